#pragma once
// The timestamped structs that flow between drivers, estimator and platform.
//
// All are trivially copyable with fixed-size arrays, so they can sit in
// lock-free queues and be copied without touching the heap.

#include <array>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/time.hpp"

namespace agriloc {

/// Row-major 3x3 covariance over (x [m], y [m], yaw [rad]).
using Cov3 = std::array<double, 9>;

/// The most beams any supported scanner delivers (UTM-30LX: 1081 steps over 270 deg).
inline constexpr int kMaxBeams = 1081;

/// One 2D laser scan in the laser frame, following sensor_msgs/LaserScan and
/// REP 117 for invalid readings:
///   +inf  no return (nothing within range_max),
///   -inf  too close (below range_min, e.g. SCIP error codes 1..5),
///   NaN   erroneous reading.
/// Beam i is at angle_min_rad + i * angle_increment_rad (counter-clockwise,
/// 0 = laser x axis). `stamp` is the host time of the first beam.
struct LaserScan {
  StampNs stamp_ns{0};
  double angle_min_rad{0.0};
  double angle_increment_rad{0.0};
  double time_increment_s{0.0};  ///< time between beams
  double scan_time_s{0.0};       ///< time between scans
  double range_min_m{0.0};
  double range_max_m{0.0};
  std::int32_t count{0};  ///< number of valid entries in ranges (<= kMaxBeams)
  bool has_intensities{false};
  std::uint32_t sequence{0};  ///< producer's scan counter (gaps = dropped scans)
  std::array<float, kMaxBeams> ranges_m{};
  std::array<float, kMaxBeams> intensities{};

  [[nodiscard]] double angle(int i) const noexcept {
    return angle_min_rad + static_cast<double>(i) * angle_increment_rad;
  }
};
static_assert(std::is_trivially_copyable_v<LaserScan>);

/// One wheel-odometry sample: the integrated pose of the base in the odom
/// frame at `stamp_ns`, the body twist, and the covariance of the pose.
struct OdometrySample {
  StampNs stamp_ns{0};
  Pose2 odom_T_base{};
  double vx_mps{0.0};    ///< forward speed in the base frame
  double wz_radps{0.0};  ///< yaw rate
  Cov3 pose_cov{};       ///< covariance of odom_T_base (grows with distance)
  bool degraded{false};  ///< true if a wheel is stale or a fault was seen
};
static_assert(std::is_trivially_copyable_v<OdometrySample>);

/// The localisation state a pose is reported with.
enum class LocalizationState : std::uint8_t {
  kUninitialized = 0,
  kGlobal = 1,     ///< global localisation running, not yet converged
  kTracking = 2,   ///< converged, single hypothesis
  kAmbiguous = 3,  ///< several well-separated hypotheses explain the data
  kLost = 4,       ///< the belief no longer explains the scans
};

/// The estimator's output for one processed scan.
struct PoseEstimate {
  StampNs stamp_ns{0};
  Pose2 map_T_base{};
  Cov3 cov{};
  LocalizationState state{LocalizationState::kUninitialized};
  [[nodiscard]] bool operator==(const PoseEstimate&) const noexcept = default;
};
static_assert(std::is_trivially_copyable_v<PoseEstimate>);

}  // namespace agriloc
