// End-to-end tests of the filter on tiny hand-built maps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "agriloc/amcl/amcl.hpp"
#include "agriloc/amcl/rng.hpp"
#include "alloc_counter.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

using test::diag_cov;
using test::odom_at;

constexpr double kPi = std::numbers::pi;

/// A recorded run: true poses, noisy odometry and simulated scans.
struct SimRun {
  std::vector<Pose2> truth;
  std::vector<OdometrySample> odom;
  std::vector<LaserScan> scans;
};

/// Drive a circle of `radius` around `centre` in `steps` steps of ~0.1 m, with
/// odometry that has a 2% scale error and random per-step noise.
SimRun make_circle_run(const OccupancyGrid& g, const LaserParams& l, Point2 centre, double radius,
                    int steps, std::uint64_t seed) {
  SimRun run;
  Rng rng(seed);
  Pose2 odom{};
  Pose2 prev{};
  for (int k = 0; k < steps; ++k) {
    const double a = 0.1 * k / radius;
    const Pose2 t{centre.x + radius * std::cos(a), centre.y + radius * std::sin(a), normalize_angle(a + kPi / 2)};
    if (k > 0) {
      Pose2 inc = prev.between(t);
      inc.x = inc.x * 1.02 + rng.normal(0.003);
      inc.y += rng.normal(0.003);
      inc.yaw += rng.normal(0.003);
      odom = odom * inc;
    }
    prev = t;
    const StampNs stamp = static_cast<StampNs>(k) * 25'000'000;
    run.truth.push_back(t);
    run.odom.push_back(odom_at(odom, stamp));
    run.scans.push_back(test::simulate_scan(g, t, l, stamp));
  }
  return run;
}

double pos_err(const Pose2& a, const Pose2& b) { return std::hypot(a.x - b.x, a.y - b.y); }

AmclParams small_params() {
  AmclParams p;
  p.min_particles = 300;
  p.max_particles = 2000;
  p.max_beams = 60;
  p.laser_likelihood_max_dist = 2.0;
  return p;
}

class PillarRoom : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    grid_ = new OccupancyGrid(test::room_with_pillars());
    laser_ = new LaserParams(test::test_laser(361));
    run_ = new SimRun(make_circle_run(*grid_, *laser_, {5.0, 5.0}, 1.5, 130, 99));
  }
  static void TearDownTestSuite() {
    delete run_;
    delete laser_;
    delete grid_;
  }
  /// Runs the filter over the whole run; returns the final position error and
  /// the largest error over the second half.
  static std::pair<double, double> track(Amcl& f) {
    double worst = 0.0;
    const std::size_t n = run_->truth.size();
    for (std::size_t k = 0; k < n; ++k) {
      f.update(run_->odom[k], run_->scans[k]);
      if (k > n / 2) worst = std::max(worst, pos_err(f.estimate().map_T_base, run_->truth[k]));
    }
    return {pos_err(f.estimate().map_T_base, run_->truth.back()), worst};
  }
  static OccupancyGrid* grid_;
  static LaserParams* laser_;
  static SimRun* run_;
};
OccupancyGrid* PillarRoom::grid_ = nullptr;
LaserParams* PillarRoom::laser_ = nullptr;
SimRun* PillarRoom::run_ = nullptr;

TEST_F(PillarRoom, ConvergesFromPerturbedStarts) {
  const Pose2 t0 = run_->truth.front();
  for (int i = 0; i < 8; ++i) {
    const double a = i * kPi / 4;
    const Pose2 start{t0.x + 0.5 * std::cos(a), t0.y + 0.5 * std::sin(a), t0.yaw + (i % 2 == 0 ? 0.25 : -0.25)};
    AmclParams p = small_params();
    p.seed = 100 + i;
    Amcl f(*grid_, p, *laser_);
    f.update_odometry(run_->odom.front());
    f.init_gaussian(start, diag_cov(0.5, 0.5, 0.25));
    const auto [final_err, worst] = track(f);
    EXPECT_LT(final_err, 0.08) << "start " << i;
    EXPECT_LT(worst, 0.15) << "start " << i;
    EXPECT_LT(std::abs(angle_diff(f.estimate().map_T_base.yaw, run_->truth.back().yaw)), 0.05);
    EXPECT_EQ(f.estimate().state, LocalizationState::kTracking);
    // Converged: KLD shrinks the set towards min_particles.
    EXPECT_LT(f.estimate().particle_count, 1000);
    EXPECT_LT(f.estimate().std_dev[0], 0.2);
  }
}

