#include "agriloc/io/map_loader.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>

#include "text_util.hpp"

namespace agriloc::io {
namespace {

std::string slurp(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw IoError(source_message(path, 0, "cannot open: is a directory"));
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw IoError(source_message(path, 0, std::string("cannot open: ") + std::strerror(errno)));
  std::string out;
  char chunk[1 << 16];
  // Reserve the file size when it is known (regular files), then read to EOF.
  if (std::fseek(f, 0, SEEK_END) == 0) {
    const long size = std::ftell(f);
    if (size > 0) out.reserve(static_cast<std::size_t>(size));
    std::rewind(f);
  }
  for (;;) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    out.append(chunk, n);
    if (n < sizeof chunk) break;
  }
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) throw IoError(source_message(path, 0, "read error"));
  return out;
}

int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

[[noreturn]] void field_error(const std::string& file, const YAML::Node& n, const std::string& key,
                              const std::string& what) {
  throw IoError(source_message(file, line_of(n), "key '" + key + "': " + what));
}

double yaml_real(const std::string& file, const YAML::Node& n, const std::string& key) {
  double v = 0.0;
  if (!n.IsScalar() || !detail::parse_real(n.Scalar(), v)) {
    field_error(file, n, key, "expected a finite number" +
                                  (n.IsScalar() ? ", got " + detail::quote(n.Scalar()) : std::string{}));
  }
  return v;
}

}  // namespace

MapMetadata parse_map_yaml(std::string_view text, const std::string& yaml_path) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    throw IoError(source_message(yaml_path, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                                 "YAML syntax error: " + e.msg));
  }
  if (!root.IsMap()) throw IoError(source_message(yaml_path, line_of(root), "map YAML must be a mapping"));
  MapMetadata m;
  m.yaml_path = yaml_path;
  try {
    const YAML::Node image = root["image"];
    if (!image) throw IoError(source_message(yaml_path, 0, "missing required key 'image'"));
    if (!image.IsScalar() || image.Scalar().empty()) field_error(yaml_path, image, "image", "expected a file name");
    const std::filesystem::path ip(image.Scalar());
    m.image_path = ip.is_absolute() ? ip.string()
                                    : (std::filesystem::path(yaml_path).parent_path() / ip).string();

    const YAML::Node res = root["resolution"];
    if (!res) throw IoError(source_message(yaml_path, 0, "missing required key 'resolution'"));
    m.resolution_m = yaml_real(yaml_path, res, "resolution");
    if (!(m.resolution_m > 0.0) || m.resolution_m > 1000.0) {
      field_error(yaml_path, res, "resolution", "value " + res.Scalar() + " out of range (0, 1000] [m/cell]");
    }

    const YAML::Node origin = root["origin"];
    if (!origin) throw IoError(source_message(yaml_path, 0, "missing required key 'origin'"));
    if (!origin.IsSequence() || origin.size() != 3) {
      field_error(yaml_path, origin, "origin", "expected a list [x, y, yaw] of 3 numbers");
    }
    for (std::size_t i = 0; i < 3; ++i) {
      m.origin[i] = yaml_real(yaml_path, origin[i], "origin[" + std::to_string(i) + "]");
      if (std::abs(m.origin[i]) > 1e9) {
        field_error(yaml_path, origin[i], "origin[" + std::to_string(i) + "]", "value out of range [-1e9, 1e9]");
      }
    }

    if (const YAML::Node neg = root["negate"]) {
      std::int64_t iv = 0;
      if (neg.IsScalar() && detail::parse_int(neg.Scalar(), iv) && (iv == 0 || iv == 1)) {
        m.negate = iv == 1;
      } else if (neg.IsScalar() && (neg.Scalar() == "true" || neg.Scalar() == "false")) {
        m.negate = neg.Scalar() == "true";
      } else {
        field_error(yaml_path, neg, "negate", "expected 0, 1, true or false");
      }
    }
    const auto thresh = [&](const char* key, double& out) {
      if (const YAML::Node t = root[key]) {
        out = yaml_real(yaml_path, t, key);
        if (out < 0.0 || out > 1.0) field_error(yaml_path, t, key, "value " + t.Scalar() + " out of range [0, 1]");
      }
    };
    thresh("occupied_thresh", m.occupied_thresh);
    thresh("free_thresh", m.free_thresh);
    if (!(m.free_thresh < m.occupied_thresh)) {
      throw IoError(source_message(yaml_path, line_of(root["free_thresh"]),
                                   "free_thresh must be below occupied_thresh"));
    }
    if (const YAML::Node mode = root["mode"]) {
      const std::string s = mode.IsScalar() ? mode.Scalar() : "";
      if (s == "trinary") {
        m.mode = MapMode::kTrinary;
      } else if (s == "scale") {
        m.mode = MapMode::kScale;
      } else if (s == "raw") {
        m.mode = MapMode::kRaw;
      } else {
        field_error(yaml_path, mode, "mode", "expected trinary, scale or raw, got " + detail::quote(s));
      }
    }
  } catch (const YAML::Exception& e) {
    throw IoError(source_message(yaml_path, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg));
  }
  return m;
}

