#include "agriloc/mapstore/map_compiler.hpp"

#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <memory>
#include <vector>

#include "agriloc/amcl/likelihood_field.hpp"
#include "agriloc/io/map_loader.hpp"

namespace agriloc::mapstore {
namespace {

using io::IoError;
using io::source_message;

std::vector<std::uint8_t> read_small_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw IoError(source_message(path, 0, std::string("cannot open: ") + std::strerror(errno)));
  std::vector<std::uint8_t> out;
  std::uint8_t chunk[1 << 14];
  for (;;) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    out.insert(out.end(), chunk, chunk + n);
    if (n < sizeof chunk) break;
  }
  std::fclose(f);
  return out;
}

struct FileCloser {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

class Writer {
 public:
  explicit Writer(std::string path) : path_(std::move(path)) {
    f_.reset(std::fopen(path_.c_str(), "wb"));
    if (!f_) throw IoError(source_message(path_, 0, std::string("cannot create: ") + std::strerror(errno)));
  }
  void write(const void* p, std::size_t n) {
    if (std::fwrite(p, 1, n, f_.get()) != n) throw IoError(source_message(path_, 0, "write failed"));
    pos_ += n;
  }
  void write_at(std::uint64_t at, const void* p, std::size_t n) {
    if (std::fseek(f_.get(), static_cast<long>(at), SEEK_SET) != 0 || std::fwrite(p, 1, n, f_.get()) != n) {
      throw IoError(source_message(path_, 0, "write failed"));
    }
  }
  void close() {
    if (std::fflush(f_.get()) != 0 || std::fclose(f_.release()) != 0) {
      throw IoError(source_message(path_, 0, "write failed"));
    }
  }
  [[nodiscard]] std::uint64_t pos() const noexcept { return pos_; }

 private:
  std::string path_;
  std::unique_ptr<std::FILE, FileCloser> f_;
  std::uint64_t pos_{0};
};


// One tile row: its cells and keys (grid rows lo_row..hi_row).
struct Band {
  int ty{0};
  int lo_row{0};
  int hi_row{0};
  int win_lo{0};
  std::vector<std::int8_t> cells;
  std::vector<std::uint16_t> keys;  ///< squared distance, saturated (band rows only)
};

// Builds, compresses and writes the tiles of a band (one band at a time).
class Encoder {
 public:
  Encoder(Writer& out, std::vector<IndexEntry>& index, std::size_t tiles_x, int width, int border,
          std::uint32_t sat, int level, std::string path)
      : out_(out), index_(index), tiles_x_(tiles_x), w_(width), sat_(sat), level_(level), path_(std::move(path)),
        raw_(kTileRawBytes), packed_(ZSTD_compressBound(kTileRawBytes)), cctx_(ZSTD_createCCtx(), &ZSTD_freeCCtx) {
    (void)border;
  }

  void encode(const Band& b) {
    const auto W = static_cast<std::size_t>(w_);
    for (std::size_t tx = 0; tx < tiles_x_; ++tx) {
      const int c0 = static_cast<int>(tx) * kTileCells;
      auto* occ = reinterpret_cast<std::int8_t*>(raw_.data());
      std::uint8_t* keys = raw_.data() + kTileCellCount;
      bool uniform = true;
      const std::int8_t first = b.cells[static_cast<std::size_t>(c0)];
      for (int j = 0; j < kTileCells; ++j) {
        const int r = b.lo_row + j;
        for (int i = 0; i < kTileCells; ++i) {
          const int c = c0 + i;
          const std::size_t k = static_cast<std::size_t>(j) * kTileCells + static_cast<std::size_t>(i);
          std::int8_t v = -1;
          std::uint32_t key = sat_;
          // Cells beyond the map's edge do not count: every lookup bounds-checks first.
          const bool inside = r < b.hi_row && c < w_;
          if (inside) {
            const std::size_t at = static_cast<std::size_t>(j) * W + static_cast<std::size_t>(c);
            v = b.cells[at];
            key = b.keys[at];
          }
          occ[k] = v;
          keys[2 * k] = static_cast<std::uint8_t>(key);
          keys[2 * k + 1] = static_cast<std::uint8_t>(key >> 8);
          uniform = uniform && (!inside || (v == first && key == sat_ && v < kOccupiedValue));
        }
      }
      IndexEntry& e = index_[static_cast<std::size_t>(b.ty) * tiles_x_ + tx];
      if (uniform) {
        e.kind = TileKind::kUniform;
        e.uniform_value = first;
        ++uniform_;
        continue;
      }
      const std::size_t n =
          ZSTD_compressCCtx(cctx_.get(), packed_.data(), packed_.size(), raw_.data(), raw_.size(), level_);
      if (ZSTD_isError(n) != 0U) throw IoError(source_message(path_, 0, std::string("zstd: ") + ZSTD_getErrorName(n)));
      e.kind = TileKind::kZstd;
      e.offset = out_.pos();
      e.stored_bytes = static_cast<std::uint32_t>(n);
      e.crc = crc32c(std::span<const std::uint8_t>(packed_.data(), n));
      out_.write(packed_.data(), n);
      ++stored_;
      max_stored_ = std::max(max_stored_, e.stored_bytes);
    }
  }
  [[nodiscard]] std::uint32_t uniform_tiles() const noexcept { return uniform_; }
  [[nodiscard]] std::uint32_t stored_tiles() const noexcept { return stored_; }
  [[nodiscard]] std::uint32_t max_stored_bytes() const noexcept { return max_stored_; }

