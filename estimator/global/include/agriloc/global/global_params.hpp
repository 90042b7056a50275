#pragma once
// Parameters of the global search (GlobalMatcher, see global_matcher.hpp).
// Owner: estimator/global. Keep visit() in sync with the fields.

#include <cstdint>

#include "agriloc/core/params.hpp"

namespace agriloc::global {

/// Most candidates a search can return (max_candidates is clamped to it).
inline constexpr int kMaxCandidates = 64;

struct GlobalMatcherParams {
  double resolution_m{0.15};           ///< search grid cell (>= the map's) [m]
  double sigma_m{0.15};               ///< score kernel width [m]
  double max_range_m{25.0};           ///< scan points farther away are not used [m]
  double min_point_spacing_m{0.2};    ///< thinning of consecutive scan points [m]
  std::int64_t max_points{100};       ///< scan points used, at most
  std::int64_t max_candidates{32};    ///< distinct candidates kept (<= kMaxCandidates)
  double min_score{0.3};              ///< a candidate explains at least this (0..1)
  double candidate_ratio{0.8};        ///< ... and at least this fraction of the best score
  double separation_m{1.0};           ///< candidates closer than this ...
  double separation_rad{0.5};         ///< ... and within this yaw are the same one
  std::int64_t max_nodes{20000000};   ///< node budget of one search (bounded time)
  std::int64_t max_top_nodes{100000}; ///< top-level nodes of a whole-map search (sets the depth)

  void visit(ParamVisitor& v) {
    v.real("resolution_m", resolution_m, 0.01, 2.0, "search grid cell size (>= map resolution) [m]");
    v.real("sigma_m", sigma_m, 0.01, 5.0, "score kernel width [m]");
    v.real("max_range_m", max_range_m, 1.0, 200.0, "farthest scan point used [m]");
    v.real("min_point_spacing_m", min_point_spacing_m, 0.0, 10.0, "scan point thinning distance [m]");
    v.integer("max_points", max_points, 8, 1081, "scan points used per search");
    v.integer("max_candidates", max_candidates, 1, kMaxCandidates, "distinct candidates kept");
    v.real("min_score", min_score, 0.0, 1.0, "smallest candidate score (mean point score, 0..1)");
    v.real("candidate_ratio", candidate_ratio, 0.0, 1.0, "candidates score at least this fraction of the best");
    v.real("separation_m", separation_m, 0.0, 100.0, "candidates closer than this are one [m]");
    v.real("separation_rad", separation_rad, 0.0, 3.1416, "... and within this yaw [rad]");
    v.integer("max_nodes", max_nodes, 1000, 2000000000, "node budget of one search (bounded time)");
    v.integer("max_top_nodes", max_top_nodes, 1000, 100000000, "top-level nodes of a whole-map search");
  }
};

}  // namespace agriloc::global
