// InitialPoseFilter: every rejection class, the order of checks, the rate limit, and the
// conversion of an accepted message (pure logic, no DDS).

#include "agriloc/dds/initial_pose.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {
namespace {

constexpr double kEps = 1e-12;
constexpr StampNs kSecond = kNsPerSecond;
const MapBounds kBounds{0.0, 0.0, 50.0, 20.0};

InitialPoseMsg good(double x = 10.0, double y = 5.0, double yaw = 0.3) {
  InitialPoseMsg m;
  m.stamp_ns = 123;
  m.frame_id = "map";
  m.position = {x, y, 0.0};
  m.orientation = {0.0, 0.0, std::sin(yaw / 2), std::cos(yaw / 2)};
  m.covariance[0] = 0.25;
  m.covariance[7] = 0.25;
  m.covariance[35] = 0.0685;
  return m;
}

class InitialPoseFilterTest : public ::testing::Test {
 protected:
  InitialPoseFilterTest() : filter_(params(), kBounds) {}
  static DdsParams params() {
    DdsParams p;
    p.initial_pose_min_interval_s = 0.5;
    p.initial_pose_max_std_xy_m = 10.0;
    p.initial_pose_max_std_yaw_rad = 2.0;
    p.initial_pose_map_margin_m = 1.0;
    return p;
  }
  InitialPoseVerdict check(const InitialPoseMsg& m, StampNs t = 100 * kSecond) { return filter_.check(m, t, out_); }
  InitialPoseFilter filter_;
  InitialPoseRequest out_{};
};

TEST_F(InitialPoseFilterTest, AcceptsAnRvizPoseAndConvertsIt) {
  ASSERT_EQ(check(good(10.0, 5.0, 0.3)), InitialPoseVerdict::kAccepted);
  EXPECT_NEAR(out_.map_T_base.x, 10.0, kEps);
  EXPECT_NEAR(out_.map_T_base.y, 5.0, kEps);
  EXPECT_NEAR(out_.map_T_base.yaw, 0.3, kEps);
  EXPECT_NEAR(out_.cov[0], 0.25, kEps);
  EXPECT_NEAR(out_.cov[4], 0.25, kEps);
  EXPECT_NEAR(out_.cov[8], 0.0685, kEps);
  EXPECT_EQ(out_.stamp_ns, 123);
  EXPECT_EQ(filter_.stats().accepted(), 1U);
}

TEST_F(InitialPoseFilterTest, RejectsNonFiniteValuesAnywhere) {
  const double bad[] = {std::nan(""), std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (double v : bad) {
    auto a = good();
    a.position[2] = v;
    EXPECT_EQ(check(a), InitialPoseVerdict::kNotFinite);
    auto b = good();
    b.orientation[3] = v;
    EXPECT_EQ(check(b), InitialPoseVerdict::kNotFinite);
    auto c = good();
    c.covariance[20] = v;  // even an unused entry
    EXPECT_EQ(check(c), InitialPoseVerdict::kNotFinite);
  }
  EXPECT_EQ(filter_.stats().count(InitialPoseVerdict::kNotFinite), 9U);
  EXPECT_EQ(filter_.stats().accepted(), 0U);
}

TEST_F(InitialPoseFilterTest, RejectsOtherFrames) {
  for (const char* f : {"odom", "", "/map", "map ", "base_link"}) {
    auto m = good();
    m.frame_id = f;
    EXPECT_EQ(check(m), InitialPoseVerdict::kWrongFrame) << f;
  }
}

TEST_F(InitialPoseFilterTest, RejectsNonUnitOrTiltedQuaternions) {
  auto zero = good();
  zero.orientation = {0, 0, 0, 0};
  EXPECT_EQ(check(zero), InitialPoseVerdict::kBadOrientation);
  auto scaled = good();
  for (double& q : scaled.orientation) q *= 1.05;
  EXPECT_EQ(check(scaled), InitialPoseVerdict::kBadOrientation);
  auto tilted = good();  // 90 deg roll
  tilted.orientation = {std::sin(std::numbers::pi / 4), 0.0, 0.0, std::cos(std::numbers::pi / 4)};
  EXPECT_EQ(check(tilted), InitialPoseVerdict::kBadOrientation);
  auto slight = good();  // 0.1 rad pitch is tolerated
  slight.orientation = {0.0, std::sin(0.05), 0.0, std::cos(0.05)};
  EXPECT_EQ(check(slight), InitialPoseVerdict::kAccepted);
}

TEST_F(InitialPoseFilterTest, RejectsPosesOffTheMapWithMargin) {
  EXPECT_EQ(check(good(-1.5, 5.0)), InitialPoseVerdict::kOffMap);
  EXPECT_EQ(check(good(51.5, 5.0)), InitialPoseVerdict::kOffMap);
  EXPECT_EQ(check(good(10.0, 21.01)), InitialPoseVerdict::kOffMap);
  EXPECT_EQ(check(good(10.0, -1e9)), InitialPoseVerdict::kOffMap);
  EXPECT_EQ(check(good(-0.9, 20.9)), InitialPoseVerdict::kAccepted);  // within the 1 m margin
}

TEST_F(InitialPoseFilterTest, RejectsAbsurdCovariances) {
  auto neg = good();
  neg.covariance[35] = -0.01;
  EXPECT_EQ(check(neg), InitialPoseVerdict::kBadCovariance);
  auto huge_xy = good();
  huge_xy.covariance[0] = 101.0;  // std > 10 m
  EXPECT_EQ(check(huge_xy), InitialPoseVerdict::kBadCovariance);
  auto huge_yaw = good();
  huge_yaw.covariance[35] = 4.1;  // std > 2 rad
  EXPECT_EQ(check(huge_yaw), InitialPoseVerdict::kBadCovariance);
  auto corr = good();
  corr.covariance[1] = 0.3;  // |cxy| > sqrt(0.25 * 0.25)
  EXPECT_EQ(check(corr), InitialPoseVerdict::kBadCovariance);
  auto at_limit = good();
  at_limit.covariance[0] = 100.0;
  at_limit.covariance[1] = 0.2;
  at_limit.covariance[6] = 0.2;
  EXPECT_EQ(check(at_limit), InitialPoseVerdict::kAccepted);
  auto zero = good();  // zero covariance (a "certain" pose) is legal
  zero.covariance = {};
  EXPECT_EQ(check(zero, 200 * kSecond), InitialPoseVerdict::kAccepted);
}

TEST_F(InitialPoseFilterTest, RateLimitsAcceptedPosesOnly) {
  EXPECT_EQ(check(good(), 10 * kSecond), InitialPoseVerdict::kAccepted);
  EXPECT_EQ(check(good(), 10 * kSecond + 100'000'000), InitialPoseVerdict::kFlood);
  EXPECT_EQ(check(good(), 10 * kSecond + 499'999'999), InitialPoseVerdict::kFlood);
  EXPECT_EQ(check(good(300.0), 10 * kSecond + 499'999'999), InitialPoseVerdict::kOffMap);  // validity first
  EXPECT_EQ(check(good(), 10 * kSecond + 500'000'000), InitialPoseVerdict::kAccepted);
  EXPECT_EQ(filter_.stats().count(InitialPoseVerdict::kFlood), 2U);
  EXPECT_EQ(filter_.stats().rejected(), 3U);
  EXPECT_EQ(filter_.stats().accepted(), 2U);
}

// Receive times at the ends of the int64 range (a fuzzer found +-9e18 ns in a
// row overflowing the interval): the interval saturates instead.
TEST_F(InitialPoseFilterTest, RateLimitHoldsAtTheEndsOfTheClockRange) {
  constexpr StampNs kMin = std::numeric_limits<StampNs>::min();
  constexpr StampNs kMax = std::numeric_limits<StampNs>::max();
  EXPECT_EQ(check(good(), kMin + 1), InitialPoseVerdict::kAccepted);
  EXPECT_EQ(check(good(), kMax), InitialPoseVerdict::kAccepted);      // far later: not a flood
  EXPECT_EQ(check(good(), kMin), InitialPoseVerdict::kFlood);         // far earlier than the last accepted
  EXPECT_EQ(check(good(), kMax - 1), InitialPoseVerdict::kFlood);     // within the interval
  EXPECT_EQ(filter_.stats().accepted(), 2U);
}

TEST_F(InitialPoseFilterTest, RejectedMessagesLeaveTheOutputUntouched) {
  out_.map_T_base = {1.0, 2.0, 3.0};
  EXPECT_EQ(check(good(999.0)), InitialPoseVerdict::kOffMap);
  EXPECT_EQ(out_.map_T_base.x, 1.0);
}

TEST(InitialPose, VerdictNames) {
  EXPECT_STREQ(to_string(InitialPoseVerdict::kAccepted), "accepted");
  EXPECT_STREQ(to_string(InitialPoseVerdict::kFlood), "flood");
  EXPECT_STREQ(to_string(InitialPoseVerdict::kBadCovariance), "bad_covariance");
}

TEST(InitialPose, MapBoundsOfARotatedGrid) {
  OccupancyGrid g(100, 50, 0.1, Pose2{2.0, 3.0, std::numbers::pi / 2});  // 10 m x 5 m, rotated 90 deg
  const MapBounds b = MapBounds::from_grid(g);
  EXPECT_NEAR(b.min_x_m, 2.0 - 5.0, 1e-9);
  EXPECT_NEAR(b.max_x_m, 2.0, 1e-9);
  EXPECT_NEAR(b.min_y_m, 3.0, 1e-9);
  EXPECT_NEAR(b.max_y_m, 13.0, 1e-9);
}

}  // namespace
}  // namespace agriloc::dds
