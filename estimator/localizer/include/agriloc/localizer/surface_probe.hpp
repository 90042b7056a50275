#pragma once
// Where a map's surfaces lie relative to its occupied cells, measured from
// scans at registered poses. The grid alone cannot tell: a map rasterised from
// surveyed geometry (a cell is occupied iff its centre is inside an obstacle)
// has the surface on the occupied/free edge, a SLAM-built map (cells holding
// beam end points) has it inside the first occupied cell, on average at its
// centre. For each beam the probe ray-casts from the laser to the entry of the
// first occupied cell and takes the residual measured range - entry distance;
// residuals within +-kWindowCells cells are averaged. A mean near 0 is the
// edge reading, near half a cell the centre reading.
//
// Holds one bit per map cell (start-up allocation). add_scan() is noexcept and
// allocation-free. Not thread-safe.

#include <cstdint>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::localizer {

class SurfaceProbe {
 public:
  static constexpr double kWindowCells = 2.0;  ///< residuals beyond this many cells are other objects
  static constexpr int kBeamStride = 4;        ///< every kBeamStride-th beam is cast
  static constexpr double kMaxRangeM = 20.0;

  explicit SurfaceProbe(const OccupancyGrid& map);

  /// Casts the beams of `scan` from `map_T_laser` and accumulates the residuals.
  void add_scan(const LaserScan& scan, const Pose2& map_T_laser) noexcept;
  /// Mean residual [m] (0 before any beam).
  [[nodiscard]] double mean_offset_m() const noexcept { return beams_ > 0 ? sum_m_ / static_cast<double>(beams_) : 0.0; }
  [[nodiscard]] std::int64_t beams() const noexcept { return beams_; }
  [[nodiscard]] double resolution_m() const noexcept { return resolution_m_; }

 private:
  [[nodiscard]] bool occupied(int c, int r) const noexcept;
  /// Distance [m] from grid-frame point (x, y) [cells] along unit (dx, dy) to
  /// the entry of the first occupied cell, or a negative value if none within max_cells.
  [[nodiscard]] double cast(double x, double y, double dx, double dy, double max_cells) const noexcept;

  int width_{0};
  int height_{0};
  double resolution_m_{0.05};
  Pose2 grid_T_world_{};
  std::vector<std::uint64_t> bits_;
  double sum_m_{0.0};
  std::int64_t beams_{0};
};

}  // namespace agriloc::localizer
