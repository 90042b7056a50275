#pragma once
// Clearpath Lynx motor-driver CAN protocol constants (Husky A300), from
// /work/shared/specs/husky-can.md section 2. Pure constexpr helpers, no I/O.
//
// Arbitration id (29-bit extended): id = ((api << 7) & 0x1FFFFF80) | (device & 0x7F).
// Indexed frames (FEEDBACK, STATUS) have DLC 5: data[0] = field index,
// data[1..4] = little-endian float32 or uint32.

#include <bit>
#include <cstdint>
#include <cstring>

namespace agriloc::can::lynx {

inline constexpr std::uint32_t kDeviceMask = 0x7FU;
inline constexpr std::uint32_t kApiShift = 7U;
inline constexpr std::uint32_t kApiMask = 0x1FFFFF80U;

// api values
inline constexpr std::uint32_t kApiVelocityDemand = 0x606B;         ///< PC -> Lynx, DLC 4 float32
inline constexpr std::uint32_t kApiFeedback = 0x7000;               ///< Lynx -> PC, indexed
inline constexpr std::uint32_t kApiStatus = 0x7001;                 ///< Lynx -> PC, indexed
inline constexpr std::uint32_t kApiDebug = 0x7002;                  ///< Lynx -> PC, debug firmware
inline constexpr std::uint32_t kApiProtectionSystemState = 0xC000;  ///< PC -> Lynx, uint8
inline constexpr std::uint32_t kApiProtectionMotorState = 0xC001;   ///< Lynx -> PC, uint8
inline constexpr std::uint32_t kApiProtectionAccumulators = 0xC002;

inline constexpr int kIndexedDlc = 5;

// FEEDBACK indices
inline constexpr std::uint8_t kFeedbackCurrent = 0;   ///< A
inline constexpr std::uint8_t kFeedbackVoltage = 1;   ///< V
inline constexpr std::uint8_t kFeedbackVelocity = 2;  ///< wheel rad/s (before joint direction)

// STATUS indices
inline constexpr std::uint8_t kStatusVersion = 0;
inline constexpr std::uint8_t kStatusMotorTemp = 1;
inline constexpr std::uint8_t kStatusMcuTemp = 2;
inline constexpr std::uint8_t kStatusPcbTemp = 3;
inline constexpr std::uint8_t kStatusFlagsStatus = 4;
inline constexpr std::uint8_t kStatusFlagsWarning = 5;
inline constexpr std::uint8_t kStatusFlagsError = 6;

/// FlagsStatus bit 4.
inline constexpr std::uint32_t kStatusFlagEstopped = 1U << 4;

/// Protection motor/system states (uint8).
enum class ProtectionState : std::uint8_t { kNormal = 0, kThrottled = 1, kOverheated = 2, kError = 3 };

[[nodiscard]] constexpr std::uint32_t make_id(std::uint32_t api, std::uint32_t device) noexcept {
  return ((api << kApiShift) & kApiMask) | (device & kDeviceMask);
}
[[nodiscard]] constexpr std::uint32_t api_of(std::uint32_t id29) noexcept {
  return (id29 & kApiMask) >> kApiShift;
}
[[nodiscard]] constexpr std::uint32_t device_of(std::uint32_t id29) noexcept {
  return id29 & kDeviceMask;
}

/// Little-endian uint32 from 4 bytes.
[[nodiscard]] constexpr std::uint32_t load_le_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
[[nodiscard]] inline float load_le_f32(const std::uint8_t* p) noexcept {
  return std::bit_cast<float>(load_le_u32(p));
}
constexpr void store_le_u32(std::uint32_t v, std::uint8_t* p) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>((v >> 8) & 0xFFU);
  p[2] = static_cast<std::uint8_t>((v >> 16) & 0xFFU);
  p[3] = static_cast<std::uint8_t>((v >> 24) & 0xFFU);
}
inline void store_le_f32(float v, std::uint8_t* p) noexcept { store_le_u32(std::bit_cast<std::uint32_t>(v), p); }

}  // namespace agriloc::can::lynx
