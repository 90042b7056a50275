#include "agriloc/can/lynx_candump_writer.hpp"

#include <array>
#include <bit>
#include <cmath>

#include "agriloc/can/candump_log.hpp"
#include "agriloc/can/lynx_protocol.hpp"

namespace agriloc::can {
namespace {

CanFrame feedback_frame(StampNs stamp_ns, std::int64_t device, std::uint8_t index, float value) noexcept {
  CanFrame f;
  f.stamp_ns = stamp_ns;
  f.can_id = lynx::make_id(lynx::kApiFeedback, static_cast<std::uint32_t>(device)) | kCanEffFlag;
  f.len = lynx::kIndexedDlc;
  f.data[0] = index;
  lynx::store_le_f32(value, &f.data[1]);
  return f;
}

CanFrame status_frame(StampNs stamp_ns, std::int64_t device, std::uint8_t index, std::uint32_t bits) noexcept {
  CanFrame f;
  f.stamp_ns = stamp_ns;
  f.can_id = lynx::make_id(lynx::kApiStatus, static_cast<std::uint32_t>(device)) | kCanEffFlag;
  f.len = lynx::kIndexedDlc;
  f.data[0] = index;
  lynx::store_le_u32(bits, &f.data[1]);
  return f;
}

std::uint32_t f32_bits(double v) noexcept { return std::bit_cast<std::uint32_t>(static_cast<float>(v)); }

/// Wheels in the order of their slots, so the log stays in time order.
constexpr int kVelocityOrder[4] = {0, 2, 3, 1};
static_assert(kLynxWheelSlot[kVelocityOrder[0]] == 0 && kLynxWheelSlot[kVelocityOrder[1]] == 1 &&
              kLynxWheelSlot[kVelocityOrder[2]] == 2 && kLynxWheelSlot[kVelocityOrder[3]] == 3);

}  // namespace

StampNs lynx_wheel_offset_ns(int wheel, const CanParams& params) noexcept {
  const double period_s = 1.0 / params.feedback_rate_hz;
  const int slot = kLynxWheelSlot[static_cast<std::size_t>(wheel & 3)];
  return seconds_to_ns(period_s * static_cast<double>(slot) / kLynxWheelOffsetDivisor);
}

StampNs lynx_mean_wheel_offset_ns(const CanParams& params) noexcept {
  return seconds_to_ns(1.5 / params.feedback_rate_hz / kLynxWheelOffsetDivisor);
}

void write_lynx_candump(std::ostream& out, std::span<const WheelSpeedSample> samples,
                        const CanParams& params) {
  const double period_s = 1.0 / params.feedback_rate_hz;
  // Current and voltage frames come after the four velocity frames of a cycle.
  const StampNs aux_base_ns = seconds_to_ns(period_s * 4.0 / kLynxWheelOffsetDivisor);
  const StampNs aux_step_ns = seconds_to_ns(period_s / kLynxWheelOffsetDivisor);
  std::array<char, kMaxCandumpLineChars> line{};
  const auto emit = [&](const CanFrame& f) {
    const std::size_t n = format_candump_line(f, params.iface, line);
    if (n == 0) return;
    out.write(line.data(), static_cast<std::streamsize>(n));
    out.put('\n');
  };
  const std::int64_t rate = std::llround(params.feedback_rate_hz * kLynxStatusPeriodS);
  const auto status_every = static_cast<std::uint64_t>(rate < 1 ? 1 : rate);
  std::uint64_t cycle = 0;
  for (const WheelSpeedSample& s : samples) {
    if (s.stamp_ns < 0) continue;
    for (const int w : kVelocityOrder) {
      const auto wi = static_cast<std::size_t>(w);
      double raw = s.wheel_radps[wi] * static_cast<double>(params.joint_directions[wi]);
      if (raw == 0.0) raw = 0.0;  // no "-0.0" on the wire for a standing wheel
      emit(feedback_frame(s.stamp_ns + lynx_wheel_offset_ns(w, params), params.device_ids[wi],
                          lynx::kFeedbackVelocity, static_cast<float>(raw)));
    }
    if (cycle % kLynxAuxDecimation == 0) {
      for (int w = 0; w < 4; ++w) {
        const auto wi = static_cast<std::size_t>(w);
        const double speed = std::isfinite(s.wheel_radps[wi]) ? std::abs(s.wheel_radps[wi]) : 0.0;
        const double current_a = kLynxIdleCurrentA + kLynxCurrentPerRadps * speed;
        const double voltage_v = kLynxBusVoltageV - kLynxSagPerAmp * current_a;
        const StampNs t = s.stamp_ns + aux_base_ns + 2 * w * aux_step_ns;
        emit(feedback_frame(t, params.device_ids[wi], lynx::kFeedbackCurrent, static_cast<float>(current_a)));
        emit(feedback_frame(t + aux_step_ns, params.device_ids[wi], lynx::kFeedbackVoltage,
                            static_cast<float>(voltage_v)));
      }
    }
    if (cycle % status_every == 0) {
      const StampNs base = s.stamp_ns + aux_base_ns + 8 * aux_step_ns;
      for (int w = 0; w < 4; ++w) {
        const auto wi = static_cast<std::size_t>(w);
        const double speed = std::isfinite(s.wheel_radps[wi]) ? std::abs(s.wheel_radps[wi]) : 0.0;
        const double current_a = kLynxIdleCurrentA + kLynxCurrentPerRadps * speed;
        const std::uint32_t fields[7] = {kLynxFirmwareVersion,
                                         f32_bits(kLynxMotorTempC + kLynxMotorTempPerAmp * current_a),
                                         f32_bits(kLynxMcuTempC),
                                         f32_bits(kLynxPcbTempC),
                                         kLynxStatusFlags,
                                         0U,
                                         0U};
        for (std::uint8_t i = 0; i < 7; ++i) {
          emit(status_frame(base + (7 * w + i) * aux_step_ns, params.device_ids[wi], i, fields[i]));
        }
      }
    }
    ++cycle;
  }
}

}  // namespace agriloc::can
