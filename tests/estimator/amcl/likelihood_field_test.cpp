#include "agriloc/amcl/likelihood_field.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "agriloc/amcl/rng.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

TEST(AmclDistanceTransform, MatchesBruteForceOnRandomGrids) {
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const int w = 5 + static_cast<int>(rng.below(30));
    const int h = 5 + static_cast<int>(rng.below(30));
    std::vector<std::uint8_t> occ(static_cast<std::size_t>(w * h));
    for (auto& o : occ) o = rng.uniform() < 0.03 ? 1 : 0;
    occ[rng.below(occ.size())] = 1;
    const std::vector<float> d2 = squared_distance_transform(occ, w, h);
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        double best = std::numeric_limits<double>::infinity();
        for (int r2 = 0; r2 < h; ++r2) {
          for (int c2 = 0; c2 < w; ++c2) {
            if (occ[static_cast<std::size_t>(r2 * w + c2)] == 0) continue;
            best = std::min(best, static_cast<double>((c - c2) * (c - c2) + (r - r2) * (r - r2)));
          }
        }
        ASSERT_DOUBLE_EQ(d2[static_cast<std::size_t>(r * w + c)], best) << c << "," << r;
      }
    }
  }
}

TEST(AmclDistanceTransform, NoObstacleGivesLargeValue) {
  std::vector<std::uint8_t> occ(12, 0);
  const std::vector<float> d2 = squared_distance_transform(occ, 4, 3);
  for (const float v : d2) EXPECT_GE(v, 25.0F);
}

OccupancyGrid single_obstacle_grid() {
  // 20 x 10 cells of 0.1 m, origin at (-1, -0.5); obstacle in cell (5, 5).
  OccupancyGrid g(20, 10, 0.1, Pose2{-1.0, -0.5, 0.0});
  for (auto& v : g.data()) v = OccupancyGrid::kFree;
  g.set(5, 5, OccupancyGrid::kOccupied);
  return g;
}

TEST(AmclLikelihoodField, DistancesAreBetweenCellCentresAndSaturate) {
  const OccupancyGrid g = single_obstacle_grid();
  LikelihoodFieldParams p;
  p.max_dist_m = 0.5;
  const LikelihoodField f(g, p);
  EXPECT_FLOAT_EQ(f.distance_m(5, 5), 0.0F);
  EXPECT_NEAR(f.distance_m(8, 5), 0.3, 1e-6);
  EXPECT_NEAR(f.distance_m(6, 6), std::sqrt(0.02), 1e-6);
  EXPECT_FLOAT_EQ(f.distance_m(15, 5), 0.5F);   // 1.0 m away: saturated
  EXPECT_FLOAT_EQ(f.distance_m(-1, 5), 0.5F);   // padding
  EXPECT_FLOAT_EQ(f.distance_m(-50, 500), 0.5F);  // clamped to padding
  EXPECT_FLOAT_EQ(f.log_likelihood(-1, -1), f.saturated_log_likelihood());
  EXPECT_EQ(f.padded_width(), 22);
  EXPECT_EQ(f.key_table().size(), 22U * 12U);
}

TEST(AmclLikelihoodField, RosCellCentresNoHalfCellOffset) {
  // The obstacle cell (5, 5) spans world [-0.5, -0.4) x [0.0, 0.1); its centre
  // is (-0.45, 0.05). nav2 would put it at the corner (-0.5, 0.0).
  const OccupancyGrid g = single_obstacle_grid();
  const Point2 c = g.cell_center(5, 5);
  EXPECT_NEAR(c.x, -0.45, 1e-12);
  EXPECT_NEAR(c.y, 0.05, 1e-12);
  int col = 0;
  int row = 0;
  g.world_to_cell({-0.41, 0.09}, col, row);
  EXPECT_EQ(col, 5);
  EXPECT_EQ(row, 5);
  g.world_to_cell({-0.5 - 1e-9, 0.0}, col, row);  // just left of the corner: previous cell
  EXPECT_EQ(col, 4);
  // A point 0.3 m right of the obstacle centre lands in the cell whose distance is 0.3.
  LikelihoodFieldParams p;
  const LikelihoodField f(g, p);
  g.world_to_cell({-0.45 + 0.3, 0.05}, col, row);
  EXPECT_NEAR(f.distance_m(col, row), 0.3, 1e-6);
  // Rotated origin: centres follow the origin pose.
  OccupancyGrid r(4, 4, 0.5, Pose2{1.0, 2.0, std::numbers::pi / 2.0});
  const Point2 rc = r.cell_center(0, 0);
  EXPECT_NEAR(rc.x, 1.0 - 0.25, 1e-12);
  EXPECT_NEAR(rc.y, 2.0 + 0.25, 1e-12);
}

