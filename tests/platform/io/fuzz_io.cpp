// Fuzz targets for the agriloc_io parsers. One source, three binaries: the
// target is chosen at compile time with AGRILOC_FUZZ_TARGET.
//   1 = PGM + map YAML,  2 = CARMEN lines,  3 = TUM
// Any input must end in a value or an IoError, never a crash.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"

namespace {

[[maybe_unused]] void fuzz_map(std::string_view in) {
  using namespace agriloc::io;
  try {
    const GrayImage img = parse_pgm(in, "fuzz.pgm", 1 << 20);
    MapMetadata m;
    m.mode = static_cast<MapMode>(in.size() % 3);
    m.negate = (in.size() & 4u) != 0;
    const agriloc::OccupancyGrid g = image_to_grid(img, m);
    if (g.width() != img.width || g.height() != img.height) __builtin_trap();
  } catch (const IoError&) {
  }
  try {
    (void)parse_map_yaml(in, "/fuzz/map.yaml");
  } catch (const IoError&) {
  }
}

[[maybe_unused]] void fuzz_carmen(std::string_view in) {
  using namespace agriloc::io;
  static CarmenRecord rec;  // large: keep it off the stack
  std::vector<std::string_view> tokens;
  std::string reason;
  LogParams p;
  p.flaser_angles = (in.size() & 1u) != 0 ? FlaserAngles::kCarmen : FlaserAngles::kGmapping;
  std::size_t pos = 0;
  while (pos <= in.size()) {
    std::size_t nl = in.find('\n', pos);
    if (nl == std::string_view::npos) nl = in.size();
    const LineResult r = parse_carmen_line(in.substr(pos, nl - pos), p, rec, tokens, reason);
    if (r == LineResult::kRecord && rec.is_laser() && (rec.scan.count < 0 || rec.scan.count > agriloc::kMaxBeams)) {
      __builtin_trap();
    }
    if ((r == LineResult::kMalformed || r == LineResult::kUnknown) && reason.empty()) __builtin_trap();
    pos = nl + 1;
  }
}

[[maybe_unused]] void fuzz_tum(std::string_view in) {
  using namespace agriloc::io;
  try {
    const auto poses = parse_tum(in, "fuzz.tum");
    for (const auto& p : poses) (void)p.pose();
  } catch (const IoError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
#if AGRILOC_FUZZ_TARGET == 1
  fuzz_map(in);
#elif AGRILOC_FUZZ_TARGET == 2
  fuzz_carmen(in);
#else
  fuzz_tum(in);
#endif
  return 0;
}
