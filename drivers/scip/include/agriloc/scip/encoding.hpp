#pragma once
// SCIP 2.0 character encoding and checksums (spec sections 1.3, 1.4).
//
// Every value on the wire is split into 6-bit groups, MSB first, each sent as
// chr(group + 0x30). Ranges use 2 (MS/GS), 3 (MD/GD/ME) or 4 (timestamps)
// characters. Every reply line after the echo ends in a one-character checksum:
//   check = (sum of the covered bytes & 0x3F) + 0x30.
// All functions are pure, constexpr where possible, allocation-free and
// noexcept; callers own every buffer.

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace agriloc::scip {

/// The first and last legal encoded character ('0' .. 'o').
inline constexpr char kEncodeBase = 0x30;
inline constexpr char kEncodeMax = 0x6F;

/// Checksum character over `bytes`.
[[nodiscard]] constexpr char checksum(std::string_view bytes) noexcept {
  unsigned sum = 0;
  for (const char c : bytes) sum += static_cast<unsigned char>(c);
  return static_cast<char>((sum & 0x3Fu) + 0x30u);
}

/// Decode `n` (1..4) encoded characters. Returns -1 if a character is outside '0'..'o'.
[[nodiscard]] constexpr std::int32_t decode(const char* p, int n) noexcept {
  std::int32_t v = 0;
  for (int i = 0; i < n; ++i) {
    const int c = static_cast<unsigned char>(p[i]) - kEncodeBase;
    if (c < 0 || c > 0x3F) return -1;
    v = (v << 6) | c;
  }
  return v;
}

/// Encode `value` (clipped to the largest value `n` characters hold) into `n`
/// characters at `out`. `out` must have room for `n` characters.
constexpr void encode(std::uint32_t value, int n, char* out) noexcept {
  const std::uint32_t max = (n >= 5) ? 0xFFFFFFFFu : ((1u << (6 * n)) - 1u);
  if (value > max) value = max;
  for (int i = n - 1; i >= 0; --i) {
    out[i] = static_cast<char>((value & 0x3Fu) + 0x30u);
    value >>= 6;
  }
}

/// Characters per encoded range value for a scan command ("MD" -> 3, "MS" -> 2, ...).
/// Returns 0 for commands that carry no range data.
[[nodiscard]] constexpr int range_chars(char c0, char c1) noexcept {
  if ((c0 == 'M' || c0 == 'G') && (c1 == 'D' || c1 == 'E')) return 3;
  if ((c0 == 'M' || c0 == 'G') && c1 == 'S') return 2;
  return 0;
}

/// True for ME/GE: each step is range(3) followed by intensity(3).
[[nodiscard]] constexpr bool has_intensity(char c0, char c1) noexcept {
  return (c0 == 'M' || c0 == 'G') && c1 == 'E';
}

}  // namespace agriloc::scip
