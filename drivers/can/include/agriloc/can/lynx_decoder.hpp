#pragma once
// Pure decoder for the Husky A300's Lynx motor-driver frames (spec section 2).
//
// decode_lynx_frame() is a pure function: one CanFrame in, one LynxMessage
// out, no state, no I/O. Every frame is put in exactly one FrameClass, so
// robot logs full of DLC-0 requests, the PC's own VELOCITY_DEMAND and
// protection frames, other devices, SFF traffic and error frames are skipped
// and counted rather than misread.
//
// LynxDecoder adds the state: per-class counters and the latest status of
// each wheel (temperatures, flags, E-stop, protection state, last current,
// voltage and velocity). Not thread-safe: one owner (the `can` thread).
// Everything is noexcept and allocation-free.

#include <array>
#include <cstdint>

#include "agriloc/can/can_frame.hpp"
#include "agriloc/can/can_params.hpp"
#include "agriloc/can/lynx_protocol.hpp"

namespace agriloc::can {

/// Wheel order used everywhere in drivers/can (the A300 joint order).
enum class Wheel : std::uint8_t { kRearLeft = 0, kFrontLeft = 1, kFrontRight = 2, kRearRight = 3 };
inline constexpr int kWheelCount = 4;
[[nodiscard]] const char* to_string(Wheel w) noexcept;
[[nodiscard]] constexpr bool is_left(int wheel) noexcept { return wheel == 0 || wheel == 1; }

/// What a frame was recognised as.
enum class FrameClass : std::uint8_t {
  kFeedback = 0,   ///< FEEDBACK field of a mapped device, value accepted
  kStatus,         ///< STATUS field of a mapped device, value accepted
  kProtection,     ///< PROTECTION_MOTOR_STATE of a mapped device
  kRequest,        ///< DLC 0 on a mapped device's id (request echo), ignored
  kCommand,        ///< PC -> Lynx frames (VELOCITY_DEMAND, system state, calibration, boot, gains, limits)
  kOtherApi,       ///< mapped device, api we do not decode (DEBUG, accumulators, unknown)
  kOtherDevice,    ///< extended frame whose device is not in the map
  kStandard,       ///< 11-bit frame (not Lynx)
  kRemote,         ///< remote (RTR) frame
  kFd,             ///< CAN FD frame (Lynx is classic CAN)
  kErrorFrame,     ///< SocketCAN error frame (class in error_class)
  kMalformed,      ///< Lynx api with wrong DLC or unknown field index
  kRejectedValue,  ///< NaN, infinity or physically impossible value
};
inline constexpr int kFrameClassCount = 13;
[[nodiscard]] const char* to_string(FrameClass c) noexcept;

/// Plausibility limits for non-velocity fields (the velocity limit is
/// CanParams::max_wheel_speed_radps).
inline constexpr double kMaxAbsCurrentA = 500.0;
inline constexpr double kMaxBusVoltageV = 100.0;
inline constexpr double kMinTemperatureC = -60.0;
inline constexpr double kMaxTemperatureC = 250.0;

/// Device-to-wheel map plus limits, built once from CanParams.
struct LynxDeviceMap {
  std::array<std::uint32_t, kWheelCount> device_ids{101, 102, 103, 104};
  std::array<double, kWheelCount> joint_directions{1.0, 1.0, -1.0, -1.0};
  double max_wheel_speed_radps{20.0};

  [[nodiscard]] static LynxDeviceMap from(const CanParams& p) noexcept;
  /// Wheel index of `device`, or -1.
  [[nodiscard]] int wheel_of(std::uint32_t device) const noexcept;
};

/// The decoded content of one frame.
struct LynxMessage {
  FrameClass cls{FrameClass::kOtherDevice};
  StampNs stamp_ns{0};
  int wheel{-1};            ///< 0..3 for frames of a mapped device, else -1
  std::uint32_t api{0};     ///< Lynx api (extended frames)
  std::uint8_t index{0};    ///< field index of FEEDBACK / STATUS
  float raw_f32{0.0F};      ///< value as float (FEEDBACK, float STATUS fields)
  std::uint32_t raw_u32{0}; ///< value as uint32 (version, flags)
  /// FEEDBACK velocity with the joint direction applied [wheel rad/s, + = forward].
  double velocity_radps{0.0};
  lynx::ProtectionState protection{lynx::ProtectionState::kNormal};
  std::uint32_t error_class{0};  ///< CAN_ERR_* bits of an error frame

  [[nodiscard]] bool is_velocity() const noexcept {
    return cls == FrameClass::kFeedback && index == lynx::kFeedbackVelocity;
  }
};

/// Classify and decode one frame. Pure.
[[nodiscard]] LynxMessage decode_lynx_frame(const CanFrame& frame, const LynxDeviceMap& map) noexcept;

/// Latest known state of one Lynx driver (NaN / 0 until first received).
struct LynxWheelStatus {
  StampNs last_velocity_ns{0};
  StampNs last_status_ns{0};
  double velocity_radps{0.0};
  double current_a{0.0};
  double voltage_v{0.0};
  double motor_temp_c{0.0};
  double mcu_temp_c{0.0};
  double pcb_temp_c{0.0};
  std::uint32_t version{0};  ///< major<<24 | minor<<16 | patch<<8 | debug
  std::uint32_t flags_status{0};
  std::uint32_t flags_warning{0};
  std::uint32_t flags_error{0};
  lynx::ProtectionState protection{lynx::ProtectionState::kNormal};
  bool seen{false};

  [[nodiscard]] bool estopped() const noexcept { return (flags_status & lynx::kStatusFlagEstopped) != 0; }
  /// Error flags set or protection ERROR: the wheel's feedback is suspect.
  [[nodiscard]] bool faulted() const noexcept {
    return flags_error != 0 || protection == lynx::ProtectionState::kError;
  }
};

/// Counters per FrameClass.
struct DecoderCounters {
  std::array<std::uint64_t, kFrameClassCount> by_class{};
  std::uint64_t total{0};
  std::uint32_t last_error_class{0};  ///< CAN_ERR_* bits of the last error frame
  /// Velocity frames rejected (NaN, inf or above max_wheel_speed_radps), a
  /// subset of kRejectedValue, and the largest finite one seen [rad/s].
  std::uint64_t rejected_speeds{0};
  double max_rejected_speed_radps{0.0};

  [[nodiscard]] std::uint64_t count(FrameClass c) const noexcept {
    return by_class[static_cast<std::size_t>(c)];
  }
};

/// Stateful wrapper: decodes, counts, keeps per-wheel status.
class LynxDecoder {
 public:
  explicit LynxDecoder(const CanParams& params) noexcept : map_(LynxDeviceMap::from(params)) {}

  /// Decode `frame`, update counters and the wheel status, return the message.
  LynxMessage feed(const CanFrame& frame) noexcept;

  [[nodiscard]] const DecoderCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const LynxWheelStatus& wheel(int w) const noexcept { return wheels_[static_cast<std::size_t>(w)]; }
  [[nodiscard]] bool any_estopped() const noexcept;
  [[nodiscard]] bool any_faulted() const noexcept;
  [[nodiscard]] const LynxDeviceMap& map() const noexcept { return map_; }

 private:
  LynxDeviceMap map_;
  DecoderCounters counters_{};
  std::array<LynxWheelStatus, kWheelCount> wheels_{};
};

}  // namespace agriloc::can
