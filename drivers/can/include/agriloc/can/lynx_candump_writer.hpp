#pragma once
// Writing wheel speeds as a `candump -l` log of Lynx FEEDBACK frames, as the
// Husky A300's motor drivers would put them on the bus. Used by `agriloc sim`
// to write DIR/can.log. Owner: drivers/can.
//
// What is written, per WheelSpeedSample (one feedback cycle):
//   - four FEEDBACK index-2 (velocity) frames, one per wheel, id
//     (0x7000 << 7) | device, DLC 5, float32 LE of wheel_radps * joint_direction
//     (the raw value the Lynx sends; the decoder multiplies the direction back);
//     wheel w is stamped at stamp_ns + lynx_wheel_offset_ns(w): the four
//     drivers do not answer in the same microsecond on a 1 Mbit/s bus. The
//     slots are interleaved (rear-left, front-right, rear-right, front-left)
//     so both sides have the same mean offset (1.5 slots): side-averaged
//     odometry then has no left/right time skew (which would show as a yaw
//     offset of v * skew / track while driving), only a common lag of
//     lynx_mean_wheel_offset_ns() behind the sample stamps.
//   - FEEDBACK index 0 (current, A) and index 1 (voltage, V) per wheel every
//     cycle (the spec's feedback triple, 8.7), stamped after the velocity
//     frames. Values are a plausible model (idle current plus a term in
//     |speed|, bus voltage with sag), not physics.
//   - every kLynxStatusPeriodS (from the first cycle), the seven STATUS fields
//     per wheel: version 1.2.3 release, motor/MCU/PCB temperatures, status
//     flags ADC_CALIBRATED|FOC_ENABLED, no warnings, no errors. The firmware's
//     real STATUS and FEEDBACK rates are not public (spec section 9).
// Lines are "(SEC.USEC) IFACE ID#DATA" with the interface name params.iface,
// microsecond stamps (truncated), in time order if the samples are and the
// sample spacing is at least 40/160 of the nominal period (all frames of a
// cycle fit in its first quarter).
// Samples with negative stamps are skipped. Not real-time code (allocates via ostream).

#include <cstdint>
#include <ostream>
#include <span>

#include "agriloc/can/can_params.hpp"
#include "agriloc/core/time.hpp"

namespace agriloc::can {

/// One feedback cycle: the four wheel speeds [wheel rad/s, positive = robot
/// forward, i.e. before joint directions are applied] at `stamp_ns`, in the
/// order rear-left, front-left, front-right, rear-right.
struct WheelSpeedSample {
  StampNs stamp_ns{0};
  double wheel_radps[4]{0.0, 0.0, 0.0, 0.0};
};

/// Wheel w's velocity frame comes kLynxWheelSlot[w] * period / kLynxWheelOffsetDivisor
/// after the cycle stamp (0.125 ms slots at 50 Hz).
inline constexpr double kLynxWheelOffsetDivisor = 160.0;
inline constexpr int kLynxWheelSlot[4] = {0, 3, 1, 2};
/// Current and voltage are written every this many cycles.
inline constexpr std::uint64_t kLynxAuxDecimation = 1;
/// STATUS fields are written once per this period [s].
inline constexpr double kLynxStatusPeriodS = 1.0;
inline constexpr std::uint32_t kLynxFirmwareVersion = 0x01020300U;  ///< 1.2.3, release
inline constexpr std::uint32_t kLynxStatusFlags = 0x3U;             ///< ADC_CALIBRATED | FOC_ENABLED
inline constexpr double kLynxMotorTempC = 30.0;
inline constexpr double kLynxMotorTempPerAmp = 2.0;
inline constexpr double kLynxMcuTempC = 38.0;
inline constexpr double kLynxPcbTempC = 33.0;
inline constexpr double kLynxIdleCurrentA = 0.4;
inline constexpr double kLynxCurrentPerRadps = 0.9;
inline constexpr double kLynxBusVoltageV = 26.4;
inline constexpr double kLynxSagPerAmp = 0.05;

/// Stamp offset of wheel `wheel` (0..3) relative to the cycle stamp [ns].
[[nodiscard]] StampNs lynx_wheel_offset_ns(int wheel, const CanParams& params) noexcept;
/// Mean of the four offsets (= per-side mean): 187.5 us at 50 Hz.
[[nodiscard]] StampNs lynx_mean_wheel_offset_ns(const CanParams& params) noexcept;

/// Append the candump lines for `samples` (see above), using `params` for
/// device ids, joint directions, feedback rate and interface name.
void write_lynx_candump(std::ostream& out, std::span<const WheelSpeedSample> samples,
                        const CanParams& params);

}  // namespace agriloc::can