MapMetadata read_map_yaml(const std::string& yaml_path) {
  constexpr std::uintmax_t kMaxYamlBytes = 1u << 20;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(yaml_path, ec);
  if (!ec && size > kMaxYamlBytes) {
    throw IoError(source_message(yaml_path, 0, "map YAML larger than " + std::to_string(kMaxYamlBytes) + " bytes"));
  }
  return parse_map_yaml(slurp(yaml_path), yaml_path);
}

GrayImage parse_pgm(std::string_view b, const std::string& source, std::int64_t max_cells) {
  const auto fail = [&](const std::string& what) -> void { throw IoError(source_message(source, 0, what)); };
  if (b.size() >= 8 && static_cast<unsigned char>(b[0]) == 0x89 && b.substr(1, 3) == "PNG") {
    fail("PNG images are not supported; convert to PGM (e.g. 'convert map.png map.pgm')");
  }
  if (b.size() < 2 || b[0] != 'P' || (b[1] != '5' && b[1] != '2')) fail("not a PGM image (expected P5 or P2 header)");
  const bool binary = b[1] == '5';
  std::size_t pos = 2;
  // Header tokens, with '#' comments running to the end of the line.
  const auto next_uint = [&](const char* what, std::uint64_t limit) -> std::uint64_t {
    for (;;) {
      while (pos < b.size() && (detail::is_space(b[pos]) || b[pos] == '\n')) ++pos;
      if (pos < b.size() && b[pos] == '#') {
        while (pos < b.size() && b[pos] != '\n') ++pos;
        continue;
      }
      break;
    }
    if (pos >= b.size()) fail(std::string("truncated header: missing ") + what);
    std::uint64_t v = 0;
    std::size_t digits = 0;
    while (pos < b.size() && b[pos] >= '0' && b[pos] <= '9') {
      v = v * 10u + static_cast<std::uint64_t>(b[pos] - '0');
      ++pos;
      if (++digits > 12 || v > limit) fail(std::string(what) + " out of range (at most " + std::to_string(limit) + ")");
    }
    if (digits == 0) fail(std::string("bad header: expected ") + what);
    return v;
  };
  constexpr std::uint64_t kMaxSide = 1u << 20;
  const std::uint64_t w = next_uint("width", kMaxSide);
  const std::uint64_t h = next_uint("height", kMaxSide);
  const std::uint64_t maxval = next_uint("maxval", 65535);
  if (w == 0 || h == 0) fail("image has zero width or height");
  if (maxval == 0 || maxval > 255) {
    fail("maxval " + std::to_string(maxval) + " not supported (8-bit PGM only: 1..255)");
  }
  const std::uint64_t cells = w * h;
  if (max_cells <= 0 || cells > static_cast<std::uint64_t>(max_cells)) {
    fail("image " + std::to_string(w) + " x " + std::to_string(h) + " = " + std::to_string(cells) +
         " cells exceeds map.max_cells " + std::to_string(max_cells));
  }
  GrayImage img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  if (binary) {
    // Exactly one whitespace byte separates maxval from the raster.
    if (pos >= b.size() || !(detail::is_space(b[pos]) || b[pos] == '\n')) fail("bad header: no whitespace after maxval");
    ++pos;
    if (b.size() - pos < cells) {
      fail("truncated raster: " + std::to_string(b.size() - pos) + " of " + std::to_string(cells) + " bytes");
    }
    img.pixels.assign(reinterpret_cast<const std::uint8_t*>(b.data() + pos),
                      reinterpret_cast<const std::uint8_t*>(b.data() + pos) + cells);
  } else {
    img.pixels.resize(static_cast<std::size_t>(cells));
    for (std::uint64_t i = 0; i < cells; ++i) {
      while (pos < b.size() && (detail::is_space(b[pos]) || b[pos] == '\n')) ++pos;
      if (pos < b.size() && b[pos] == '#') {  // comments are tolerated in P2 bodies
        while (pos < b.size() && b[pos] != '\n') ++pos;
        --i;
        continue;
      }
      if (pos >= b.size()) fail("truncated raster: " + std::to_string(i) + " of " + std::to_string(cells) + " values");
      std::uint64_t v = 0;
      std::size_t digits = 0;
      while (pos < b.size() && b[pos] >= '0' && b[pos] <= '9') {
        v = v * 10u + static_cast<std::uint64_t>(b[pos] - '0');
        ++pos;
        if (++digits > 5) break;
      }
      if (digits == 0 || v > maxval) {
        fail("bad pixel value at index " + std::to_string(i) + " (expected 0.." + std::to_string(maxval) + ")");
      }
      img.pixels[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v);
    }
  }
  if (maxval != 255) {
    for (auto& p : img.pixels) {
      p = static_cast<std::uint8_t>(std::min<std::uint64_t>(255u, (p * 255u + maxval / 2u) / maxval));
    }
  }
  return img;
}

