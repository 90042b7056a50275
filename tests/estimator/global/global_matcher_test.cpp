// Branch-and-bound global search on synthetic plantations: finds the true pose
// from no prior, reports several candidates on a perfect (aliased) grid,
// window search, pruning is exact (equals brute force), bounded node budget,
// zero allocation, bad configuration.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "agriloc/global/global_matcher.hpp"
#include "alloc_counter.hpp"
#include "synthetic_world.hpp"

namespace agriloc::global {
namespace {

LaserScan scan_at(const testing::World& w, const Pose2& truth, std::uint32_t seed = 5) {
  return testing::simulate_scan(w, truth, 1081, 1.5 * std::numbers::pi, 30.0, 0.01, seed);
}

double pos_err(const Pose2& a, const Pose2& b) { return std::hypot(a.x - b.x, a.y - b.y); }

TEST(GlobalMatcher, FindsTheTruePoseWithoutPrior) {
  const testing::World w = testing::plantation(60.0, 40.0, 9.0, 0.75, 0.3, 7);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcher m(g, GlobalMatcherParams{});
  for (const Pose2 truth : {Pose2{12.3, 14.7, 0.4}, Pose2{40.1, 22.0, -2.5}, Pose2{30.0, 10.0, 1.6}}) {
    SCOPED_TRACE(truth.x);
    ASSERT_GT(m.set_scan(scan_at(w, truth), Pose2{}), 20);
    const SearchResult& r = m.search_global();
    ASSERT_GE(r.count, 1);
    EXPECT_TRUE(r.complete);
    const Candidate& best = r.candidates[0];
    EXPECT_LT(pos_err(best.map_T_base, truth), 0.25);
    EXPECT_LT(std::abs(angle_diff(best.map_T_base.yaw, truth.yaw)), 0.05);
    for (int i = 1; i < r.count; ++i) {
      EXPECT_LE(r.candidates[static_cast<std::size_t>(i)].score, best.score);
    }
  }
}

TEST(GlobalMatcher, PerfectGridGivesSeveralDistinctCandidates) {
  const testing::World w = testing::plantation(80.0, 60.0, 9.0, 0.75, 0.0, 7);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcher m(g, GlobalMatcherParams{});
  const Pose2 truth{39.0, 28.0, 0.0};
  m.set_scan(scan_at(w, truth), Pose2{});
  const SearchResult& r = m.search_global();
  ASSERT_GE(r.count, 3);
  // The runner-up explains the scan almost as well: an alias, far away.
  EXPECT_GT(r.candidates[1].score, 0.9 * r.candidates[0].score);
  bool truth_listed = false;
  for (int i = 0; i < r.count; ++i) {
    const Pose2& p = r.candidates[static_cast<std::size_t>(i)].map_T_base;
    truth_listed = truth_listed || (pos_err(p, truth) < 0.3 && std::abs(angle_diff(p.yaw, truth.yaw)) < 0.05);
    for (int j = 0; j < i; ++j) {
      const Pose2& q = r.candidates[static_cast<std::size_t>(j)].map_T_base;
      EXPECT_TRUE(pos_err(p, q) >= 1.0 || std::abs(angle_diff(p.yaw, q.yaw)) >= 0.5);
    }
  }
  // Either the truth is listed or the list overflowed with equally good aliases.
  EXPECT_TRUE(truth_listed || r.saturated) << r.count;
  EXPECT_GE(r.count, 10);
}

TEST(GlobalMatcher, WindowSearchAndExactPruning) {
  const testing::World w = testing::plantation(40.0, 30.0, 9.0, 0.75, 0.3, 3);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcherParams p;
  p.max_candidates = 1;
  p.candidate_ratio = 0.0;
  p.min_score = 0.0;
  p.max_points = 40;
  GlobalMatcher m(g, p);
  const Pose2 truth{20.0, 13.5, 0.3};
  m.set_scan(scan_at(w, truth), Pose2{});
  const Pose2 guess{21.5, 12.0, 0.5};
  const SearchResult& r = m.search_window(guess, 2.0, 0.3);
  ASSERT_EQ(r.count, 1);
  const Candidate best = r.candidates[0];
  EXPECT_LT(pos_err(best.map_T_base, truth), 0.25);
  // Brute force over the same discrete window: no pose beats the B&B answer.
  const double res = p.resolution_m;
  double brute = 0.0;
  for (int a = 0; a < r.angles; ++a) {
    const double yaw = guess.yaw - (r.angles / 2) * r.yaw_step_rad + a * r.yaw_step_rad;
    for (double y = 10.0; y <= 14.0 + 1e-9; y += res) {
      for (double x = 19.5; x <= 23.5 + 1e-9; x += res) {
        brute = std::max(brute, m.score(Pose2{std::floor(x / res) * res + res / 2, std::floor(y / res) * res + res / 2, yaw}));
      }
    }
  }
  // score() rounds points to cells exactly as the search does up to half a cell.
  EXPECT_GE(best.score, brute - 0.02);
  EXPECT_GT(r.nodes, 0);
}

TEST(GlobalMatcher, IncrementalSearchEqualsOneShotAndIgnoresNewerScans) {
  const testing::World w = testing::plantation(60.0, 40.0, 9.0, 0.75, 0.3, 7);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcher m(g, GlobalMatcherParams{});
  const Pose2 truth{22.0, 17.5, -1.1};
  m.set_scan(scan_at(w, truth), Pose2{});
  const SearchResult once = m.search_global();
  m.begin_global();
  // A newer scan elsewhere arrives while the search runs: score() uses it,
  // the running search keeps its snapshot.
  m.set_scan(scan_at(w, Pose2{40.0, 10.0, 0.3}), Pose2{});
  int steps = 0;
  const test::AllocCounter c;
  while (!m.step(5000)) ++steps;
  EXPECT_EQ(c.thread_allocations(), 0u);
  EXPECT_GT(steps, 10);
  EXPECT_FALSE(m.searching());
  const SearchResult& inc = m.result();
  ASSERT_EQ(inc.count, once.count);
  for (int i = 0; i < once.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    EXPECT_EQ(inc.candidates[k].map_T_base.x, once.candidates[k].map_T_base.x);
    EXPECT_EQ(inc.candidates[k].map_T_base.yaw, once.candidates[k].map_T_base.yaw);
    EXPECT_EQ(inc.candidates[k].score, once.candidates[k].score);
  }
  EXPECT_EQ(inc.nodes, once.nodes);
  EXPECT_GT(m.score(Pose2{40.0, 10.0, 0.3}), 0.8);  // the newer scan
}

TEST(GlobalMatcher, NodeBudgetBoundsTheSearch) {
  const testing::World w = testing::plantation(60.0, 40.0, 9.0, 0.75, 0.3, 7);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcherParams p;
  p.max_nodes = 5000;
  GlobalMatcher m(g, p);
  m.set_scan(scan_at(w, Pose2{12.3, 14.7, 0.4}), Pose2{});
  const SearchResult& r = m.search_global();
  EXPECT_FALSE(r.complete);
  EXPECT_LE(r.nodes, 5000);
  EXPECT_GT(r.top_nodes, 0);
}

TEST(GlobalMatcher, ZeroAllocationAndDeterministic) {
  const testing::World w = testing::plantation(60.0, 40.0, 9.0, 0.75, 0.3, 7);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcher m(g, GlobalMatcherParams{});
  const LaserScan s = scan_at(w, Pose2{25.0, 18.0, 1.0});
  m.set_scan(s, Pose2{});
  const SearchResult first = m.search_global();
  const test::AllocCounter c;
  m.set_scan(s, Pose2{});
  const SearchResult& again = m.search_global();
  m.search_window(Pose2{25.0, 18.0, 1.0}, 3.0, 0.5);
  EXPECT_EQ(c.thread_allocations(), 0u);
  m.search_global();
  ASSERT_EQ(again.count, first.count);
  for (int i = 0; i < first.count; ++i) {
    EXPECT_EQ(again.candidates[static_cast<std::size_t>(i)].map_T_base.x, first.candidates[static_cast<std::size_t>(i)].map_T_base.x);
    EXPECT_EQ(again.candidates[static_cast<std::size_t>(i)].score, first.candidates[static_cast<std::size_t>(i)].score);
  }
}

TEST(GlobalMatcher, DegenerateInputs) {
  const testing::World w = testing::plantation(30.0, 20.0);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  GlobalMatcher m(g, GlobalMatcherParams{});
  LaserScan empty = scan_at(w, Pose2{10, 10, 0});
  for (float& r : empty.ranges_m) r = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(m.set_scan(empty, Pose2{}), 0);
  EXPECT_EQ(m.search_global().count, 0);
  EXPECT_EQ(m.search_window(Pose2{std::nan(""), 0, 0}, 1.0, 1.0).count, 0);
  GlobalMatcherParams bad;
  bad.max_candidates = 0;
  EXPECT_DEATH(GlobalMatcher(g, bad), "localizer.search.max_candidates");  // the loader rejects it
  OccupancyGrid blank(10, 10, 0.05, Pose2{});
  EXPECT_THROW(GlobalMatcher(blank, GlobalMatcherParams{}), std::invalid_argument);
}

}  // namespace
}  // namespace agriloc::global
