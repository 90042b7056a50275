// Simulator world: analytic ray casting, the bucket index against brute force,
// the planting layout and the map's faithfulness to the world.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "agriloc/sim/rng.hpp"
#include "agriloc/sim/simulator.hpp"
#include "alloc_counter.hpp"
#include "agriloc/sim/world.hpp"

namespace agriloc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(SimRay, CircleAnalytic) {
  // Ray from the origin along +x; circle at (5, 0) radius 1: first hit at x = 4.
  EXPECT_DOUBLE_EQ(ray_circle({0, 0}, 1, 0, {5, 0}, 1.0), 4.0);
  // Circle at (5, 0.6) r 1: hit at x = 5 - sqrt(1 - 0.36) = 4.2.
  EXPECT_NEAR(ray_circle({0, 0}, 1, 0, {5, 0.6}, 1.0), 4.2, 1e-12);
  // Tangent-free miss, circle behind the origin, and origin inside (0).
  EXPECT_EQ(ray_circle({0, 0}, 1, 0, {5, 1.2}, 1.0), kInf);
  EXPECT_EQ(ray_circle({0, 0}, 1, 0, {-5, 0}, 1.0), kInf);
  EXPECT_EQ(ray_circle({5, 0}, 1, 0, {5, 0}, 1.0), 0.0);
  // Diagonal: from (0,0) at 45 deg to a circle centred on the diagonal at
  // distance 10 with r 2: hit at 8.
  const double c = std::sqrt(0.5);
  EXPECT_NEAR(ray_circle({0, 0}, c, c, {10 * c, 10 * c}, 2.0), 8.0, 1e-12);
}

TEST(SimRay, BoxAnalytic) {
  // Box centred at (5, 0), heading 0, half extents 1 x 0.5: hit at x = 4.
  EXPECT_NEAR(ray_box({0, 0}, 1, 0, {5, 0, 0}, 1.0, 0.5), 4.0, 1e-12);
  // Rotated by 90 deg: its half length lies along y, so the face is at 5 - 0.5.
  EXPECT_NEAR(ray_box({0, 0}, 1, 0, {5, 0, std::numbers::pi / 2}, 1.0, 0.5), 4.5, 1e-12);
  EXPECT_EQ(ray_box({0, 0}, 1, 0, {5, 3, 0}, 1.0, 0.5), kInf);
  EXPECT_EQ(ray_box({0, 0}, -1, 0, {5, 0, 0}, 1.0, 0.5), kInf);
}

TEST(SimRay, IndexMatchesBruteForce) {
  Rng rng(7, 1);
  std::vector<Trunk> trunks;
  for (int i = 0; i < 300; ++i) {
    trunks.push_back({{rng.uniform(0, 100), rng.uniform(0, 80)}, rng.uniform(0.1, 1.0)});
  }
  const TrunkIndex index(trunks, 3.0);
  int hits = 0;
  for (int k = 0; k < 5000; ++k) {
    const Point2 o{rng.uniform(-10, 110), rng.uniform(-10, 90)};
    const double a = rng.uniform(-4, 4);
    double best = kInf;
    for (const Trunk& t : trunks) best = std::min(best, ray_circle(o, std::cos(a), std::sin(a), t.centre, t.radius_m));
    if (best > 30.0) best = kInf;
    const double got = index.cast(o, a, 30.0);
    if (std::isinf(best)) {
      EXPECT_TRUE(std::isinf(got)) << k;
    } else {
      ++hits;
      EXPECT_NEAR(got, best, 1e-9) << k;
    }
  }
  EXPECT_GT(hits, 1000);  // the test exercises hits, not only misses
}

TEST(SimRay, CastScanDoesNotAllocate) {
  SimOptions o;
  o.scenario.dynamic_objects = 4;
  const World w = build_world(o);
  const TrunkIndex index(w.trunks, 3.0);
  std::vector<float> out(1081);
  std::vector<std::uint8_t> dyn(1081);
  cast_scan(w, index, o.laser, {60.0, w.lane_y_m[5], 0.3}, 1.0, out.data(), dyn.data());
  const test::AllocCounter c;
  for (int k = 0; k < 20; ++k) {
    cast_scan(w, index, o.laser, {60.0, w.lane_y_m[5], 0.1 * k}, 1.0 + k, out.data(), dyn.data());
  }
  EXPECT_EQ(c.thread_allocations(), 0U);
  // And it sees the lane's trunks: in a lane, most beams hit something within 30 m.
  int hits = 0;
  for (const float r : out) hits += std::isfinite(r) ? 1 : 0;
  EXPECT_GT(hits, 300);
}

TEST(SimWorld, PlantationLayoutLikeThePaper) {
  SimOptions o;
  const World w = build_world(o);
  EXPECT_DOUBLE_EQ(w.width_m, 126.75);
  EXPECT_NEAR(w.row_pitch_m, 9.0 * std::sqrt(3.0) / 2.0, 1e-12);
  EXPECT_EQ(w.row_y_m.size(), 12U);
  EXPECT_EQ(w.lane_y_m.size(), 11U);
  // 12 rows x 12 palms, about 5 % missing.
  EXPECT_GT(w.trunks.size(), 125U);
  EXPECT_LT(w.trunks.size(), 144U);
  for (const Trunk& t : w.trunks) {
    EXPECT_GT(t.radius_m, 0.75 - 0.1);
    EXPECT_LT(t.radius_m, 0.75 + 0.1);
    EXPECT_GT(t.centre.x, 0.0);
    EXPECT_LT(t.centre.x, w.width_m);
  }
  // Triangular grid: every trunk has a neighbour at about 9 m in an adjacent row.
  int with_diag = 0;
  for (const Trunk& a : w.trunks) {
    for (const Trunk& b : w.trunks) {
      const double d = std::hypot(a.centre.x - b.centre.x, a.centre.y - b.centre.y);
      if (std::abs(b.centre.y - a.centre.y) > 5.0 && std::abs(d - 9.0) < 1.0) {
        ++with_diag;
        break;
      }
    }
  }
  EXPECT_GT(with_diag, static_cast<int>(w.trunks.size()) * 9 / 10);
}

