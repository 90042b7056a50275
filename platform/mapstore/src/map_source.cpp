#include "agriloc/mapstore/map_source.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "agriloc/io/map_loader.hpp"
#include "agriloc/mapstore/agrimap_file.hpp"

namespace agriloc::mapstore {
namespace fs = std::filesystem;

bool is_compiled_map_path(const std::string& path) noexcept {
  constexpr std::string_view kExt = ".agrimap";
  return path.size() >= kExt.size() && path.compare(path.size() - kExt.size(), kExt.size(), kExt) == 0;
}

std::string cache_path_for(const std::string& yaml_path) {
  const fs::path yaml(yaml_path);
  fs::path dir = yaml.parent_path().empty() ? fs::path(".") : yaml.parent_path();
  if (::access(dir.c_str(), W_OK) == 0) return (dir / (yaml.stem().string() + ".agrimap")).string();
  std::error_code ec;
  const fs::path abs = fs::absolute(yaml, ec);
  SourceHasher h;
  const std::string key = abs.string();
  h.update(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(key.data()), key.size()));
  fs::path cache;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x == '/') {
    cache = fs::path(x) / "agriloc";
  } else if (const char* home = std::getenv("HOME"); home != nullptr && *home == '/') {
    cache = fs::path(home) / ".cache" / "agriloc";
  } else {
    throw io::IoError(yaml_path + ": folder not writable and no XDG_CACHE_HOME or HOME for the compiled-map cache");
  }
  fs::create_directories(cache, ec);
  if (ec) throw io::IoError(cache.string() + ": cannot create the compiled-map cache: " + ec.message());
  char name[64];
  std::snprintf(name, sizeof name, "%016llx.agrimap", static_cast<unsigned long long>(h.digest()));
  return (cache / (yaml.stem().string() + "-" + name)).string();
}

ResolvedMap resolve_compiled_map(const std::string& path, const CompileOptions& options) {
  ResolvedMap r;
  if (is_compiled_map_path(path)) {
    r.agrimap = path;
    return r;
  }
  r.from_cache = true;
  r.agrimap = cache_path_for(path);
  std::error_code ec;
  if (fs::exists(r.agrimap, ec)) {
    try {
      const AgrimapFile cached(r.agrimap);
      const SourceId id = hash_map_source(path);
      cached.check_source(id.hash, id.bytes, path);
      if (cached.header().distance_cap_m == options.distance_cap_m) return r;
    } catch (const io::IoError&) {
      // stale, corrupt or of another version: recompile below
    }
  }
  (void)compile_map(path, r.agrimap, options);
  r.compiled = true;
  return r;
}

OccupancyGrid load_occupancy(const std::string& path, std::int64_t max_cells) {
  if (!is_compiled_map_path(path)) return io::load_map(path, max_cells);
  const AgrimapFile file(path);
  const Header& h = file.header();
  const auto cells = static_cast<std::uint64_t>(h.width) * h.height;
  if (max_cells <= 0 || cells > static_cast<std::uint64_t>(max_cells)) {
    throw io::IoError(path + ": map " + std::to_string(h.width) + " x " + std::to_string(h.height) + " = " +
                      std::to_string(cells) + " cells exceeds map.max_cells " + std::to_string(max_cells));
  }
  OccupancyGrid grid(static_cast<int>(h.width), static_cast<int>(h.height), h.resolution_m,
                     Pose2{h.origin_x_m, h.origin_y_m, h.origin_yaw_rad});
  std::vector<std::uint8_t> packed(std::max<std::uint32_t>(h.max_stored_bytes, 1));
  TileDecoder dec;
  std::vector<std::int8_t> occ(kTileCellCount);
  std::vector<std::uint16_t> keys(kTileCellCount);
  for (std::uint32_t ty = 0; ty < h.tiles_y; ++ty) {
    for (std::uint32_t tx = 0; tx < h.tiles_x; ++tx) {
      const std::size_t t = static_cast<std::size_t>(ty) * h.tiles_x + tx;
      const IndexEntry& e = file.entry(t);
      if (e.kind == TileKind::kUniform) {
        std::fill(occ.begin(), occ.end(), static_cast<std::int8_t>(e.uniform_value));
      } else if (const auto ok = file.read_tile(t, packed, dec, {occ, keys}); !ok) {
        throw io::IoError(path + ": tile " + std::to_string(tx) + "," + std::to_string(ty) + ": " +
                          to_string(ok.error()) + " (corrupt file)");
      }
      const int c0 = static_cast<int>(tx) * kTileCells;
      const int r0 = static_cast<int>(ty) * kTileCells;
      const int cw = std::min(kTileCells, grid.width() - c0);
      for (int j = 0; j < kTileCells && r0 + j < grid.height(); ++j) {
        std::copy_n(occ.data() + static_cast<std::size_t>(j) * kTileCells, cw,
                    grid.data().data() + grid.index(c0, r0 + j));
      }
    }
  }
  return grid;
}

}  // namespace agriloc::mapstore
