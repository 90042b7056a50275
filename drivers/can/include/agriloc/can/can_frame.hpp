#pragma once
// The one CAN frame type every part of drivers/can exchanges: transports
// (SocketCAN, candump replay) produce it, the Lynx decoder consumes it.
//
// Layout mirrors Linux `struct can_frame` / `struct canfd_frame` semantics
// without including kernel headers, so the pure code (decoder, log parser,
// odometry) builds and tests anywhere. Trivially copyable, fixed size, no heap.

#include <array>
#include <cstdint>
#include <type_traits>

#include "agriloc/core/time.hpp"

namespace agriloc::can {

/// Flag bits inside `CanFrame::can_id`, identical to <linux/can.h>.
inline constexpr std::uint32_t kCanEffFlag = 0x80000000U;  ///< 29-bit extended id
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000U;  ///< remote transmission request
inline constexpr std::uint32_t kCanErrFlag = 0x20000000U;  ///< error frame (class in the id bits)
inline constexpr std::uint32_t kCanSffMask = 0x000007FFU;
inline constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFU;
inline constexpr std::uint32_t kCanErrMask = 0x1FFFFFFFU;

/// CAN FD flags (`canfd_frame::flags`).
inline constexpr std::uint8_t kCanFdBrs = 0x01;  ///< bit-rate switch
inline constexpr std::uint8_t kCanFdEsi = 0x02;  ///< error state indicator
inline constexpr std::uint8_t kCanFdFdf = 0x04;  ///< FD frame marker

inline constexpr int kCanMaxDlen = 8;
inline constexpr int kCanFdMaxDlen = 64;

/// One received (or replayed) CAN frame.
struct CanFrame {
  /// Receive stamp [ns]: kernel SO_TIMESTAMPNS (CLOCK_REALTIME) for the socket
  /// transport, the log's stamp for replay.
  StampNs stamp_ns{0};
  /// Identifier plus kCanEffFlag / kCanRtrFlag / kCanErrFlag, as in Linux.
  std::uint32_t can_id{0};
  std::uint8_t len{0};        ///< payload length in bytes (0..8, FD 0..64); RTR: requested length
  std::uint8_t fd_flags{0};   ///< kCanFdBrs | kCanFdEsi, only if `fd`
  bool fd{false};             ///< CAN FD frame (`##` in candump logs)
  std::array<std::uint8_t, kCanFdMaxDlen> data{};

  [[nodiscard]] bool extended() const noexcept { return (can_id & kCanEffFlag) != 0; }
  [[nodiscard]] bool remote() const noexcept { return (can_id & kCanRtrFlag) != 0; }
  [[nodiscard]] bool error() const noexcept { return (can_id & kCanErrFlag) != 0; }
  /// The bare identifier (11 or 29 bits), or the error class for error frames.
  [[nodiscard]] std::uint32_t id() const noexcept {
    if (error()) return can_id & kCanErrMask;
    return extended() ? (can_id & kCanEffMask) : (can_id & kCanSffMask);
  }
};
static_assert(std::is_trivially_copyable_v<CanFrame>);

}  // namespace agriloc::can
