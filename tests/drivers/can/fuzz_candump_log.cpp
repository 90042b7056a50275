// Fuzz target: the candump -l line parser. Every line of the input is parsed;
// accepted frames must survive format -> parse unchanged (the round-trip
// invariant), and nothing may crash or read out of bounds.
#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "agriloc/can/candump_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace agriloc::can;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::size_t pos = 0;
  std::array<char, kMaxCandumpLineChars> buf{};
  while (pos <= text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const LogLine l = parse_candump_line(text.substr(pos, end - pos));
    if (l.kind == LogLineKind::kFrame) {
      if (l.frame.len > (l.frame.fd ? kCanFdMaxDlen : kCanMaxDlen)) std::abort();
      if (l.frame.stamp_ns < 0) std::abort();
      const std::size_t n = format_candump_line(l.frame, l.iface.substr(0, 64), buf);
      if (n == 0 && l.iface.size() <= 64) std::abort();
      if (n != 0) {
        const LogLine again = parse_candump_line(std::string_view(buf.data(), n));
        if (again.kind != LogLineKind::kFrame) std::abort();
        const CanFrame& a = l.frame;
        const CanFrame& b = again.frame;
        // 9-digit stamps are written with 6 digits: compare at microseconds.
        if (a.stamp_ns / 1000 != b.stamp_ns / 1000 || a.can_id != b.can_id || a.len != b.len || a.fd != b.fd ||
            a.fd_flags != b.fd_flags) {
          std::abort();
        }
        if (!a.remote() && std::memcmp(a.data.data(), b.data.data(), a.len) != 0) std::abort();
      }
    } else if (l.kind == LogLineKind::kError && to_string(l.error)[0] == '\0') {
      std::abort();
    }
    pos = end + 1;
  }
  return 0;
}
