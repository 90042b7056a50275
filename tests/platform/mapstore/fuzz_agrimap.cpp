// Fuzz target: the .agrimap reader (open, the tile pool, every tile) on
// arbitrary bytes. Any outcome but a clean open or an io::IoError is a failure.
//
// The first byte picks how the rest is used: odd, as is (the checks at open
// see it); even, with every checksum recomputed and the size field set to the
// input's, so the geometry and index validation, the zstd decoder and the
// value-range checks see the mutated bytes too.

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "agriloc/io/io_error.hpp"
#include "agriloc/mapstore/agrimap_file.hpp"
#include "agriloc/mapstore/tile_store.hpp"

namespace {

using namespace agriloc::mapstore;

void fix_checksums(std::vector<std::uint8_t>& b) {
  if (b.size() < kHeaderBytes) return;
  std::span<std::uint8_t, kHeaderBytes> head(b.data(), kHeaderBytes);
  Header h = decode_header(head);
  h.file_bytes = b.size();
  if (h.index_offset <= b.size() && h.index_bytes <= b.size() - h.index_offset) {
    const std::size_t n = static_cast<std::size_t>(h.index_bytes) / kIndexEntryBytes;
    for (std::size_t i = 0; i < n; ++i) {
      std::span<std::uint8_t, kIndexEntryBytes> es(b.data() + h.index_offset + i * kIndexEntryBytes, kIndexEntryBytes);
      IndexEntry e = decode_entry(es);
      if (e.kind == TileKind::kZstd && e.offset <= b.size() && e.stored_bytes <= b.size() - e.offset) {
        e.crc = crc32c(std::span<const std::uint8_t>(b.data() + e.offset, e.stored_bytes));
        encode_entry(e, es);
      }
    }
    h.index_crc = crc32c(std::span<const std::uint8_t>(b.data() + h.index_offset, static_cast<std::size_t>(h.index_bytes)));
  }
  std::array<std::uint8_t, kHeaderBytes> magic_kept{};
  encode_header(h, magic_kept);
  std::memcpy(magic_kept.data(), b.data(), kMagic.size());  // keep the input's magic
  std::memcpy(b.data(), magic_kept.data(), kHeaderBytes - 4);
  const std::uint32_t crc = computed_header_crc(std::span<const std::uint8_t, kHeaderBytes>(b.data(), kHeaderBytes));
  for (int i = 0; i < 4; ++i) b[kHeaderBytes - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  std::vector<std::uint8_t> bytes(data + 1, data + size);
  if ((data[0] & 1U) == 0) fix_checksums(bytes);
  // An in-memory file, opened by path as the daemon does.
  static const int fd = ::memfd_create("agrimap_fuzz", MFD_CLOEXEC);
  if (fd < 0 || ::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, bytes.data(), bytes.size(), 0) != static_cast<ssize_t>(bytes.size())) {
    return 0;
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    TileStore store(AgrimapFile(path), 4);
    const agriloc::Point2 c[1] = {store.origin() * agriloc::Point2{1.0, 1.0}};
    (void)store.prefetch(c, 20.0);
    (void)store.key(3, 3);
    (void)store.occupancy(300, 3);
    store.file().verify_tiles();
  } catch (const agriloc::io::IoError&) {
  }
  return 0;
}
