// DegradationLadder's contract with costs the test chooses (no clocks): it
// sheds one level per hold period while over budget, restores once the budget
// returns, holds between the two limits, and never skips a scan.
#include "degradation_ladder.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace agriloc::daemon {
namespace {

constexpr double kBudgetNs = 1'000'000.0;  // 1 ms deadline
constexpr double kPeriodNs = 25'000'000.0; // 40 Hz
constexpr int kHold = DegradationLadder::kHoldScans;

ScanCost predict(double ns) { return ScanCost{ns, ns, false}; }

// Feed `n` scans of one cost; the level after each.
std::vector<int> feed(DegradationLadder& l, int n, ScanCost c, double budget = kBudgetNs, bool adapt = true) {
  std::vector<int> levels;
  for (int i = 0; i < n; ++i) {
    (void)l.on_scan(c, budget, kPeriodNs, adapt);
    levels.push_back(l.level());
  }
  return levels;
}

TEST(DegradationLadder, ShedsOneLevelPerHoldWhileOverBudgetThenRestores) {
  DegradationLadder l;
  // Twice the budget: the first scan sheds, then one more level every kHold scans, up to the bottom.
  const auto down = feed(l, 1 + 4 * kHold + 100, predict(2.0 * kBudgetNs));
  EXPECT_EQ(down[0], 1);
  EXPECT_EQ(down[static_cast<std::size_t>(kHold) - 1], 1);
  EXPECT_EQ(down[static_cast<std::size_t>(kHold)], 2);
  EXPECT_EQ(down[static_cast<std::size_t>(3 * kHold)], 4);
  EXPECT_EQ(down.back(), DegradationLadder::kMaxLevel);  // stays at the bottom while over budget
  EXPECT_EQ(l.steps_up(), 4u);
  EXPECT_EQ(l.max_level(), 4);
  EXPECT_EQ(l.step().skip_ndt, true);
  EXPECT_EQ(l.step().beam_stride, 4);
  // The budget returns (1 % of it used): one level back per hold period, to full quality.
  const auto up = feed(l, 4 * kHold + 10, predict(0.01 * kBudgetNs), kBudgetNs);
  EXPECT_EQ(up[static_cast<std::size_t>(kHold) - 1], 3);
  EXPECT_EQ(up.back(), 0);
  EXPECT_EQ(l.steps_down(), 4u);
  EXPECT_EQ(l.step().beam_stride, 1);
  EXPECT_EQ(l.step().particle_divisor, 1);
  EXPECT_FALSE(l.step().skip_ndt);
}

TEST(DegradationLadder, HoldsBetweenTheLimits) {
  DegradationLadder l;
  (void)feed(l, 1, predict(2.0 * kBudgetNs));
  ASSERT_EQ(l.level(), 1);
  // 30 % of the budget: under the shed limit (60 %), above the restore limit (12.5 %).
  const auto hold = feed(l, 10 * kHold, predict(0.3 * kBudgetNs));
  for (const int lv : hold) EXPECT_EQ(lv, 1);
  EXPECT_NEAR(l.load(), 0.3, 1e-9);
}

TEST(DegradationLadder, ARaisedDeadlineRestoresTheSameWork) {
  DegradationLadder l;
  const ScanCost c = predict(0.5 * kBudgetNs);
  (void)feed(l, 3 * kHold, c, 0.1 * kBudgetNs);  // an impossible deadline
  EXPECT_GE(l.level(), 3);
  (void)feed(l, 5 * kHold, c, 100.0 * kBudgetNs);  // the same cost against a generous one
  EXPECT_EQ(l.level(), 0);
}

TEST(DegradationLadder, TheWholeFilterUpdateScanMustFitTheScanPeriod) {
  DegradationLadder l;
  // The pose itself meets the deadline (50 %), but pose + finish() takes 80 % of the period.
  const ScanCost update{0.5 * kBudgetNs, 0.8 * kPeriodNs, true};
  (void)feed(l, 1, update);
  EXPECT_EQ(l.level(), 1);
  EXPECT_NEAR(l.load(), 0.8, 1e-9);
  // Cheap predictions between the updates do not hide them: the more expensive average decides.
  for (int i = 0; i < kHold / 2; ++i) {  // kHold scans
    (void)l.on_scan(predict(0.01 * kBudgetNs), kBudgetNs, kPeriodNs, true);
    (void)l.on_scan(update, kBudgetNs, kPeriodNs, true);
  }
  EXPECT_EQ(l.level(), 2);
}

TEST(DegradationLadder, AveragesTheCostWithWeightOneTenth) {
  DegradationLadder l;
  (void)l.on_scan(predict(0.1 * kBudgetNs), kBudgetNs, kPeriodNs, true);
  EXPECT_NEAR(l.load(), 0.1, 1e-12);
  (void)l.on_scan(predict(1.1 * kBudgetNs), kBudgetNs, kPeriodNs, true);  // 0.9 * 0.1 + 0.1 * 1.1
  EXPECT_NEAR(l.load(), 0.2, 1e-12);
  EXPECT_EQ(l.level(), 0);
  for (int i = 0; i < 20; ++i) (void)l.on_scan(predict(1.1 * kBudgetNs), kBudgetNs, kPeriodNs, true);
  EXPECT_EQ(l.level(), 1) << "the average crossed 60 %";
}

TEST(DegradationLadder, OffMeansNoChange) {
  DegradationLadder l;
  const auto levels = feed(l, 5 * kHold, predict(10.0 * kBudgetNs), kBudgetNs, false);
  for (const int lv : levels) EXPECT_EQ(lv, 0);
  EXPECT_EQ(l.steps_up() + l.steps_down(), 0u);
}

}  // namespace
}  // namespace agriloc::daemon
