#pragma once
// Validation of rt/<ns>/initialpose messages (geometry_msgs/PoseWithCovarianceStamped, as
// rviz2's "2D Pose Estimate" sends them) before the filter is re-initialised around them.
//
// Pure logic, no DDS: the Publisher decodes each received sample into an InitialPoseMsg
// and asks InitialPoseFilter whether to accept it. Checks, in this order (the first
// failing one is the verdict):
//   kNotFinite      any NaN or infinity in position, orientation or covariance
//   kWrongFrame     header.frame_id != global_frame_id (exact match, like nav2_amcl)
//   kBadOrientation quaternion not unit (|q| outside 1 +- kQuaternionNormTolerance) or the
//                   pose tilted by more than kMaxTiltRad (the robot is planar)
//   kOffMap         (x, y) outside the map's bounding box grown by initial_pose_map_margin_m
//   kBadCovariance  negative variance of x, y or yaw; std above initial_pose_max_std_*;
//                   or a correlation |c_ij| > sqrt(c_ii c_jj) (not a covariance)
//   kFlood          less than initial_pose_min_interval_s since the last accepted pose
// Rejected messages do not consume the rate limit. Allocation-free and noexcept;
// one instance per subscriber, used from one thread.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/dds/dds_params.hpp"

namespace agriloc::dds {

/// Axis-aligned bounds of the map in the global frame [m].
struct MapBounds {
  double min_x_m{0.0};
  double min_y_m{0.0};
  double max_x_m{0.0};
  double max_y_m{0.0};

  /// The bounding box of the grid's four corners (the grid origin may be rotated).
  [[nodiscard]] static MapBounds from_grid(const OccupancyGrid& grid) noexcept;
  [[nodiscard]] bool contains(double x_m, double y_m, double margin_m) const noexcept {
    return x_m >= min_x_m - margin_m && x_m <= max_x_m + margin_m && y_m >= min_y_m - margin_m &&
           y_m <= max_y_m + margin_m;
  }
};

/// The fields of a received PoseWithCovarianceStamped that matter, as plain values.
struct InitialPoseMsg {
  StampNs stamp_ns{0};
  std::string_view frame_id{};
  std::array<double, 3> position{};     ///< x, y, z [m]
  std::array<double, 4> orientation{};  ///< quaternion x, y, z, w
  std::array<double, 36> covariance{};  ///< row-major 6x6 over (x, y, z, roll, pitch, yaw)
};

/// An accepted initial pose, ready for the estimator.
struct InitialPoseRequest {
  StampNs stamp_ns{0};   ///< header stamp of the message
  Pose2 map_T_base{};
  Cov3 cov{};            ///< (x, y, yaw) block of the 6x6 covariance
};

enum class InitialPoseVerdict : std::uint8_t {
  kAccepted = 0,
  kNotFinite,
  kWrongFrame,
  kBadOrientation,
  kOffMap,
  kBadCovariance,
  kFlood,
};
inline constexpr int kInitialPoseVerdictCount = 7;

/// Short lower-case name of a verdict ("accepted", "not_finite", ...).
[[nodiscard]] const char* to_string(InitialPoseVerdict v) noexcept;

/// Counters per verdict since start.
struct InitialPoseStats {
  std::array<std::uint64_t, kInitialPoseVerdictCount> by_verdict{};
  [[nodiscard]] std::uint64_t count(InitialPoseVerdict v) const noexcept {
    return by_verdict[static_cast<std::size_t>(v)];
  }
  [[nodiscard]] std::uint64_t accepted() const noexcept { return count(InitialPoseVerdict::kAccepted); }
  [[nodiscard]] std::uint64_t rejected() const noexcept;
};

class InitialPoseFilter {
 public:
  static constexpr double kQuaternionNormTolerance = 0.01;
  static constexpr double kMaxTiltRad = 0.2;

  /// Keeps a copy of the thresholds and of global_frame_id (start-up; allocates).
  InitialPoseFilter(const DdsParams& params, const MapBounds& bounds);

  /// Check one message received at `receive_ns` (any monotonic clock; only differences
  /// are used). On kAccepted fills `out`; otherwise leaves it untouched. Counts the verdict.
  InitialPoseVerdict check(const InitialPoseMsg& msg, StampNs receive_ns,
                           InitialPoseRequest& out) noexcept;

  [[nodiscard]] const InitialPoseStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const MapBounds& bounds() const noexcept { return bounds_; }

 private:
  InitialPoseVerdict classify(const InitialPoseMsg& msg, StampNs receive_ns,
                              InitialPoseRequest& out) const noexcept;

  std::string frame_id_;
  MapBounds bounds_;
  double margin_m_{0.0};
  double max_var_xy_{0.0};
  double max_var_yaw_{0.0};
  StampNs min_interval_ns_{0};
  bool has_last_{false};
  StampNs last_accepted_ns_{0};
  InitialPoseStats stats_{};
};

}  // namespace agriloc::dds
