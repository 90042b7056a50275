// NDT map construction: cell statistics, regularisation, overlap grids,
// distance field and start-up errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "agriloc/ndt/ndt_map.hpp"
#include "synthetic_world.hpp"

namespace agriloc::ndt {
namespace {

OccupancyGrid empty_grid(int w, int h, double res) {
  OccupancyGrid g(w, h, res, Pose2{});
  std::fill(g.data().begin(), g.data().end(), OccupancyGrid::kFree);
  return g;
}

NdtParams single_level() {
  NdtParams p;
  p.resolution_m = 2.0;
  p.levels = 1;
  p.overlap_grids = 1;
  p.map_points = MapPoints::kOccupied;
  return p;
}

TEST(NdtMap, CellMeanAndCovarianceOfASquareBlob) {
  // A 4x4 block of occupied cells at 0.1 m: mean at its centre, isotropic variance.
  OccupancyGrid g = empty_grid(100, 100, 0.1);
  for (int r = 40; r < 44; ++r) {
    for (int c = 40; c < 44; ++c) g.set(c, r, OccupancyGrid::kOccupied);
  }
  const NdtMap map(g, single_level());
  ASSERT_EQ(map.cell_count(), 1u);
  EXPECT_EQ(map.point_count(), 16u);
  const NdtCell& cell = map.cells()[0];
  EXPECT_NEAR(cell.mean_x_m, 4.2, 1e-9);
  EXPECT_NEAR(cell.mean_y_m, 4.2, 1e-9);
  // Sample variance of {0.05, 0.15, 0.25, 0.35} with n-1 over 16 points.
  const double var = (4.0 * (0.15 * 0.15 + 0.05 * 0.05 + 0.05 * 0.05 + 0.15 * 0.15)) / 15.0;
  EXPECT_NEAR(cell.inv_xx, 1.0 / var, 1e-6);
  EXPECT_NEAR(cell.inv_yy, 1.0 / var, 1e-6);
  EXPECT_NEAR(cell.inv_xy, 0.0, 1e-9);
}

TEST(NdtMap, CollinearPointsAreRegularised) {
  // A diagonal line of cells: zero variance across it before regularisation.
  OccupancyGrid g = empty_grid(100, 100, 0.1);
  for (int i = 40; i < 52; ++i) g.set(i, i, OccupancyGrid::kOccupied);
  NdtParams p = single_level();
  p.resolution_m = 4.0;
  p.eigen_ratio_min = 0.01;
  p.min_std_m = 0.001;
  const NdtMap map(g, p);
  ASSERT_EQ(map.cell_count(), 1u);
  const NdtCell& c = map.cells()[0];
  // Inverse covariance eigenvalues: 1/l_along and 1/l_cross, with l_cross = 0.01 l_along.
  const double tr = c.inv_xx + c.inv_yy;
  const double det = c.inv_xx * c.inv_yy - c.inv_xy * c.inv_xy;
  const double disc = std::sqrt(tr * tr / 4.0 - det);
  const double big = tr / 2.0 + disc;
  const double small = tr / 2.0 - disc;
  EXPECT_TRUE(std::isfinite(big));
  EXPECT_NEAR(big / small, 100.0, 1e-6);
  // The weak direction of the inverse (largest covariance) is the diagonal.
  EXPECT_NEAR(c.inv_xx, c.inv_yy, 1e-6 * big);
  EXPECT_LT(c.inv_xy, 0.0);
}

TEST(NdtMap, MinPointsDropsSparseCells) {
  OccupancyGrid g = empty_grid(100, 100, 0.1);
  g.set(10, 10, OccupancyGrid::kOccupied);
  g.set(11, 10, OccupancyGrid::kOccupied);  // 2 points in one 2 m cell
  for (int c = 60; c < 64; ++c) g.set(c, 60, OccupancyGrid::kOccupied);  // 4 in another
  NdtParams p = single_level();
  p.min_points_per_cell = 3;
  const NdtMap map(g, p);
  EXPECT_EQ(map.cell_count(), 1u);
  EXPECT_NEAR(map.cells()[0].mean_x_m, 6.2, 1e-9);
}

TEST(NdtMap, OverlapGridsAndLevelsCoverEveryPoint) {
  const testing::World w = testing::plantation(40.0, 30.0);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  NdtParams p;  // defaults: 3 levels x 4 grids
  const NdtMap map(g, p);
  ASSERT_EQ(map.levels(), 3);
  ASSERT_EQ(map.grids_per_level(), 4);
  EXPECT_EQ(map.constants(2).resolution_m, 0.5);
  EXPECT_LT(map.constants(0).d1, 0.0);
  EXPECT_GT(map.constants(0).d2, 0.0);
  // Every trunk-surface point falls into a cell of each grid of the finest level.
  for (const testing::Circle& c : w.circles) {
    const double x = c.x + c.r - 0.03;
    for (int k = 0; k < 4; ++k) EXPECT_NE(map.grid(2, k).lookup(x, c.y, map.cells()), nullptr);
  }
  EXPECT_GT(map.cell_count(2), map.cell_count(0));
}

TEST(NdtMap, QueriesFarOutsideOrNotFiniteFindNothing) {
  const testing::World w = testing::plantation(40.0, 30.0);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  const NdtMap map(g, NdtParams{});
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Beyond the int range of a cell index too (a float-to-int conversion there is undefined).
  for (const double v : {-1e12, 1e12, 3e9, -kInf, kInf, nan}) {
    for (int level = 0; level < map.levels(); ++level) {
      for (int k = 0; k < map.grids_per_level(); ++k) {
        EXPECT_EQ(map.grid(level, k).lookup(v, 10.0, map.cells()), nullptr) << v;
        EXPECT_EQ(map.grid(level, k).lookup(10.0, v, map.cells()), nullptr) << v;
      }
    }
    EXPECT_EQ(map.distance_m({v, 10.0}), NdtMap::kDistanceCapM) << v;
    EXPECT_EQ(map.distance_m({10.0, v}), NdtMap::kDistanceCapM) << v;
  }
}

TEST(NdtMap, MapPointModes) {
  OccupancyGrid g = empty_grid(100, 100, 0.1);
  for (int r = 30; r < 50; ++r) {
    for (int c = 30; c < 50; ++c) g.set(c, r, OccupancyGrid::kOccupied);
  }
  NdtParams p = single_level();
  p.map_points = MapPoints::kEdges;
  EXPECT_EQ(NdtMap(g, p).point_count(), 20u * 4u);  // one edge midpoint per free side
  p.map_points = MapPoints::kSurface;
  EXPECT_EQ(NdtMap(g, p).point_count(), 20u * 4u - 4u);  // the ring of boundary cells
  p.map_points = MapPoints::kOccupied;
  EXPECT_EQ(NdtMap(g, p).point_count(), 400u);
  // A boundary cell next to unknown space only is not a surface.
  g.set(29, 40, OccupancyGrid::kUnknown);
  p.map_points = MapPoints::kEdges;
  EXPECT_EQ(NdtMap(g, p).point_count(), 20u * 4u - 1u);
}

TEST(NdtMap, RingWithAFreeInteriorHasOnlyItsOuterSurface) {
  // The same 10x10 trunk drawn filled, as a 2-cell ring around a free
  // interior (36 cells, under kReachableShare of the 39900 around it) and as a
  // ring around an unknown interior: a beam from the free space around it
  // reaches only the outer surface, so every drawing gives the filled one's points.
  NdtParams p = single_level();
  const auto draw = [](std::int8_t interior) {
    OccupancyGrid g = empty_grid(200, 200, 0.1);
    for (int r = 60; r < 70; ++r) {
      for (int c = 60; c < 70; ++c) {
        const bool inside = r >= 62 && r < 68 && c >= 62 && c < 68;
        g.set(c, r, inside ? interior : OccupancyGrid::kOccupied);
      }
    }
    return g;
  };
  for (const MapPoints mode : {MapPoints::kEdges, MapPoints::kSurface}) {
    p.map_points = mode;
    const std::size_t filled = NdtMap(draw(OccupancyGrid::kOccupied), p).point_count();
    EXPECT_EQ(filled, mode == MapPoints::kEdges ? 40u : 36u);
    EXPECT_EQ(NdtMap(draw(OccupancyGrid::kFree), p).point_count(), filled);
    EXPECT_EQ(NdtMap(draw(OccupancyGrid::kUnknown), p).point_count(), filled);
  }
  // A free region as large as the one around it is reachable: a 40x40 room
  // inside a 1-cell wall in a 100x100 map has its inner surface.
  OccupancyGrid room = empty_grid(100, 100, 0.1);
  for (int i = 30; i < 71; ++i) {
    room.set(i, 30, OccupancyGrid::kOccupied);
    room.set(i, 70, OccupancyGrid::kOccupied);
    room.set(30, i, OccupancyGrid::kOccupied);
    room.set(70, i, OccupancyGrid::kOccupied);
  }
  p.map_points = MapPoints::kEdges;
  EXPECT_EQ(NdtMap(room, p).point_count(), 4u * 41u + 4u * 39u);  // outer and inner faces
}

TEST(NdtMap, DistanceFieldIsEuclidean) {
  OccupancyGrid g = empty_grid(200, 100, 0.05);
  g.set(100, 50, OccupancyGrid::kOccupied);
  for (int i = 0; i < 3; ++i) g.set(150 + i, 50, OccupancyGrid::kOccupied);
  const NdtMap map(g, single_level());
  const Point2 centre = g.cell_center(100, 50);
  EXPECT_NEAR(map.distance_m(centre), 0.0, 1e-9);
  EXPECT_NEAR(map.distance_m({centre.x + 0.30, centre.y + 0.40}), 0.50, 0.006);
  EXPECT_NEAR(map.distance_m({centre.x - 1.0, centre.y}), 1.0, 0.006);
  EXPECT_NEAR(map.distance_m({centre.x, centre.y + 4.0}), NdtMap::kDistanceCapM, 1e-9);  // saturated
  EXPECT_NEAR(map.distance_m({-5.0, 1.0}), NdtMap::kDistanceCapM, 1e-9);  // outside
}

// Brute force over a sparse random grid: every cell centre's stored distance
// is the rounded exact one (1 cm) or saturated, for the byte-buffer transform
// (5 cm cells) and the float fallback (5 mm cells).
void expect_brute_force_distances(double res, int w, int h, double density) {
  OccupancyGrid g = empty_grid(w, h, res);
  std::uint64_t s = 12345;
  const auto next = [&s] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(s >> 11) / 9007199254740992.0;
  };
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      if (next() < density) g.set(c, r, OccupancyGrid::kOccupied);
    }
  }
  g.set(w / 2, h / 2, OccupancyGrid::kOccupied);
  const NdtMap map(g, single_level());
  for (int r = 0; r < h; r += 3) {
    for (int c = 0; c < w; c += 3) {
      double best = 1e30;
      for (int r2 = 0; r2 < h; ++r2) {
        for (int c2 = 0; c2 < w; ++c2) {
          if (g.at(c2, r2) < 65) continue;
          best = std::min(best, std::hypot(static_cast<double>(c - c2), static_cast<double>(r - r2)) * res);
        }
      }
      const double want = std::min(NdtMap::kDistanceCapM, 0.01 * std::round(100.0 * best));
      ASSERT_NEAR(map.distance_m(g.cell_center(c, r)), want, 1e-9) << c << "," << r << " res " << res;
    }
  }
}

