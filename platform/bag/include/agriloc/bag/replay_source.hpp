#pragma once
// Estimator inputs from a rosbag2 bag: laser scans with the odometry at their
// stamp, for `agriloc replay --bag`.
//
// The bag is read twice. Pass 1 (constructor): the odometry stream, either
// nav_msgs/Odometry on the odometry topic or, when that topic is a
// tf2_msgs/TFMessage (/tf), the odom_frame -> base_frame transforms in it; the
// static transforms on /tf_static (for the laser mount); the scan count.
// Pass 2 (next()): each sensor_msgs/LaserScan on the scan topic, in bag order,
// with the odometry interpolated at the scan's header stamp (an odometry sample
// with exactly that stamp is used as it is, so a bag and the equivalent CARMEN
// log give identical inputs). Stamps are header stamps, never bag receive
// times. Scans outside the odometry's time span are skipped and counted.
//
// With an IMU topic, each odometry step keeps its base-frame translation from the
// wheels and takes its heading change from the gyro's angular_velocity.z, integrated
// (trapezoid) over the step.
//
// The laser mount base_frame -> scan frame is chained through /tf_static (any
// 3D rotation). An upside-down mount (laser z axis pointing down) mirrors the
// scan: beams are reversed so that the scan is again counter-clockwise about
// the base's z axis, and the mount's yaw is that of the laser x axis.
//
// Messages that do not decode are data faults: skipped, counted, the first
// reason kept. A missing topic, a topic of another type, or a bag without any
// decodable scan or odometry is a BagError (one line naming the bag and topic).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "agriloc/bag/bag_reader.hpp"
#include "agriloc/bag/cdr.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::bag {

struct BagReplayOptions {
  std::string scan_topic;  ///< "" = /scan if present, else the only LaserScan topic
  std::string odom_topic;  ///< "" = /odom if it is an Odometry topic, else /tf
  std::string odom_frame{"odom"};
  std::string base_frame;  ///< "" = the Odometry child_frame_id, or base_link for /tf
  /// "" = none. A sensor_msgs/Imu topic: the heading of every odometry step comes from
  /// its angular_velocity.z (integrated over the step), the step's translation in the
  /// base frame from the wheels (skid-steer wheel yaw drifts; a gyro much less).
  std::string imu_topic;
};

/// A rigid transform in 3D (translation [m], unit quaternion).
struct Transform3 {
  cdr::Vector3 t{};
  cdr::Quaternion q{};
};

struct BagReplayStats {
  std::int64_t scans{0};                ///< scans returned by next()
  std::int64_t skipped_no_odometry{0};  ///< scans outside the odometry span
  std::int64_t bad_scans{0};            ///< scan messages that did not decode
  std::int64_t bad_odometry{0};         ///< odometry/tf messages that did not decode
  std::int64_t bad_imu{0};              ///< Imu messages that did not decode
  std::string first_fault;              ///< "TOPIC at T s: reason" of the first bad message
};

class BagReplaySource {
 public:
  /// Pass 1. Throws BagError.
  BagReplaySource(const std::string& path, BagReplayOptions options);

  /// Next scan (pass 2) and the odometry at its stamp. False at the end.
  /// Throws BagError only if the file itself fails.
  bool next(OdometrySample& odom, LaserScan& scan);

  [[nodiscard]] const std::string& scan_topic() const noexcept { return scan_topic_; }
  [[nodiscard]] const std::string& odom_topic() const noexcept { return odom_topic_; }
  [[nodiscard]] const std::string& base_frame() const noexcept { return options_.base_frame; }
  /// Scans on the scan topic (pass 1 count, including undecodable ones).
  [[nodiscard]] std::int64_t scan_count() const noexcept { return scan_count_; }
  [[nodiscard]] std::size_t odometry_count() const noexcept { return odom_.size(); }
  /// base_T_laser projected to the plane, if /tf_static links the frames.
  [[nodiscard]] const std::optional<Pose2>& base_T_laser() const noexcept { return base_T_laser_; }
  /// True if the mount is upside down (scans are mirrored).
  [[nodiscard]] bool mirrored() const noexcept { return mirrored_; }
  /// The frame of the first decodable scan ("" if none), the mount's child.
  [[nodiscard]] const std::string& laser_frame() const noexcept { return laser_frame_; }
  [[nodiscard]] const BagReplayStats& stats() const noexcept { return stats_; }

 private:
  struct OdomPoint {
    StampNs stamp_ns{0};
    Pose2 pose{};
    double vx{0.0};
    double wz{0.0};
    Cov3 cov{};
  };
  struct ImuPoint {
    StampNs stamp_ns{0};
    double wz{0.0};  ///< angular_velocity.z [rad/s]
  };
  [[nodiscard]] bool odometry_at(StampNs t, OdometrySample& out) const;
  [[nodiscard]] double imu_yaw_change(StampNs a, StampNs b) const noexcept;
  void apply_imu_heading() noexcept;
  void fault(std::int64_t& counter, const std::string& topic, StampNs t, const char* why);
  void resolve_mount(const std::string& laser_frame);

  std::string path_;
  BagReplayOptions options_;
  std::string scan_topic_;
  std::string odom_topic_;
  bool odom_from_tf_{false};
  std::int64_t scan_count_{0};
  std::vector<OdomPoint> odom_;
  std::vector<ImuPoint> imu_;
  /// child frame -> (parent frame, parent_T_child) from /tf_static
  std::vector<std::pair<std::string, std::pair<std::string, Transform3>>> statics_;
  std::optional<Pose2> base_T_laser_;
  bool mirrored_{false};
  std::string laser_frame_;
  BagReader reader_;  ///< pass 2
  std::uint32_t sequence_{0};
  BagReplayStats stats_{};
  cdr::LaserScanMsg msg_{};  ///< pass 2 scratch
};

/// a_T_c = a_T_b * b_T_c.
[[nodiscard]] Transform3 compose(const Transform3& a_T_b, const Transform3& b_T_c) noexcept;

/// A 3D mount projected to the plane: (x, y, yaw of the child's x axis) and
/// whether the child's z axis points down (then the scan is mirrored).
[[nodiscard]] Pose2 project_mount(const Transform3& base_T_laser, bool& mirrored) noexcept;

}  // namespace agriloc::bag
