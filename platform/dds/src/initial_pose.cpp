#include "agriloc/dds/initial_pose.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {

MapBounds MapBounds::from_grid(const OccupancyGrid& grid) noexcept {
  const double w = grid.width() * grid.resolution();
  const double h = grid.height() * grid.resolution();
  const Point2 corners[4] = {grid.origin() * Point2{0.0, 0.0}, grid.origin() * Point2{w, 0.0},
                             grid.origin() * Point2{0.0, h}, grid.origin() * Point2{w, h}};
  MapBounds b{corners[0].x, corners[0].y, corners[0].x, corners[0].y};
  for (const Point2& c : corners) {
    b.min_x_m = std::min(b.min_x_m, c.x);
    b.min_y_m = std::min(b.min_y_m, c.y);
    b.max_x_m = std::max(b.max_x_m, c.x);
    b.max_y_m = std::max(b.max_y_m, c.y);
  }
  return b;
}

const char* to_string(InitialPoseVerdict v) noexcept {
  switch (v) {
    case InitialPoseVerdict::kAccepted: return "accepted";
    case InitialPoseVerdict::kNotFinite: return "not_finite";
    case InitialPoseVerdict::kWrongFrame: return "wrong_frame";
    case InitialPoseVerdict::kBadOrientation: return "bad_orientation";
    case InitialPoseVerdict::kOffMap: return "off_map";
    case InitialPoseVerdict::kBadCovariance: return "bad_covariance";
    case InitialPoseVerdict::kFlood: return "flood";
  }
  return "unknown";
}

std::uint64_t InitialPoseStats::rejected() const noexcept {
  std::uint64_t n = 0;
  for (std::size_t i = 1; i < by_verdict.size(); ++i) n += by_verdict[i];
  return n;
}

InitialPoseFilter::InitialPoseFilter(const DdsParams& params, const MapBounds& bounds)
    : frame_id_(params.global_frame_id),
      bounds_(bounds),
      margin_m_(params.initial_pose_map_margin_m),
      max_var_xy_(params.initial_pose_max_std_xy_m * params.initial_pose_max_std_xy_m),
      max_var_yaw_(params.initial_pose_max_std_yaw_rad * params.initial_pose_max_std_yaw_rad),
      min_interval_ns_(seconds_to_ns(params.initial_pose_min_interval_s)) {}

InitialPoseVerdict InitialPoseFilter::check(const InitialPoseMsg& msg, StampNs receive_ns,
                                            InitialPoseRequest& out) noexcept {
  const InitialPoseVerdict v = classify(msg, receive_ns, out);
  ++stats_.by_verdict[static_cast<std::size_t>(v)];
  if (v == InitialPoseVerdict::kAccepted) {
    has_last_ = true;
    last_accepted_ns_ = receive_ns;
  }
  return v;
}

InitialPoseVerdict InitialPoseFilter::classify(const InitialPoseMsg& msg, StampNs receive_ns,
                                               InitialPoseRequest& out) const noexcept {
  const auto finite = [](const auto& values) {
    return std::all_of(values.begin(), values.end(), [](double x) { return std::isfinite(x); });
  };
  if (!finite(msg.position) || !finite(msg.orientation) || !finite(msg.covariance)) {
    return InitialPoseVerdict::kNotFinite;
  }
  if (msg.frame_id != frame_id_) return InitialPoseVerdict::kWrongFrame;

  const auto& q = msg.orientation;
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) return InitialPoseVerdict::kBadOrientation;
  // Tilt = angle between the body z axis and the world z axis: cos = 1 - 2 (x^2 + y^2).
  const double cos_tilt = 1.0 - 2.0 * (q[0] * q[0] + q[1] * q[1]) / (norm * norm);
  if (cos_tilt < std::cos(kMaxTiltRad)) return InitialPoseVerdict::kBadOrientation;

  if (!bounds_.contains(msg.position[0], msg.position[1], margin_m_)) return InitialPoseVerdict::kOffMap;

  const Cov3 c = ros_to_cov3(msg.covariance);
  const double var[3] = {c[0], c[4], c[8]};
  if (var[0] < 0.0 || var[1] < 0.0 || var[2] < 0.0) return InitialPoseVerdict::kBadCovariance;
  if (var[0] > max_var_xy_ || var[1] > max_var_xy_ || var[2] > max_var_yaw_) {
    return InitialPoseVerdict::kBadCovariance;
  }
  constexpr double kCorrelationSlack = 1.0 + 1e-9;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (i == j) continue;
      const double cij = c[static_cast<std::size_t>(i * 3 + j)];
      if (std::abs(cij) > std::sqrt(var[i] * var[j]) * kCorrelationSlack) {
        return InitialPoseVerdict::kBadCovariance;
      }
    }
  }

  if (has_last_) {
    // Time since the last accepted pose, saturated: receive times far apart
    // (any two int64 values) must not overflow. Earlier than the last is a flood.
    StampNs since_ns = 0;
    if (__builtin_sub_overflow(receive_ns, last_accepted_ns_, &since_ns))
      since_ns = receive_ns < last_accepted_ns_ ? INT64_MIN : INT64_MAX;
    if (since_ns < min_interval_ns_) return InitialPoseVerdict::kFlood;
  }

  out.stamp_ns = msg.stamp_ns;
  out.map_T_base = {msg.position[0], msg.position[1], quaternion_to_yaw(q[0], q[1], q[2], q[3])};
  out.cov = c;
  // Symmetrise: rviz2 sends a diagonal, but a hand-written message may not be exactly symmetric.
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      const auto ij = static_cast<std::size_t>(i * 3 + j);
      const auto ji = static_cast<std::size_t>(j * 3 + i);
      const double m = 0.5 * (out.cov[ij] + out.cov[ji]);
      out.cov[ij] = m;
      out.cov[ji] = m;
    }
  }
  return InitialPoseVerdict::kAccepted;
}

}  // namespace agriloc::dds
