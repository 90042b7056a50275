#include <algorithm>
#include <cmath>
#include <numbers>

#include "agriloc/amcl/amcl.hpp"

namespace agriloc::amcl {
namespace {
// Below this translation the heading of the motion is noise: treat as a pure rotation.
constexpr double kMinTransForHeadingM = 0.01;

double reduced_rotation(double rot) noexcept {
  // Driving backwards: the rotation that matters for noise is the smaller of
  // rot and rot - pi (nav2 does the same).
  return std::min(std::abs(angle_diff(rot, 0.0)), std::abs(angle_diff(rot, std::numbers::pi)));
}
}  // namespace

OdometryDelta odometry_delta(const Pose2& from, const Pose2& to) noexcept {
  OdometryDelta d;
  const Pose2 rel = from.between(to);
  d.dx_m = rel.x;
  d.dy_m = rel.y;
  d.dyaw_rad = angle_diff(to.yaw, from.yaw);
  d.trans_m = std::hypot(to.x - from.x, to.y - from.y);
  d.rot1_rad = d.trans_m < kMinTransForHeadingM
                   ? 0.0
                   : angle_diff(std::atan2(to.y - from.y, to.x - from.x), from.yaw);
  d.rot2_rad = angle_diff(d.dyaw_rad, d.rot1_rad);
  return d;
}

MotionNoise differential_noise(const OdometryDelta& d, const AmclParams& p) noexcept {
  const double r1 = reduced_rotation(d.rot1_rad);
  const double r2 = reduced_rotation(d.rot2_rad);
  const double t2 = d.trans_m * d.trans_m;
  MotionNoise n;
  n.rot1 = std::sqrt(p.alpha1 * r1 * r1 + p.alpha2 * t2);
  n.trans = std::sqrt(p.alpha3 * t2 + p.alpha4 * (r1 * r1 + r2 * r2));
  n.rot2 = std::sqrt(p.alpha1 * r2 * r2 + p.alpha2 * t2);
  return n;
}

}  // namespace agriloc::amcl
