#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_initStaticDCtx: decompression in caller-owned memory
#include "agriloc/mapstore/agrimap_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "agriloc/io/io_error.hpp"

namespace agriloc::mapstore {
namespace {

using io::IoError;

bool pread_all(int fd, std::uint8_t* p, std::size_t n, std::uint64_t at) noexcept {
  while (n > 0) {
    const ssize_t got = ::pread(fd, p, n, static_cast<off_t>(at));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    p += got;
    n -= static_cast<std::size_t>(got);
    at += static_cast<std::uint64_t>(got);
  }
  return true;
}

}  // namespace

const char* to_string(TileError e) noexcept {
  switch (e) {
    case TileError::kNotStored: return "not stored";
    case TileError::kRead: return "read error";
    case TileError::kChecksum: return "checksum mismatch";
    case TileError::kDecode: return "cannot decode";
  }
  return "?";
}

TileDecoder::TileDecoder() : workspace_(ZSTD_estimateDCtxSize()), raw_(kTileRawBytes) {
  ctx_ = ZSTD_initStaticDCtx(workspace_.data(), workspace_.size());
  if (ctx_ == nullptr) throw std::runtime_error("zstd: cannot initialise a static decompression context");
}
TileDecoder::~TileDecoder() = default;  // the context lives in workspace_

AgrimapFile::AgrimapFile(const std::string& path) : path_(path) {
  const auto fail = [&](const std::string& what) { throw IoError(path_ + ": " + what); };
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) fail(std::string("cannot open: ") + std::strerror(errno));
  try {
    struct stat st{};
    if (::fstat(fd_, &st) != 0) fail(std::string("cannot stat: ") + std::strerror(errno));
    if (S_ISDIR(st.st_mode)) fail("cannot open: is a directory");
    const auto size = static_cast<std::uint64_t>(st.st_size);
    std::array<std::uint8_t, kHeaderBytes> head{};
    if (size < 8 || !pread_all(fd_, head.data(), std::min<std::uint64_t>(size, kHeaderBytes), 0)) {
      fail("truncated: " + std::to_string(size) + " bytes, not a compiled map");
    }
    if (std::memcmp(head.data(), kMagic.data(), kMagic.size()) != 0) {
      fail("not an .agrimap file (bad magic); compile a map_server YAML with 'agriloc map compile'");
    }
    if (size < kHeaderBytes) fail("truncated: " + std::to_string(size) + " bytes, shorter than the header");
    const Header h = decode_header(head);
    if (h.version != kFormatVersion) {
      fail("format version " + std::to_string(h.version) + ", this build reads version " +
           std::to_string(kFormatVersion) + "; recompile it with 'agriloc map compile'");
    }
    if (stored_header_crc(head) != computed_header_crc(head)) fail("header checksum mismatch (corrupt file)");
    if (h.file_bytes != size) {
      fail(std::string(size < h.file_bytes ? "truncated" : "unexpected trailing bytes") + ": " + std::to_string(size) +
           " bytes, header says " + std::to_string(h.file_bytes));
    }
    const std::uint64_t tiles = static_cast<std::uint64_t>(h.tiles_x) * h.tiles_y;
    const bool geometry_ok =
        h.tile_cells == static_cast<std::uint32_t>(kTileCells) && h.width > 0 && h.height > 0 &&
        h.tiles_x == (h.width + kTileCells - 1) / kTileCells && h.tiles_y == (h.height + kTileCells - 1) / kTileCells &&
        std::isfinite(h.resolution_m) && h.resolution_m > 0.0 && std::isfinite(h.origin_x_m) &&
        std::isfinite(h.origin_y_m) && std::isfinite(h.origin_yaw_rad) && std::isfinite(h.distance_cap_m) &&
        h.distance_cap_m > 0.0 && h.border_cells >= 1 && h.border_cells <= static_cast<std::uint32_t>(kMaxBorderCells) &&
        h.saturated_key == h.border_cells * h.border_cells + 1 && h.max_stored_bytes <= ZSTD_compressBound(kTileRawBytes);
    if (!geometry_ok) fail("inconsistent header (corrupt file)");
    if (h.index_bytes != tiles * kIndexEntryBytes || h.index_offset < kHeaderBytes ||
        h.index_offset + h.index_bytes != h.file_bytes) {
      fail("inconsistent tile index position (corrupt file)");
    }
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(h.index_bytes));
    if (!pread_all(fd_, bytes.data(), bytes.size(), h.index_offset)) fail("cannot read the tile index");
    if (crc32c(bytes) != h.index_crc) fail("tile index checksum mismatch (corrupt file)");
    index_.resize(static_cast<std::size_t>(tiles));
    std::uint32_t stored = 0;
    for (std::size_t i = 0; i < index_.size(); ++i) {
      const IndexEntry e = decode_entry(
          std::span<const std::uint8_t, kIndexEntryBytes>(bytes.data() + i * kIndexEntryBytes, kIndexEntryBytes));
      const bool ok = e.kind == TileKind::kUniform
                          ? e.uniform_value >= -1 && e.uniform_value < kOccupiedValue
                          : e.kind == TileKind::kZstd && e.stored_bytes > 0 && e.stored_bytes <= h.max_stored_bytes &&
                                e.offset >= kHeaderBytes && e.offset + e.stored_bytes <= h.index_offset;
      if (!ok) fail("tile index entry " + std::to_string(i) + " is invalid (corrupt file)");
      stored += e.kind == TileKind::kZstd ? 1U : 0U;
      index_[i] = e;
    }
    if (stored != h.stored_tiles) fail("tile index disagrees with the header's tile count (corrupt file)");
    header_ = h;
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
}

