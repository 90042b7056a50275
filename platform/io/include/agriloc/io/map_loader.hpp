#pragma once
// ROS map_server maps: a YAML description plus an 8-bit greyscale image.
//
//   image: map.pgm            # relative to the YAML's folder, or absolute
//   resolution: 0.05          # [m / cell], > 0
//   origin: [x, y, yaw]       # [m, m, rad]: world pose of the image's lower-left pixel corner
//   negate: 0                 # 0/1 (or false/true)
//   occupied_thresh: 0.65     # in [0, 1]
//   free_thresh: 0.196        # in [0, 1], < occupied_thresh
//   mode: trinary             # trinary (default) | scale | raw
//
// Images: binary PGM (P5) and ASCII PGM (P2), maxval 1..255 (values are
// rescaled to 0..255 when maxval < 255). PNG is not supported (no extra
// dependency); convert with `convert map.png map.pgm`.
//
// Pixel interpretation, as ROS map_server (image_loader.cpp):
//   v = pixel value (255 - v if negate)
//   trinary/scale: p = (255 - v) / 255;  p > occupied_thresh -> 100,
//                  p < free_thresh -> 0, otherwise -1 (trinary) or
//                  int(1 + 98 * (p - free) / (occupied - free)) (scale)
//   raw:           v itself if 0 <= v <= 100, otherwise -1 (nav2 map_io rule;
//                  ROS 1 would wrap v > 127 into negative int8 values)
//
// Geometry: image row 0 is the TOP of the map; OccupancyGrid row 0 is the
// bottom (at the origin), so rows are flipped. Cell (col, row) has its centre
// at origin * ((col + 0.5) * res, (row + 0.5) * res) (see occupancy_grid.hpp).
//
// Errors (missing file, bad YAML field, corrupt or truncated image, more than
// MapParams::max_cells cells) throw IoError naming the file and, for the
// YAML, the line. Nothing here is real-time: call at start-up.

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/io/io_error.hpp"
#include "agriloc/io/io_params.hpp"

namespace agriloc::io {

enum class MapMode : std::uint8_t { kTrinary, kScale, kRaw };

/// The parsed map YAML.
struct MapMetadata {
  std::string yaml_path;   ///< the YAML file as given
  std::string image_path;  ///< resolved image path (relative paths joined to the YAML's folder)
  double resolution_m{0.05};
  std::array<double, 3> origin{0.0, 0.0, 0.0};  ///< [x m, y m, yaw rad]
  bool negate{false};
  double occupied_thresh{0.65};
  double free_thresh{0.196};
  MapMode mode{MapMode::kTrinary};
};

/// An 8-bit greyscale image, row 0 at the top (file order).
struct GrayImage {
  int width{0};
  int height{0};
  std::vector<std::uint8_t> pixels;  ///< width * height, row-major
};

/// Parse a map YAML. Missing optional keys take the defaults above (the
/// required ones are image, resolution, origin); unknown keys are ignored, as
/// map_server does. IoError "FILE:LINE: key 'resolution': ..." on bad values.
[[nodiscard]] MapMetadata read_map_yaml(const std::string& yaml_path);
/// The same over text; `yaml_path` is used for messages and to resolve the image.
[[nodiscard]] MapMetadata parse_map_yaml(std::string_view text, const std::string& yaml_path);

/// Read a P5/P2 PGM file. IoError if it is corrupt, truncated, not 8-bit or
/// larger than `max_cells` pixels (checked from the header, before the raster
/// is allocated); files larger than 8 bytes per allowed cell + 64 KiB are
/// refused without being read.
[[nodiscard]] GrayImage read_pgm(const std::string& path, std::int64_t max_cells);
/// The same over bytes in memory; `source` names it in errors.
[[nodiscard]] GrayImage parse_pgm(std::string_view bytes, const std::string& source,
                                  std::int64_t max_cells);

/// The cell value of every pixel value under the map's thresholds, negate and mode.
[[nodiscard]] std::array<std::int8_t, 256> pixel_lut(const MapMetadata& meta);

/// Streams a PGM (P5 or P2) row by row in file order (row 0 = top) without
/// holding the image: memory is one read buffer. For maps larger than any
/// dense grid (the map compiler). Every byte of the file, header and any
/// trailing bytes included, is passed to `observer` (if set) in file order.
/// Throws IoError naming the file on a bad header or truncated raster.
class PgmRowReader {
 public:
  using Observer = std::function<void(std::span<const std::uint8_t>)>;
  explicit PgmRowReader(const std::string& path, Observer observer = {});
  ~PgmRowReader();
  PgmRowReader(const PgmRowReader&) = delete;
  PgmRowReader& operator=(const PgmRowReader&) = delete;

  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  /// The next row (width() pixels, rescaled to 0..255 when maxval < 255).
  void read_row(std::span<std::uint8_t> out);
  /// Reads (and observes) the rest of the file; call after the last row.
  void finish();

 private:
  bool fill();  ///< refills the buffer; false at end of file
  int peek();   ///< next byte or -1
  int get();
  [[noreturn]] void fail(const std::string& what) const;
  std::uint64_t header_uint(const char* what, std::uint64_t limit);

  std::string path_;
  Observer observer_;
  std::FILE* file_{nullptr};
  std::vector<std::uint8_t> buf_;
  std::size_t pos_{0};
  std::size_t len_{0};
  int width_{0};
  int height_{0};
  int maxval_{255};
  bool binary_{true};
  int rows_read_{0};
};

/// Interpret an image with the map's thresholds (rows flipped, see above).
[[nodiscard]] OccupancyGrid image_to_grid(const GrayImage& image, const MapMetadata& meta);

/// Load a map: YAML, then its image, then the grid.
[[nodiscard]] OccupancyGrid load_map(const std::string& yaml_path, std::int64_t max_cells);
/// Same, taking the path and the cell cap from the configuration.
[[nodiscard]] OccupancyGrid load_map(const MapParams& params);
/// Same, also returning the metadata.
struct LoadedMap {
  MapMetadata meta;
  OccupancyGrid grid;
};
[[nodiscard]] LoadedMap load_map_with_metadata(const std::string& yaml_path, std::int64_t max_cells);

/// Write `grid` as `dir/basename.yaml` + `dir/basename.pgm` (P5, trinary, like
/// map_saver: occupied (>= 65) -> 0, free (0..25) -> 254, anything else -> 205;
/// YAML: occupied_thresh 0.65, free_thresh 0.196, negate 0, mode trinary).
/// free_thresh is 0.196, not 0.25: 205 reads back as p = 50/255 = 0.19608, which
/// a 0.25 threshold would turn into free space. So the written map loads back
/// as the same trinary grid (values strictly between 25 and 65 become unknown).
/// `dir` must exist. IoError on any write failure.
void write_map(const OccupancyGrid& grid, const std::string& dir, const std::string& basename);

}  // namespace agriloc::io
