// libFuzzer target for the SCIP reply parser: any bytes, split in two at a
// position taken from the input, must never crash, overrun, or deliver a scan
// with more values than the echo asked for.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "agriloc/scip/parser.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static agriloc::scip::ScipScan scan;
  agriloc::scip::ScipParser parser(scan);
  const std::size_t cut = size == 0 ? 0 : data[0] % (size + 1);
  const std::size_t parts[2][2] = {{0, cut}, {cut, size}};
  for (const auto& part : parts) {
    std::size_t off = part[0];
    while (off < part[1]) {
      const auto r = parser.feed(data + off, part[1] - off);
      if (r.consumed == 0) std::abort();  // must always make progress
      off += r.consumed;
      if (r.event == agriloc::scip::ParseEvent::kScan) {
        const int want = (scan.end_step - scan.start_step + scan.cluster) / scan.cluster;
        if (scan.count != want || scan.count > agriloc::scip::kMaxSteps) std::abort();
      }
    }
  }
  return 0;
}