GrayImage read_pgm(const std::string& path, std::int64_t max_cells) {
  // Refuse files that cannot hold an acceptable image before reading them:
  // an ASCII PGM needs at most ~4 bytes per pixel, plus a header.
  constexpr std::uintmax_t kHeaderSlack = 1u << 16;
  constexpr std::uintmax_t kMaxBytesPerPixel = 8;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  const std::uintmax_t limit = static_cast<std::uintmax_t>(std::max<std::int64_t>(max_cells, 0)) * kMaxBytesPerPixel + kHeaderSlack;
  if (!ec && size > limit) {
    throw IoError(source_message(path, 0, "file of " + std::to_string(size) + " bytes is too large for map.max_cells " +
                                              std::to_string(max_cells)));
  }
  return parse_pgm(slurp(path), path, max_cells);
}

std::array<std::int8_t, 256> pixel_lut(const MapMetadata& meta) {
  // A 256-entry table: every pixel value maps to one cell value.
  std::array<std::int8_t, 256> lut{};
  for (int v0 = 0; v0 < 256; ++v0) {
    const int v = meta.negate ? 255 - v0 : v0;
    std::int8_t cell = OccupancyGrid::kUnknown;
    if (meta.mode == MapMode::kRaw) {
      cell = v <= 100 ? static_cast<std::int8_t>(v) : OccupancyGrid::kUnknown;
    } else {
      const double p = (255.0 - static_cast<double>(v)) / 255.0;
      if (p > meta.occupied_thresh) {
        cell = OccupancyGrid::kOccupied;
      } else if (p < meta.free_thresh) {
        cell = OccupancyGrid::kFree;
      } else if (meta.mode == MapMode::kScale) {
        const double ratio = (p - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
        cell = static_cast<std::int8_t>(1.0 + 98.0 * ratio);
      }
    }
    lut[static_cast<std::size_t>(v0)] = cell;
  }
  return lut;
}

PgmRowReader::PgmRowReader(const std::string& path, Observer observer)
    : path_(path), observer_(std::move(observer)), buf_(std::size_t{1} << 20) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail("cannot open: is a directory");
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) fail(std::string("cannot open: ") + std::strerror(errno));
  if (peek() == 0x89) fail("PNG images are not supported; convert to PGM (e.g. 'convert map.png map.pgm')");
  const int p = get();
  const int kind = get();
  if (p != 'P' || (kind != '5' && kind != '2')) fail("not a PGM image (expected P5 or P2 header)");
  binary_ = kind == '5';
  constexpr std::uint64_t kMaxSide = 1u << 20;
  width_ = static_cast<int>(header_uint("width", kMaxSide));
  height_ = static_cast<int>(header_uint("height", kMaxSide));
  const std::uint64_t maxval = header_uint("maxval", 65535);
  if (width_ == 0 || height_ == 0) fail("image has zero width or height");
  if (maxval == 0 || maxval > 255) fail("maxval " + std::to_string(maxval) + " not supported (8-bit PGM only: 1..255)");
  maxval_ = static_cast<int>(maxval);
  if (binary_) {
    const int c = get();
    if (!(c >= 0 && (detail::is_space(static_cast<char>(c)) || c == '\n'))) fail("bad header: no whitespace after maxval");
  }
}