 private:
  Writer& out_;
  std::vector<IndexEntry>& index_;
  std::size_t tiles_x_;
  int w_;
  std::uint32_t sat_;
  int level_;
  std::string path_;
  std::vector<std::uint8_t> raw_;
  std::vector<std::uint8_t> packed_;
  std::unique_ptr<ZSTD_CCtx, decltype(&ZSTD_freeCCtx)> cctx_;
  std::uint32_t uniform_{0};
  std::uint32_t stored_{0};
  std::uint32_t max_stored_{0};
};

}  // namespace

SourceId hash_map_source(const std::string& yaml_path) {
  const io::MapMetadata meta = io::read_map_yaml(yaml_path);
  SourceHasher h;
  h.update(read_small_file(yaml_path));
  io::PgmRowReader reader(meta.image_path, [&](std::span<const std::uint8_t> b) { h.update(b); });
  reader.finish();
  return {h.digest(), h.bytes()};
}

CompileReport compile_map(const std::string& yaml_path, const std::string& out_path, const CompileOptions& opt) {
  const io::MapMetadata meta = io::read_map_yaml(yaml_path);
  SourceHasher hasher;
  hasher.update(read_small_file(yaml_path));
  io::PgmRowReader pgm(meta.image_path, [&](std::span<const std::uint8_t> b) { hasher.update(b); });
  const auto lut = io::pixel_lut(meta);

  const int w = pgm.width();
  const int h = pgm.height();
  const auto cells = static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h);
  if (cells > static_cast<std::uint64_t>(opt.max_cells)) {
    throw IoError(source_message(meta.image_path, 0, "image of " + std::to_string(cells) + " cells exceeds the limit " +
                                                        std::to_string(opt.max_cells)));
  }
  const double border_d = std::ceil(opt.distance_cap_m / meta.resolution_m - 1e-9);
  if (!(opt.distance_cap_m > 0.0) || !(border_d <= kMaxBorderCells)) {
    throw IoError(source_message(yaml_path, 0, "distance cap " + std::to_string(opt.distance_cap_m) +
                                                   " m must be > 0 and at most " + std::to_string(kMaxBorderCells) +
                                                   " cells of this map's resolution"));
  }
  const int border = std::max(1, static_cast<int>(border_d));
  const auto sat = static_cast<std::uint32_t>(border * border + 1);

  Header hd;
  hd.width = static_cast<std::uint32_t>(w);
  hd.height = static_cast<std::uint32_t>(h);
  hd.tiles_x = static_cast<std::uint32_t>((w + kTileCells - 1) / kTileCells);
  hd.tiles_y = static_cast<std::uint32_t>((h + kTileCells - 1) / kTileCells);
  hd.resolution_m = meta.resolution_m;
  hd.origin_x_m = meta.origin[0];
  hd.origin_y_m = meta.origin[1];
  hd.origin_yaw_rad = meta.origin[2];
  hd.distance_cap_m = opt.distance_cap_m;
  hd.border_cells = static_cast<std::uint32_t>(border);
  hd.saturated_key = sat;

  const std::string tmp_path = out_path + ".tmp";
  Writer out(tmp_path);
  std::array<std::uint8_t, kHeaderBytes> head{};
  out.write(head.data(), head.size());  // rewritten at the end

  const auto tx_n = static_cast<std::size_t>(hd.tiles_x);
  const auto ty_n = static_cast<std::size_t>(hd.tiles_y);
  std::vector<IndexEntry> index(tx_n * ty_n);

  // Ring of grid rows (full width, cell values). Grid row r = image row h-1-r.
  const auto W = static_cast<std::size_t>(w);
  const int ring_rows = kTileCells + 2 * border + 1;
  std::vector<std::int8_t> ring(static_cast<std::size_t>(ring_rows) * W);
  std::vector<std::uint8_t> pixels(W);
  int next_grid_row = h - 1;  // next row the image delivers
  const auto ring_row = [&](int r) { return ring.data() + static_cast<std::size_t>(r % ring_rows) * W; };

  CompileReport rep;
  rep.image_cells = cells;
  Encoder enc(out, index, tx_n, w, border, sat, opt.zstd_level, out_path);
  std::future<void> pending;  // the previous band, encoded while this one is read and transformed
  for (int ty = static_cast<int>(ty_n) - 1; ty >= 0; --ty) {
    Band band;
    band.ty = ty;
    band.lo_row = ty * kTileCells;
    band.hi_row = std::min(h, band.lo_row + kTileCells);
    band.win_lo = std::max(0, band.lo_row - border);
    const int hi = std::min(h, band.hi_row + border);
    while (next_grid_row >= band.win_lo) {
      pgm.read_row(pixels);
      std::int8_t* dst = ring_row(next_grid_row);
      for (std::size_t c = 0; c < W; ++c) dst[c] = lut[pixels[c]];
      --next_grid_row;
    }
    // The band's cells, and the clamped exact EDT of the window [win_lo, hi).
    band.cells.resize(static_cast<std::size_t>(band.hi_row - band.lo_row) * W);
    for (int r = band.lo_row; r < band.hi_row; ++r) {
      std::memcpy(band.cells.data() + static_cast<std::size_t>(r - band.lo_row) * W, ring_row(r), W);
    }
    const int win = hi - band.win_lo;
    std::vector<std::uint8_t> sites(static_cast<std::size_t>(win) * W);
    for (int r = band.win_lo; r < hi; ++r) {
      const std::int8_t* src = ring_row(r);
      std::uint8_t* site = sites.data() + static_cast<std::size_t>(r - band.win_lo) * W;
      const bool in_band = r >= band.lo_row && r < band.hi_row;
      for (std::size_t c = 0; c < W; ++c) {
        site[c] = src[c] >= kOccupiedValue ? 1 : 0;
        hd.occupied_cells += in_band ? site[c] : 0U;
      }
    }
    {
      const std::vector<float> sq = amcl::squared_distance_transform(sites, w, win);
      sites = {};
      band.keys.resize(band.cells.size());
      const auto fsat = static_cast<float>(sat);
      const std::size_t skip = static_cast<std::size_t>(band.lo_row - band.win_lo) * W;
      for (std::size_t i = 0; i < band.keys.size(); ++i) {
        const float d2 = sq[skip + i];
        band.keys[i] = static_cast<std::uint16_t>(d2 >= fsat ? sat : static_cast<std::uint32_t>(d2 + 0.5F));
      }
    }
    if (pending.valid()) pending.get();  // rethrows the encoder's error
    pending = std::async(std::launch::async, [&enc, b = std::move(band)]() mutable { enc.encode(b); });
  }
  if (pending.valid()) pending.get();
  rep.uniform_tiles = enc.uniform_tiles();
  hd.stored_tiles = enc.stored_tiles();
  hd.max_stored_bytes = enc.max_stored_bytes();
  pgm.finish();

  std::vector<std::uint8_t> index_bytes(index.size() * kIndexEntryBytes);
  for (std::size_t i = 0; i < index.size(); ++i) {
    encode_entry(index[i], std::span<std::uint8_t, kIndexEntryBytes>(index_bytes.data() + i * kIndexEntryBytes,
                                                                     kIndexEntryBytes));
  }
  hd.index_offset = out.pos();
  hd.index_bytes = index_bytes.size();
  hd.index_crc = crc32c(index_bytes);
  out.write(index_bytes.data(), index_bytes.size());
  hd.file_bytes = out.pos();
  hd.source_hash = hasher.digest();
  hd.source_bytes = hasher.bytes();
  encode_header(hd, head);
  out.write_at(0, head.data(), head.size());
  out.close();
  std::error_code ec;
  std::filesystem::rename(tmp_path, out_path, ec);
  if (ec) throw IoError(source_message(out_path, 0, "cannot rename " + tmp_path + ": " + ec.message()));
  rep.header = hd;
  return rep;
}

}  // namespace agriloc::mapstore
