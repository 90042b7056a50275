#pragma once
// Internal helpers shared by the agriloc_io parsers (not installed).

#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace agriloc::io::detail {

inline bool is_space(char c) noexcept { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/// Split on spaces/tabs into `out` (cleared first). Returns false (and stops)
/// once more than `max_tokens` tokens are found.
inline bool split(std::string_view line, std::vector<std::string_view>& out, std::size_t max_tokens) {
  out.clear();
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    while (i < n && is_space(line[i])) ++i;
    if (i >= n) break;
    const std::size_t b = i;
    while (i < n && !is_space(line[i])) ++i;
    if (out.size() >= max_tokens) return false;
    out.push_back(line.substr(b, i - b));
  }
  return true;
}

/// Strict finite real: the whole token, decimal or exponent form; no inf/nan.
inline bool parse_real(std::string_view s, double& v) noexcept {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;  // from_chars rejects a leading '+'
  if (b == e) return false;
  const auto r = std::from_chars(b, e, v, std::chars_format::general);
  return r.ec == std::errc{} && r.ptr == e && std::isfinite(v);
}

/// Strict base-10 integer (optional leading '+' or '-').
inline bool parse_int(std::string_view s, std::int64_t& v) noexcept {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, v, 10);
  return r.ec == std::errc{} && r.ptr == e;
}

/// Quote a token for a message, shortened to a readable length.
inline std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  if (s.size() > kMax) {
    out.append(s.substr(0, kMax));
    out += "...";
  } else {
    out.append(s);
  }
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  out += "'";
  return out;
}

}  // namespace agriloc::io::detail

namespace agriloc::io::detail {

/// Shortest text that parses back to exactly `v` ("0.05", "2", "1e-06").
inline std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace agriloc::io::detail