TEST(AmclGlobalInit, UniformOverFreeCellsStoredAsRuns) {
  // Free space in runs of different lengths (1 to 9 cells), cut by occupied
  // and unknown cells and by row ends, first and last cell of the grid free:
  // every particle lands on a free cell and each free cell gets its share.
  OccupancyGrid g(12, 6, 0.1, Pose2{1.0, -2.0, 0.3});
  int free_cells = 0;
  for (int r = 0; r < g.height(); ++r) {
    for (int c = 0; c < g.width(); ++c) {
      const int k = (r * g.width() + c) % 11;
      const std::int8_t v = k == 4 ? OccupancyGrid::kOccupied : (k == 9 ? OccupancyGrid::kUnknown : OccupancyGrid::kFree);
      g.set(c, r, v);
      free_cells += v == OccupancyGrid::kFree ? 1 : 0;
    }
  }
  ASSERT_EQ(g.at(0, 0), OccupancyGrid::kFree);
  ASSERT_EQ(g.at(11, 5), OccupancyGrid::kFree);
  AmclParams p = small_params();
  p.max_particles = 20000;
  p.min_particles = 100;
  LaserParams l;
  Amcl f(g, p, l);
  f.init_global();
  std::vector<int> count(g.data().size(), 0);
  for (const Particle& q : f.particles()) {
    int c = 0;
    int r = 0;
    g.world_to_cell({q.pose.x, q.pose.y}, c, r);
    ASSERT_TRUE(g.in_bounds(c, r));
    ASSERT_EQ(g.at(c, r), OccupancyGrid::kFree) << c << "," << r;
    ++count[g.index(c, r)];
  }
  const double expected = static_cast<double>(f.particles().size()) / free_cells;
  double chi2 = 0.0;
  for (std::size_t i = 0; i < count.size(); ++i) {
    if (g.data()[i] != OccupancyGrid::kFree) continue;
    chi2 += (count[i] - expected) * (count[i] - expected) / expected;
  }
  // ~58 degrees of freedom: mean 58, 99.9% quantile ~ 100.
  EXPECT_LT(chi2, 100.0) << "free cells " << free_cells;
}

TEST_F(PillarRoom, GlobalLocalisationOnAsymmetricMap) {
  AmclParams p = small_params();
  p.max_particles = 20000;
  p.min_particles = 500;
  p.update_min_d = 0.05;
  // Tempering: with the plain product over 60 beams the first update puts all
  // the weight on the single best of 20000 coarse hypotheses.
  // A broader model than the tracking defaults keeps several hypotheses alive
  // while the robot moves (the room has a 3 m-off mode that fits most beams).
  p.likelihood_effective_beams = 5.0;
  p.unconverged_effective_beams = 5.0;
  p.sigma_hit = 0.2;
  p.z_hit = 0.5;
  p.z_rand = 0.5;
  Amcl f(*grid_, p, *laser_);
  f.update_odometry(run_->odom.front());
  f.init_global();
  EXPECT_EQ(f.estimate().state, LocalizationState::kGlobal);
  EXPECT_EQ(f.estimate().particle_count, 20000);
  // Every initial particle is on a free cell.
  for (const Particle& q : f.particles()) {
    int c = 0;
    int r = 0;
    grid_->world_to_cell({q.pose.x, q.pose.y}, c, r);
    ASSERT_TRUE(grid_->in_bounds(c, r));
    ASSERT_EQ(grid_->at(c, r), OccupancyGrid::kFree);
  }
  const auto [final_err, worst] = track(f);
  (void)worst;
  EXPECT_LT(final_err, 0.1);
  EXPECT_EQ(f.estimate().state, LocalizationState::kTracking);
  EXPECT_LT(f.estimate().particle_count, 5000);
}