PgmRowReader::~PgmRowReader() {
  if (file_ != nullptr) std::fclose(file_);
}

void PgmRowReader::fail(const std::string& what) const { throw IoError(source_message(path_, 0, what)); }

bool PgmRowReader::fill() {
  if (file_ == nullptr) return false;
  len_ = std::fread(buf_.data(), 1, buf_.size(), file_);
  pos_ = 0;
  if (len_ == 0 && std::ferror(file_) != 0) fail("read error");
  if (len_ > 0 && observer_) observer_(std::span<const std::uint8_t>(buf_.data(), len_));
  return len_ > 0;
}

int PgmRowReader::peek() {
  if (pos_ >= len_ && !fill()) return -1;
  return buf_[pos_];
}

int PgmRowReader::get() {
  const int c = peek();
  if (c >= 0) ++pos_;
  return c;
}

std::uint64_t PgmRowReader::header_uint(const char* what, std::uint64_t limit) {
  for (;;) {
    int c = peek();
    while (c >= 0 && (detail::is_space(static_cast<char>(c)) || c == '\n')) {
      ++pos_;
      c = peek();
    }
    if (c == '#') {
      while (c >= 0 && c != '\n') {
        ++pos_;
        c = peek();
      }
      continue;
    }
    break;
  }
  if (peek() < 0) fail(std::string(binary_ || rows_read_ == 0 ? "truncated header: missing " : "truncated raster: missing ") + what);
  std::uint64_t v = 0;
  std::size_t digits = 0;
  for (int c = peek(); c >= '0' && c <= '9'; c = peek()) {
    v = v * 10u + static_cast<std::uint64_t>(c - '0');
    ++pos_;
    if (++digits > 12 || v > limit) fail(std::string(what) + " out of range (at most " + std::to_string(limit) + ")");
  }
  if (digits == 0) fail(std::string("bad header: expected ") + what);
  return v;
}

void PgmRowReader::read_row(std::span<std::uint8_t> out) {
  if (out.size() != static_cast<std::size_t>(width_)) fail("read_row: buffer is not one row wide");
  if (rows_read_ >= height_) fail("read past the last row");
  if (binary_) {
    std::size_t got = 0;
    while (got < out.size()) {
      if (pos_ >= len_ && !fill()) {
        fail("truncated raster: row " + std::to_string(rows_read_) + " of " + std::to_string(height_) + " ends after " +
             std::to_string(got) + " of " + std::to_string(width_) + " bytes");
      }
      const std::size_t n = std::min(out.size() - got, len_ - pos_);
      std::memcpy(out.data() + got, buf_.data() + pos_, n);
      pos_ += n;
      got += n;
    }
  } else {
    for (auto& px : out) {
      const std::uint64_t v = header_uint("pixel value", 99999);
      if (v > static_cast<std::uint64_t>(maxval_)) fail("bad pixel value in row " + std::to_string(rows_read_));
      px = static_cast<std::uint8_t>(v);
    }
  }
  if (maxval_ != 255) {
    const auto m = static_cast<unsigned>(maxval_);
    for (auto& px : out) px = static_cast<std::uint8_t>(std::min(255u, (px * 255u + m / 2u) / m));
  }
  ++rows_read_;
}

