// NDT registration: recovery of known offsets from perturbed starts, analytic
// derivatives against finite differences, degeneracy in a corridor, fitness
// acceptance, zero allocation and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <span>
#include <vector>

#include "agriloc/ndt/ndt_matcher.hpp"
#include "alloc_counter.hpp"
#include "synthetic_world.hpp"

namespace agriloc::ndt {
namespace {

class PlantationFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    world_ = testing::plantation(60.0, 50.0);
    grid_ = testing::rasterize(world_, 0.05);
    map_ = std::make_unique<NdtMap>(grid_, params_);
    matcher_ = std::make_unique<NdtMatcher>(*map_, params_);
  }
  testing::World world_;
  OccupancyGrid grid_;
  NdtParams params_{};
  std::unique_ptr<NdtMap> map_;
  std::unique_ptr<NdtMatcher> matcher_;
};

// Between two palm rows (rows are 7.8 m apart, palms start at y = 3).
constexpr Pose2 kTruth{25.3, 6.9, 0.2};

TEST_F(PlantationFixture, RecoversKnownOffsetsFromPerturbedStarts) {
  const LaserScan scan = testing::simulate_scan(world_, kTruth, 1081, 1.5 * std::numbers::pi, 30.0, 0.01);
  ASSERT_GT(matcher_->set_scan(scan, Pose2{}), 100);
  const Pose2 offsets[] = {{0.3, 0.0, 0.0},  {0.0, -0.3, 0.0},  {0.0, 0.0, 0.08},
                           {-0.25, 0.2, -0.05}, {0.4, 0.3, 0.1}, {-0.1, -0.35, 0.06}};
  for (const Pose2& o : offsets) {
    const Pose2 start{kTruth.x + o.x, kTruth.y + o.y, kTruth.yaw + o.yaw};
    const NdtResult r = matcher_->align(start);
    SCOPED_TRACE(::testing::Message() << "offset " << o.x << " " << o.y << " " << o.yaw);
    EXPECT_TRUE(r.ran);
    EXPECT_TRUE(r.accepted);
    EXPECT_TRUE(r.converged);
    EXPECT_NEAR(r.map_T_base.x, kTruth.x, 0.02);
    EXPECT_NEAR(r.map_T_base.y, kTruth.y, 0.02);
    EXPECT_NEAR(angle_diff(r.map_T_base.yaw, kTruth.yaw), 0.0, 0.004);
    EXPECT_LT(r.fitness_m2, 0.01);
    EXPECT_GT(r.inlier_fraction, 0.9);
    EXPECT_LE(r.iterations, 3 * params_.max_iterations);
    EXPECT_EQ(r.weak_mask, 0);
    // Covariance is symmetric positive definite.
    EXPECT_GT(r.cov[0], 0.0);
    EXPECT_GT(r.cov[4], 0.0);
    EXPECT_GT(r.cov[8], 0.0);
    EXPECT_DOUBLE_EQ(r.cov[1], r.cov[3]);
  }
}

TEST_F(PlantationFixture, StepIsClippedToStepSize) {
  const LaserScan scan = testing::simulate_scan(world_, kTruth);
  NdtParams p = params_;
  p.max_iterations = 1;
  p.levels = 1;
  const NdtMap coarse(grid_, p);
  NdtMatcher one(coarse, p);
  one.set_scan(scan, Pose2{});
  const Pose2 start{kTruth.x + 0.5, kTruth.y, kTruth.yaw};
  const NdtResult r = one.align(start);
  EXPECT_EQ(r.iterations, 1);
  const double moved = std::hypot(r.map_T_base.x - start.x, r.map_T_base.y - start.y,
                                  r.map_T_base.yaw - start.yaw);
  EXPECT_GT(moved, 0.0);
  EXPECT_LE(moved, p.step_size + 1e-12);
  EXPECT_LT(r.map_T_base.x, start.x);  // towards the truth
}

