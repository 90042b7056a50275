#pragma once
// DDS inputs: laser scans, wheel odometry and the laser mount from ROS 2 topics, so agrilocd
// can run beside urg_node and a robot base driver instead of owning the devices.
//
//   topic (DDS name)        type                    reader QoS
//   rt/<ns>/scan            sensor_msgs/LaserScan   best effort, volatile, depth 5 (sensor data;
//                                                   matches best-effort and reliable writers)
//   rt/<ns>/odom            nav_msgs/Odometry       best effort, volatile, depth 50 (matches both)
//   rt/<ns>/tf_static       tf2_msgs/TFMessage      reliable, transient local, depth 100
//                                                   (tf2_ros StaticListenerQoS: gets the latched mount)
//
// The laser mount is the transform base_frame_id -> laser_frame_id found on tf_static (one hop;
// a chain through intermediate frames is not composed). Any 3D rotation whose laser plane is
// level within max_mount_tilt_rad is accepted, including an upside-down mount (laser z axis
// pointing down): its beams are mirrored, so the scan handed on is the one a level laser with
// the mount's yaw would see. The planar part of the mount (x, y, yaw) is what laser.base_T_laser
// must be for the estimator.
//
// THREAD CONTRACT: one thread (the daemon's source thread) calls the poll members. MEMORY: the
// conversions write into caller-owned fixed structs and make no allocation of their own;
// Cyclone allocates each received sample internally (C malloc, as for any DDS reader).
// Faults (frames, sizes, NaN poses) are counted, never fatal. Not yet wired into agrilocd.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <tl/expected.hpp>

#include "agriloc/core/types.hpp"
#include "agriloc/dds/dds_params.hpp"
#include "ros2_types.h"

namespace agriloc::dds {

struct LaserMount {
  Pose2 base_T_laser{};     ///< planar part of the mount in the base frame
  bool upside_down{false};  ///< laser z axis points down: beam angles are mirrored
  double tilt_rad{0.0};     ///< angle between the laser plane and the base plane (or its flip)
};

/// The mount from a 3D base -> laser transform (translation [m], quaternion x, y, z, w).
/// Errors name the problem: a non-unit or non-finite quaternion, or a laser plane tilted by
/// more than `max_tilt_rad` from level (upside down counts as level).
[[nodiscard]] tl::expected<LaserMount, std::string> laser_mount_from_transform(double tx, double ty, double tz,
                                                                                double qx, double qy, double qz,
                                                                                double qw, double max_tilt_rad);

enum class InputFault : std::uint8_t { kNone, kTooManyBeams, kBadGeometry, kWrongFrame, kNotFinite };
[[nodiscard]] const char* to_string(InputFault f) noexcept;

/// A received sensor_msgs/LaserScan as agriloc's LaserScan for `mount` (mirrored if upside
/// down). Rejects more than kMaxBeams beams, a non-positive or non-finite increment, and
/// intensities of another length than the ranges (then dropped, not a fault). noexcept,
/// allocation-free.
[[nodiscard]] InputFault convert_scan(const sensor_msgs_msg_dds__LaserScan_& in, const LaserMount& mount,
                                      LaserScan& out) noexcept;

/// A received nav_msgs/Odometry as an OdometrySample: frames must be odom_frame_id ->
/// base_frame_id; pose (x, y, yaw of the quaternion), twist.linear.x, twist.angular.z and the
/// (x, y, yaw) covariance block.
[[nodiscard]] InputFault convert_odometry(const nav_msgs_msg_dds__Odometry_& in, const DdsParams& frames,
                                          OdometrySample& out) noexcept;

struct DdsInputStats {
  std::uint64_t scans{0};
  std::uint64_t scans_without_mount{0};  ///< dropped: no base -> laser transform on tf_static yet
  std::uint64_t scans_rejected{0};
  std::uint64_t odometry{0};
  std::uint64_t odometry_rejected{0};
  std::uint64_t mounts{0};               ///< base -> laser transforms accepted
  std::uint64_t mounts_rejected{0};
};

class DdsInputs {
 public:
  /// Participant on params.domain_id and the three readers. `max_mount_tilt_rad` bounds the
  /// accepted laser tilt.
  [[nodiscard]] static tl::expected<std::unique_ptr<DdsInputs>, std::string> create(const DdsParams& params,
                                                                                   double max_mount_tilt_rad = 0.1);
  ~DdsInputs();
  DdsInputs(const DdsInputs&) = delete;
  DdsInputs& operator=(const DdsInputs&) = delete;

  /// Takes the next scan (reading tf_static first); true with `out` filled when one was
  /// converted. Scans before a mount is known, or rejected, are counted and skipped (at most
  /// 5 per call, the reader's depth).
  bool poll_scan(LaserScan& out) noexcept;
  /// Takes the next valid odometry sample (at most 50 per call).
  bool poll_odometry(OdometrySample& out) noexcept;
  [[nodiscard]] std::optional<LaserMount> mount() const noexcept;
  [[nodiscard]] DdsInputStats stats() const noexcept;

 private:
  struct Impl;
  explicit DdsInputs(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace agriloc::dds
