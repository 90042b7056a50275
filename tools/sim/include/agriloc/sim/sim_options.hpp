#pragma once
// Options of the plantation simulator (`agriloc sim`, with field scenarios).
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

/// The world preset. kIdeal is the original world (flat ground, circular
/// trunks, laser at the base origin, beams from the stamp pose, map from the
/// survey circles); kRealistic is as hard as a field (FieldOptions).
enum class WorldPreset : std::uint8_t { kIdeal, kRealistic };

/// How the map is made.
///   kDisk       survey circles filled (cell centre inside), all else free
///   kThinRing   cells whose centre lies within half a cell of the circle
///               occupied, all else free (an outline on a white sheet)
///   kThickRing  occupied from 12 cm inside the circle to the circle, the
///               interior unknown, outside free
///   kOuterBand  occupied from the circle to 6 cm outside it, the interior
///               unknown, outside free
///   kSlam       a simulated mapping drive with slowly varying SLAM pose
///               error, ray-cast into a log-odds grid and thresholded as
///               map_server does (occupied >= 0.65, free <= 0.196, else and
///               never seen: unknown)
enum class MapStyle : std::uint8_t { kDisk, kThinRing, kThickRing, kOuterBand, kSlam };

/// The realistic world (WorldPreset::kRealistic).
struct FieldOptions {
  // terrain
  double slope_rms_deg{2.5};          ///< RMS terrain slope angle [deg]
  double terrain_cell_m{0.25};        ///< height grid resolution [m]
  double wheelbase_m{0.512};          ///< Husky contact points (attitude from the ground under them)
  double track_m{0.555};
  double laser_height_m{0.45};        ///< scan plane above the ground along the base z axis [m]
  // palms
  double core_radius_m{0.42};         ///< trunk core radius without frond bases [m]
  double core_radius_sd_m{0.04};
  double lobe_max_m{0.04};            ///< low-order cross-section lobes, amplitude up to [m]
  double frond_protrusion_min_m{0.20};///< frond bases stick out 0.2-0.4 m beyond the core
  double frond_protrusion_max_m{0.40};
  double frond_pitch_m{0.12};         ///< height between successive frond bases [m]
  double frond_present{0.85};         ///< fraction of frond bases still on the trunk
  double clean_trunk_max_m{1.2};      ///< frond bases start 0..this above the ground [m]
  double lean_sd_deg{2.5};            ///< trunk lean (1 sigma, clamped to 10 deg)
  double trunk_height_min_m{3.5};
  double trunk_height_max_m{6.0};
  // survey (what the drawn maps are made from)
  double survey_height_m{1.3};        ///< breast height
  double survey_centre_sd_m{0.03};
  double survey_radius_sd_m{0.02};
  // undergrowth and fallen fronds (persistent, not in a survey map)
  double bushes_per_palm{0.8};
  double fronds_per_palm{0.5};
  double clear_lane_half_width_m{1.3}; ///< wheel tracks kept clear around the lane centre
  // laser effects
  double mixed_pixel_prob{0.5};        ///< a beam next to a depth jump returns in between
  double mixed_pixel_jump_m{0.3};
  // SLAM mapping drive (MapStyle::kSlam)
  double slam_xy_sd_m{0.02};           ///< slowly varying SLAM position error (1 sigma per axis)
  double slam_yaw_sd_deg{0.15};
  double slam_error_tau_s{20.0};       ///< its correlation time
  double slam_scan_rate_hz{5.0};       ///< scans inserted into the grid
  double slam_speed_mps{1.0};
};

/// Odometry timing and faults.
struct OdometryTimingOptions {
  double latency_s{0.0};      ///< ODOM stamps are this much later than the motion they measure
  double jitter_s{0.0};       ///< plus |N(0, jitter)| per sample (stamps stay increasing)
  /// Odometry fault: from fault_start_s for fault_duration_s the robot
  /// reverses at fault_reverse_mps while the wheel odometry reads the same
  /// speed forward (a sign fault). Negative start: none.
  double fault_start_s{-1.0};
  double fault_duration_s{5.0};
  double fault_reverse_mps{0.5};
};

/// Field conditions. Each is reproducible with the seed and draws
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
  /// kTwoRowsOver: the kidnap moves the robot two rows over (same x, same
  /// heading, lane +-2) as soon as it is inside a lane pass after
  /// kidnap_time_s: the worst alias in a plantation.
  bool kidnap_two_rows{false};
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
  WorldPreset world{WorldPreset::kIdeal};
  MapStyle map_style{MapStyle::kDisk};
  PlantationOptions plantation{};
  FieldOptions field{};               ///< used by WorldPreset::kRealistic
  OdometryTimingOptions timing{};
  ScenarioOptions scenario{};
  OdometryErrorOptions odometry{};
  LaserNoiseOptions laser_noise{};
  LaserParams laser{};             ///< scanner geometry and base_T_laser
  can::CanParams can{};            ///< wheel geometry (nominal) and Lynx ids for can.log

  /// Throws std::invalid_argument naming the first bad field and its range.
  void validate() const;
};

/// Options of a preset: kIdeal returns SimOptions{} (with the seed);
/// kRealistic also mounts the laser 0.35 m ahead of the base, records motion
/// skew, delays the odometry by 10 ms with 2 ms jitter, adds slip (3 mild
/// events a minute, 2 bursts), keeps 0.5 % of random short returns (the
/// physical ground strikes, undergrowth and fronds replace the old clutter
/// blobs) and maps by a SLAM drive.
[[nodiscard]] SimOptions preset_options(WorldPreset preset, std::uint64_t seed);

[[nodiscard]] const char* to_string(WorldPreset p) noexcept;
[[nodiscard]] const char* to_string(MapStyle s) noexcept;
/// Parse "ideal"/"realistic" and "disk"/"thin-ring"/"thick-ring"/"outer-band"/"slam"; false if unknown.
bool parse_world_preset(const std::string& s, WorldPreset& out) noexcept;
bool parse_map_style(const std::string& s, MapStyle& out) noexcept;

}  // namespace agriloc::sim
