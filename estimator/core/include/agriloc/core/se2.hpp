#pragma once
// SE(2) pose math used everywhere in agriloc.
//
// Naming follows the `parent_T_child` convention: `map_T_base` maps points
// expressed in the base frame into the map frame, so
//   map_T_laser = map_T_base * base_T_laser
//   p_map       = map_T_base * p_base
// Angles are radians; `yaw_rad` is always kept in (-pi, pi].
// Everything here is constexpr-friendly, noexcept and allocation-free.

#include <cmath>
#include <numbers>

namespace agriloc {

/// Wrap an angle to (-pi, pi].
[[nodiscard]] inline double normalize_angle(double a) noexcept {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  a = std::fmod(a, kTwoPi);
  if (a <= -std::numbers::pi) a += kTwoPi;
  if (a > std::numbers::pi) a -= kTwoPi;
  return a;
}

/// Smallest signed difference a - b, wrapped to (-pi, pi].
[[nodiscard]] inline double angle_diff(double a, double b) noexcept { return normalize_angle(a - b); }

/// A 2D point (metres).
struct Point2 {
  double x{0.0};
  double y{0.0};
};

/// A rigid 2D transform / pose: rotation by yaw then translation (x, y).
struct Pose2 {
  double x{0.0};
  double y{0.0};
  double yaw{0.0};

  [[nodiscard]] static Pose2 identity() noexcept { return {}; }
  /// Exact (bit-for-bit for finite values) equality.
  [[nodiscard]] bool operator==(const Pose2&) const noexcept = default;

  /// Composition: (this * other). If this is a_T_b and other is b_T_c, the result is a_T_c.
  [[nodiscard]] Pose2 operator*(const Pose2& o) const noexcept {
    const double c = std::cos(yaw);
    const double s = std::sin(yaw);
    return {x + c * o.x - s * o.y, y + s * o.x + c * o.y, normalize_angle(yaw + o.yaw)};
  }

  /// Transform a point from the child frame into the parent frame.
  [[nodiscard]] Point2 operator*(const Point2& p) const noexcept {
    const double c = std::cos(yaw);
    const double s = std::sin(yaw);
    return {x + c * p.x - s * p.y, y + s * p.x + c * p.y};
  }

  /// Inverse: if this is a_T_b, returns b_T_a.
  [[nodiscard]] Pose2 inverse() const noexcept {
    const double c = std::cos(yaw);
    const double s = std::sin(yaw);
    return {-c * x - s * y, s * x - c * y, normalize_angle(-yaw)};
  }

  /// Relative transform from this to other: this^-1 * other.
  [[nodiscard]] Pose2 between(const Pose2& other) const noexcept { return inverse() * other; }
};

/// Exponential map of se(2): twist (vx, vy, wz) integrated over unit time with
/// constant velocity (exact arc), as a pose increment in the starting frame.
[[nodiscard]] inline Pose2 se2_exp(double vx, double vy, double wz) noexcept {
  double a = 1.0;  // sin(w)/w
  double b = 0.0;  // (1-cos(w))/w
  if (std::abs(wz) > 1e-9) {
    a = std::sin(wz) / wz;
    b = (1.0 - std::cos(wz)) / wz;
  } else {
    a = 1.0 - wz * wz / 6.0;
    b = wz / 2.0;
  }
  return {a * vx - b * vy, b * vx + a * vy, normalize_angle(wz)};
}

}  // namespace agriloc
