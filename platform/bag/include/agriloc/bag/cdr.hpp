#pragma once
// CDR (XCDR1 / PLAIN_CDR) decoding of the ROS 2 messages agriloc consumes, as
// rmw writes them on the wire and rosbag2 stores them.
//
// A payload starts with a 4-byte encapsulation header {0x00, kind, options x2}:
// kind 0x00 = CDR_BE, 0x01 = CDR_LE (the options bytes are ignored, as rmw
// does). Every primitive is aligned to its size (8-byte doubles included),
// relative to the first byte after the header. string = u32 length including
// the terminating NUL, then the bytes; sequence<T> = u32 count, then the
// elements; fixed arrays carry no length. Field order as in the upstream .msg
// files (see /work/shared/specs/ros2-dds.md, section 2). XCDR2 and parameter
// lists (PL_CDR) are rejected: rmw never writes them for these types.
//
// The decoders are pure (no I/O, no allocation, never throw) and write into
// fixed-capacity structs, so they can serve a real-time DDS input as well as
// bag replay. They return kOk or a DecodeError; trailing bytes after the last
// field are allowed (padding).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "agriloc/core/time.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::bag::cdr {

enum class DecodeError : std::uint8_t {
  kOk = 0,
  kNoHeader,          ///< fewer than 4 bytes
  kEncapsulation,     ///< not CDR_LE / CDR_BE (XCDR2, PL_CDR, garbage)
  kTruncated,         ///< a field runs past the end
  kStringTooLong,     ///< a frame id longer than FrameId::kCapacity
  kTooManyBeams,      ///< more than kMaxBeams ranges or intensities
  kTooManyTransforms, ///< more than TfMessage::kCapacity transforms
  kBadString,         ///< string without its terminating NUL
};

[[nodiscard]] const char* to_string(DecodeError e) noexcept;

/// Cursor over one CDR payload.
class Reader {
 public:
  /// Checks the encapsulation header; error() tells whether it was valid.
  explicit Reader(std::span<const std::uint8_t> payload) noexcept;

  [[nodiscard]] DecodeError error() const noexcept { return error_; }
  [[nodiscard]] bool ok() const noexcept { return error_ == DecodeError::kOk; }
  [[nodiscard]] bool little_endian() const noexcept { return little_; }
  /// Bytes after the encapsulation header not consumed yet.
  [[nodiscard]] std::size_t remaining() const noexcept { return end_ - pos_; }

  // Each reads one aligned primitive; after the first failure every call
  // returns false and leaves the value untouched.
  bool u8(std::uint8_t& v) noexcept;
  bool u32(std::uint32_t& v) noexcept;
  bool i32(std::int32_t& v) noexcept;
  bool f32(float& v) noexcept;
  bool f64(double& v) noexcept;
  /// A string into `out` (capacity `cap` bytes, NUL excluded); `len` = its length.
  bool string(char* out, std::size_t cap, std::size_t& len) noexcept;
  /// A sequence length that must fit in what is left at `min_elem_bytes` each.
  bool count(std::uint32_t& n, std::size_t min_elem_bytes) noexcept;
  /// Marks the payload bad (used by decoders for semantic limits).
  bool fail(DecodeError e) noexcept;

 private:
  bool align(std::size_t n) noexcept;
  template <typename T>
  bool raw(T& v) noexcept;

  const std::uint8_t* base_{nullptr};  ///< first byte after the header (alignment origin)
  std::size_t pos_{0};
  std::size_t end_{0};
  bool little_{true};
  DecodeError error_{DecodeError::kOk};
};

/// A frame id, stored inline.
struct FrameId {
  static constexpr std::size_t kCapacity = 127;
  std::array<char, kCapacity + 1> chars{};
  std::size_t size{0};
  [[nodiscard]] std::string_view view() const noexcept { return {chars.data(), size}; }
};

struct Header {
  std::int32_t sec{0};
  std::uint32_t nanosec{0};
  FrameId frame_id{};
  /// sec * 1e9 + nanosec.
  [[nodiscard]] StampNs stamp_ns() const noexcept {
    return static_cast<StampNs>(sec) * kNsPerSecond + static_cast<StampNs>(nanosec);
  }
};

struct Vector3 {
  double x{0.0}, y{0.0}, z{0.0};
};
struct Quaternion {
  double x{0.0}, y{0.0}, z{0.0}, w{1.0};
};

/// sensor_msgs/msg/LaserScan. Angles and ranges stay float32 as on the wire.
struct LaserScanMsg {
  Header header{};
  float angle_min{0.0F}, angle_max{0.0F}, angle_increment{0.0F};
  float time_increment{0.0F}, scan_time{0.0F};
  float range_min{0.0F}, range_max{0.0F};
  std::uint32_t ranges_size{0};
  std::uint32_t intensities_size{0};
  std::array<float, kMaxBeams> ranges{};
  std::array<float, kMaxBeams> intensities{};
};

/// nav_msgs/msg/Odometry.
struct OdometryMsg {
  Header header{};
  FrameId child_frame_id{};
  Vector3 position{};
  Quaternion orientation{};
  std::array<double, 36> pose_covariance{};
  Vector3 linear{};
  Vector3 angular{};
  std::array<double, 36> twist_covariance{};
};

/// geometry_msgs/msg/TransformStamped.
struct TransformStampedMsg {
  Header header{};
  FrameId child_frame_id{};
  Vector3 translation{};
  Quaternion rotation{};
};

/// tf2_msgs/msg/TFMessage.
struct TfMessage {
  static constexpr std::size_t kCapacity = 64;
  std::size_t size{0};
  std::array<TransformStampedMsg, kCapacity> transforms{};
};

/// sensor_msgs/msg/Imu.
struct ImuMsg {
  Header header{};
  Quaternion orientation{};
  std::array<double, 9> orientation_covariance{};
  Vector3 angular_velocity{};
  std::array<double, 9> angular_velocity_covariance{};
  Vector3 linear_acceleration{};
  std::array<double, 9> linear_acceleration_covariance{};
};

[[nodiscard]] DecodeError decode(std::span<const std::uint8_t> payload, LaserScanMsg& out) noexcept;
[[nodiscard]] DecodeError decode(std::span<const std::uint8_t> payload, OdometryMsg& out) noexcept;
[[nodiscard]] DecodeError decode(std::span<const std::uint8_t> payload, TfMessage& out) noexcept;
[[nodiscard]] DecodeError decode(std::span<const std::uint8_t> payload, ImuMsg& out) noexcept;

/// Yaw of a rotation [rad] (rotation about z of the ZYX decomposition).
[[nodiscard]] double yaw_of(const Quaternion& q) noexcept;

/// LaserScan message -> agriloc::LaserScan: stamp = header stamp, angles =
/// the float32 values widened to double, ranges/intensities copied (REP 117
/// values kept), sequence = `sequence`. has_intensities only if there is one
/// intensity per range.
void to_laser_scan(const LaserScanMsg& m, std::uint32_t sequence, LaserScan& out) noexcept;

}  // namespace agriloc::bag::cdr
