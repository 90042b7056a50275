// SurfaceProbe: the residual of beams against a wall drawn the two ways a map
// is made. Rasterised from geometry: a cell is occupied iff its centre is
// inside the wall, so the surface lies within half a cell of the occupied
// cells' edge (mean residual 0). SLAM-built: the cell holding the end point is
// occupied, so the surface lies inside the first occupied cell (mean residual
// half a cell at normal incidence).
#include "agriloc/localizer/surface_probe.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace agriloc::localizer {
namespace {

constexpr double kRes = 0.05;

// A wall filling x >= wall_x_m; column c spans [c * kRes, (c + 1) * kRes).
OccupancyGrid wall_map(double wall_x_m, bool slam) {
  OccupancyGrid g(200, 100, kRes, Pose2{});
  for (int r = 0; r < 100; ++r) {
    for (int c = 0; c < 200; ++c) {
      const bool occupied = slam ? (c + 1) * kRes > wall_x_m : (c + 0.5) * kRes >= wall_x_m;
      g.set(c, r, occupied ? OccupancyGrid::kOccupied : OccupancyGrid::kFree);
    }
  }
  return g;
}

// Exact ranges from `laser` to the wall over +-0.5 rad.
LaserScan fan_to(double wall_x_m, const Pose2& laser) {
  LaserScan s;
  s.count = 101;
  s.angle_min_rad = -0.5;
  s.angle_increment_rad = 0.01;
  s.range_min_m = 0.1;
  s.range_max_m = 30.0;
  for (int i = 0; i < s.count; ++i) {
    s.ranges_m[static_cast<std::size_t>(i)] = static_cast<float>((wall_x_m - laser.x) / std::cos(laser.yaw + s.angle(i)));
  }
  return s;
}

// Mean residual over walls at ten positions across one cell.
double mean_offset(bool slam) {
  const Pose2 laser{1.0, 2.5, 0.0};
  double sum = 0.0;
  for (int k = 0; k < 10; ++k) {
    const double wall = 5.0 + (k + 0.5) * kRes / 10.0;
    SurfaceProbe probe(wall_map(wall, slam));
    probe.add_scan(fan_to(wall, laser), laser);
    EXPECT_GT(probe.beams(), 20);
    sum += probe.mean_offset_m();
  }
  return sum / 10.0;
}

TEST(SurfaceProbe, RasterisedWallReadsTheEdge) { EXPECT_NEAR(mean_offset(false), 0.0, 0.1 * kRes); }

TEST(SurfaceProbe, SlamWallReadsInsideTheCell) {
  const double m = mean_offset(true);
  EXPECT_GT(m, 0.4 * kRes);  // half a cell, a little more at oblique incidence
  EXPECT_LT(m, 0.7 * kRes);
}

TEST(SurfaceProbe, FarResidualsAreIgnored) {
  // Ranges 1 m short of the wall (an object not in the map): nothing counted.
  const Pose2 laser{1.0, 2.5, 0.0};
  SurfaceProbe probe(wall_map(5.0, false));
  probe.add_scan(fan_to(4.0, laser), laser);
  EXPECT_EQ(probe.beams(), 0);
  EXPECT_EQ(probe.mean_offset_m(), 0.0);
}

}  // namespace
}  // namespace agriloc::localizer
