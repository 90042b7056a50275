#pragma once
// Map and log-reading parameters. Owner: platform/io. Keep visit() in sync.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::io {

/// log.flaser_angles: the FLASER beam angle convention (see carmen.hpp).
enum class FlaserAngles : std::uint8_t { kGmapping = 0, kCarmen = 1 };
constexpr std::array<std::string_view, 2> enum_names(FlaserAngles) { return {"gmapping", "carmen"}; }

struct MapParams {
  std::string yaml{"/etc/agriloc/map.yaml"};  ///< map_server YAML, or a compiled .agrimap
  std::int64_t max_cells{100'000'000};        ///< refuse larger images

  void visit(ParamVisitor& v) {
    v.text("yaml", yaml, "map_server map YAML file");
    v.integer("max_cells", max_cells, 1, 2'000'000'000, "largest map accepted [cells]");
  }
};

struct LogParams {
  /// FLASER beam angles: "gmapping" (-0.5*res*n + i*res) or "carmen" (-90 deg + i*res).
  FlaserAngles flaser_angles{FlaserAngles::kGmapping};
  /// FLASER lines carry no maximum range; readings at or beyond this are "no
  /// return" (+inf). SICK LMS units report 81.91 m when nothing is hit.
  double flaser_max_range_m{80.0};

  void visit(ParamVisitor& v) {
    v.choice("flaser_angles", flaser_angles, "FLASER beam angle convention");
    v.real("flaser_max_range_m", flaser_max_range_m, 0.1, 1000.0,
           "FLASER readings at or beyond this are no-return (+inf) [m]");
  }
};

}  // namespace agriloc::io
