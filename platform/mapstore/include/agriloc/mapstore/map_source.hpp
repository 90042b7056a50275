#pragma once
// Where a map comes from: a map_server YAML or a compiled .agrimap.
//
// A path is a compiled map when it ends in ".agrimap" (anything else is read
// as a map_server YAML). A YAML's compiled form lives in a cache:
// "<yaml without extension>.agrimap" next to it when that folder is writable,
// else $XDG_CACHE_HOME/agriloc/ (or ~/.cache/agriloc/) under a name derived
// from the YAML's absolute path. The cache is reused while its source hash
// (YAML + image bytes) and distance cap match, and recompiled otherwise.
//
// Start-up only: throws io::IoError with one line naming the file.

#include <cstdint>
#include <string>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/mapstore/map_compiler.hpp"

namespace agriloc::mapstore {

[[nodiscard]] bool is_compiled_map_path(const std::string& path) noexcept;

/// The cache file a YAML compiles into (see above; the folder is created).
[[nodiscard]] std::string cache_path_for(const std::string& yaml_path);

struct ResolvedMap {
  std::string agrimap;      ///< the compiled map to open
  bool compiled{false};     ///< compiled by this call (cache missing or stale)
  bool from_cache{false};   ///< the source was a YAML
};
/// An .agrimap path as is; a YAML through the cache, compiled when needed.
[[nodiscard]] ResolvedMap resolve_compiled_map(const std::string& path, const CompileOptions& options);

/// The occupancy grid of a map file (YAML: io::load_map, unchanged; .agrimap:
/// every tile decoded). Refuses more than max_cells cells, naming the file.
[[nodiscard]] OccupancyGrid load_occupancy(const std::string& path, std::int64_t max_cells);

}  // namespace agriloc::mapstore
