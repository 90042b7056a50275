#pragma once
// The NDT map: the occupancy grid summarised as normal distributions.
//
// Built once at start-up from an OccupancyGrid's surface points
// (NdtParams::map_points: occupied/free edge midpoints, surface cell centres
// or all occupied cell centres). Cells with a value >= 65 (map_server's
// occupied_thresh 0.65) are occupied. It holds:
//   * `levels` resolution levels, cell size resolution_m / 2^k (coarse to fine);
//   * per level `overlap_grids` axis-aligned grids offset by half a cell, so
//     every map point falls into one cell of each grid and the summed score is
//     smooth across cell borders (Biber & Strasser 2003);
//   * per cell: mean [m] and the inverse of the regularised covariance [1/m^2]
//     (eigenvalues floored at eigen_ratio_min * largest and at min_std_m^2);
//   * a distance field (one byte per occupancy cell, centimetres to the nearest
//     occupied cell centre, saturated at 2.55 m) for the fitness score.
//
// Memory: each grid stores a dense int32 index (nx * ny, sized from the map's
// world bounding box) into one shared contiguous array of non-empty cells
// (64 bytes each); the distance field is the size of the occupancy grid in
// bytes (for cells >= 1 cm it is built in place, with no float image of the
// grid as a temporary, so the start-up peak is the same). For a 1 km x 1 km estate at 0.05 m (occupancy 400 MB itself) with the
// defaults (2.0/1.0/0.5 m, 4 grids): index 4 * (0.25 + 1 + 4) M * 4 B = 84 MB,
// distance field 400 MB, cells O(occupied area). For the paper's 126.75 m x
// 100 m map: 0.9 MB of index, 5.1 MB of distance field.
//
// Thread rules: immutable after construction; any number of threads may read.

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/ndt/ndt_params.hpp"

namespace agriloc::ndt {

inline constexpr int kMaxLevels = 4;
inline constexpr int kMaxOverlapGrids = 4;
/// A region of non-occupied cells whose free cells are fewer than this share
/// of the largest region's is not reachable by a beam (NdtParams::map_points).
inline constexpr double kReachableShare = 0.01;

/// One normal distribution: mean, inverse covariance (symmetric 2x2) and the
/// "geometric" information used for observability: for an elongated cell
/// (largest / smallest eigenvalue >= kElongatedRatio) only the normal part
/// n n^T / lambda_min (a point on a line constrains only its normal
/// direction), else the full inverse covariance.
struct NdtCell {
  double mean_x_m{0.0};
  double mean_y_m{0.0};
  double inv_xx{0.0};
  double inv_xy{0.0};
  double inv_yy{0.0};
  double geo_xx{0.0};
  double geo_xy{0.0};
  double geo_yy{0.0};
};
inline constexpr double kElongatedRatio = 4.0;

/// One axis-aligned grid of NDT cells (world frame).
struct NdtGrid {
  double origin_x_m{0.0};  ///< world x of the corner of cell (0, 0)
  double origin_y_m{0.0};
  double inv_resolution{1.0};  ///< 1 / cell size [1/m]
  int nx{0};
  int ny{0};
  const std::int32_t* index{nullptr};  ///< nx*ny entries, -1 = empty, else into cells()

  /// Cell holding world point (x, y), or nullptr.
  [[nodiscard]] const NdtCell* lookup(double x_m, double y_m, const NdtCell* cells) const noexcept {
    const double gx = (x_m - origin_x_m) * inv_resolution;
    const double gy = (y_m - origin_y_m) * inv_resolution;
    // Bounds in floating point (also rejects NaN and values beyond int range).
    if (!(gx >= 0.0 && gx < static_cast<double>(nx)) || !(gy >= 0.0 && gy < static_cast<double>(ny))) {
      return nullptr;
    }
    const int ix = static_cast<int>(gx);
    const int iy = static_cast<int>(gy);
    const std::int32_t c = index[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) +
                                 static_cast<std::size_t>(ix)];
    return c < 0 ? nullptr : cells + c;
  }
};

/// Score-mixture constants of one level (Magnusson 2009, eq. 6.8).
struct LevelConstants {
  double resolution_m{0.0};
  double d1{0.0};  ///< negative
  double d2{0.0};  ///< positive
};

/// Bounding box of the map points [m, world frame].
struct PointBounds {
  double min_x{std::numeric_limits<double>::infinity()};
  double min_y{std::numeric_limits<double>::infinity()};
  double max_x{-std::numeric_limits<double>::infinity()};
  double max_y{-std::numeric_limits<double>::infinity()};
};

class NdtMap {
 public:
  /// Builds the map. Throws std::invalid_argument (start-up only) if the grid
  /// is empty, the parameters are inconsistent or no cell has enough points.
  NdtMap(const OccupancyGrid& grid, const NdtParams& params);

  NdtMap(const NdtMap&) = delete;
  NdtMap& operator=(const NdtMap&) = delete;
  NdtMap(NdtMap&&) = default;
  NdtMap& operator=(NdtMap&&) = default;

  [[nodiscard]] int levels() const noexcept { return levels_; }
  [[nodiscard]] int grids_per_level() const noexcept { return grids_per_level_; }
  [[nodiscard]] const NdtGrid& grid(int level, int k) const noexcept {
    return grids_[static_cast<std::size_t>(level * grids_per_level_ + k)];
  }
  [[nodiscard]] const LevelConstants& constants(int level) const noexcept {
    return constants_[static_cast<std::size_t>(level)];
  }
  [[nodiscard]] const NdtCell* cells() const noexcept { return cells_.data(); }
  [[nodiscard]] std::size_t cell_count() const noexcept { return cells_.size(); }
  /// Non-empty cells of one level (summed over its overlapping grids).
  [[nodiscard]] std::size_t cell_count(int level) const noexcept {
    return level_cells_[static_cast<std::size_t>(level)];
  }
  /// Map points (surface edge midpoints or occupied cell centres) the cells were built from.
  [[nodiscard]] std::size_t point_count() const noexcept { return point_count_; }
  /// Bytes held (index + cells + distance field).
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

  /// Distance [m] from world point p to the nearest occupied cell centre,
  /// saturated at kDistanceCapM (also outside the map).
  [[nodiscard]] double distance_m(Point2 p) const noexcept;
  static constexpr double kDistanceCapM = 2.55;

 private:
  /// Sizes the levels' grids over `bounds` and the shared index; returns each
  /// grid's first index entry.
  std::vector<std::size_t> lay_out_grids(const PointBounds& bounds, const NdtParams& params);
  /// Counts, numbers and fills the cells of every grid from the map points.
  void build_cells(const std::vector<Point2>& points, const std::vector<std::size_t>& index_begin,
                   const NdtParams& params);
  /// The distance field of the fitness score over the occupancy grid.
  void build_distance_field(const OccupancyGrid& grid);

  int levels_{0};
  int grids_per_level_{0};
  std::array<LevelConstants, kMaxLevels> constants_{};
  std::array<std::size_t, kMaxLevels> level_cells_{};
  std::vector<NdtGrid> grids_{};
  std::vector<std::int32_t> index_{};
  std::vector<NdtCell> cells_{};
  std::size_t point_count_{0};
  // distance field, in the occupancy grid's frame
  Pose2 grid_T_world_{};
  double grid_cos_{1.0};  ///< cos / sin of grid_T_world_.yaw
  double grid_sin_{0.0};
  double inv_map_resolution_{1.0};
  int df_width_{0};
  int df_height_{0};
  std::vector<std::uint8_t> distance_cm_{};
};

}  // namespace agriloc::ndt
