// StampGuard and IntegrityMonitor with clocks the test drives: every fault of
// the time-jump and stale-input tables, one transition at a time.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "agriloc/runtime/integrity.hpp"
#include "agriloc/runtime/stamp_guard.hpp"

namespace agriloc::runtime {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kS = 1'000'000'000;
constexpr StampNs kWall0 = 1'700'000'000 * kS;  // realtime at mono 0
constexpr StampNs kScanPeriod = 25 * kMs;

/// Feed `n` scans at 40 Hz from mono `t0`, stamps realtime + `wall_step` from
/// scan `step_at` on, one bad stamp (+bad) at `bad_at`; returns accepted stamps.
struct Fed {
  std::vector<StampNs> out;
  std::vector<StampVerdict> verdicts;
};
Fed feed(StampGuard& g, int n, int step_at, StampNs wall_step, int bad_at, StampNs bad) {
  Fed r;
  for (int k = 0; k < n; ++k) {
    const StampNs mono = 10 * kS + k * kScanPeriod;
    StampNs stamp = kWall0 + mono + (k % 3) * kMs;  // a little jitter
    if (k >= step_at) stamp += wall_step;
    if (k == bad_at) stamp += bad;
    StampNs o = 0;
    const StampVerdict v = g.check(stamp, mono + 2 * kMs, o);
    r.verdicts.push_back(v);
    if (v != StampVerdict::kOutlier) r.out.push_back(o);
  }
  return r;
}

bool strictly_increasing(const std::vector<StampNs>& v) {
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (v[i] <= v[i - 1]) return false;
  }
  return true;
}

TEST(StampGuard, OneBadStampCostsOneSample) {
  for (const StampNs bad : {10 * kS, 1'000'000 * kS, -3 * kS}) {
    StampGuard g;
    const Fed r = feed(g, 400, 1 << 30, 0, 100, bad);
    EXPECT_EQ(r.out.size(), 399u);  // only the bad one dropped, not seconds of data
    EXPECT_EQ(r.verdicts[100], StampVerdict::kOutlier);
    EXPECT_EQ(r.verdicts[101], StampVerdict::kOk);
    EXPECT_EQ(g.counters().outliers, 1u);
    EXPECT_EQ(g.counters().forward_jumps + g.counters().backward_jumps, 0u);
    EXPECT_NEAR(static_cast<double>(g.counters().largest_outlier_ns), static_cast<double>(bad), 3e6);  // + jitter
    EXPECT_TRUE(strictly_increasing(r.out));
  }
}

TEST(StampGuard, ClockStepIsConfirmedOnTheNextSampleAndRebased) {
  for (const StampNs step : {-5 * kS, 3600 * kS}) {
    StampGuard g;
    const Fed r = feed(g, 400, 200, step, -1, 0);
    EXPECT_EQ(r.verdicts[200], StampVerdict::kOutlier);  // could be one bad stamp
    EXPECT_EQ(r.verdicts[201], StampVerdict::kJump);     // no: the clock moved (one scan period)
    EXPECT_EQ(r.out.size(), 399u);
    EXPECT_NEAR(static_cast<double>(g.counters().last_jump_ns), static_cast<double>(step), 3e6);  // + jitter
    EXPECT_EQ(g.correction_ns(), g.counters().last_jump_ns);
    EXPECT_EQ(step < 0 ? g.counters().backward_jumps : g.counters().forward_jumps, 1u);
    // The rebased stamps continue the old timeline: no gap, no step back.
    EXPECT_TRUE(strictly_increasing(r.out));
    EXPECT_LT(r.out[200] - r.out[199], 2 * kScanPeriod + 3 * kMs);
  }
}

TEST(StampGuard, BothSensorsRebasedAlikeOnAHostStep) {
  StampGuard scans;
  StampGuard odom;
  const StampNs step = -5 * kS;
  StampNs last_scan = 0;
  StampNs last_odom = 0;
  int dropped = 0;
  for (StampNs mono = kS; mono < 20 * kS; mono += 5 * kMs) {
    const StampNs wall = kWall0 + mono + (mono >= 10 * kS ? step : 0);
    StampNs o = 0;
    if (mono % kScanPeriod == 0) {
      if (scans.check(wall, mono, o) == StampVerdict::kOutlier) ++dropped;
      else last_scan = o;
    }
    if (mono % (20 * kMs) == 0) {
      if (odom.check(wall, mono, o) == StampVerdict::kOutlier) ++dropped;
      else last_odom = o;
    }
  }
  EXPECT_EQ(dropped, 2);  // one scan, one odometry sample
  EXPECT_EQ(scans.correction_ns(), odom.correction_ns());
  EXPECT_LT(std::abs(last_scan - last_odom), 25 * kMs);  // still pair up in the merger
}

