#pragma once
// The `candump -l` log format (can-utils), as users record it on the robot:
//
//   (1699999999.133456) vcan0 00380065#0200005040
//   (0000000012.000000)  can0 123#R5 T
//
// Grammar (spec section 7):
//   line   = "(" SEC "." FRAC ")" SP+ IFNAME SP FRAME [SP EXTRA]
//   FRAC   = 6 digits (us) or 9 digits (ns)
//   FRAME  = ID "#" DATA ["_" L8DLC]      classic frame, DATA 0..8 bytes, "." separators allowed
//          | ID "#" ("R"|"r") [DLC] ["_" L8DLC]   remote frame
//          | ID "##" FLAGS DATA          CAN FD, FLAGS one hex nibble, 0..64 bytes
//   ID     = 3 hex (SFF) | 8 hex (EFF; value & 0x20000000 -> error frame)
//   EXTRA  = "R" | "T"                    candump -x direction (rx / tx)
// Hex is case-insensitive. Lines that do not start with "(" are comments
// (canplayer ignores them); empty lines too.
//
// Pure functions: no I/O, no allocation, noexcept. Safe on any input (fuzzed).

#include <cstdint>
#include <span>
#include <string_view>

#include "agriloc/can/can_frame.hpp"

namespace agriloc::can {

/// Why a log line was rejected.
enum class LogLineError : std::uint8_t {
  kNone = 0,
  kBadStamp,      ///< "(sec.frac)" malformed, fraction not 6 or 9 digits
  kNoInterface,   ///< missing interface name or frame
  kBadId,         ///< id not 3 or 8 hex digits, SFF id > 0x7FF
  kBadData,       ///< odd nibble count, non-hex, too many bytes
  kBadDlc,        ///< RTR or len8_dlc out of range
  kTrailing,      ///< unexpected text after the frame (other than R/T)
};

[[nodiscard]] const char* to_string(LogLineError e) noexcept;

/// What a line turned out to be.
enum class LogLineKind : std::uint8_t { kFrame, kComment, kError };

/// The parse result of one line.
struct LogLine {
  LogLineKind kind{LogLineKind::kComment};
  LogLineError error{LogLineError::kNone};
  CanFrame frame{};
  std::string_view iface{};  ///< points into the input line
  char direction{'\0'};      ///< 'R' / 'T' from candump -x, or '\0'
};

/// Parse one line (without or with a trailing '\n' / "\r\n").
[[nodiscard]] LogLine parse_candump_line(std::string_view line) noexcept;

/// Longest line format_candump_line() can produce (FD, 64 bytes, iface <= 64 chars).
inline constexpr std::size_t kMaxCandumpLineChars = 240;

/// Format `frame` as a candump -l line (upper-case hex, 6-digit fraction,
/// `iface` as given, no newline) into `out`. Returns the characters written,
/// or 0 if `out` is too small or the stamp is negative.
[[nodiscard]] std::size_t format_candump_line(const CanFrame& frame, std::string_view iface,
                                              std::span<char> out) noexcept;

}  // namespace agriloc::can
