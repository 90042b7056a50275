#pragma once
// `agriloc map compile`: a map_server map (YAML + PGM) into a .agrimap
// (agrimap_format.hpp), streamed.
//
// The image is read row by row; memory is a band of one tile row
// (kTileCells grid rows) plus `border` rows on each side, full width, which
// is all the clamped distance transform needs: a distance up to the cap only
// sees occupied cells within `border` rows, so the band's transform is exact
// up to the cap. Two bands are in flight: one is read and transformed while
// a second thread compresses and writes the previous one. Peak memory grows
// with the width only, about 4.3 KB per cell of width (84 MiB for 20,280
// cells, 1 km at 0.05 m), whatever the height. The file is written to
// OUT.tmp and renamed, so a reader never sees a half-written map.
//
// Start-up / offline only: throws io::IoError naming the file on any failure.

#include <cstdint>
#include <string>

#include "agriloc/mapstore/agrimap_format.hpp"

namespace agriloc::mapstore {

struct CompileOptions {
  /// Distances are exact up to this [m]; must be >= the estimator's
  /// laser_likelihood_max_dist and the NDT fitness cap (2.55 m) to serve both.
  double distance_cap_m{2.55};
  int zstd_level{1};
  std::int64_t max_cells{std::int64_t{1} << 40};  ///< refuse larger images
};

struct CompileReport {
  Header header;
  std::uint32_t uniform_tiles{0};
  std::uint64_t image_cells{0};
};

/// The identity of a map source: hash of the YAML's bytes then the image's.
struct SourceId {
  std::uint64_t hash{0};
  std::uint64_t bytes{0};
};
[[nodiscard]] SourceId hash_map_source(const std::string& yaml_path);

CompileReport compile_map(const std::string& yaml_path, const std::string& out_path, const CompileOptions& options);

}  // namespace agriloc::mapstore