IntegrityInputs at(StampNs now, LocalizationState s, StampNs odom, StampNs scan, StampNs fault = 0) {
  IntegrityInputs in;
  in.now_ns = now;
  in.estimator = s;
  in.last_odom_ns = odom;
  in.last_scan_ns = scan;
  in.last_clock_fault_ns = fault;
  return in;
}

TEST(Integrity, StaleOdometryDegradesAndInflatesCovarianceWithTime) {
  IntegrityMonitor m;
  const auto T = LocalizationState::kTracking;
  EXPECT_EQ(m.update(at(kS, T, kS - 10 * kMs, kS - 5 * kMs)).state, Integrity::kTracking);
  Cov3 c{0.0001, 0, 0, 0, 0.0001, 0, 0, 0, 0.00001};
  m.inflate(c);
  EXPECT_DOUBLE_EQ(c[0], 0.0001);  // fresh odometry: untouched
  // The CAN feed stops at 1 s: degraded 0.2 s later, naming the odometry.
  EXPECT_EQ(m.update(at(kS + 200 * kMs, T, kS, kS + 195 * kMs)).state, Integrity::kTracking);
  const IntegrityStatus& s = m.update(at(kS + 201 * kMs, T, kS, kS + 200 * kMs));
  EXPECT_EQ(s.state, Integrity::kDegraded);
  EXPECT_EQ(s.degraded, kDegradedOdometry);
  EXPECT_EQ(s.since_ns, kS + 201 * kMs);
  // Covariance grows with the time without odometry (top speed 2 m/s).
  m.update(at(kS + 500 * kMs, T, kS, kS + 500 * kMs));
  c = {0.0001, 0, 0, 0, 0.0001, 0, 0, 0, 0.00001};
  m.inflate(c);
  EXPECT_NEAR(std::sqrt(c[0]), std::hypot(0.01, 2.0 * 0.5), 1e-12);
  EXPECT_NEAR(std::sqrt(c[8]), std::hypot(std::sqrt(0.00001), 2.0 * 0.5), 1e-12);
  m.update(at(3 * kS, T, kS, 3 * kS));
  Cov3 later = {0.0001, 0, 0, 0, 0.0001, 0, 0, 0, 0.00001};
  m.inflate(later);
  EXPECT_GT(later[0], c[0]);
  EXPECT_EQ(m.status().since_ns, kS + 201 * kMs);  // since when, kept while degraded
  // Odometry returns: tracking again at once.
  EXPECT_EQ(m.update(at(3 * kS + 10 * kMs, T, 3 * kS + 5 * kMs, 3 * kS)).state, Integrity::kTracking);
  EXPECT_EQ(m.status().transitions, 2u);
}

TEST(Integrity, LaserClockLostAndGlobalSearch) {
  IntegrityMonitor m;
  const auto T = LocalizationState::kTracking;
  EXPECT_EQ(m.update(at(kS, LocalizationState::kGlobal, kS, kS)).state, Integrity::kGlobalSearch);
  EXPECT_EQ(m.update(at(2 * kS, T, 2 * kS, 2 * kS)).state, Integrity::kTracking);
  const IntegrityStatus& s = m.update(at(3 * kS, T, 3 * kS, 2 * kS + 400 * kMs));
  EXPECT_EQ(s.degraded, kDegradedLaser);
  EXPECT_EQ(m.update(at(3 * kS + 10 * kMs, T, 3 * kS, 3 * kS, 3 * kS)).degraded, kDegradedClock);
  EXPECT_EQ(m.update(at(4 * kS + 20 * kMs, T, 4 * kS, 4 * kS, 3 * kS)).state, Integrity::kTracking);
  EXPECT_EQ(m.update(at(5 * kS, LocalizationState::kLost, 5 * kS, 5 * kS)).state, Integrity::kLost);
  EXPECT_EQ(m.update(at(5 * kS, LocalizationState::kAmbiguous, 5 * kS, 5 * kS)).state, Integrity::kLost);
  EXPECT_STREQ(to_string(Integrity::kDegraded), "degraded");
}

}  // namespace
}  // namespace agriloc::runtime