TEST(AmclLikelihoodField, LogLikelihoodIsTheNormalisedMixture) {
  const OccupancyGrid g = single_obstacle_grid();
  LikelihoodFieldParams p;
  p.z_hit = 0.8;
  p.z_rand = 0.2;
  p.sigma_hit_m = 0.1;
  p.range_max_m = 20.0;
  p.max_dist_m = 2.0;
  const LikelihoodField f(g, p);
  const double norm = 1.0 / (std::sqrt(2.0 * std::numbers::pi) * 0.1);
  const double at0 = std::log(0.8 * norm + 0.2 / 20.0);
  const double at03 = std::log(0.8 * norm * std::exp(-0.5 * 9.0) + 0.2 / 20.0);
  EXPECT_NEAR(f.log_likelihood(5, 5), at0, 1e-5);
  EXPECT_NEAR(f.log_likelihood(8, 5), at03, 1e-5);
  EXPECT_NEAR(f.log_likelihood_of_distance(0.3), at03, 1e-5);
  // Far away: the z_rand floor (the Gaussian term is ~0 at 1.5 m).
  EXPECT_NEAR(f.log_likelihood(19, 0), std::log(0.2 / 20.0), 1e-4);
}

TEST(AmclLikelihoodField, UnknownCellsAreNotObstacles) {
  OccupancyGrid g(10, 10, 0.1, Pose2{});
  g.set(2, 2, OccupancyGrid::kOccupied);  // others stay unknown (-1)
  g.set(7, 7, 50);                        // below occupied_thresh 65
  const LikelihoodField f(g, LikelihoodFieldParams{});
  EXPECT_NEAR(f.distance_m(7, 7), std::hypot(0.5, 0.5), 1e-6);
  EXPECT_THROW(LikelihoodField(OccupancyGrid{}, LikelihoodFieldParams{}), std::invalid_argument);
}

OccupancyGrid random_grid(Rng& rng, int w, int h, double res) {
  OccupancyGrid g(w, h, res, Pose2{});
  for (auto& v : g.data()) v = rng.uniform() < 0.02 ? OccupancyGrid::kOccupied : OccupancyGrid::kFree;
  g.set(static_cast<int>(rng.below(static_cast<std::uint64_t>(w))), 0, OccupancyGrid::kOccupied);
  return g;
}

TEST(AmclLikelihoodField, KeyTableMatchesTheExactTransform) {
  Rng rng(5);
  const OccupancyGrid g = random_grid(rng, 57, 43, 0.05);
  std::vector<std::uint8_t> occ(g.data().size());
  for (std::size_t i = 0; i < occ.size(); ++i) occ[i] = g.data()[i] >= 65 ? 1 : 0;
  const std::vector<float> d2 = squared_distance_transform(occ, 57, 43);
  LikelihoodFieldParams p;
  p.max_dist_m = 0.6;
  const LikelihoodField f(g, p);
  ASSERT_TRUE(f.exact_keys());
  for (int r = 0; r < 43; ++r) {
    for (int c = 0; c < 57; ++c) {
      const double d = std::min(std::sqrt(static_cast<double>(d2[static_cast<std::size_t>(r * 57 + c)])) * 0.05, 0.6);
      ASSERT_NEAR(f.distance_m(c, r), d, 1e-6) << c << "," << r;
      ASSERT_FLOAT_EQ(f.log_likelihood(c, r), f.log_likelihood_of_distance(static_cast<double>(f.distance_m(c, r))));
    }
  }
}

TEST(AmclLikelihoodField, QuantisedKeysWhenTheSquaredDistanceDoesNotFit) {
  // 1 mm cells, 0.5 m saturation: 250000 squared cells > uint16, so keys are
  // the distance quantised to 0.5 m / 65534 (7.6 um).
  OccupancyGrid g(700, 5, 0.001, Pose2{});
  for (auto& v : g.data()) v = OccupancyGrid::kFree;
  g.set(0, 2, OccupancyGrid::kOccupied);
  LikelihoodFieldParams p;
  p.max_dist_m = 0.5;
  const LikelihoodField f(g, p);
  EXPECT_FALSE(f.exact_keys());
  const double quantum = 0.5 / 65534.0;
  for (int c = 0; c < 700; c += 7) {
    const double d = std::min(std::hypot(static_cast<double>(c), 1.0) * 0.001, 0.5);
    ASSERT_NEAR(f.distance_m(c, 1), d, 0.5 * quantum + 1e-7) << c;
  }
  EXPECT_FLOAT_EQ(f.distance_m(699, 2), 0.5F);
  EXPECT_FLOAT_EQ(f.log_likelihood(-1, -1), f.saturated_log_likelihood());
}

TEST(AmclLikelihoodField, MemoryBoundPerCell) {
  // The daemon's memory budget: the paper-size map (2535 x 2014) must fit agrilocd's
  // 64 MiB with 5000 particles. Guard the bytes per (padded) cell here on a
  // smaller map of the same resolution and saturation distance.
  Rng rng(9);
  const OccupancyGrid g = random_grid(rng, 400, 300, 0.05);
  const LikelihoodField f(g, LikelihoodFieldParams{});
  const auto cells = static_cast<double>(f.padded_width()) * static_cast<double>(f.padded_height());
  const double per_cell = static_cast<double>(f.memory_bytes()) / cells;
  EXPECT_LE(per_cell, 2.2);  // uint16 key, plus the per-key tables (a few KB)
  EXPECT_GE(per_cell, 2.0);  // the accessor counts what it holds
}

}  // namespace
}  // namespace agriloc::amcl
