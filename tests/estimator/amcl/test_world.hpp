#pragma once
// Tiny hand-built worlds for the AMCL tests: occupancy grids with walls and
// pillars, and an exact-enough scan simulator (ray marching at 1/8 cell).

#include <cmath>
#include <cstdint>
#include <limits>

#include "agriloc/core/laser_params.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::amcl::test {

/// Mark a filled axis-aligned box [x0, x1] x [y0, y1] (world metres) occupied.
inline void fill_box(OccupancyGrid& g, double x0, double y0, double x1, double y1) {
  for (int r = 0; r < g.height(); ++r) {
    for (int c = 0; c < g.width(); ++c) {
      const Point2 p = g.cell_center(c, r);
      if (p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1) g.set(c, r, OccupancyGrid::kOccupied);
    }
  }
}

/// A free room of size_m x size_m (origin at 0,0) with 0.1 m walls.
inline OccupancyGrid room(double size_m, double res_m = 0.05) {
  const int n = static_cast<int>(std::lround(size_m / res_m));
  OccupancyGrid g(n, n, res_m, Pose2{0.0, 0.0, 0.0});
  for (auto& v : g.data()) v = OccupancyGrid::kFree;
  fill_box(g, 0.0, 0.0, size_m, 0.1);
  fill_box(g, 0.0, size_m - 0.1, size_m, size_m);
  fill_box(g, 0.0, 0.0, 0.1, size_m);
  fill_box(g, size_m - 0.1, 0.0, size_m, size_m);
  return g;
}

/// The 10 m room with a few pillars, placed without symmetry.
inline OccupancyGrid room_with_pillars() {
  OccupancyGrid g = room(10.0);
  fill_box(g, 2.0, 2.0, 2.4, 2.4);
  fill_box(g, 7.0, 3.0, 7.3, 3.3);
  fill_box(g, 3.5, 7.5, 4.1, 7.8);
  fill_box(g, 6.0, 6.5, 6.2, 8.5);
  fill_box(g, 8.2, 8.0, 8.6, 8.4);
  return g;
}

inline LaserParams test_laser(int beams = 361) {
  LaserParams l;
  l.beams = beams;
  l.range_max_m = 30.0;
  l.range_min_m = 0.1;
  return l;
}

/// Range along one ray from a map pose, by marching at resolution / 8.
inline double cast(const OccupancyGrid& g, const Pose2& map_T_laser, double angle, double range_max) {
  const double step = g.resolution() / 8.0;
  const double c = std::cos(map_T_laser.yaw + angle);
  const double s = std::sin(map_T_laser.yaw + angle);
  for (double t = 0.0; t < range_max; t += step) {
    int col = 0;
    int row = 0;
    g.world_to_cell({map_T_laser.x + c * t, map_T_laser.y + s * t}, col, row);
    if (!g.in_bounds(col, row)) return std::numeric_limits<double>::infinity();
    if (g.at(col, row) >= 65) return t;
  }
  return std::numeric_limits<double>::infinity();
}

/// A simulated scan from the robot pose map_T_base (beams spread over the laser's FOV).
inline LaserScan simulate_scan(const OccupancyGrid& g, const Pose2& map_T_base, const LaserParams& l,
                               StampNs stamp_ns = 0) {
  LaserScan s;
  s.stamp_ns = stamp_ns;
  s.count = static_cast<std::int32_t>(l.beams);
  s.angle_min_rad = l.angle_min_rad;
  s.angle_increment_rad = (l.angle_max_rad - l.angle_min_rad) / static_cast<double>(l.beams - 1);
  s.range_min_m = l.range_min_m;
  s.range_max_m = l.range_max_m;
  const Pose2 map_T_laser = map_T_base * l.base_T_laser_pose();
  for (int i = 0; i < s.count; ++i) {
    const double r = cast(g, map_T_laser, s.angle(i), l.range_max_m);
    s.ranges_m[static_cast<std::size_t>(i)] =
        std::isfinite(r) ? static_cast<float>(r) : std::numeric_limits<float>::infinity();
  }
  return s;
}

inline OdometrySample odom_at(const Pose2& odom_T_base, StampNs stamp_ns = 0) {
  OdometrySample o;
  o.stamp_ns = stamp_ns;
  o.odom_T_base = odom_T_base;
  return o;
}

inline Cov3 diag_cov(double sx, double sy, double syaw) {
  return {sx * sx, 0.0, 0.0, 0.0, sy * sy, 0.0, 0.0, 0.0, syaw * syaw};
}

}  // namespace agriloc::amcl::test
