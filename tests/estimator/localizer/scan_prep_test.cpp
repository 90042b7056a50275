// Scan preparation: the odometry delay, de-skew of a sweep taken while moving,
// and the extended-surface filter (a ground-strike line not in the map is
// removed, a mapped wall and a trunk arc are kept, nothing without a prior).
#include "agriloc/localizer/scan_prep.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "agriloc/amcl/likelihood_field.hpp"
#include "alloc_counter.hpp"

namespace agriloc::localizer {
namespace {

constexpr double kRes = 0.05;
constexpr int kBeams = 1081;
constexpr double kInc = 4.71238898038469 / 1080.0;

struct Circle {
  double x, y, r;
};

// Ray from (ox, oy) along angle a: distance to the nearest of the circles and
// of the vertical line x = wall_x (if wall_x > ox), +inf if none within 30 m.
double cast(double ox, double oy, double a, const std::vector<Circle>& circles, double wall_x) {
  const double ux = std::cos(a);
  const double uy = std::sin(a);
  double best = std::numeric_limits<double>::infinity();
  for (const Circle& c : circles) {
    const double fx = ox - c.x;
    const double fy = oy - c.y;
    const double b = fx * ux + fy * uy;
    const double disc = b * b - (fx * fx + fy * fy - c.r * c.r);
    if (disc < 0.0) continue;
    const double t = -b - std::sqrt(disc);
    if (t > 0.0) best = std::min(best, t);
  }
  if (wall_x > ox && ux > 1e-9) best = std::min(best, (wall_x - ox) / ux);
  return best <= 30.0 ? best : std::numeric_limits<double>::infinity();
}

LaserScan empty_scan() {
  LaserScan s;
  s.count = kBeams;
  s.angle_min_rad = -2.35619449019234492885;
  s.angle_increment_rad = kInc;
  s.range_min_m = 0.1;
  s.range_max_m = 30.0;
  return s;
}

// A scan taken by a laser whose base moves with (v, w) from `base0`; beam i
// at time i * dt (dt = 0: all beams from base0).
LaserScan sweep(const Pose2& base0, const Pose2& base_T_laser, double v, double w, double dt,
                const std::vector<Circle>& circles, double wall_x) {
  LaserScan s = empty_scan();
  s.time_increment_s = dt;
  for (int i = 0; i < kBeams; ++i) {
    const double t = i * dt;
    const Pose2 laser = base0 * se2_exp(v * t, 0.0, w * t) * base_T_laser;
    s.ranges_m[static_cast<std::size_t>(i)] =
        static_cast<float>(cast(laser.x, laser.y, laser.yaw + s.angle(i), circles, wall_x));
  }
  return s;
}

// Mean distance of the end points of `a`, placed from the laser pose at the
// stamp, to the surfaces they should lie on.
double mean_surface_error(const LaserScan& a, const Pose2& map_T_laser, const std::vector<Circle>& circles,
                          double wall_x) {
  double sum = 0.0;
  int n = 0;
  for (int i = 0; i < a.count; ++i) {
    const float r = a.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r)) continue;
    const Point2 w = map_T_laser * Point2{r * std::cos(a.angle(i)), r * std::sin(a.angle(i))};
    double best = std::abs(w.x - wall_x);
    for (const Circle& c : circles) best = std::min(best, std::abs(std::hypot(w.x - c.x, w.y - c.y) - c.r));
    sum += best;
    ++n;
  }
  return n > 0 ? sum / n : 1e9;
}

TEST(ScanPrep, DelayedOdometryMovesAlongTheTwist) {
  OdometrySample o;
  o.stamp_ns = 123;
  o.odom_T_base = {1.0, 2.0, 0.5};
  const OdometrySample d = delayed_odometry(o, 1.0, 0.6, 0.01);
  const Pose2 expect = o.odom_T_base * se2_exp(0.01, 0.0, 0.006);
  EXPECT_NEAR(d.odom_T_base.x, expect.x, 1e-12);
  EXPECT_NEAR(d.odom_T_base.y, expect.y, 1e-12);
  EXPECT_NEAR(d.odom_T_base.yaw, expect.yaw, 1e-12);
  EXPECT_EQ(d.stamp_ns, 123);
  const OdometrySample z = delayed_odometry(o, 1.0, 0.6, 0.0);
  EXPECT_EQ(z.odom_T_base.x, 1.0);
}

TEST(ScanPrep, DeskewUndoesTheSweepMotion) {
  const std::vector<Circle> trunks{{6.0, 3.0, 0.4}, {8.0, -4.0, 0.5}, {-3.0, 5.0, 0.4}, {2.0, -6.0, 0.45}};
  const Pose2 mount{0.35, 0.0, 0.0};
  const Pose2 base0{0.0, 0.0, 0.1};
  const double dt = 1.0 / (40.0 * 1440.0);
  const double v = 1.0;
  const double w = 0.6;
  const LaserScan moving = sweep(base0, mount, v, w, dt, trunks, 12.0);
  const double skewed = mean_surface_error(moving, base0 * mount, trunks, 12.0);
  LaserScan out;
  const int moved = deskew_scan(moving, out, mount, v, w, dt);
  EXPECT_GT(moved, 100);
  const double fixed = mean_surface_error(out, base0 * mount, trunks, 12.0);
  EXPECT_GT(skewed, 0.02);  // 19 ms of 1 m/s and 0.6 rad/s
  EXPECT_LT(fixed, 0.1 * skewed);
  // No motion or no timing: a copy.
  LaserScan copy;
  EXPECT_EQ(deskew_scan(moving, copy, mount, 0.0, 0.0, dt), 0);
  EXPECT_EQ(deskew_scan(moving, copy, mount, v, w, 0.0), 0);
  for (int i = 0; i < kBeams; ++i) {
    const float a = moving.ranges_m[static_cast<std::size_t>(i)];
    const float b = copy.ranges_m[static_cast<std::size_t>(i)];
    EXPECT_TRUE((std::isinf(a) && std::isinf(b)) || a == b) << i;
  }
}

