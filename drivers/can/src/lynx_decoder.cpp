#include "agriloc/can/lynx_decoder.hpp"

#include <cmath>

namespace agriloc::can {
namespace {

bool is_command_api(std::uint32_t api) noexcept {
  switch (api) {
    case lynx::kApiVelocityDemand:
    case lynx::kApiProtectionSystemState:
      return true;
    default:
      break;
  }
  // gains 0x9000-2, limits 0xA000-2, calibration 0xB000-3, boot 0xF000-3
  const std::uint32_t group = api & 0xFFF0U;
  const std::uint32_t sub = api & 0x000FU;
  return ((group == 0x9000U || group == 0xA000U) && sub <= 2U) ||
         ((group == 0xB000U || group == 0xF000U) && sub <= 3U);
}

void decode_feedback(const CanFrame& f, const LynxDeviceMap& map, LynxMessage& m) noexcept {
  m.index = f.data[0];
  m.raw_f32 = lynx::load_le_f32(&f.data[1]);
  m.raw_u32 = lynx::load_le_u32(&f.data[1]);
  if (m.index > lynx::kFeedbackVelocity) {
    m.cls = FrameClass::kMalformed;
    return;
  }
  const double v = static_cast<double>(m.raw_f32);
  bool ok = std::isfinite(v);
  if (ok && m.index == lynx::kFeedbackVelocity) ok = std::abs(v) <= map.max_wheel_speed_radps;
  if (ok && m.index == lynx::kFeedbackCurrent) ok = std::abs(v) <= kMaxAbsCurrentA;
  if (ok && m.index == lynx::kFeedbackVoltage) ok = v >= 0.0 && v <= kMaxBusVoltageV;
  if (!ok) {
    m.cls = FrameClass::kRejectedValue;
    return;
  }
  if (m.index == lynx::kFeedbackVelocity) {
    m.velocity_radps = v * map.joint_directions[static_cast<std::size_t>(m.wheel)];
  }
  m.cls = FrameClass::kFeedback;
}

void decode_status(const CanFrame& f, LynxMessage& m) noexcept {
  m.index = f.data[0];
  m.raw_f32 = lynx::load_le_f32(&f.data[1]);
  m.raw_u32 = lynx::load_le_u32(&f.data[1]);
  if (m.index > lynx::kStatusFlagsError) {
    m.cls = FrameClass::kMalformed;
    return;
  }
  if (m.index >= lynx::kStatusMotorTemp && m.index <= lynx::kStatusPcbTemp) {
    const double t = static_cast<double>(m.raw_f32);
    if (!std::isfinite(t) || t < kMinTemperatureC || t > kMaxTemperatureC) {
      m.cls = FrameClass::kRejectedValue;
      return;
    }
  }
  m.cls = FrameClass::kStatus;
}

}  // namespace

const char* to_string(Wheel w) noexcept {
  switch (w) {
    case Wheel::kRearLeft: return "rear-left";
    case Wheel::kFrontLeft: return "front-left";
    case Wheel::kFrontRight: return "front-right";
    case Wheel::kRearRight: return "rear-right";
  }
  return "?";
}

const char* to_string(FrameClass c) noexcept {
  switch (c) {
    case FrameClass::kFeedback: return "feedback";
    case FrameClass::kStatus: return "status";
    case FrameClass::kProtection: return "protection";
    case FrameClass::kRequest: return "request";
    case FrameClass::kCommand: return "command";
    case FrameClass::kOtherApi: return "other-api";
    case FrameClass::kOtherDevice: return "other-device";
    case FrameClass::kStandard: return "sff";
    case FrameClass::kRemote: return "rtr";
    case FrameClass::kFd: return "fd";
    case FrameClass::kErrorFrame: return "error-frame";
    case FrameClass::kMalformed: return "malformed";
    case FrameClass::kRejectedValue: return "rejected-value";
  }
  return "?";
}

LynxDeviceMap LynxDeviceMap::from(const CanParams& p) noexcept {
  LynxDeviceMap m;
  for (std::size_t w = 0; w < kWheelCount; ++w) {
    m.device_ids[w] = static_cast<std::uint32_t>(p.device_ids[w]) & lynx::kDeviceMask;
    m.joint_directions[w] = p.joint_directions[w] < 0 ? -1.0 : 1.0;
  }
  m.max_wheel_speed_radps = p.max_wheel_speed_radps;
  return m;
}

int LynxDeviceMap::wheel_of(std::uint32_t device) const noexcept {
  for (std::size_t w = 0; w < kWheelCount; ++w) {
    if (device_ids[w] == device) return static_cast<int>(w);
  }
  return -1;
}

LynxMessage decode_lynx_frame(const CanFrame& f, const LynxDeviceMap& map) noexcept {
  LynxMessage m;
  m.stamp_ns = f.stamp_ns;
  if (f.error()) {
    m.cls = FrameClass::kErrorFrame;
    m.error_class = f.id();
    return m;
  }
  if (f.fd) {
    m.cls = FrameClass::kFd;
    return m;
  }
  if (f.remote()) {
    m.cls = FrameClass::kRemote;
    return m;
  }
  if (!f.extended()) {
    m.cls = FrameClass::kStandard;
    return m;
  }
  const std::uint32_t id = f.id();
  m.api = lynx::api_of(id);
  m.wheel = map.wheel_of(lynx::device_of(id));
  if (m.wheel < 0) {
    m.cls = FrameClass::kOtherDevice;
    return m;
  }
  if (f.len == 0) {
    m.cls = FrameClass::kRequest;
    return m;
  }
  switch (m.api) {
    case lynx::kApiFeedback:
      if (f.len != lynx::kIndexedDlc) {
        m.cls = FrameClass::kMalformed;
      } else {
        decode_feedback(f, map, m);
      }
      return m;
    case lynx::kApiStatus:
      if (f.len != lynx::kIndexedDlc) {
        m.cls = FrameClass::kMalformed;
      } else {
        decode_status(f, m);
      }
      return m;
    case lynx::kApiProtectionMotorState:
      if (f.data[0] > static_cast<std::uint8_t>(lynx::ProtectionState::kError)) {
        m.cls = FrameClass::kMalformed;
      } else {
        m.protection = static_cast<lynx::ProtectionState>(f.data[0]);
        m.raw_u32 = f.data[0];
        m.cls = FrameClass::kProtection;
      }
      return m;
    default:
      m.cls = is_command_api(m.api) ? FrameClass::kCommand : FrameClass::kOtherApi;
      return m;
  }
}

LynxMessage LynxDecoder::feed(const CanFrame& frame) noexcept {
  const LynxMessage m = decode_lynx_frame(frame, map_);
  ++counters_.by_class[static_cast<std::size_t>(m.cls)];
  ++counters_.total;
  if (m.cls == FrameClass::kErrorFrame) counters_.last_error_class = m.error_class;
  if (m.cls == FrameClass::kRejectedValue && m.index == lynx::kFeedbackVelocity) {
    ++counters_.rejected_speeds;
    const double v = static_cast<double>(m.raw_f32);
    if (std::isfinite(v) && std::abs(v) > std::abs(counters_.max_rejected_speed_radps)) {
      counters_.max_rejected_speed_radps = v;
    }
  }
  if (m.wheel < 0) return m;
  LynxWheelStatus& s = wheels_[static_cast<std::size_t>(m.wheel)];
  if (m.cls == FrameClass::kFeedback) {
    s.seen = true;
    switch (m.index) {
      case lynx::kFeedbackCurrent: s.current_a = static_cast<double>(m.raw_f32); break;
      case lynx::kFeedbackVoltage: s.voltage_v = static_cast<double>(m.raw_f32); break;
      default:
        s.velocity_radps = m.velocity_radps;
        s.last_velocity_ns = m.stamp_ns;
        break;
    }
  } else if (m.cls == FrameClass::kStatus) {
    s.seen = true;
    s.last_status_ns = m.stamp_ns;
    switch (m.index) {
      case lynx::kStatusVersion: s.version = m.raw_u32; break;
      case lynx::kStatusMotorTemp: s.motor_temp_c = static_cast<double>(m.raw_f32); break;
      case lynx::kStatusMcuTemp: s.mcu_temp_c = static_cast<double>(m.raw_f32); break;
      case lynx::kStatusPcbTemp: s.pcb_temp_c = static_cast<double>(m.raw_f32); break;
      case lynx::kStatusFlagsStatus: s.flags_status = m.raw_u32; break;
      case lynx::kStatusFlagsWarning: s.flags_warning = m.raw_u32; break;
      default: s.flags_error = m.raw_u32; break;
    }
  } else if (m.cls == FrameClass::kProtection) {
    s.seen = true;
    s.protection = m.protection;
  }
  return m;
}

bool LynxDecoder::any_estopped() const noexcept {
  for (const auto& w : wheels_) {
    if (w.estopped()) return true;
  }
  return false;
}

bool LynxDecoder::any_faulted() const noexcept {
  for (const auto& w : wheels_) {
    if (w.faulted()) return true;
  }
  return false;
}

}  // namespace agriloc::can
