#include "agriloc/can/candump_log.hpp"

namespace agriloc::can {
namespace {

constexpr std::uint64_t kMaxLogSeconds = 9'000'000'000ULL;  // keeps sec * 1e9 inside int64
constexpr char kHexUpper[] = "0123456789ABCDEF";

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_space(char c) noexcept { return c == ' ' || c == '\t'; }

LogLine fail(LogLineError e) noexcept {
  LogLine l;
  l.kind = LogLineKind::kError;
  l.error = e;
  return l;
}

/// Parses "<hexpairs>[_X]" (classic) into frame.data/len; `s` is the text after '#'.
/// Hex byte pairs of s from i (dots between bytes allowed, as candump -l writes
/// them with -x) into f.data, at most `max` bytes, up to the end or an '_'.
/// Sets f.len; leaves i at the first unconsumed character.
LogLineError parse_hex_bytes(std::string_view s, std::size_t& i, int max, CanFrame& f) noexcept {
  int n = 0;
  while (i < s.size() && s[i] != '_') {
    if (s[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= s.size()) return LogLineError::kBadData;
    const int hi = hex_value(s[i]);
    const int lo = hex_value(s[i + 1]);
    if (hi < 0 || lo < 0 || n >= max) return LogLineError::kBadData;
    f.data[static_cast<std::size_t>(n++)] = static_cast<std::uint8_t>((hi << 4) | lo);
    i += 2;
  }
  f.len = static_cast<std::uint8_t>(n);
  return LogLineError::kNone;
}

LogLineError parse_classic_data(std::string_view s, CanFrame& f) noexcept {
  std::size_t i = 0;
  if (const auto e = parse_hex_bytes(s, i, kCanMaxDlen, f); e != LogLineError::kNone) return e;
  const int n = f.len;
  if (i < s.size()) {  // "_X": len8_dlc, only meaningful for 8-byte frames, 9..F
    if (n != kCanMaxDlen || s.size() != i + 2) return LogLineError::kBadDlc;
    const int dlc = hex_value(s[i + 1]);
    if (dlc < 9) return LogLineError::kBadDlc;
  }
  return LogLineError::kNone;
}

LogLineError parse_fd_data(std::string_view s, CanFrame& f) noexcept {
  if (s.empty()) return LogLineError::kBadData;
  const int flags = hex_value(s[0]);
  if (flags < 0) return LogLineError::kBadData;
  f.fd = true;
  f.fd_flags = static_cast<std::uint8_t>(flags & (kCanFdBrs | kCanFdEsi));
  std::size_t i = 1;
  if (const auto e = parse_hex_bytes(s, i, kCanFdMaxDlen, f); e != LogLineError::kNone) return e;
  return i == s.size() ? LogLineError::kNone : LogLineError::kBadData;  // no "_X" on CAN FD
}

LogLineError parse_remote(std::string_view s, CanFrame& f) noexcept {
  // s is the text after 'R' / 'r': [DLC] ["_" L8DLC]
  f.can_id |= kCanRtrFlag;
  f.len = 0;
  std::size_t i = 0;
  if (i < s.size() && s[i] >= '0' && s[i] <= '8') {
    f.len = static_cast<std::uint8_t>(s[i] - '0');
    ++i;
  }
  if (i == s.size()) return LogLineError::kNone;
  if (s[i] != '_' || f.len != kCanMaxDlen || s.size() != i + 2 || hex_value(s[i + 1]) < 9) {
    return LogLineError::kBadDlc;
  }
  return LogLineError::kNone;
}

LogLineError parse_frame(std::string_view tok, CanFrame& f) noexcept {
  const std::size_t hash = tok.find('#');
  if (hash != 3 && hash != 8) return LogLineError::kBadId;
  std::uint32_t id = 0;
  for (std::size_t i = 0; i < hash; ++i) {
    const int v = hex_value(tok[i]);
    if (v < 0) return LogLineError::kBadId;
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  if (hash == 3) {
    if (id > kCanSffMask) return LogLineError::kBadId;
    f.can_id = id;
  } else {
    if ((id & ~(kCanEffMask | kCanErrFlag)) != 0) return LogLineError::kBadId;
    f.can_id = (id & kCanErrFlag) != 0 ? id : (id | kCanEffFlag);
  }
  const std::string_view rest = tok.substr(hash + 1);
  if (!rest.empty() && rest[0] == '#') {
    if (f.error()) return LogLineError::kBadData;  // error frames are classic
    return parse_fd_data(rest.substr(1), f);
  }
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) return parse_remote(rest.substr(1), f);
  return parse_classic_data(rest, f);
}

}  // namespace

const char* to_string(LogLineError e) noexcept {
  switch (e) {
    case LogLineError::kNone: return "ok";
    case LogLineError::kBadStamp: return "malformed timestamp (expected '(SEC.FRAC)' with 6 or 9 fraction digits)";
    case LogLineError::kNoInterface: return "missing interface name or frame";
    case LogLineError::kBadId: return "bad CAN id (expected 3 hex digits <= 7FF or 8 hex digits)";
    case LogLineError::kBadData: return "bad frame data (odd nibble count, non-hex or too many bytes)";
    case LogLineError::kBadDlc: return "bad remote-frame length or len8_dlc suffix";
    case LogLineError::kTrailing: return "unexpected text after the frame";
  }
  return "unknown error";
}

LogLine parse_candump_line(std::string_view line) noexcept {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  LogLine out;
  if (line.empty() || line[0] != '(') return out;  // comment

  // "(" SEC "." FRAC ")"
  std::size_t i = 1;
  std::uint64_t sec = 0;
  const std::size_t sec_begin = i;
  while (i < line.size() && line[i] >= '0' && line[i] <= '9') {
    sec = sec * 10U + static_cast<std::uint64_t>(line[i] - '0');
    if (sec > kMaxLogSeconds) return fail(LogLineError::kBadStamp);
    ++i;
  }
  if (i == sec_begin || i >= line.size() || line[i] != '.') return fail(LogLineError::kBadStamp);
  ++i;
  std::uint64_t frac = 0;
  const std::size_t frac_begin = i;
  while (i < line.size() && line[i] >= '0' && line[i] <= '9' && i - frac_begin < 9) {
    frac = frac * 10U + static_cast<std::uint64_t>(line[i] - '0');
    ++i;
  }
  const std::size_t frac_digits = i - frac_begin;
  if ((frac_digits != 6 && frac_digits != 9) || i >= line.size() || line[i] != ')') {
    return fail(LogLineError::kBadStamp);
  }
  ++i;
  if (frac_digits == 6) frac *= 1000U;
  out.frame.stamp_ns = static_cast<StampNs>(sec * 1'000'000'000ULL + frac);

  // SP+ IFNAME SP+ FRAME
  const auto skip_spaces = [&] {
    const std::size_t b = i;
    while (i < line.size() && is_space(line[i])) ++i;
    return i - b;
  };
  const auto token = [&] {
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    return line.substr(b, i - b);
  };
  if (skip_spaces() == 0) return fail(LogLineError::kNoInterface);
  out.iface = token();
  if (out.iface.empty() || skip_spaces() == 0) return fail(LogLineError::kNoInterface);
  const std::string_view frame_tok = token();
  if (frame_tok.empty()) return fail(LogLineError::kNoInterface);
  if (const LogLineError e = parse_frame(frame_tok, out.frame); e != LogLineError::kNone) return fail(e);

  // [SP EXTRA]
  skip_spaces();
  if (i < line.size()) {
    const std::string_view extra = token();
    if (extra != "R" && extra != "T") return fail(LogLineError::kTrailing);
    out.direction = extra[0];
    skip_spaces();
    if (i < line.size()) return fail(LogLineError::kTrailing);
  }
  out.kind = LogLineKind::kFrame;
  return out;
}

std::size_t format_candump_line(const CanFrame& f, std::string_view iface, std::span<char> out) noexcept {
  if (f.stamp_ns < 0 || out.size() < kMaxCandumpLineChars || iface.size() > 64) return 0;
  std::size_t n = 0;
  const auto put = [&](char c) { out[n++] = c; };
  const auto put_dec = [&](std::uint64_t v, int width) {
    char tmp[24];
    int k = 0;
    do {
      tmp[k++] = static_cast<char>('0' + v % 10U);
      v /= 10U;
    } while (v != 0 && k < 24);
    for (int pad = k; pad < width; ++pad) put('0');
    while (k > 0) put(tmp[--k]);
  };
  const auto put_hex = [&](std::uint32_t v, int digits) {
    for (int d = digits - 1; d >= 0; --d) put(kHexUpper[(v >> (4 * d)) & 0xFU]);
  };
  const auto ns = static_cast<std::uint64_t>(f.stamp_ns);
  put('(');
  put_dec(ns / 1'000'000'000ULL, 10);
  put('.');
  put_dec((ns % 1'000'000'000ULL) / 1000U, 6);
  put(')');
  put(' ');
  for (const char c : iface) put(c);
  put(' ');
  if (f.error()) {
    put_hex(f.can_id & (kCanErrFlag | kCanErrMask), 8);
  } else if (f.extended()) {
    put_hex(f.can_id & kCanEffMask, 8);
  } else {
    put_hex(f.can_id & kCanSffMask, 3);
  }
  put('#');
  if (f.fd) {
    put('#');
    put(kHexUpper[f.fd_flags & 0xFU]);
  } else if (f.remote()) {
    put('R');
    if (f.len > 0 && f.len <= kCanMaxDlen) put(kHexUpper[f.len]);
    return n;
  }
  const int max_len = f.fd ? kCanFdMaxDlen : kCanMaxDlen;
  const int len = f.len > max_len ? max_len : f.len;
  for (int b = 0; b < len; ++b) put_hex(f.data[static_cast<std::size_t>(b)], 2);
  return n;
}

}  // namespace agriloc::can
