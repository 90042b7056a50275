#pragma once
// An open .agrimap (agrimap_format.hpp): validated header and tile index in
// memory, tiles read on demand with pread.
//
// Opening checks, and throws io::IoError with one line "FILE: what" on:
// a file that cannot be opened or is shorter than its header ("truncated"),
// another magic ("not an .agrimap"), another format version, a header or
// index checksum mismatch, a file size other than the header says
// (truncated or appended), inconsistent geometry or index entries. A stored
// tile's bytes are checked (CRC32C, exact decompressed size, value ranges)
// when it is read: read_tile() is noexcept and returns a TileError; a bad tile
// is a counted data fault, never fatal (see TileStore).
//
// Memory: the index (24 bytes per tile: 150 KB for 1 km^2 at 0.05 m).
// Thread rules: immutable after construction; read_tile() may be called from
// any one thread at a time per scratch buffer set (pread has no file offset).

#include <tl/expected.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "agriloc/mapstore/agrimap_format.hpp"

struct ZSTD_DCtx_s;

namespace agriloc::mapstore {

enum class TileError : std::uint8_t {
  kNotStored,  ///< a uniform tile: nothing to read
  kRead,       ///< pread failed or was short
  kChecksum,   ///< CRC32C mismatch
  kDecode,     ///< zstd error, wrong size or out-of-range values
};
[[nodiscard]] const char* to_string(TileError e) noexcept;

/// Decoded tile cells (kTileCellCount each), the layout a tile slot holds.
struct TileCells {
  std::span<std::int8_t> occupancy;
  std::span<std::uint16_t> keys;
};

/// A zstd decompression context in caller-owned memory (no allocation after construction).
class TileDecoder {
 public:
  TileDecoder();
  ~TileDecoder();
  TileDecoder(const TileDecoder&) = delete;
  TileDecoder& operator=(const TileDecoder&) = delete;
  [[nodiscard]] ZSTD_DCtx_s* context() const noexcept { return ctx_; }
  [[nodiscard]] std::span<std::uint8_t> raw() noexcept { return raw_; }

 private:
  std::vector<std::uint8_t> workspace_;
  std::vector<std::uint8_t> raw_;
  ZSTD_DCtx_s* ctx_{nullptr};
};

class AgrimapFile {
 public:
  explicit AgrimapFile(const std::string& path);
  ~AgrimapFile();
  AgrimapFile(AgrimapFile&& o) noexcept;
  AgrimapFile& operator=(AgrimapFile&&) = delete;
  AgrimapFile(const AgrimapFile&) = delete;
  AgrimapFile& operator=(const AgrimapFile&) = delete;

  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] const Header& header() const noexcept { return header_; }
  [[nodiscard]] std::size_t tile_count() const noexcept { return index_.size(); }
  [[nodiscard]] const IndexEntry& entry(std::size_t tile) const noexcept { return index_[tile]; }

  /// Reads, checks and decodes stored tile `tile` into `out`, using `packed`
  /// (>= header().max_stored_bytes) and `dec`. Allocation-free.
  tl::expected<void, TileError> read_tile(std::size_t tile, std::span<std::uint8_t> packed, TileDecoder& dec,
                                          const TileCells& out) const noexcept;

  /// Throws io::IoError "FILE: compiled from another source ..." unless the
  /// file was compiled from a source with this identity.
  void check_source(std::uint64_t hash, std::uint64_t bytes, const std::string& source_name) const;
  /// Reads every stored tile; throws io::IoError naming the file and the first bad tile.
  void verify_tiles() const;

 private:
  std::string path_;
  int fd_{-1};
  Header header_{};
  std::vector<IndexEntry> index_;
};

}  // namespace agriloc::mapstore