TEST_F(PlantationFixture, GradientAndHessianMatchFiniteDifferences) {
  // The score is piecewise smooth (points jump between cells), so the check
  // uses only points that stay in the same cell of every grid under all the
  // perturbations.
  const LaserScan scan = testing::simulate_scan(world_, kTruth);
  matcher_->set_scan(scan, Pose2{});
  const std::vector<Point2> all(matcher_->points().begin(), matcher_->points().end());
  const Pose2 at{kTruth.x + 0.07, kTruth.y - 0.05, kTruth.yaw + 0.02};
  constexpr double kH = 1e-6;
  std::vector<Pose2> probes{at};
  for (int i = 0; i < 3; ++i) {
    for (double sign : {-1.0, 1.0}) {
      Pose2 q = at;
      (i == 0 ? q.x : (i == 1 ? q.y : q.yaw)) += sign * kH;
      probes.push_back(q);
    }
  }
  for (int level = 0; level < map_->levels(); ++level) {
    SCOPED_TRACE(level);
    std::vector<Point2> stable;
    for (const Point2& p : all) {
      bool same = true;
      for (int k = 0; k < map_->grids_per_level() && same; ++k) {
        const Point2 w0 = at * p;
        const NdtCell* c0 = map_->grid(level, k).lookup(w0.x, w0.y, map_->cells());
        for (const Pose2& q : probes) {
          const Point2 wq = q * p;
          same = same && map_->grid(level, k).lookup(wq.x, wq.y, map_->cells()) == c0;
        }
      }
      if (same) stable.push_back(p);
    }
    ASSERT_GT(stable.size(), all.size() / 2);
    matcher_->set_points(stable);
    const ScoreDerivatives d = matcher_->evaluate(at, level);
    EXPECT_LT(d.score, 0.0);
    for (int i = 0; i < 3; ++i) {
      const ScoreDerivatives dm = matcher_->evaluate(probes[static_cast<std::size_t>(1 + 2 * i)], level);
      const ScoreDerivatives dp = matcher_->evaluate(probes[static_cast<std::size_t>(2 + 2 * i)], level);
      const double g_fd = (dp.score - dm.score) / (2.0 * kH);
      const auto ui = static_cast<std::size_t>(i);
      EXPECT_NEAR(d.gradient[ui], g_fd, 1e-4 * (1.0 + std::abs(g_fd)));
      for (int j = 0; j < 3; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        const double h_fd = (dp.gradient[uj] - dm.gradient[uj]) / (2.0 * kH);
        EXPECT_NEAR(d.hessian[ui * 3 + uj], h_fd, 1e-4 * (1.0 + std::abs(h_fd)));
      }
    }
  }
}

// Term-by-term score, gradient, Hessian and information of one level
// (Magnusson 2009 reduced to SE(2)), with std::exp: the reference for the
// vectorised kernel (cells two per register, per-point moments, padding).
ScoreDerivatives reference_derivatives(const NdtMap& map, std::span<const Point2> points, const Pose2& pose,
                                       int level) {
  const LevelConstants& k = map.constants(level);
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  ScoreDerivatives d;
  for (const Point2& p : points) {
    const double rx = c * p.x - s * p.y;
    const double ry = s * p.x + c * p.y;
    const double x = pose.x + rx;
    const double y = pose.y + ry;
    for (int g = 0; g < map.grids_per_level(); ++g) {
      const NdtCell* cell = map.grid(level, g).lookup(x, y, map.cells());
      if (cell == nullptr) continue;
      const double qx = x - cell->mean_x_m;
      const double qy = y - cell->mean_y_m;
      const double cq[2] = {cell->inv_xx * qx + cell->inv_xy * qy, cell->inv_xy * qx + cell->inv_yy * qy};
      const double e = std::exp(-0.5 * k.d2 * (qx * cq[0] + qy * cq[1]));
      const double f = -k.d1 * k.d2 * e;
      const double jx[3] = {1.0, 0.0, -ry};  // d(x, y)/d(x, y, yaw)
      const double jy[3] = {0.0, 1.0, rx};
      const double inv[2][2] = {{cell->inv_xx, cell->inv_xy}, {cell->inv_xy, cell->inv_yy}};
      const double geo[2][2] = {{cell->geo_xx, cell->geo_xy}, {cell->geo_xy, cell->geo_yy}};
      double a[3];
      for (int i = 0; i < 3; ++i) a[i] = cq[0] * jx[i] + cq[1] * jy[i];
      d.score += k.d1 * e;
      for (int i = 0; i < 3; ++i) {
        d.gradient[static_cast<std::size_t>(i)] += f * a[i];
        for (int j = 0; j < 3; ++j) {
          const double ji[2] = {jx[i], jy[i]};
          const double jj[2] = {jx[j], jy[j]};
          double jcj = 0.0;
          double jgj = 0.0;
          for (int u = 0; u < 2; ++u) {
            for (int v = 0; v < 2; ++v) {
              jcj += ji[u] * inv[u][v] * jj[v];
              jgj += ji[u] * geo[u][v] * jj[v];
            }
          }
          const double second = (i == 2 && j == 2) ? -(cq[0] * rx + cq[1] * ry) : 0.0;  // q^T C d2T/dyaw2
          d.hessian[static_cast<std::size_t>(i * 3 + j)] += f * (jcj + second - k.d2 * a[i] * a[j]);
          d.information[static_cast<std::size_t>(i * 3 + j)] += e * jgj;
        }
      }
    }
  }
  return d;
}

