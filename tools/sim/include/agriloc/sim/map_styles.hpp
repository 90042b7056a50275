#pragma once
// Maps made the way users make them (MapStyle): drawn from a survey of the
// trunks, or built by a simulated SLAM mapping drive.
//
// Survey styles draw every surveyed circle (centre c, radius r; a cell's
// distance d is from its centre to c) into a grid that is free elsewhere:
//   kDisk       occupied where d <= r (rasterize())
//   kThinRing   occupied where |d - r| <= resolution / 2, inside free
//   kThickRing  occupied where r - 0.12 <= d <= r, inside (d < r - 0.12) unknown
//   kOuterBand  occupied where r <= d <= r + 0.06, inside (d < r) unknown
// Occupied wins over unknown where drawings touch.
//
// kSlam: the robot drives every lane once (plan_coverage_route) in the
// mapping season's field (World::mapped_field: the palms before felling and
// replanting, the undergrowth of then, the same terrain, so the tilted scan
// plane strikes the ground as it does now). Scans at
// FieldOptions::slam_scan_rate_hz, every other beam, with the laser noise of
// the run, are inserted at the SLAM pose: the true 2D laser pose plus an
// Ornstein-Uhlenbeck error (slam_xy_sd_m per axis, slam_yaw_sd_deg, time
// constant slam_error_tau_s). Insertion: log-odds, +0.847 (p = 0.7) at the
// end cell, -0.405 (p = 0.4) on every cell the beam crosses before it,
// clamped to [-5, 5]; no-return beams are not inserted. Thresholds as
// map_server's trinary mode: p >= 0.65 occupied, p <= 0.196 free, otherwise
// (and never crossed) unknown. Deterministic per seed.

#include <cstdint>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/sim/sim_options.hpp"
#include "agriloc/sim/world.hpp"

namespace agriloc::sim {

inline constexpr double kThickRingM = 0.12;
inline constexpr double kOuterBandM = 0.06;
inline constexpr double kSlamLogOddsHit = 0.8472978603872037;    // log(0.7 / 0.3)
inline constexpr double kSlamLogOddsMiss = -0.4054651081081644;  // log(0.4 / 0.6)
inline constexpr double kSlamLogOddsClamp = 5.0;
inline constexpr double kMapOccupiedThresh = 0.65;
inline constexpr double kMapFreeThresh = 0.196;

/// Draw survey circles in a survey style (kDisk, kThinRing, kThickRing, kOuterBand).
[[nodiscard]] OccupancyGrid draw_survey_map(const std::vector<Trunk>& trunks, double width_m, double height_m,
                                            double resolution_m, MapStyle style);

struct SlamMapStats {
  double duration_s{0.0};
  double distance_m{0.0};
  std::int64_t scans{0};
  double xy_error_rms_m{0.0};   ///< of the SLAM pose error over the drive
  double yaw_error_rms_rad{0.0};
};

/// The SLAM-built map of `world` (see above).
[[nodiscard]] OccupancyGrid build_slam_map(const SimOptions& options, const World& world, SlamMapStats* stats);

/// The map of `world` in `style` (what simulate() stores in SimRun::map when
/// options.map_style == style); `stats` is filled for kSlam.
[[nodiscard]] OccupancyGrid make_map(const SimOptions& options, const World& world, MapStyle style,
                                     SlamMapStats* stats);

/// Threshold a log-odds grid like map_server (cells never updated stay unknown).
[[nodiscard]] std::int8_t threshold_log_odds(float log_odds, bool seen) noexcept;

}  // namespace agriloc::sim
