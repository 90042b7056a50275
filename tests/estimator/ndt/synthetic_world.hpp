#pragma once
// Tiny continuous worlds for the NDT and localizer tests and benchmarks:
// circles (palm trunks) and segments (walls), rasterised into an occupancy
// grid and ray-cast into laser scans. Header-only, test code (allocates).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::testing {

struct Circle {
  double x{0.0};
  double y{0.0};
  double r{0.75};
};
struct Segment {
  double x0{0.0};
  double y0{0.0};
  double x1{0.0};
  double y1{0.0};
};
/// A filled axis-aligned rectangle (a thick wall).
struct Box {
  double x0{0.0};
  double y0{0.0};
  double x1{0.0};
  double y1{0.0};
};
struct World {
  double width_m{0.0};
  double height_m{0.0};
  std::vector<Circle> circles;
  std::vector<Segment> segments;  ///< thin walls (one cell in the map)
  std::vector<Box> boxes;
};

/// Palms on a triangular grid (`spacing` apart, alternate rows offset by half),
/// positions jittered by up to `jitter_m`, fixed seed.
inline World plantation(double width_m, double height_m, double spacing_m = 9.0,
                        double radius_m = 0.75, double jitter_m = 0.3, std::uint32_t seed = 7) {
  World w{width_m, height_m, {}, {}, {}};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter_m, jitter_m);
  const double row_step = spacing_m * std::sqrt(3.0) / 2.0;
  int row = 0;
  for (double y = 3.0; y < height_m - 2.0; y += row_step, ++row) {
    const double x0 = 3.0 + ((row % 2) != 0 ? spacing_m / 2.0 : 0.0);
    for (double x = x0; x < width_m - 2.0; x += spacing_m) {
      w.circles.push_back({x + u(rng), y + u(rng), radius_m});
    }
  }
  return w;
}

/// A straight corridor along x between two 1 m thick walls whose faces are at
/// y = centre +- half_width, from x = 0 to length.
inline World corridor(double length_m, double half_width_m) {
  World w{length_m, 2.0 * half_width_m + 4.0, {}, {}, {}};
  const double yc = w.height_m / 2.0;
  w.boxes.push_back({0.0, yc - half_width_m - 1.0, length_m, yc - half_width_m});
  w.boxes.push_back({0.0, yc + half_width_m, length_m, yc + half_width_m + 1.0});
  return w;
}

/// Occupancy grid at `res` with origin (0, 0): occupied inside circles and
/// within half a cell of a segment, free elsewhere.
inline OccupancyGrid rasterize(const World& w, double res) {
  const int nx = static_cast<int>(std::ceil(w.width_m / res));
  const int ny = static_cast<int>(std::ceil(w.height_m / res));
  OccupancyGrid g(nx, ny, res, Pose2{});
  std::fill(g.data().begin(), g.data().end(), OccupancyGrid::kFree);
  for (const Circle& c : w.circles) {
    const int c0 = std::max(0, static_cast<int>((c.x - c.r) / res) - 1);
    const int c1 = std::min(nx - 1, static_cast<int>((c.x + c.r) / res) + 1);
    const int r0 = std::max(0, static_cast<int>((c.y - c.r) / res) - 1);
    const int r1 = std::min(ny - 1, static_cast<int>((c.y + c.r) / res) + 1);
    for (int r = r0; r <= r1; ++r) {
      for (int col = c0; col <= c1; ++col) {
        const Point2 p = g.cell_center(col, r);
        if (std::hypot(p.x - c.x, p.y - c.y) <= c.r) g.set(col, r, OccupancyGrid::kOccupied);
      }
    }
  }
  for (const Box& b : w.boxes) {
    for (int r = 0; r < ny; ++r) {
      for (int col = 0; col < nx; ++col) {
        const Point2 p = g.cell_center(col, r);
        if (p.x >= b.x0 && p.x < b.x1 && p.y >= b.y0 && p.y < b.y1) g.set(col, r, OccupancyGrid::kOccupied);
      }
    }
  }
  for (const Segment& s : w.segments) {
    const double len = std::hypot(s.x1 - s.x0, s.y1 - s.y0);
    const int steps = static_cast<int>(len / (res * 0.25)) + 1;
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      int col = 0;
      int r = 0;
      g.world_to_cell({s.x0 + t * (s.x1 - s.x0), s.y0 + t * (s.y1 - s.y0)}, col, r);
      if (g.in_bounds(col, r)) g.set(col, r, OccupancyGrid::kOccupied);
    }
  }
  return g;
}

/// Range along a ray from (ox, oy) with direction (dx, dy) (unit), +inf if nothing.
inline double raycast(const World& w, double ox, double oy, double dx, double dy) {
  double best = std::numeric_limits<double>::infinity();
  for (const Circle& c : w.circles) {
    const double fx = ox - c.x;
    const double fy = oy - c.y;
    const double b = fx * dx + fy * dy;
    const double cc = fx * fx + fy * fy - c.r * c.r;
    const double disc = b * b - cc;
    if (disc < 0.0) continue;
    const double t = -b - std::sqrt(disc);
    if (t > 0.0 && t < best) best = t;
  }
  std::vector<Segment> edges = w.segments;
  for (const Box& b : w.boxes) {
    edges.push_back({b.x0, b.y0, b.x1, b.y0});
    edges.push_back({b.x1, b.y0, b.x1, b.y1});
    edges.push_back({b.x1, b.y1, b.x0, b.y1});
    edges.push_back({b.x0, b.y1, b.x0, b.y0});
  }
  for (const Segment& s : edges) {
    const double ex = s.x1 - s.x0;
    const double ey = s.y1 - s.y0;
    const double den = dx * ey - dy * ex;
    if (std::abs(den) < 1e-12) continue;
    const double t = ((s.x0 - ox) * ey - (s.y0 - oy) * ex) / den;
    const double u = ((s.x0 - ox) * dy - (s.y0 - oy) * dx) / den;
    if (t > 0.0 && u >= 0.0 && u <= 1.0 && t < best) best = t;
  }
  return best;
}

/// A UTM-30LX-like scan (beams over fov, centred on the laser x axis) taken at
/// map_T_laser, with Gaussian range noise (fixed seed).
inline LaserScan simulate_scan(const World& w, const Pose2& map_T_laser, int beams = 1081,
                               double fov_rad = 1.5 * std::numbers::pi, double range_max_m = 30.0,
                               double noise_std_m = 0.0, std::uint32_t seed = 1) {
  LaserScan scan;
  scan.count = beams;
  scan.angle_min_rad = -fov_rad / 2.0;
  scan.angle_increment_rad = fov_rad / (beams - 1);
  scan.range_min_m = 0.1;
  scan.range_max_m = range_max_m;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_std_m > 0.0 ? noise_std_m : 1.0);
  for (int i = 0; i < beams; ++i) {
    const double a = map_T_laser.yaw + scan.angle(i);
    double r = raycast(w, map_T_laser.x, map_T_laser.y, std::cos(a), std::sin(a));
    if (noise_std_m > 0.0 && std::isfinite(r)) r += n(rng);
    scan.ranges_m[static_cast<std::size_t>(i)] =
        r < range_max_m ? static_cast<float>(r) : std::numeric_limits<float>::infinity();
  }
  return scan;
}

}  // namespace agriloc::testing