TEST(SimWorld, PerfectGridIsExact) {
  SimOptions o;
  o.scenario.perfect_grid = true;
  const World w = build_world(o);
  ASSERT_EQ(w.trunks.size(), 144U);
  for (const Trunk& t : w.trunks) {
    EXPECT_DOUBLE_EQ(t.radius_m, 0.75);
    const double col = (t.centre.x - 11.0) / 4.5;
    EXPECT_NEAR(col, std::round(col), 1e-9);
  }
}

TEST(SimWorld, MapMatchesWorldWithinOneCell) {
  SimOptions o;
  const World w = build_world(o);
  const OccupancyGrid g = rasterize(w.mapped_trunks, w.width_m, w.height_m, 0.05);
  ASSERT_EQ(g.width(), 2535);
  ASSERT_EQ(g.height(), 2014);
  const double res = g.resolution();
  // Every occupied cell centre lies inside a trunk; every cell centre more than
  // one cell inside a trunk is occupied; every cell centre more than one cell
  // outside all trunks is free (checked around each trunk and on a sparse grid).
  for (const Trunk& t : w.mapped_trunks) {
    for (double dy = -t.radius_m - 2 * res; dy <= t.radius_m + 2 * res; dy += res / 3) {
      for (double dx = -t.radius_m - 2 * res; dx <= t.radius_m + 2 * res; dx += res / 3) {
        const Point2 p{t.centre.x + dx, t.centre.y + dy};
        int c = 0;
        int r = 0;
        g.world_to_cell(p, c, r);
        const double d = std::hypot(dx, dy);
        if (d < t.radius_m - res) {
          EXPECT_EQ(g.at(c, r), OccupancyGrid::kOccupied);
        } else if (d > t.radius_m + res) {
          bool near_other = false;
          for (const Trunk& u : w.mapped_trunks) {
            near_other = near_other || std::hypot(p.x - u.centre.x, p.y - u.centre.y) < u.radius_m + res;
          }
          if (!near_other) {
            EXPECT_EQ(g.at(c, r), OccupancyGrid::kFree);
          }
        }
      }
    }
  }
  std::size_t occupied = 0;
  for (int r = 0; r < g.height(); ++r) {
    for (int c = 0; c < g.width(); ++c) {
      if (g.at(c, r) != OccupancyGrid::kOccupied) continue;
      ++occupied;
      const Point2 p = g.cell_center(c, r);
      double best = kInf;
      for (const Trunk& t : w.mapped_trunks) best = std::min(best, std::hypot(p.x - t.centre.x, p.y - t.centre.y) - t.radius_m);
      EXPECT_LE(best, 1e-9);
    }
  }
  // Area check: about pi r^2 / res^2 cells per trunk.
  double area = 0.0;
  for (const Trunk& t : w.mapped_trunks) area += std::numbers::pi * t.radius_m * t.radius_m;
  EXPECT_NEAR(static_cast<double>(occupied) * res * res, area, 0.01 * area);
}

TEST(SimWorld, MapChangeFellsAndReplants) {
  SimOptions o;
  const World base = build_world(o);
  o.scenario.map_change_fraction = 0.1;
  const World w = build_world(o);
  const auto n = static_cast<std::int64_t>(base.trunks.size());
  EXPECT_EQ(w.felled + w.replanted, std::llround(0.1 * static_cast<double>(n)));
  EXPECT_GT(w.felled, 0);
  EXPECT_GT(w.replanted, 0);
  EXPECT_EQ(static_cast<std::int64_t>(w.trunks.size()), n - w.felled);
  // The map is the surveyed plantation, unchanged.
  ASSERT_EQ(w.mapped_trunks.size(), base.trunks.size());
  for (std::size_t i = 0; i < base.trunks.size(); ++i) {
    EXPECT_EQ(w.mapped_trunks[i].centre.x, base.trunks[i].centre.x);
  }
  int young = 0;
  for (const Trunk& t : w.trunks) young += t.radius_m < 0.4 ? 1 : 0;
  EXPECT_EQ(young, w.replanted);
}

TEST(SimWorld, MoversFollowTheirBeat) {
  MovingObstacle m;
  m.a = {0, 0};
  m.b = {10, 0};
  m.speed_mps = 2.0;
  EXPECT_NEAR(m.pose_at(2.5).x, 5.0, 1e-12);
  EXPECT_NEAR(m.pose_at(7.5).x, 5.0, 1e-12);  // on the way back
  EXPECT_NEAR(std::abs(m.pose_at(7.5).yaw), std::numbers::pi, 1e-12);
}

}  // namespace
}  // namespace agriloc::sim
