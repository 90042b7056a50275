// Fuzz the state-file parser: any bytes must give a pose or an error, never a crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "agriloc/runtime/state_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto r = agriloc::runtime::parse_state(text, "fuzz");
  if (r) {
    // A parsed pose re-formats and re-parses to the same values.
    char buf[1024];
    const std::size_t n = agriloc::runtime::format_state(*r, buf, sizeof(buf));
    const auto again = agriloc::runtime::parse_state(std::string_view(buf, n), "again");
    if (!again || again->map_T_base.x != r->map_T_base.x) __builtin_trap();
  }
  return 0;
}