void PgmRowReader::finish() {
  pos_ = len_;
  while (fill()) pos_ = len_;
}

OccupancyGrid image_to_grid(const GrayImage& image, const MapMetadata& meta) {
  const std::array<std::int8_t, 256> lut = pixel_lut(meta);
  OccupancyGrid grid(image.width, image.height, meta.resolution_m,
                     Pose2{meta.origin[0], meta.origin[1], meta.origin[2]});
  auto& data = grid.data();
  const auto w = static_cast<std::size_t>(image.width);
  const auto h = static_cast<std::size_t>(image.height);
  for (std::size_t r = 0; r < h; ++r) {
    const std::uint8_t* src = image.pixels.data() + (h - 1 - r) * w;  // image top row -> grid last row
    std::int8_t* dst = data.data() + r * w;
    for (std::size_t c = 0; c < w; ++c) dst[c] = lut[src[c]];
  }
  return grid;
}

LoadedMap load_map_with_metadata(const std::string& yaml_path, std::int64_t max_cells) {
  LoadedMap out;
  out.meta = read_map_yaml(yaml_path);
  const GrayImage img = read_pgm(out.meta.image_path, max_cells);
  out.grid = image_to_grid(img, out.meta);
  return out;
}

OccupancyGrid load_map(const std::string& yaml_path, std::int64_t max_cells) {
  return load_map_with_metadata(yaml_path, max_cells).grid;
}

OccupancyGrid load_map(const MapParams& params) { return load_map(params.yaml, params.max_cells); }

void write_map(const OccupancyGrid& grid, const std::string& dir, const std::string& basename) {
  if (grid.width() <= 0 || grid.height() <= 0) throw IoError(dir + "/" + basename + ": cannot write an empty map");
  const bool safe_name = !basename.empty() && basename.size() <= 200 &&
                         basename.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") ==
                             std::string::npos;
  if (!safe_name) throw IoError("write_map: basename '" + basename + "' must be 1..200 characters of [A-Za-z0-9_.-]");
  const std::filesystem::path d(dir);
  const std::string pgm_name = basename + ".pgm";
  const std::string pgm_path = (d / pgm_name).string();
  const std::string yaml_path = (d / (basename + ".yaml")).string();

  const auto w = static_cast<std::size_t>(grid.width());
  const auto h = static_cast<std::size_t>(grid.height());
  std::string bytes = "P5\n# agriloc map, " + detail::shortest(grid.resolution()) + " m/cell\n" +
                      std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  const std::size_t header = bytes.size();
  bytes.resize(header + w * h);
  const auto& data = grid.data();
  for (std::size_t r = 0; r < h; ++r) {
    const std::int8_t* src = data.data() + (h - 1 - r) * w;
    char* dst = bytes.data() + header + r * w;
    for (std::size_t c = 0; c < w; ++c) {
      const int v = src[c];
      const unsigned char px = v >= 65 ? 0 : (v >= 0 && v <= 25 ? 254 : 205);
      dst[c] = static_cast<char>(px);
    }
  }
  const auto write_file = [](const std::string& path, const std::string& content) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) throw IoError(source_message(path, 0, std::string("cannot create: ") + std::strerror(errno)));
    const bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size();
    const bool closed = std::fclose(f) == 0;
    if (!ok || !closed) throw IoError(source_message(path, 0, "write failed"));
  };
  write_file(pgm_path, bytes);
  const std::string yaml = "image: " + pgm_name + "\nresolution: " + detail::shortest(grid.resolution()) +
                           "\norigin: [" + detail::shortest(grid.origin().x) + ", " +
                           detail::shortest(grid.origin().y) + ", " + detail::shortest(grid.origin().yaw) +
                           "]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";
  write_file(yaml_path, yaml);
}

}  // namespace agriloc::io