AgrimapFile::AgrimapFile(AgrimapFile&& o) noexcept
    : path_(std::move(o.path_)), fd_(o.fd_), header_(o.header_), index_(std::move(o.index_)) {
  o.fd_ = -1;
}

AgrimapFile::~AgrimapFile() {
  if (fd_ >= 0) ::close(fd_);
}

tl::expected<void, TileError> AgrimapFile::read_tile(std::size_t tile, std::span<std::uint8_t> packed,
                                                     TileDecoder& dec, const TileCells& out) const noexcept {
  const IndexEntry& e = index_[tile];
  if (e.kind != TileKind::kZstd) return tl::unexpected(TileError::kNotStored);
  if (packed.size() < e.stored_bytes || !pread_all(fd_, packed.data(), e.stored_bytes, e.offset)) {
    return tl::unexpected(TileError::kRead);
  }
  if (crc32c(packed.first(e.stored_bytes)) != e.crc) return tl::unexpected(TileError::kChecksum);
  std::span<std::uint8_t> raw = dec.raw();
  const std::size_t n = ZSTD_decompressDCtx(dec.context(), raw.data(), raw.size(), packed.data(), e.stored_bytes);
  if (ZSTD_isError(n) != 0U || n != kTileRawBytes) return tl::unexpected(TileError::kDecode);
  bool ok = true;
  for (std::size_t i = 0; i < kTileCellCount; ++i) {
    const auto v = static_cast<std::int8_t>(raw[i]);
    const auto k = static_cast<std::uint16_t>(raw[kTileCellCount + 2 * i] | (raw[kTileCellCount + 2 * i + 1] << 8));
    ok = ok && v >= -1 && v <= 100 && k <= header_.saturated_key;
    out.occupancy[i] = v;
    out.keys[i] = k;
  }
  if (!ok) return tl::unexpected(TileError::kDecode);
  return {};
}

void AgrimapFile::check_source(std::uint64_t hash, std::uint64_t bytes, const std::string& source_name) const {
  if (hash != header_.source_hash || bytes != header_.source_bytes) {
    throw IoError(path_ + ": compiled from another source than " + source_name +
                  " (source changed since; recompile with 'agriloc map compile')");
  }
}

void AgrimapFile::verify_tiles() const {
  std::vector<std::uint8_t> packed(header_.max_stored_bytes);
  TileDecoder dec;
  std::vector<std::int8_t> occ(kTileCellCount);
  std::vector<std::uint16_t> keys(kTileCellCount);
  for (std::size_t t = 0; t < index_.size(); ++t) {
    if (index_[t].kind != TileKind::kZstd) continue;
    const auto r = read_tile(t, packed, dec, {occ, keys});
    if (!r) {
      throw IoError(path_ + ": tile " + std::to_string(t % header_.tiles_x) + "," + std::to_string(t / header_.tiles_x) +
                    ": " + to_string(r.error()) + " (corrupt file)");
    }
  }
}

}  // namespace agriloc::mapstore