TEST_F(PlantationFixture, VectorisedKernelMatchesTermByTermReferenceForEveryGridCount) {
  const LaserScan scan = testing::simulate_scan(world_, kTruth, 1081, 1.5 * std::numbers::pi, 30.0, 0.01);
  for (const std::int64_t grids : {1, 2, 4}) {
    NdtParams p = params_;
    p.overlap_grids = grids;
    p.max_points = 1081;
    p.min_point_spacing_m = 0.0;
    const NdtMap map(grid_, p);
    NdtMatcher m(map, p);
    const int n = m.set_scan(scan, Pose2{});
    // Odd and even point counts (the kernel pads to pairs).
    for (const int count : {n, n - 1}) {
      const std::vector<Point2> pts(m.points().begin(), m.points().begin() + count);
      NdtMatcher sub(map, p);
      sub.set_points(pts);
      for (const Pose2& at : {Pose2{kTruth.x + 0.07, kTruth.y - 0.05, kTruth.yaw + 0.02},
                              Pose2{kTruth.x - 0.3, kTruth.y + 0.2, kTruth.yaw - 0.05}}) {
        for (int level = 0; level < map.levels(); ++level) {
          SCOPED_TRACE(::testing::Message() << "grids " << grids << " points " << count << " level " << level);
          const ScoreDerivatives got = sub.evaluate(at, level);
          const ScoreDerivatives want = reference_derivatives(map, pts, at, level);
          // fast exp: relative error < 3e-8 per term
          EXPECT_NEAR(got.score, want.score, 1e-6 * std::abs(want.score));
          double gmax = 0.0, hmax = 0.0, imax = 0.0;
          for (std::size_t i = 0; i < 9; ++i) {
            if (i < 3) gmax = std::max(gmax, std::abs(want.gradient[i]));
            hmax = std::max(hmax, std::abs(want.hessian[i]));
            imax = std::max(imax, std::abs(want.information[i]));
          }
          for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(got.gradient[i], want.gradient[i], 1e-6 * gmax);
          for (std::size_t i = 0; i < 9; ++i) {
            EXPECT_NEAR(got.hessian[i], want.hessian[i], 1e-6 * hmax);
            EXPECT_NEAR(got.information[i], want.information[i], 1e-6 * imax);
          }
        }
      }
    }
  }
}

TEST_F(PlantationFixture, RejectsAWrongPlaceByFitness) {
  const LaserScan scan = testing::simulate_scan(world_, kTruth);
  NdtParams p = params_;
  p.fitness_score_threshold = 0.05;
  NdtMatcher m(*map_, p);
  m.set_scan(scan, Pose2{});
  const NdtResult good = m.align({kTruth.x + 0.1, kTruth.y, kTruth.yaw});
  EXPECT_TRUE(good.accepted);
  const NdtResult bad = m.align({kTruth.x + 3.0, kTruth.y + 2.0, kTruth.yaw + 0.6});
  EXPECT_TRUE(bad.ran);
  EXPECT_FALSE(bad.accepted);
  EXPECT_GT(bad.fitness_m2, 0.05);
}

