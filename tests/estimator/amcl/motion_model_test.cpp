// Statistical tests of the odometry motion model: sample moments of many
// propagated particles against the model's analytic values.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "agriloc/amcl/amcl.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

using test::diag_cov;
using test::odom_at;

TEST(AmclMotionModel, OdometryDeltaDecomposition) {
  const OdometryDelta d = odometry_delta({1.0, 1.0, 0.0}, {2.0, 2.0, std::numbers::pi / 2.0});
  EXPECT_NEAR(d.trans_m, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(d.rot1_rad, std::numbers::pi / 4.0, 1e-12);
  EXPECT_NEAR(d.rot2_rad, std::numbers::pi / 4.0, 1e-12);
  EXPECT_NEAR(d.dx_m, 1.0, 1e-12);
  EXPECT_NEAR(d.dy_m, 1.0, 1e-12);
  // Pure rotation: no heading noise from atan2 of a tiny translation.
  const OdometryDelta r = odometry_delta({0.0, 0.0, 0.0}, {0.001, 0.0005, 0.3});
  EXPECT_DOUBLE_EQ(r.rot1_rad, 0.0);
  EXPECT_NEAR(r.rot2_rad, 0.3, 1e-12);
}

TEST(AmclMotionModel, BackwardMotionNoiseUsesTheReducedRotation) {
  AmclParams p;
  p.alpha1 = 0.1;
  p.alpha2 = 0.0;
  p.alpha3 = 0.0;
  p.alpha4 = 0.0;
  const OdometryDelta d = odometry_delta({0.0, 0.0, 0.0}, {-1.0, 0.0, 0.0});  // straight back
  EXPECT_NEAR(std::abs(d.rot1_rad), std::numbers::pi, 1e-12);
  const MotionNoise n = differential_noise(d, p);
  EXPECT_NEAR(n.rot1, 0.0, 1e-9);  // not sqrt(0.1) * pi
  EXPECT_NEAR(n.rot2, 0.0, 1e-9);
}

// Propagate max_particles particles from a point through one straight
// translation and compare moments with the analytic values of the model.
TEST(AmclMotionModel, StraightTranslationMomentsMatchTheModel) {
  OccupancyGrid g = test::room(40.0, 0.1);
  AmclParams p;
  p.alpha1 = 0.05;
  p.alpha2 = 0.02;
  p.alpha3 = 0.08;
  p.alpha4 = 0.01;
  p.min_particles = 100000;
  p.max_particles = 100000;
  Amcl f(g, p, test::test_laser());
  const Pose2 start{20.0, 20.0, 0.0};
  f.update_odometry(odom_at({0.0, 0.0, 0.0}));
  f.init_gaussian(start, diag_cov(0.0, 0.0, 0.0));  // regularised to ~1e-9 variance
  // An invalid scan: only the motion is applied.
  LaserScan empty;
  const double dist = 2.0;
  f.update(odom_at({dist, 0.0, 0.0}), empty, true);
  const auto ps = f.particles();
  ASSERT_EQ(ps.size(), 100000U);
  double mx = 0.0, my = 0.0, myaw = 0.0;
  for (const auto& q : ps) {
    mx += q.pose.x - start.x;
    my += q.pose.y - start.y;
    myaw += q.pose.yaw;
  }
  const double n = static_cast<double>(ps.size());
  mx /= n;
  my /= n;
  myaw /= n;
  double vx = 0.0, vy = 0.0, vyaw = 0.0;
  for (const auto& q : ps) {
    vx += (q.pose.x - start.x - mx) * (q.pose.x - start.x - mx);
    vy += (q.pose.y - start.y - my) * (q.pose.y - start.y - my);
    vyaw += (q.pose.yaw - myaw) * (q.pose.yaw - myaw);
  }
  vx /= n;
  vy /= n;
  vyaw /= n;
  // Model: e1, e2 ~ N(0, a2 d^2) (rotations), et ~ N(0, a3 d^2);
  // x = (d - et) cos e1, y = (d - et) sin e1, yaw = -(e1 + e2).
  const double s1 = p.alpha2 * dist * dist;  // variance of e1, e2
  const double st = p.alpha3 * dist * dist;
  const double ex = dist * std::exp(-s1 / 2.0);
  const double ex2 = (dist * dist + st) * 0.5 * (1.0 + std::exp(-2.0 * s1));
  const double ey2 = (dist * dist + st) * 0.5 * (1.0 - std::exp(-2.0 * s1));
  EXPECT_NEAR(mx, ex, 0.005);
  EXPECT_NEAR(my, 0.0, 0.005);
  EXPECT_NEAR(myaw, 0.0, 0.003);
  EXPECT_NEAR(vx, ex2 - ex * ex, 0.05 * (ex2 - ex * ex));
  EXPECT_NEAR(vy, ey2, 0.05 * ey2);
  EXPECT_NEAR(vyaw, 2.0 * s1, 0.05 * 2.0 * s1);
}

TEST(AmclMotionModel, PureRotationMoments) {
  OccupancyGrid g = test::room(20.0, 0.1);
  AmclParams p;
  p.alpha1 = 0.1;
  p.alpha4 = 0.05;
  p.min_particles = 50000;
  p.max_particles = 50000;
  Amcl f(g, p, test::test_laser());
  f.update_odometry(odom_at({}));
  f.init_gaussian({10.0, 10.0, 0.0}, diag_cov(0.0, 0.0, 0.0));
  LaserScan empty;
  const double rot = 0.8;
  f.update(odom_at({0.0, 0.0, rot}), empty, true);
  double m = 0.0, v = 0.0, vr = 0.0;
  for (const auto& q : f.particles()) m += q.pose.yaw;
  m /= static_cast<double>(f.particles().size());
  for (const auto& q : f.particles()) {
    v += (q.pose.yaw - m) * (q.pose.yaw - m);
    const double dx = q.pose.x - 10.0;
    const double dy = q.pose.y - 10.0;
    vr += dx * dx + dy * dy;
  }
  v /= static_cast<double>(f.particles().size());
  vr /= static_cast<double>(f.particles().size());
  EXPECT_NEAR(m, rot, 0.005);
  EXPECT_NEAR(v, p.alpha1 * rot * rot, 0.05 * p.alpha1 * rot * rot);  // rot2 noise only
  EXPECT_NEAR(vr, p.alpha4 * rot * rot, 0.05 * p.alpha4 * rot * rot);  // trans noise from rotation
}

TEST(AmclMotionModel, OmniStrafeNoiseUsesAlpha5) {
  OccupancyGrid g = test::room(20.0, 0.1);
  AmclParams p;
  p.robot_model_type = RobotModel::kOmnidirectional;
  p.alpha1 = 0.0;
  p.alpha2 = 0.0;
  p.alpha3 = 0.04;
  p.alpha4 = 0.0;
  p.alpha5 = 0.09;
  p.min_particles = 50000;
  p.max_particles = 50000;
  Amcl f(g, p, test::test_laser());
  f.update_odometry(odom_at({}));
  f.init_gaussian({10.0, 10.0, std::numbers::pi / 2.0}, diag_cov(0.0, 0.0, 0.0));
  LaserScan empty;
  // Sideways motion (to the robot's left) of 1 m.
  f.update(odom_at({0.0, 1.0, 0.0}), empty, true);
  double mx = 0.0, my = 0.0;
  for (const auto& q : f.particles()) {
    mx += q.pose.x;
    my += q.pose.y;
  }
  const double n = static_cast<double>(f.particles().size());
  mx /= n;
  my /= n;
  double v_along = 0.0, v_strafe = 0.0;
  for (const auto& q : f.particles()) {
    v_along += (q.pose.x - mx) * (q.pose.x - mx);  // robot faces +y, moves to -x in the map
    v_strafe += (q.pose.y - my) * (q.pose.y - my);
  }
  EXPECT_NEAR(mx, 9.0, 0.005);
  EXPECT_NEAR(my, 10.0, 0.005);
  EXPECT_NEAR(v_along / n, 0.04, 0.002);
  EXPECT_NEAR(v_strafe / n, 0.09, 0.0045);
}

}  // namespace
}  // namespace agriloc::amcl