TEST_F(PillarRoom, BaseTLaserIsApplied) {
  LaserParams l = *laser_;
  l.base_T_laser = {0.4, 0.1, 0.2};
  const SimRun run = make_circle_run(*grid_, l, {5.0, 5.0}, 1.5, 60, 5);
  AmclParams p = small_params();
  Amcl f(*grid_, p, l);
  f.update_odometry(run.odom.front());
  f.init_gaussian(run.truth.front(), diag_cov(0.3, 0.3, 0.1));
  for (std::size_t k = 0; k < run.truth.size(); ++k) f.update(run.odom[k], run.scans[k]);
  EXPECT_LT(pos_err(f.estimate().map_T_base, run.truth.back()), 0.08);
  EXPECT_LT(std::abs(angle_diff(f.estimate().map_T_base.yaw, run.truth.back().yaw)), 0.04);
}

TEST_F(PillarRoom, BeamModelTracks) {
  AmclParams p = small_params();
  p.laser_model_type = LaserModel::kBeam;
  p.max_particles = 500;
  p.min_particles = 200;
  p.max_beams = 30;
  p.laser_max_range = 12.0;
  Amcl f(*grid_, p, *laser_);
  f.update_odometry(run_->odom.front());
  f.init_gaussian(run_->truth.front(), diag_cov(0.2, 0.2, 0.1));
  for (std::size_t k = 0; k < 60; ++k) f.update(run_->odom[k], run_->scans[k]);
  EXPECT_LT(pos_err(f.estimate().map_T_base, run_->truth[59]), 0.1);
}

TEST_F(PillarRoom, BeamSkippingSkipsUnexplainedBeams) {
  AmclParams p = small_params();
  p.do_beamskip = true;
  p.laser_model_type = LaserModel::kLikelihoodFieldProb;
  Amcl f(*grid_, p, *laser_);
  f.update_odometry(run_->odom.front());
  f.init_gaussian(run_->truth.front(), diag_cov(0.05, 0.05, 0.02));
  for (std::size_t k = 0; k < 5; ++k) f.update(run_->odom.front(), run_->scans.front(), true);
  ASSERT_EQ(f.estimate().state, LocalizationState::kTracking);
  // A person in front of the robot: the first third of the scan (20 of the 60
  // beams used) ends 0.5 m away in free space, > beam_skip_distance from any obstacle.
  LaserScan s = run_->scans.front();
  for (int i = 0; i < s.count / 3; ++i) s.ranges_m[static_cast<std::size_t>(i)] = 0.5F;
  f.update(run_->odom.front(), s, true);
  EXPECT_GE(f.estimate().beams_skipped, 18);
  EXPECT_LE(f.estimate().beams_skipped, 20);
  EXPECT_EQ(f.estimate().beams_used, 60 - f.estimate().beams_skipped);
  EXPECT_LT(pos_err(f.estimate().map_T_base, run_->truth.front()), 0.05);
  // Without beam skipping the same scan pulls the estimate less well: all 60 used.
  AmclParams q = small_params();
  Amcl g(*grid_, q, *laser_);
  g.update_odometry(run_->odom.front());
  g.init_gaussian(run_->truth.front(), diag_cov(0.05, 0.05, 0.02));
  g.update(run_->odom.front(), s, true);
  EXPECT_EQ(g.estimate().beams_skipped, 0);
  EXPECT_EQ(g.estimate().beams_used, 60);
}

TEST_F(PillarRoom, DeterministicForASeed) {
  auto trajectory = [](std::int64_t seed) {
    AmclParams p = small_params();
    p.seed = seed;
    Amcl f(*grid_, p, *laser_);
    f.update_odometry(run_->odom.front());
    f.init_gaussian(run_->truth.front(), diag_cov(0.3, 0.3, 0.1));
    std::vector<Pose2> out;
    for (std::size_t k = 0; k < 40; ++k) {
      f.update(run_->odom[k], run_->scans[k]);
      out.push_back(f.estimate().map_T_base);
    }
    return out;
  };
  const auto a = trajectory(1);
  const auto b = trajectory(1);
  const auto c = trajectory(2);
  ASSERT_EQ(a.size(), b.size());
  bool differs = false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].x, b[k].x);
    EXPECT_EQ(a[k].y, b[k].y);
    EXPECT_EQ(a[k].yaw, b[k].yaw);
    differs = differs || a[k].x != c[k].x;
  }
  EXPECT_TRUE(differs);
}

