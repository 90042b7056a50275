#pragma once
// Options of the plantation simulator (`agriloc sim`, issue 2; scenarios, issue 9).
//
// Plain structs with defaults; `validate()` throws std::invalid_argument with a
// message naming the field and its allowed range. Every random choice is drawn
// from `seed`, so the same options give the same bytes.

#include <cstdint>
#include <string>

#include "agriloc/can/can_params.hpp"
#include "agriloc/core/laser_params.hpp"

namespace agriloc::sim {

/// The plantation geometry (defaults: the paper's 126.75 m x 100 m field,
/// 2535 x 2014 cells at 0.05 m, 1.5 m trunks, triangular 9 m planting).
struct PlantationOptions {
  double width_m{126.75};          ///< map/world extent along x [m]
  double height_m{100.7};          ///< map/world extent along y [m] (2014 cells)
  double resolution_m{0.05};       ///< map cell size [m]
  double spacing_m{9.0};           ///< palm-to-palm distance (triangle side) [m]
  double trunk_diameter_m{1.5};    ///< mean trunk diameter [m]
  double trunk_diameter_sd_m{0.06};///< diameter spread (1 sigma, clamped to +-3 sigma) [m]
  double jitter_sd_m{0.15};        ///< planting position error (1 sigma per axis, clamped) [m]
  double missing_fraction{0.05};   ///< palms that died or were never planted
  double headland_m{11.0};         ///< free strip at the west and east ends of the rows [m]
};

/// Field conditions (issue 9). Each is reproducible with the seed and draws
/// from its own random stream, so it changes nothing else.
struct ScenarioOptions {
  /// Near-perfect planting grid (strong aliasing): no jitter, no missing palms,
  /// no diameter spread.
  bool perfect_grid{false};
  /// Fraction of beams returning short (fronds, weeds, ground strikes) [0, 0.2].
  double clutter_fraction{0.02};
  /// Moving people (circles) and vehicles (boxes) that are not in the map.
  std::int64_t dynamic_objects{0};
  /// Fraction of palms felled (in the map, not in the world) or replanted
  /// (young palm in the world, not in the map) since mapping [0, 0.5].
  double map_change_fraction{0.0};
  /// At this time [s from start] the robot is carried elsewhere: the true pose
  /// jumps, the odometry sees nothing. Negative: no kidnapping.
  double kidnap_time_s{-1.0};
  /// Strong odometry slip bursts (wheels spinning 15-40 % for 1-3 s).
  std::int64_t slip_bursts{0};
  /// Fraction of scans dropped, in bursts (mean 4 scans) [0, 0.5].
  double drop_scan_fraction{0.0};
};

/// Wheel-odometry error model. The truth uses the perturbed geometry; the
/// odometry integrates with the nominal CanParams geometry.
struct OdometryErrorOptions {
  double scale_error_max{0.015};   ///< |wheel radius error| drawn in [0.3 max, max], random sign
  double track_error_max{0.08};    ///< |effective track error| drawn in [0.3 max, max], random sign
  double side_asymmetry_max{0.003};///< left/right radius difference, drawn in [-max, max]
  double wheel_noise_radps{0.03};  ///< white noise on every wheel speed sample [rad/s]
  double slip_rate_per_min{1.0};   ///< mild slip events per minute (3-8 % for 0.3-1 s)
};

/// Laser noise model (UTM-30LX-like).
struct LaserNoiseOptions {
  double range_sd_m{0.01};         ///< range noise at 0 m [m]
  double range_sd_per_m{0.0003};   ///< extra noise per metre of range [m/m]
  double dropout_prob{0.003};      ///< no-return probability of any beam
  double far_dropout_prob{0.05};   ///< extra no-return probability at range_max (linear in range)
  /// Beams measured while the robot moves (1440 steps per 25 ms mirror turn),
  /// as a real scanner; off by default so every beam comes from the stamp pose.
  bool motion_skew{false};
};

struct SimOptions {
  std::uint64_t seed{1};
  double minutes{4.0};             ///< driving time [min]
  double speed_mps{1.0};           ///< cruise speed [m/s]
  double start_epoch_s{1700000000.0};  ///< stamp of the first sample [s since 1970]
  PlantationOptions plantation{};
  ScenarioOptions scenario{};
  OdometryErrorOptions odometry{};
  LaserNoiseOptions laser_noise{};
  LaserParams laser{};             ///< scanner geometry and base_T_laser
  can::CanParams can{};            ///< wheel geometry (nominal) and Lynx ids for can.log

  /// Throws std::invalid_argument naming the first bad field and its range.
  void validate() const;
};

}  // namespace agriloc::sim
