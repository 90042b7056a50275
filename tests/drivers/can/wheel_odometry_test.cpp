#include "agriloc/can/wheel_odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

namespace agriloc::can {
namespace {

constexpr StampNs kT0 = 1'700'000'000 * kNsPerSecond;
constexpr StampNs kPeriod = 20'000'000;  // 50 Hz
constexpr StampNs kWheelStep = 125'000;

struct Trace {
  std::vector<OdometrySample> samples;
};

/// Wheel speeds [rad/s, forward] for body twist (v, w) under the A300 model.
std::array<double, 4> wheel_speeds(const CanParams& p, double v, double w) {
  const double track = p.wheel_separation_m * p.wheel_separation_multiplier;
  const double l = (v - w * track / 2.0) / p.wheel_radius_m;
  const double r = (v + w * track / 2.0) / p.wheel_radius_m;
  return {l, l, r, r};
}

/// Feeds `cycles` feedback cycles starting at cycle `first`; speed(t_s) gives the twist.
template <typename F>
void drive(WheelOdometry& odo, const CanParams& p, int first, int cycles, F twist, Trace& run,
           std::uint8_t silent_mask = 0) {
  for (int k = first; k < first + cycles; ++k) {
    for (int w = 0; w < 4; ++w) {
      if ((silent_mask >> w) & 1U) continue;
      const StampNs t = kT0 + k * kPeriod + w * kWheelStep;
      const auto [v, om] = twist(ns_to_seconds(t - kT0));
      OdometrySample s;
      if (odo.add_velocity(w, t, wheel_speeds(p, v, om)[static_cast<std::size_t>(w)], s)) {
        run.samples.push_back(s);
      }
    }
  }
}

void expect_pose_near(const Pose2& a, const Pose2& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(angle_diff(a.yaw, b.yaw), 0.0, tol);
}

struct Constant {
  double v;
  double w;
  std::pair<double, double> operator()(double) const { return {v, w}; }
};

class WheelOdometryAnalytic : public ::testing::TestWithParam<Constant> {};

TEST_P(WheelOdometryAnalytic, MatchesExactArc) {
  const CanParams p;
  WheelOdometry odo(p);
  Trace run;
  constexpr int kCycles = 501;  // 10 s after the initialisation cycle
  drive(odo, p, 0, kCycles, GetParam(), run);
  ASSERT_EQ(run.samples.size(), static_cast<std::size_t>(kCycles - 1));
  const double duration_s = ns_to_seconds((kCycles - 1) * kPeriod);
  const Pose2 expected = se2_exp(GetParam().v * duration_s, 0.0, GetParam().w * duration_s);
  expect_pose_near(run.samples.back().odom_T_base, expected, 1e-5);
  EXPECT_NEAR(run.samples.back().vx_mps, GetParam().v, 1e-6);
  EXPECT_NEAR(run.samples.back().wz_radps, GetParam().w, 1e-6);
  EXPECT_FALSE(run.samples.back().degraded);
  EXPECT_EQ(run.samples.back().stamp_ns, kT0 + (kCycles - 1) * kPeriod + 3 * kWheelStep);
  // Midway check too: integration is exact at every cycle, not just at the end.
  const auto& mid = run.samples[249];
  const double t_mid = ns_to_seconds(250 * kPeriod);
  expect_pose_near(mid.odom_T_base, se2_exp(GetParam().v * t_mid, 0.0, GetParam().w * t_mid), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(Motions, WheelOdometryAnalytic,
                         ::testing::Values(Constant{1.0, 0.0},     // straight
                                           Constant{-0.5, 0.0},    // reverse
                                           Constant{1.2, 0.3},     // arc left
                                           Constant{0.8, -0.6},    // arc right
                                           Constant{0.0, 1.0},     // spin in place
                                           Constant{0.0, -2.0}));  // fast spin the other way

TEST(WheelOdometry, TrapezoidIsExactForConstantAcceleration) {
  const CanParams p;
  WheelOdometry odo(p);
  Trace run;
  const double a = 0.5;  // m/s^2
  drive(odo, p, 0, 201, [&](double t) { return std::pair{a * t, 0.0}; }, run);
  // Wheels are aligned to the cycle stamps (the last wheel's frame): from
  // 3 steps after cycle 0 to 3 steps after cycle 200.
  const double t0 = ns_to_seconds(3 * kWheelStep);
  const double t1 = ns_to_seconds(200 * kPeriod) + t0;
  EXPECT_NEAR(run.samples.back().odom_T_base.x, 0.5 * a * (t1 * t1 - t0 * t0), 1e-6);
  EXPECT_NEAR(run.samples.back().odom_T_base.y, 0.0, 1e-7);
  EXPECT_NEAR(run.samples.back().odom_T_base.yaw, 0.0, 1e-7);
}

TEST(WheelOdometry, SkidSteerMultiplierScalesYawOnly) {
  CanParams p;
  WheelOdometry odo(p);
  OdometrySample s;
  // Left 1 rad/s back, right 1 rad/s forward for 1 s: dyaw = 2 r / (1.75 * 0.562).
  for (int k = 0; k <= 50; ++k) {
    for (int w = 0; w < 4; ++w) {
      (void)odo.add_velocity(w, kT0 + k * kPeriod, is_left(w) ? -1.0 : 1.0, s);
    }
  }
  EXPECT_NEAR(s.odom_T_base.yaw, 2.0 * 0.1625 / (1.75 * 0.562), 1e-9);
  EXPECT_NEAR(s.odom_T_base.x, 0.0, 1e-12);
}

TEST(WheelOdometry, CovarianceGrowsWithDistanceAndTurning) {
  const CanParams p;
  WheelOdometry straight(p);
  Trace a;
  drive(straight, p, 0, 251, Constant{1.0, 0.0}, a);
  const Cov3& c5 = a.samples[124].pose_cov;
  const Cov3& c10 = a.samples.back().pose_cov;
  EXPECT_GT(c10[0], c5[0]);
  EXPECT_NEAR(c10[0], p.var_forward_per_m * 5.0, 1e-6);  // random walk along x
  EXPECT_GT(c10[4], c5[4]);                               // lateral grows faster than linearly (yaw)
  EXPECT_GT(c10[8], 0.0);
  for (const Cov3& c : {c5, c10}) {
    EXPECT_NEAR(c[1], c[3], 1e-15);
    EXPECT_NEAR(c[2], c[6], 1e-15);
    EXPECT_NEAR(c[5], c[7], 1e-15);
  }
  WheelOdometry spin(p);
  Trace b;
  drive(spin, p, 0, 251, Constant{0.0, 1.0}, b);
  EXPECT_NEAR(b.samples.back().pose_cov[8], p.var_yaw_per_rad * 5.0, 1e-6);
  EXPECT_NEAR(b.samples.back().pose_cov[0], 0.0, 1e-12);  // no translation, no xy growth
}

TEST(WheelOdometry, StaleWheelIsLeftOutAndMarksDegraded) {
  const CanParams p;
  WheelOdometry odo(p);
  Trace run;
  drive(odo, p, 0, 51, Constant{1.0, 0.0}, run);
  ASSERT_FALSE(run.samples.back().degraded);
  const std::size_t before = run.samples.size();
  // Rear-right goes silent for 1 s.
  drive(odo, p, 51, 50, Constant{1.0, 0.0}, run, 0b1000);
  EXPECT_EQ(odo.stale_mask(), 0b1000);
  EXPECT_EQ(odo.counters().stale_events, 1U);
  EXPECT_TRUE(run.samples.back().degraded);
  // While waiting for the silent wheel, cycles stall for the stale timeout, then resume.
  EXPECT_GT(run.samples.size() - before, 40U);
  // The other right wheel carries that side: straight motion still exact.
  const auto travelled = [](const OdometrySample& s) { return ns_to_seconds(s.stamp_ns - kT0 - 3 * kWheelStep); };
  EXPECT_NEAR(run.samples.back().odom_T_base.x, travelled(run.samples.back()), 1e-5);
  EXPECT_NEAR(run.samples.back().odom_T_base.yaw, 0.0, 1e-9);
  // It comes back: first cycle still degraded (not yet covered), then clean.
  drive(odo, p, 101, 3, Constant{1.0, 0.0}, run);
  EXPECT_EQ(odo.stale_mask(), 0);
  EXPECT_EQ(odo.counters().recoveries, 1U);
  EXPECT_FALSE(run.samples.back().degraded);
  EXPECT_NEAR(run.samples.back().odom_T_base.x, travelled(run.samples.back()), 1e-5);
}

TEST(WheelOdometry, WholeSideStaleHoldsPoseInsteadOfIntegrating) {
  const CanParams p;
  WheelOdometry odo(p);
  Trace run;
  drive(odo, p, 0, 51, Constant{1.0, 0.0}, run);
  drive(odo, p, 51, 50, Constant{1.0, 0.0}, run, 0b1100);
  const OdometrySample held = run.samples.back();
  EXPECT_TRUE(held.degraded);
  EXPECT_EQ(odo.stale_mask(), 0b1100);
  EXPECT_DOUBLE_EQ(held.vx_mps, 0.0);
  // Integration stopped after at most the stale timeout: pose held near 1 s of travel.
  EXPECT_LT(held.odom_T_base.x, 1.0 + ns_to_seconds(p.stale_timeout_ns()) + 1e-6);
  EXPECT_GT(held.odom_T_base.x, 0.99);
}

TEST(WheelOdometry, UpdateTimeDetectsSilenceWithoutFrames) {
  const CanParams p;
  WheelOdometry odo(p);
  Trace run;
  drive(odo, p, 0, 10, Constant{0.5, 0.0}, run);
  EXPECT_FALSE(odo.update_time(kT0 + 10 * kPeriod));
  EXPECT_FALSE(odo.degraded());
  EXPECT_TRUE(odo.update_time(kT0 + 9 * kPeriod + p.stale_timeout_ns() + 1'000'000));
  EXPECT_EQ(odo.stale_mask(), 0b1111);
  EXPECT_TRUE(odo.degraded());
  // The gap is not integrated when feedback returns 2 s later.
  const double x_before = run.samples.back().odom_T_base.x;
  drive(odo, p, 110, 5, Constant{0.5, 0.0}, run);
  EXPECT_NEAR(run.samples.back().odom_T_base.x - x_before, 0.5 * ns_to_seconds(3 * kPeriod), 1e-6);
}

TEST(WheelOdometry, WheelNeverHeardFromIsDroppedAfterTheGracePeriod) {
  const CanParams p;
  WheelOdometry odo(p);
  Trace run;
  // Front-left (bit 1) never reports: no samples until its grace period ends,
  // then degraded samples from the other three, with the correct motion.
  drive(odo, p, 0, 3, Constant{1.0, 0.0}, run, 0b0010);
  EXPECT_TRUE(run.samples.empty());
  drive(odo, p, 3, 50, Constant{1.0, 0.0}, run, 0b0010);
  ASSERT_FALSE(run.samples.empty());
  EXPECT_EQ(odo.stale_mask(), 0b0010);
  EXPECT_TRUE(run.samples.back().degraded);
  EXPECT_NEAR(run.samples.back().odom_T_base.yaw, 0.0, 1e-9);
  EXPECT_NEAR(run.samples.back().vx_mps, 1.0, 1e-9);
}

TEST(WheelOdometry, ClampsLongIntervalsAndCountsOddStamps) {
  CanParams p;
  p.feedback_rate_hz = 2.0;  // stale timeout 1.75 s
  p.max_integration_dt_s = 0.1;
  WheelOdometry odo(p);
  OdometrySample s;
  for (int k = 0; k < 3; ++k) {
    for (int w = 0; w < 4; ++w) (void)odo.add_velocity(w, kT0 + k * 500'000'000LL, 4.0, s);
  }
  EXPECT_EQ(odo.counters().clamped_intervals, 8U);
  EXPECT_NEAR(s.odom_T_base.x, 2 * 0.1 * 4.0 * p.wheel_radius_m, 1e-9);
  (void)odo.add_velocity(0, kT0 + 1'000'000'000LL, 4.0, s);  // same stamp again
  EXPECT_EQ(odo.counters().zero_intervals, 1U);
  (void)odo.add_velocity(0, kT0, 4.0, s);  // clock stepped back
  EXPECT_EQ(odo.counters().backward_stamps, 1U);
  EXPECT_FALSE(odo.add_velocity(0, kT0, std::nan(""), s));
}

TEST(OdometryInterpolation, MidpointOfArcIsOnTheArc) {
  OdometrySample a;
  a.stamp_ns = 1000;
  a.odom_T_base = {1.0, 2.0, 0.3};
  a.vx_mps = 1.0;
  OdometrySample b;
  b.stamp_ns = 3000;
  b.odom_T_base = a.odom_T_base * se2_exp(1.0, 0.0, 0.8);
  b.vx_mps = 2.0;
  b.pose_cov[0] = 0.2;
  b.degraded = true;
  OdometrySample m;
  ASSERT_TRUE(interpolate_odometry(a, b, 2000, m));
  expect_pose_near(m.odom_T_base, a.odom_T_base * se2_exp(0.5, 0.0, 0.4), 1e-12);
  EXPECT_DOUBLE_EQ(m.vx_mps, 1.5);
  EXPECT_DOUBLE_EQ(m.pose_cov[0], 0.1);
  EXPECT_TRUE(m.degraded);
  EXPECT_EQ(m.stamp_ns, 2000);
  ASSERT_TRUE(interpolate_odometry(a, b, 3000, m));
  expect_pose_near(m.odom_T_base, b.odom_T_base, 1e-12);
  EXPECT_FALSE(interpolate_odometry(a, b, 3001, m));
  EXPECT_FALSE(interpolate_odometry(a, b, 999, m));
  EXPECT_FALSE(interpolate_odometry(b, a, 2000, m));
}

TEST(OdometryInterpolation, LogInvertsExp) {
  for (const Pose2 p : {Pose2{1.0, -2.0, 0.5}, Pose2{0.0, 0.0, 3.0}, Pose2{-0.3, 0.1, 1e-12}, Pose2{2.0, 1.0, -2.5}}) {
    const Twist2 t = se2_log(p);
    expect_pose_near(se2_exp(t.vx, t.vy, t.wz), p, 1e-12);
  }
}

}  // namespace
}  // namespace agriloc::can