// A map of `trunks` as filled disks and, optionally, a wall x >= wall_x.
OccupancyGrid draw(const std::vector<Circle>& trunks, double wall_x) {
  OccupancyGrid g(800, 1300, kRes, Pose2{-20.0, -32.5, 0.0});
  for (int r = 0; r < 1300; ++r) {
    for (int c = 0; c < 800; ++c) {
      const double x = -20.0 + (c + 0.5) * kRes;
      const double y = -32.5 + (r + 0.5) * kRes;
      bool occ = wall_x < 100.0 && x >= wall_x;
      for (const Circle& t : trunks) occ = occ || std::hypot(x - t.x, y - t.y) <= t.r;
      g.set(c, r, occ ? OccupancyGrid::kOccupied : OccupancyGrid::kFree);
    }
  }
  return g;
}

struct Fixture {
  std::vector<Circle> trunks{{4.0, 2.0, 0.45}, {5.0, -3.0, 0.45}, {-2.0, 4.0, 0.45}};
  OccupancyGrid map;
  std::unique_ptr<amcl::LikelihoodField> field;
  explicit Fixture(double wall_x) : map(draw(trunks, wall_x)) {
    amcl::LikelihoodFieldParams lp;
    lp.max_dist_m = 2.0;
    field = std::make_unique<amcl::LikelihoodField>(map, lp);
  }
};

int finite_beams(const LaserScan& s) {
  int n = 0;
  for (int i = 0; i < s.count; ++i) n += std::isfinite(s.ranges_m[static_cast<std::size_t>(i)]) ? 1 : 0;
  return n;
}

TEST(ScanPrep, FilterRemovesAnUnmappedLineAndKeepsTrunksAndMappedWalls) {
  const Pose2 base{0.0, 0.0, 0.0};
  // The world has a straight "ground strike" at x = 8 m; the first map lacks it.
  const Fixture unmapped(1000.0);
  const Fixture mapped(8.0);
  const LaserScan scan = sweep(base, Pose2{}, 0.0, 0.0, 0.0, unmapped.trunks, 8.0);
  int line_beams = 0;
  int trunk_beams = 0;
  for (int i = 0; i < kBeams; ++i) {
    const float r = scan.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r)) continue;
    const double x = r * std::cos(scan.angle(i));
    (std::abs(x - 8.0) < 1e-6 ? line_beams : trunk_beams)++;
  }
  ASSERT_GT(line_beams, 200);
  ASSERT_GT(trunk_beams, 50);
  ScanParams p;
  p.deskew = false;
  ScanPrep prep(p, *unmapped.field, unmapped.map, Pose2{});
  const LaserScan& out = prep.prepare(scan, 0.0, 0.0, true, base, 0.02);
  int kept_line = 0;
  int kept_trunk = 0;
  for (int i = 0; i < kBeams; ++i) {
    const float r = out.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r)) continue;
    const double x = r * std::cos(out.angle(i));
    (std::abs(x - 8.0) < 1e-6 ? kept_line : kept_trunk)++;
  }
  EXPECT_LT(kept_line, line_beams / 10);
  EXPECT_EQ(kept_trunk, trunk_beams);
  EXPECT_GT(prep.stats().removed_pieces, 0);

  // The same line drawn in the map (a wall) is kept.
  ScanPrep prep_wall(p, *mapped.field, mapped.map, Pose2{});
  EXPECT_EQ(finite_beams(prep_wall.prepare(scan, 0.0, 0.0, true, base, 0.02)), finite_beams(scan));
  // A prior turned by 0.08 rad moves the far wall by up to 2 m: removed at a
  // fixed tolerance, kept once the tolerance grows with the yaw uncertainty.
  const Pose2 turned{0.0, 0.0, 0.08};
  EXPECT_LT(finite_beams(prep_wall.prepare(scan, 0.0, 0.0, true, turned, 0.02, 0.0)), finite_beams(scan));
  EXPECT_EQ(finite_beams(prep_wall.prepare(scan, 0.0, 0.0, true, turned, 0.02, 0.16)), finite_beams(scan));
  // No confident prior: nothing removed.
  ScanPrep prep2(p, *unmapped.field, unmapped.map, Pose2{});
  EXPECT_EQ(finite_beams(prep2.prepare(scan, 0.0, 0.0, false, base, 0.02)), finite_beams(scan));
  EXPECT_EQ(finite_beams(prep2.prepare(scan, 0.0, 0.0, true, base, 5.0)), finite_beams(scan));
}

TEST(ScanPrep, PrepareDoesNotAllocate) {
  const Fixture f(1000.0);
  ScanParams p;
  ScanPrep prep(p, *f.field, f.map, Pose2{0.35, 0.0, 0.0});
  LaserScan scan = sweep(Pose2{}, Pose2{0.35, 0.0, 0.0}, 1.0, 0.3, 1.0 / 57600.0, f.trunks, 8.0);
  const test::AllocCounter c;
  for (int k = 0; k < 5; ++k) (void)prep.prepare(scan, 1.0, 0.3, true, Pose2{}, 0.02);
  EXPECT_EQ(c.thread_allocations(), 0U);
}

}  // namespace
}  // namespace agriloc::localizer
