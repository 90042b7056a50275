// Property tests of the core pose math the filter relies on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "agriloc/amcl/fast_math.hpp"
#include "agriloc/amcl/rng.hpp"
#include "agriloc/core/se2.hpp"

namespace agriloc {
namespace {

Pose2 random_pose(amcl::Rng& r) {
  return {r.uniform(-50.0, 50.0), r.uniform(-50.0, 50.0), r.uniform(-std::numbers::pi, std::numbers::pi)};
}

void expect_pose_near(const Pose2& a, const Pose2& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(angle_diff(a.yaw, b.yaw), 0.0, tol);
}

TEST(AmclSe2Property, ComposeWithInverseIsIdentity) {
  amcl::Rng r(5);
  for (int i = 0; i < 1000; ++i) {
    const Pose2 a = random_pose(r);
    expect_pose_near(a * a.inverse(), Pose2::identity(), 1e-9);
    expect_pose_near(a.inverse() * a, Pose2::identity(), 1e-9);
    const Pose2 b = random_pose(r);
    expect_pose_near(a * a.between(b), b, 1e-9);
  }
}

TEST(AmclSe2Property, CompositionIsAssociativeAndActsOnPoints) {
  amcl::Rng r(6);
  for (int i = 0; i < 1000; ++i) {
    const Pose2 a = random_pose(r);
    const Pose2 b = random_pose(r);
    const Pose2 c = random_pose(r);
    expect_pose_near((a * b) * c, a * (b * c), 1e-9);
    const Point2 p{r.uniform(-10.0, 10.0), r.uniform(-10.0, 10.0)};
    const Point2 q1 = (a * b) * p;
    const Point2 q2 = a * (b * p);
    EXPECT_NEAR(q1.x, q2.x, 1e-9);
    EXPECT_NEAR(q1.y, q2.y, 1e-9);
    const Point2 back = a.inverse() * (a * p);
    EXPECT_NEAR(back.x, p.x, 1e-9);
    EXPECT_NEAR(back.y, p.y, 1e-9);
  }
}

TEST(AmclSe2Property, ExpIsTheConstantTwistArc) {
  amcl::Rng r(7);
  for (int i = 0; i < 500; ++i) {
    const double vx = r.uniform(-2.0, 2.0);
    const double vy = r.uniform(-2.0, 2.0);
    const double wz = r.uniform(-3.0, 3.0);
    // exp(t) composed from 1000 small steps approaches the closed form.
    Pose2 acc = Pose2::identity();
    constexpr int kSteps = 1000;
    const double dt = 1.0 / kSteps;
    for (int k = 0; k < kSteps; ++k) acc = acc * se2_exp(vx * dt, vy * dt, wz * dt);
    expect_pose_near(acc, se2_exp(vx, vy, wz), 1e-6);
    // exp(v) * exp(-v) = identity for a pure rotation or pure translation.
    expect_pose_near(se2_exp(vx, vy, 0.0) * se2_exp(-vx, -vy, 0.0), Pose2::identity(), 1e-12);
    expect_pose_near(se2_exp(0.0, 0.0, wz) * se2_exp(0.0, 0.0, -wz), Pose2::identity(), 1e-12);
  }
  // Small-angle branch agrees with the exact one across the threshold.
  const Pose2 a = se2_exp(1.0, 0.5, 1e-10);
  const Pose2 b = se2_exp(1.0, 0.5, 1e-8);
  expect_pose_near(a, b, 1e-7);
}

TEST(AmclSe2Property, AngleNormalisation) {
  EXPECT_DOUBLE_EQ(normalize_angle(std::numbers::pi), std::numbers::pi);
  EXPECT_NEAR(normalize_angle(-std::numbers::pi), std::numbers::pi, 1e-15);
  EXPECT_NEAR(normalize_angle(3.0 * std::numbers::pi + 0.1), -std::numbers::pi + 0.1, 1e-12);
  EXPECT_NEAR(angle_diff(-3.1, 3.1), 2.0 * std::numbers::pi - 6.2, 1e-12);
}

}  // namespace
}  // namespace agriloc

namespace agriloc::amcl {
namespace {

TEST(AmclFastMath, SinCosMatchesLibm) {
  Rng r(8);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double a = i < 100000 ? r.uniform(-7.0, 7.0) : r.uniform(-1e4, 1e4);
    double s = 0.0;
    double c = 0.0;
    fast_sincos(a, s, c);
    worst = std::max({worst, std::abs(s - std::sin(a)), std::abs(c - std::cos(a))});
  }
  EXPECT_LT(worst, 2e-15 * 1e4);  // reduction error grows with |a|
  for (const double a : {0.0, std::numbers::pi / 4, std::numbers::pi / 2, std::numbers::pi, -std::numbers::pi}) {
    double s = 0.0;
    double c = 0.0;
    fast_sincos(a, s, c);
    EXPECT_NEAR(s, std::sin(a), 1e-15);
    EXPECT_NEAR(c, std::cos(a), 1e-15);
  }
  EXPECT_EQ(fast_floor(-0.5), -1);
  EXPECT_EQ(fast_floor(-1.0), -1);
  EXPECT_EQ(fast_floor(2.9), 2);
  EXPECT_EQ(fast_floor(0.0), 0);
}

TEST(AmclFastMath, SinCosSmallRangeIsNearlyExact) {
  Rng r(9);
  for (int i = 0; i < 100000; ++i) {
    const double a = r.uniform(-4.0, 4.0);
    double s = 0.0;
    double c = 0.0;
    fast_sincos(a, s, c);
    ASSERT_NEAR(s, std::sin(a), 3e-15);
    ASSERT_NEAR(c, std::cos(a), 3e-15);
  }
}

}  // namespace
}  // namespace agriloc::amcl