TEST_F(PlantationFixture, AGuessFarOffTheMapIsRejectedNotACrash) {
  const LaserScan scan = testing::simulate_scan(world_, kTruth);
  matcher_->set_scan(scan, Pose2{});
  for (const Pose2& guess : {Pose2{1e12, -1e12, 0.3}, Pose2{3e9, 5.0, 0.0}, Pose2{-500.0, 7.0, 1.0}}) {
    const NdtResult r = matcher_->align(guess);
    EXPECT_TRUE(r.ran);
    EXPECT_FALSE(r.accepted);
    EXPECT_EQ(r.score, 0.0);  // no point in any cell
  }
}

TEST_F(PlantationFixture, TooFewPointsDoesNotRun) {
  LaserScan scan;
  scan.count = 100;
  scan.angle_increment_rad = 0.01;
  scan.range_max_m = 30.0;
  for (auto& r : scan.ranges_m) r = std::numeric_limits<float>::infinity();
  EXPECT_EQ(matcher_->set_scan(scan, Pose2{}), 0);
  const NdtResult r = matcher_->align(kTruth);
  EXPECT_FALSE(r.ran);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.map_T_base.x, kTruth.x);
}

TEST_F(PlantationFixture, ZeroAllocationAndDeterministic) {
  const LaserScan scan = testing::simulate_scan(world_, kTruth, 1081, 1.5 * std::numbers::pi, 30.0, 0.01);
  const Pose2 start{kTruth.x + 0.2, kTruth.y - 0.1, kTruth.yaw + 0.03};
  matcher_->set_scan(scan, Pose2{});
  const NdtResult first = matcher_->align(start);
  const test::AllocCounter counter;
  matcher_->set_scan(scan, Pose2{});
  const NdtResult second = matcher_->align(start);
  EXPECT_EQ(counter.thread_allocations(), 0u);
  EXPECT_EQ(std::memcmp(&first, &second, sizeof(NdtResult)), 0);
}

TEST_F(PlantationFixture, SubsamplesToMaxPointsAndFiltersRanges) {
  LaserScan scan = testing::simulate_scan(world_, kTruth);
  NdtParams p = params_;
  p.max_points = 50;
  p.min_point_spacing_m = 0.0;
  p.max_range_m = 10.0;
  NdtMatcher m(*map_, p);
  EXPECT_EQ(m.set_scan(scan, Pose2{}), 50);
  for (const Point2& q : m.points()) EXPECT_LT(std::hypot(q.x, q.y), 10.0);
  scan.ranges_m[0] = std::numeric_limits<float>::quiet_NaN();
  scan.ranges_m[1] = -std::numeric_limits<float>::infinity();
  EXPECT_EQ(m.set_scan(scan, Pose2{}), 50);
}

TEST(NdtCorridor, ReportsTheWeakAxisAndDoesNotDriftAlongIt) {
  // 60 m corridor, 4 m wide, range limited to 10 m: no end wall is visible.
  const testing::World w = testing::corridor(60.0, 2.0);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  NdtParams p;
  const NdtMap map(g, p);
  NdtMatcher m(map, p);
  const double yc = w.height_m / 2.0;
  const Pose2 truth{30.0, yc + 0.4, 0.05};
  const LaserScan scan = testing::simulate_scan(w, truth, 1081, 1.5 * std::numbers::pi, 10.0, 0.005);
  ASSERT_GT(m.set_scan(scan, Pose2{}), 50);
  const Pose2 start{truth.x + 0.3, truth.y - 0.15, truth.yaw + 0.03};
  const NdtResult r = m.align(start);
  EXPECT_TRUE(r.accepted);
  EXPECT_NEAR(r.map_T_base.y, truth.y, 0.02);  // cross-corridor corrected
  EXPECT_NEAR(angle_diff(r.map_T_base.yaw, truth.yaw), 0.0, 0.005);
  EXPECT_NEAR(r.map_T_base.x, start.x, 0.02);  // along-corridor kept (the prior)
  EXPECT_NE(r.weak_mask, 0);
  EXPECT_LT(r.eig_along, 0.01 * r.eig_cross);
  EXPECT_NEAR(std::abs(r.weak_axis_yaw_rad), 0.0, 0.05);  // weak axis along x
  // The weak axis gets the floored eigenvalue: a much larger variance.
  EXPECT_GT(r.cov[0], 20.0 * r.cov[4]);
}

}  // namespace
}  // namespace agriloc::ndt
