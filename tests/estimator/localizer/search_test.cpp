// Multi-hypothesis search in the localizer: global localisation from no prior,
// an aliased (perfect) grid is reported ambiguous and never confidently wrong,
// a kidnapping is detected and recovered, a wide initial Gaussian (3 m / 15 deg
// off) converges, zero allocation while searching, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "agriloc/localizer/localizer.hpp"
#include "alloc_counter.hpp"
#include "drive.hpp"

namespace agriloc::localizer {
namespace {

Cov3 diag(double sx, double sy, double syaw) { return {sx * sx, 0, 0, 0, sy * sy, 0, 0, 0, syaw * syaw}; }

double err(const LocalizerOutput& o, const Pose2& truth) {
  return std::hypot(o.pose.estimate.map_T_base.x - truth.x, o.pose.estimate.map_T_base.y - truth.y);
}

bool confident(const LocalizerOutput& o) {
  return o.pose.estimate.state == LocalizationState::kTracking && std::max(o.pose.std_dev[0], o.pose.std_dev[1]) < 0.5;
}

struct Irregular {
  testing::World world = testing::plantation(60.0, 40.0, 9.0, 0.75, 0.3, 7);
  OccupancyGrid grid = testing::rasterize(world, 0.05);
  std::vector<testing::DriveStep> steps = testing::drive(world, Pose2{5.0, 14.7, 0.0}, 300);
};
const Irregular& irregular() {
  static const Irregular f;
  return f;
}

TEST(Search, GlobalLocalisationConvergesWithoutPrior) {
  const Irregular& f = irregular();
  Localizer loc(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  loc.init_global();
  int first_good = -1;
  bool saw_search = false;
  double worst_after = 0.0;
  for (std::size_t i = 0; i < f.steps.size(); ++i) {
    const LocalizerOutput& o = loc.process(f.steps[i].odom, f.steps[i].scan);
    saw_search = saw_search || o.diag.search_active;
    const double e = err(o, f.steps[i].truth);
    if (o.diag.search_active) {
      EXPECT_NE(o.pose.estimate.state, LocalizationState::kTracking);
    }
    if (first_good < 0 && o.pose.estimate.state == LocalizationState::kTracking && e < 0.1) first_good = static_cast<int>(i);
    if (first_good >= 0) worst_after = std::max(worst_after, e);
    EXPECT_FALSE(confident(o) && e > 1.0) << "confidently wrong at scan " << i;
  }
  EXPECT_TRUE(saw_search);
  ASSERT_GE(first_good, 0);
  EXPECT_LT(first_good, 100);  // within 10 m of travel
  EXPECT_LT(worst_after, 0.15);
  EXPECT_EQ(loc.output().totals.searches_started, 1u);
}

TEST(Search, PerfectGridIsAmbiguousNeverConfidentlyWrong) {
  // No jitter, no missing palms: interior poses one palm spacing apart are
  // indistinguishable.
  const testing::World w = testing::plantation(90.0, 60.0, 9.0, 0.75, 0.0, 7);
  const OccupancyGrid g = testing::rasterize(w, 0.05);
  const std::vector<testing::DriveStep> steps = testing::drive(w, Pose2{30.0, 25.9, 0.0}, 250);
  Localizer loc(g, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  loc.init_global();
  int ambiguous = 0;
  int max_candidates = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const LocalizerOutput& o = loc.process(steps[i].odom, steps[i].scan);
    ambiguous += o.pose.estimate.state == LocalizationState::kAmbiguous ? 1 : 0;
    max_candidates = std::max(max_candidates, o.diag.candidate_count);
    EXPECT_FALSE(confident(o) && err(o, steps[i].truth) > 1.0) << "confidently wrong at scan " << i;
    if (o.diag.search_active && o.diag.candidate_count > 1) {
      double wsum = 0.0;
      for (int k = 0; k < o.diag.candidate_count; ++k) wsum += o.diag.candidates[static_cast<std::size_t>(k)].weight;
      EXPECT_NEAR(wsum, 1.0, 1e-9);
    }
  }
  EXPECT_GT(ambiguous, 100);
  EXPECT_GE(max_candidates, 3);
}

TEST(Search, KidnapIsDetectedAndRecovered) {
  const Irregular& f = irregular();
  // 150 scans from the first drive, then the robot is carried 20 m away and
  // drives on; odometry continues smoothly (it saw nothing).
  const std::vector<testing::DriveStep> second = testing::drive(f.world, Pose2{25.0, 22.5, 0.0}, 250, 1.0, 10.0, 1081, 11);
  std::vector<testing::DriveStep> steps(f.steps.begin(), f.steps.begin() + 150);
  const Pose2 odom_end = steps.back().odom.odom_T_base;
  for (const testing::DriveStep& s0 : second) {
    testing::DriveStep s = s0;
    s.odom.odom_T_base = odom_end * s0.odom.odom_T_base;
    s.odom.stamp_ns += steps.back().odom.stamp_ns;
    s.scan.stamp_ns = s.odom.stamp_ns;
    steps.push_back(s);
  }
  Localizer loc(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  loc.init_gaussian(Pose2{5.0, 14.7, 0.0}, diag(0.1, 0.1, 0.05));
  int detected_at = -1;
  int recovered_at = -1;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const LocalizerOutput& o = loc.process(steps[i].odom, steps[i].scan);
    if (i < 150) {
      EXPECT_LT(err(o, steps[i].truth), 0.2);
      continue;
    }
    if (detected_at < 0 && !confident(o)) detected_at = static_cast<int>(i);
    if (detected_at >= 0 && recovered_at < 0 && confident(o) && err(o, steps[i].truth) < 0.1) {
      recovered_at = static_cast<int>(i);
    }
  }
  ASSERT_GE(detected_at, 0);
  EXPECT_LT(detected_at - 150, 50);  // within 5 m
  ASSERT_GE(recovered_at, 0);
  EXPECT_LT(recovered_at - 150, 200);  // within 20 m of travel
  EXPECT_GE(loc.output().totals.lost_total, 1u);
}

TEST(Search, WideInitialGaussianThreeMetresFifteenDegreesOff) {
  const Irregular& f = irregular();
  const Pose2 truth0 = f.steps.front().truth;
  for (const double dir : {0.0, 1.6, 3.1, 4.7}) {
    SCOPED_TRACE(dir);
    const Pose2 init{truth0.x + 3.0 * std::cos(dir), truth0.y + 3.0 * std::sin(dir), truth0.yaw - 0.26};
    Localizer loc(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
    loc.init_gaussian(init, diag(3.0, 3.0, 0.26));
    double final_err = 0.0;
    bool wrong_confident = false;
    for (std::size_t i = 0; i < 200; ++i) {
      const LocalizerOutput& o = loc.process(f.steps[i].odom, f.steps[i].scan);
      final_err = err(o, f.steps[i].truth);
      wrong_confident = wrong_confident || (confident(o) && final_err > 1.0);
    }
    EXPECT_LT(final_err, 0.05);
    EXPECT_FALSE(wrong_confident);
  }
}

TEST(Search, ZeroAllocationWhileSearchingAndDeterministic) {
  const Irregular& f = irregular();
  Localizer a(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  Localizer b(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  std::uint64_t allocations = 0;
  {
    const test::AllocCounter c;
    a.init_global();
    b.init_global();
    allocations += c.thread_allocations();
  }
  for (std::size_t i = 0; i < 60; ++i) {
    const test::AllocCounter c;
    const LocalizerOutput oa = a.process(f.steps[i].odom, f.steps[i].scan);
    allocations += c.thread_allocations();
    const LocalizerOutput ob = b.process(f.steps[i].odom, f.steps[i].scan);
    EXPECT_EQ(std::memcmp(&oa.pose.estimate, &ob.pose.estimate, sizeof(PoseEstimate)), 0);
  }
  EXPECT_EQ(allocations, 0u);
}

TEST(SearchDeathTest, UnvalidatedSearchConfigurationAborts) {
  const Irregular& f = irregular();
  LocalizerParams lp;
  lp.search.matcher.max_candidates = 100;  // the loader rejects it (range [1, 64])
  EXPECT_DEATH(Localizer(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, lp, LaserParams{}),
               "localizer.search.max_candidates");
}

}  // namespace
}  // namespace agriloc::localizer