TEST(NdtMap, DistanceFieldMatchesBruteForce) {
  expect_brute_force_distances(0.05, 150, 120, 0.002);
  expect_brute_force_distances(0.005, 120, 90, 0.001);
}

TEST(NdtMap, StartUpErrors) {
  EXPECT_THROW(NdtMap(OccupancyGrid{}, NdtParams{}), std::invalid_argument);
  EXPECT_THROW(NdtMap(empty_grid(10, 10, 0.1), NdtParams{}), std::invalid_argument);
}

// Parameters the loader rejects are a broken invariant in the constructor.
TEST(NdtMapDeathTest, UnvalidatedParametersAbort) {
  NdtParams bad;
  bad.overlap_grids = 3;
  OccupancyGrid g = empty_grid(10, 10, 0.1);
  g.set(1, 1, OccupancyGrid::kOccupied);
  EXPECT_DEATH(NdtMap(g, bad), "ndt.overlap_grids: overlap_grids must be 1, 2 or 4");
}

TEST(NdtMap, MemoryIsBoundedByTheGrid) {
  const OccupancyGrid g = testing::rasterize(testing::plantation(126.75, 100.0), 0.05);
  const NdtMap map(g, NdtParams{});
  // distance field (1 B per map cell) + index (4 grids x 3 levels) + cells
  EXPECT_LT(map.memory_bytes(), g.data().size() + 2'000'000u);
  EXPECT_GT(map.memory_bytes(), g.data().size());
}

}  // namespace
}  // namespace agriloc::ndt
