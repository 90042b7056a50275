// Fuzz targets for agriloc_bag. One source, two binaries (AGRILOC_FUZZ_TARGET):
//   1 = MCAP: the pure record parsers over the input, then McapReader over the
//       input as a whole file (any input ends in messages or one BagError);
//   2 = CDR: the input decoded as LaserScan, Odometry, TFMessage and Imu.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agriloc/bag/cdr.hpp"
#include "agriloc/bag/mcap.hpp"

namespace {

using namespace agriloc::bag;

[[maybe_unused]] void fuzz_mcap(mcap::Bytes in) {
  std::string why;
  std::vector<std::uint8_t> buf;
  std::size_t pos = 0;
  while (pos < in.size()) {
    mcap::RecordView r;
    std::size_t n = 0;
    if (mcap::split_record(in.subspan(pos), r, n) != mcap::Parse::kOk) break;
    if (n < 9 || n > in.size() - pos) __builtin_trap();
    pos += n;
    mcap::Schema s;
    mcap::Channel c;
    mcap::Message m;
    mcap::Chunk k;
    mcap::Header h;
    mcap::Footer f;
    std::uint32_t crc = 0;
    switch (static_cast<mcap::Op>(r.op)) {
      case mcap::Op::kHeader: (void)mcap::parse_header(r.content, h, why); break;
      case mcap::Op::kSchema: (void)mcap::parse_schema(r.content, s, why); break;
      case mcap::Op::kChannel: (void)mcap::parse_channel(r.content, c, why); break;
      case mcap::Op::kMessage:
        if (mcap::parse_message(r.content, m, why) == mcap::Parse::kOk &&
            m.data.data() + m.data.size() > r.content.data() + r.content.size()) {
          __builtin_trap();
        }
        break;
      case mcap::Op::kChunk:
        if (mcap::parse_chunk(r.content, k, why) == mcap::Parse::kOk) {
          k.uncompressed_size %= (1u << 20);  // keep the fuzzer's memory small
          if (mcap::decompress_chunk(k, buf, why) && buf.size() != k.uncompressed_size) __builtin_trap();
        }
        break;
      case mcap::Op::kFooter: (void)mcap::parse_footer(r.content, f, why); break;
      case mcap::Op::kDataEnd: (void)mcap::parse_data_end(r.content, crc, why); break;
      default: break;
    }
  }
  // The whole input as a file, with a valid magic in front and at the end so
  // the reader gets past the first checks.
  std::vector<std::uint8_t> file(mcap::kMagic.begin(), mcap::kMagic.end());
  file.insert(file.end(), in.begin(), in.end());
  file.insert(file.end(), mcap::kMagic.begin(), mcap::kMagic.end());
  for (const mcap::Bytes b : {in, mcap::Bytes(file.data(), file.size())}) {
    try {
      mcap::McapReader reader("fuzz.mcap", b);
      mcap::MessageView v;
      int count = 0;
      while (reader.next(v) && count++ < 100000) {
        if (v.channel == nullptr) __builtin_trap();
      }
    } catch (const BagError&) {
    }
  }
}

[[maybe_unused]] void fuzz_cdr(mcap::Bytes in) {
  static auto scan = std::make_unique<cdr::LaserScanMsg>();
  static auto odom = std::make_unique<cdr::OdometryMsg>();
  static auto tf = std::make_unique<cdr::TfMessage>();
  static auto imu = std::make_unique<cdr::ImuMsg>();
  if (cdr::decode(in, *scan) == cdr::DecodeError::kOk) {
    if (scan->ranges_size > static_cast<std::uint32_t>(agriloc::kMaxBeams)) __builtin_trap();
    if (scan->header.frame_id.size > cdr::FrameId::kCapacity) __builtin_trap();
    static agriloc::LaserScan out;
    cdr::to_laser_scan(*scan, 0, out);
  }
  if (cdr::decode(in, *odom) == cdr::DecodeError::kOk) (void)cdr::yaw_of(odom->orientation);
  if (cdr::decode(in, *tf) == cdr::DecodeError::kOk && tf->size > cdr::TfMessage::kCapacity) __builtin_trap();
  (void)cdr::decode(in, *imu);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const mcap::Bytes in(data, size);
#if AGRILOC_FUZZ_TARGET == 1
  fuzz_mcap(in);
#else
  fuzz_cdr(in);
#endif
  return 0;
}