TEST_F(PillarRoom, ZeroAllocationsPerUpdate) {
  AmclParams p = small_params();
  p.recovery_alpha_slow = 0.001;
  p.recovery_alpha_fast = 0.1;
  p.do_beamskip = true;
  Amcl f(*grid_, p, *laser_);
  f.update_odometry(run_->odom.front());
  const agriloc::test::AllocCounter c;
  f.init_gaussian(run_->truth.front(), diag_cov(0.3, 0.3, 0.1));
  std::size_t ran = 0;
  for (std::size_t k = 0; k < run_->truth.size(); ++k) {
    ran += f.update(run_->odom[k], run_->scans[k], k % 3 == 0) ? 1U : 0U;
    if (k == 60) {
      // Kidnap: scans from elsewhere make w_fast drop and trigger injections.
      for (std::size_t j = 0; j < 10; ++j) f.update(run_->odom[k], run_->scans[(k + 40 + j) % run_->scans.size()], true);
    }
    if (k == 100) f.init_global();  // re-initialisation request mid-run
    if (k % 20 == 0) {
      f.inject_gaussian(run_->truth[k], diag_cov(0.2, 0.2, 0.1), 0.1);
      for (Particle& q : f.particles()) q.weight *= 1.0 + 0.01 * q.pose.x;
      f.recompute_estimate();
    }
  }
  f.init_gaussian(run_->truth.back(), diag_cov(0.3, 0.3, 0.1));
  f.request_update();
  ran += f.update(run_->odom.back(), run_->scans.back()) ? 1U : 0U;
  EXPECT_EQ(c.thread_allocations(), 0U);
  EXPECT_GT(ran, 60U);
  EXPECT_GT(f.stats().resamples, 50U);
  EXPECT_GT(f.stats().injected_particles, 0U);
}

TEST(AmclFilter, ZeroAllocationsBeamModel) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams l = test::test_laser(181);
  AmclParams p = small_params();
  p.laser_model_type = LaserModel::kBeam;
  p.max_particles = 300;
  p.max_beams = 20;
  Amcl f(g, p, l);
  const SimRun run = make_circle_run(g, l, {5.0, 5.0}, 1.5, 20, 3);
  f.update_odometry(run.odom.front());
  f.init_gaussian(run.truth.front(), diag_cov(0.2, 0.2, 0.1));
  const agriloc::test::AllocCounter c;
  for (std::size_t k = 0; k < run.truth.size(); ++k) f.update(run.odom[k], run.scans[k], true);
  EXPECT_EQ(c.thread_allocations(), 0U);
}

TEST(AmclFilter, UpdateGatingAndForcedUpdates) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams l = test::test_laser(181);
  AmclParams p = small_params();
  Amcl f(g, p, l);
  const Pose2 truth{5.0, 5.0, 0.0};
  const LaserScan s = test::simulate_scan(g, truth, l);
  EXPECT_FALSE(f.update(odom_at({}), s));  // not initialised
  EXPECT_FALSE(f.initialized());
  f.update_odometry(odom_at({}));
  f.init_gaussian(truth, diag_cov(0.1, 0.1, 0.05));
  EXPECT_TRUE(f.update(odom_at({}), s));  // first update after init is forced
  EXPECT_FALSE(f.update(odom_at({0.1, 0.0, 0.0}, 5), s));  // 0.1 m < update_min_d
  // Between updates the estimate follows odometry.
  const Pose2 before = f.estimate().map_T_base;
  EXPECT_FALSE(f.update(odom_at({0.15, 0.0, 0.3}, 6), s));
  EXPECT_NEAR(f.estimate().map_T_base.x - before.x, 0.05 * std::cos(before.yaw) , 0.01);
  EXPECT_EQ(f.estimate().stamp_ns, 6);
  EXPECT_TRUE(f.update(odom_at({0.21, 0.0, 0.0}), s));  // 0.21 m >= 0.2
  EXPECT_TRUE(f.update(odom_at({0.21, 0.0, 0.51}), s));  // turned 0.51 rad >= 0.5
  EXPECT_FALSE(f.update(odom_at({0.21, 0.0, 0.51}), s));
  EXPECT_TRUE(f.update(odom_at({0.21, 0.0, 0.51}), s, true));  // forced
  f.request_update();
  EXPECT_TRUE(f.update(odom_at({0.21, 0.0, 0.51}), s));
  EXPECT_FALSE(f.update(odom_at({0.21, 0.0, 0.51}), s));
  EXPECT_EQ(f.stats().filter_updates, 5U);
}

