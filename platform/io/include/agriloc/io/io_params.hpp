#pragma once
// Map and log-reading parameters. Owner: platform/io (issue 2). Keep visit() in sync.

#include <cstdint>
#include <string>

#include "agriloc/core/params.hpp"

namespace agriloc::io {

struct MapParams {
  std::string yaml{"/etc/agriloc/map.yaml"};  ///< map_server YAML
  std::int64_t max_cells{100'000'000};        ///< refuse larger images

  void visit(ParamVisitor& v) {
    v.text("yaml", yaml, "map_server map YAML file");
    v.integer("max_cells", max_cells, 1, 2'000'000'000, "largest map accepted [cells]");
  }
};

struct LogParams {
  /// FLASER beam angles: "gmapping" (-0.5*res*n + i*res) or "carmen" (-90 deg + i*res).
  std::string flaser_angles{"gmapping"};

  void visit(ParamVisitor& v) {
    v.choice("flaser_angles", flaser_angles, {"gmapping", "carmen"}, "FLASER beam angle convention");
  }
};

}  // namespace agriloc::io
