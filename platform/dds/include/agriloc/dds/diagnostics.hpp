#pragma once
// The localisation health the daemon reports on rt/<ns>/agriloc/diagnostics
// (wire type agriloc_msgs::msg::dds_::LocalizationDiagnostics_, idl/agriloc_msgs.idl).
// Plain, trivially copyable: the estimator fills one and hands it to the publish thread
// through a queue like any pose.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "agriloc/core/types.hpp"

namespace agriloc::dds {

struct LocalizationDiagnostics {
  StampNs stamp_ns{0};  ///< stamp of the last processed scan
  LocalizationState state{LocalizationState::kUninitialized};
  float scan_rate_hz{0.0F};   ///< scans received per second over the daemon's window
  float odom_rate_hz{0.0F};   ///< odometry samples per second over the window
  std::uint32_t scans_processed{0};
  std::uint32_t scans_dropped{0};    ///< queue overflow, stale or invalid scans
  std::uint32_t deadline_misses{0};  ///< scans that exceeded the processing budget
  /// NDT fitness of the last match in [0, 1] (1 = every point explained); NaN if NDT did not run.
  float ndt_score{std::numeric_limits<float>::quiet_NaN()};
  float std_x_m{0.0F};  ///< pose std in the map frame (sqrt of the covariance diagonal)
  float std_y_m{0.0F};
  float std_yaw_rad{0.0F};
  float std_along_m{0.0F};   ///< pose std along the robot heading (along a plantation row)
  float std_across_m{0.0F};  ///< pose std across the heading (across the row)
  /// How well the last scan match constrains each direction, in [0, 1] (1 = fully);
  /// the estimator derives it from the NDT Hessian. In a row, `along` is the weak one.
  float observability_along{0.0F};
  float observability_across{0.0F};
  // Filled in by the Publisher from its own counters (caller values are overwritten).
  std::uint32_t initial_pose_accepted{0};
  std::uint32_t initial_pose_rejected{0};
};
static_assert(std::is_trivially_copyable_v<LocalizationDiagnostics>);

/// Std deviations [m] of the position along and across a heading `yaw_rad` (map frame):
/// the covariance rotated into the heading frame, R^T * C_xy * R. Allocation-free.
struct AlongAcross {
  double along_m{0.0};
  double across_m{0.0};
};
[[nodiscard]] inline AlongAcross along_across_std(const Cov3& cov, double yaw_rad) noexcept {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  const double xx = cov[0];
  const double xy = 0.5 * (cov[1] + cov[3]);
  const double yy = cov[4];
  const double along = c * c * xx + 2.0 * c * s * xy + s * s * yy;
  const double across = s * s * xx - 2.0 * c * s * xy + c * c * yy;
  return {std::sqrt(std::max(along, 0.0)), std::sqrt(std::max(across, 0.0))};
}

/// Fill stamp, state and the std_* fields of `d` from a pose estimate (map-frame std from the
/// covariance diagonal, along/across from along_across_std at the estimate's heading). The
/// rates, counters, NDT score and observability stay as the caller set them.
inline void set_pose_fields(LocalizationDiagnostics& d, const PoseEstimate& e) noexcept {
  d.stamp_ns = e.stamp_ns;
  d.state = e.state;
  d.std_x_m = static_cast<float>(std::sqrt(std::max(e.cov[0], 0.0)));
  d.std_y_m = static_cast<float>(std::sqrt(std::max(e.cov[4], 0.0)));
  d.std_yaw_rad = static_cast<float>(std::sqrt(std::max(e.cov[8], 0.0)));
  const AlongAcross aa = along_across_std(e.cov, e.map_T_base.yaw);
  d.std_along_m = static_cast<float>(aa.along_m);
  d.std_across_m = static_cast<float>(aa.across_m);
}

}  // namespace agriloc::dds