TEST(AmclFilter, InvalidScansAreCountedAndWeightsSurviveFewHits) {
  const OccupancyGrid g = test::room(10.0);
  const LaserParams l = test::test_laser(181);
  Amcl f(g, small_params(), l);
  f.update_odometry(odom_at({}));
  f.init_gaussian({5.0, 5.0, 0.0}, diag_cov(0.3, 0.3, 0.1));
  LaserScan s = test::simulate_scan(g, {5.0, 5.0, 0.0}, l);
  LaserScan none = s;
  for (auto& r : none.ranges_m) r = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(f.update(odom_at({}), none, true));
  EXPECT_EQ(f.stats().invalid_scans, 1U);
  // Only 4 beams hit (plantation at night: most beams see nothing).
  LaserScan few = none;
  for (int i : {10, 60, 120, 170}) few.ranges_m[static_cast<std::size_t>(i)] = s.ranges_m[static_cast<std::size_t>(i)];
  EXPECT_TRUE(f.update(odom_at({}), few, true));
  EXPECT_EQ(f.estimate().beams_used, 4);
  EXPECT_GT(f.estimate().effective_sample_size, 5.0);
  double sum = 0.0;
  for (const Particle& q : f.particles()) {
    ASSERT_TRUE(std::isfinite(q.weight));
    sum += q.weight;
  }
  EXPECT_NEAR(sum, 1.0, 1e-9);
  // max_beams subsampling over the valid beams.
  EXPECT_TRUE(f.update(odom_at({}), s, true));
  EXPECT_EQ(f.estimate().beams_used, 60);
}

TEST(AmclFilter, ClusterCovarianceIsOfTheHeaviestClusterOnly) {
  const OccupancyGrid g = test::room(10.0);
  AmclParams p = small_params();
  p.min_particles = 1000;
  p.max_particles = 1000;
  Amcl f(g, p, test::test_laser());
  f.update_odometry(odom_at({}));
  f.init_gaussian({2.0, 2.0, 0.0}, diag_cov(0.1, 0.1, 0.05));
  // 70 % of the weight in a tight cluster at (2, 2), 30 % far away at (8, 8).
  auto ps = f.particles();
  Rng r(4);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const bool heavy = i < 500;
    ps[i].pose = heavy ? Pose2{2.0 + r.normal(0.05), 2.0 + r.normal(0.02), r.normal(0.03)}
                       : Pose2{8.0 + r.normal(0.05), 8.0 + r.normal(0.05), 1.0};
    ps[i].weight = heavy ? 0.7 / 500.0 : 0.3 / 500.0;
  }
  f.recompute_estimate();
  const AmclEstimate& e = f.estimate();
  EXPECT_EQ(e.cluster_count, 2);
  EXPECT_NEAR(e.cluster_weight, 0.7, 1e-9);
  EXPECT_NEAR(e.second_cluster_weight, 0.3, 1e-9);
  EXPECT_EQ(e.state, LocalizationState::kAmbiguous);
  EXPECT_NEAR(e.map_T_base.x, 2.0, 0.01);
  EXPECT_NEAR(e.map_T_base.y, 2.0, 0.01);
  EXPECT_NEAR(std::sqrt(e.cov[0]), 0.05, 0.006);
  EXPECT_NEAR(std::sqrt(e.cov[4]), 0.02, 0.003);
  EXPECT_NEAR(std::sqrt(e.cov[8]), 0.03, 0.004);
  EXPECT_DOUBLE_EQ(e.cov[1], e.cov[3]);
  // The whole set's x std would be ~2.8 m.
  EXPECT_LT(e.std_dev[0], 0.1);
}

