#pragma once
// 2D NDT scan-to-map registration parameters. Defaults are the paper's (§III.E)
// where it gives them (resolution 2.0 m, step size 0.1, transformation epsilon
// 0.01, fitness threshold 2.0); the rest were chosen by measurement on the
// simulated plantation and the MIT CSAIL log (README, section "ndt").
// Owner: estimator/ndt (issue 4). Keep visit() in sync with the fields.

#include <array>
#include <cstdint>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::ndt {

/// ndt.map_points: which map points the NDT cells are built from (NdtParams::map_points).
enum class MapPoints : std::uint8_t { kEdges = 0, kSurface = 1, kOccupied = 2, kAuto = 3 };
constexpr std::array<std::string_view, 4> enum_names(MapPoints) { return {"edges", "surface", "occupied", "auto"}; }

struct NdtParams {
  // --- NDT map (built once at start-up) -----------------------------------
  /// Cell size of the coarsest level (the paper's "NDT resolution"). Level k
  /// has cells of resolution_m / 2^k; registration runs coarse to fine.
  double resolution_m{2.0};
  /// Number of resolution levels (1 = the paper's single grid).
  std::int64_t levels{3};
  /// Overlapping grids per level: 1, 2 (second offset by half a cell in x and
  /// y) or 4 (offsets (0,0), (h,0), (0,h), (h,h), Biber & Strasser 2003).
  std::int64_t overlap_grids{4};
  /// Cells with fewer occupied map cells than this are left out.
  std::int64_t min_points_per_cell{3};
  /// Covariance regularisation: every eigenvalue is raised to at least
  /// eigen_ratio_min * largest eigenvalue and to at least min_std_m^2.
  double eigen_ratio_min{0.01};
  double min_std_m{0.02};
  /// Which map points the cells are built from:
  ///   "edges"    midpoints of the edges between occupied and free cells: where
  ///              the surface is in a map rasterised from surveyed geometry
  ///              (a cell is occupied iff its centre is inside an obstacle, as
  ///              `agriloc sim` and CAD exports do);
  ///   "surface"  centres of occupied cells with a free 4-neighbour: where the
  ///              surface is on average in a SLAM-built map (cells holding beam
  ///              end points, e.g. gmapping, slam_toolbox);
  ///   "occupied" centres of all occupied cells (PCL-style map cloud);
  ///   "auto"     (default) read as "edges" until the Localizer has measured
  ///              where the scans end relative to the occupied cells
  ///              (SurfaceProbe, over the first accepted filter updates), then
  ///              "surface" if they end inside the cells (a SLAM-built map),
  ///              else "edges" (a map rasterised from geometry). The grid alone
  ///              cannot tell how it was drawn; the scans can.
  /// "edges" and "surface" only use free cells a beam can reach: those of the
  /// regions of non-occupied cells holding at least kReachableShare of the
  /// largest region's free cells (an obstacle drawn as a ring around a free
  /// interior has no inner surface).
  MapPoints map_points{MapPoints::kAuto};
  /// Magnusson's outlier ratio for the Gaussian + uniform mixture (d1, d2).
  double outlier_ratio{0.55};

  // --- registration ----------------------------------------------------------
  double step_size{0.1};                 ///< maximum Newton step [m / rad]
  double transformation_epsilon{0.01};   ///< convergence on the step norm [m / rad]
  double fitness_score_threshold{2.0};   ///< accept when fitness score below this [m^2]
  std::int64_t max_iterations{10};       ///< Newton iteration cap per level
  std::int64_t max_backtracks{4};        ///< line-search halvings per iteration
  std::int64_t max_points{500};          ///< scan points used per registration
  double min_range_m{0.3};               ///< scan points closer than this are dropped
  double max_range_m{30.0};              ///< scan points farther than this are dropped
  /// Consecutive kept points are at least this far apart (even spatial
  /// subsampling; near objects otherwise dominate the score). 0 = keep all.
  double min_point_spacing_m{0.1};
  /// Directions whose (scaled) Hessian eigenvalue is below this fraction of the
  /// largest are degenerate: the solver does not move along them.
  double degenerate_eigen_ratio{0.01};
  /// Distance cap of the fitness score (PCL's getFitnessScore max range) [m].
  double fitness_max_distance_m{2.0};
  /// Covariance reported = covariance_scale * (regularised Hessian)^-1.
  double covariance_scale{1.0};

  void visit(ParamVisitor& v) {
    v.real("resolution_m", resolution_m, 0.1, 20.0, "NDT cell size of the coarsest level [m]");
    v.integer("levels", levels, 1, 4, "resolution levels, each half the cell size of the previous");
    v.integer("overlap_grids", overlap_grids, 1, 4, "overlapping grids per level (1, 2 or 4)");
    v.integer("min_points_per_cell", min_points_per_cell, 2, 100000,
              "occupied map cells needed for an NDT cell");
    v.real("eigen_ratio_min", eigen_ratio_min, 0.0, 1.0,
           "covariance eigenvalue floor relative to the largest");
    v.real("min_std_m", min_std_m, 1e-4, 10.0, "covariance standard-deviation floor [m]");
    v.choice("map_points", map_points,
             "map points of the NDT cells: occupied/free edges, surface cells, all occupied cells, or auto (measured from the scans)");
    v.real("outlier_ratio", outlier_ratio, 0.0, 0.99, "uniform outlier fraction of the score mixture");
    v.real("step_size", step_size, 1e-4, 10.0, "maximum step per Newton iteration [m, rad]");
    v.real("transformation_epsilon", transformation_epsilon, 1e-9, 1.0,
           "stop when the step is smaller than this");
    v.real("fitness_score_threshold", fitness_score_threshold, 0.0, 1000.0,
           "accept the registration when the fitness score is below this [m^2]");
    v.integer("max_iterations", max_iterations, 1, 1000, "Newton iteration cap per level");
    v.integer("max_backtracks", max_backtracks, 0, 30, "line-search halvings per iteration");
    v.integer("max_points", max_points, 10, 1081, "scan points used per registration");
    v.real("min_range_m", min_range_m, 0.0, 100.0, "minimum range of a used scan point [m]");
    v.real("max_range_m", max_range_m, 0.1, 200.0, "maximum range of a used scan point [m]");
    v.real("min_point_spacing_m", min_point_spacing_m, 0.0, 10.0,
           "minimum distance between consecutive used points [m]");
    v.real("degenerate_eigen_ratio", degenerate_eigen_ratio, 0.0, 1.0,
           "Hessian eigenvalue ratio below which a direction is not updated");
    v.real("fitness_max_distance_m", fitness_max_distance_m, 0.05, 2.5,
           "distance cap of the fitness score [m]");
    v.real("covariance_scale", covariance_scale, 1e-6, 1e6, "scale of the Hessian covariance");
    v.rule(overlap_grids == 1 || overlap_grids == 2 || overlap_grids == 4, {"overlap_grids"},
           "overlap_grids must be 1, 2 or 4");
  }
};

}  // namespace agriloc::ndt