TEST(AmclFilter, ClusteringAcrossPlusMinusPi) {
  const OccupancyGrid g = test::room(10.0);
  AmclParams p = small_params();
  p.min_particles = 400;
  p.max_particles = 400;
  Amcl f(g, p, test::test_laser());
  f.update_odometry(odom_at({}));
  f.init_gaussian({5.0, 5.0, kPi}, diag_cov(0.05, 0.05, 0.05));
  auto ps = f.particles();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    // Alternate just below +pi and just above -pi.
    const double off = 0.01 + 0.0001 * static_cast<double>(i % 50);
    ps[i].pose = {5.0 + 0.001 * static_cast<double>(i % 7), 5.0, i % 2 == 0 ? kPi - off : -kPi + off};
    ps[i].weight = 1.0;
  }
  f.recompute_estimate();
  const AmclEstimate& e = f.estimate();
  EXPECT_EQ(e.cluster_count, 1);
  EXPECT_NEAR(e.cluster_weight, 1.0, 1e-9);
  EXPECT_NEAR(std::abs(e.map_T_base.yaw), kPi, 0.005);  // circular mean, not 0
  EXPECT_LT(e.std_dev[2], 0.04);                      // wrapped deviations
}

TEST(AmclFilter, InjectGaussianReplacesLowestWeights) {
  const OccupancyGrid g = test::room(10.0);
  AmclParams p = small_params();
  p.min_particles = 100;
  p.max_particles = 100;
  Amcl f(g, p, test::test_laser());
  f.update_odometry(odom_at({}));
  f.init_gaussian({5.0, 5.0, 0.0}, diag_cov(0.2, 0.2, 0.1));
  auto ps = f.particles();
  for (std::size_t i = 0; i < ps.size(); ++i) ps[i].weight = static_cast<double>(i + 1);
  f.recompute_estimate();
  const double w_top = f.particles()[99].weight;
  f.inject_gaussian({2.0, 8.0, 1.0}, diag_cov(0.01, 0.01, 0.01), 0.25);
  int injected = 0;
  double sum = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    sum += ps[i].weight;
    if (std::hypot(ps[i].pose.x - 2.0, ps[i].pose.y - 8.0) < 0.1) {
      ++injected;
      EXPECT_LT(i, 25U);  // the 25 lightest were replaced
      EXPECT_NEAR(ps[i].weight, 0.25 / 25.0, 1e-12);
    }
  }
  EXPECT_EQ(injected, 25);
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_GT(ps[99].weight, 0.0);
  EXPECT_LT(ps[99].weight, w_top);  // survivors scaled to 0.75 in total
}

TEST(AmclFilter, KidnapTriggersRandomInjection) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams l = test::test_laser(181);
  AmclParams p = small_params();
  p.recovery_alpha_slow = 0.001;
  p.recovery_alpha_fast = 0.1;
  Amcl f(g, p, l);
  f.update_odometry(odom_at({}));
  const Pose2 a{3.0, 5.0, 0.0};
  const Pose2 b{8.0, 1.5, 2.0};
  f.init_gaussian(a, diag_cov(0.1, 0.1, 0.05));
  const LaserScan sa = test::simulate_scan(g, a, l);
  const LaserScan sb = test::simulate_scan(g, b, l);
  for (int k = 0; k < 20; ++k) f.update(odom_at({}), sa, true);
  EXPECT_EQ(f.stats().injected_particles, 0U);
  for (int k = 0; k < 40; ++k) f.update(odom_at({}), sb, true);
  EXPECT_GT(f.stats().injected_particles, 100U);
}

TEST(AmclFilterDeathTest, ConfigurationErrorsNameTheParameter) {
  const OccupancyGrid g = test::room(5.0);
  AmclParams p;
  p.min_particles = 3000;
  p.max_particles = 2000;
  // The loader rejects this file; built in code, it is a broken invariant.
  EXPECT_DEATH(Amcl(g, p, test::test_laser()), "amcl.min_particles: min_particles must not exceed max_particles");
  OccupancyGrid full(10, 10, 0.1, Pose2{});
  for (auto& v : full.data()) v = OccupancyGrid::kOccupied;
  EXPECT_THROW(Amcl(full, AmclParams{}, test::test_laser()), std::invalid_argument);
}

}  // namespace
}  // namespace agriloc::amcl
