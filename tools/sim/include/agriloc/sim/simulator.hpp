#pragma once
// The plantation simulator: a Husky driving a palm-oil plantation with a
// UTM-30LX, producing what the real robot would log.
//
//   SimOptions opt;                 // defaults: 4 min, seed 1, paper-size field
//   opt.scenario.clutter_fraction = 0.1;
//   SimRun run = simulate(opt);     // everything in memory (about 45 MB for 4 min)
//   write_run(run, "out/");         // map.yaml+pgm, run.clf, gt.tum, can.log
//
// Time base: the first sample is at options.start_epoch_s. The truth is
// integrated at 200 Hz; wheel speeds (and odometry) are sampled at
// can.feedback_rate_hz (50 Hz) at t0 + k*20 ms; scans at laser.scan_rate_hz
// (40 Hz) at t0 + 5 ms + j*25 ms. Each scan is taken from the true pose at its
// stamp, or, with laser_noise.motion_skew, each beam from the pose at its own
// time within the sweep (the stamp is the first beam's time).
//
// Wheel odometry: the truth moves with a perturbed geometry (wheel radius scale
// error, left/right asymmetry, effective skid-steer track error, slip events),
// the four Lynx wheel speeds are what the motors would report for that motion
// plus white noise, rounded to float32 as on the bus; the odometry integrates
// those exact values with the nominal CanParams geometry (trapezoid per wheel,
// mean per side, exact arc), so ODOM lines and can.log agree.
//
// Determinism: same options (seed included) -> same SimRun -> same bytes.
// Thread rules: simulate() is a pure function of its options (thread-safe).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "agriloc/can/lynx_candump_writer.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/sim/map_styles.hpp"
#include "agriloc/sim/route.hpp"
#include "agriloc/sim/sim_options.hpp"
#include "agriloc/sim/world.hpp"

namespace agriloc::sim {

/// A slip event: the wheels of one or both sides turn faster than the ground
/// moves by `ratio` (0.1 = 10 %) for `duration_s`.
struct SlipEvent {
  double start_s{0.0};
  double duration_s{0.0};
  double ratio{0.0};
  int side{0};  ///< -1 left, +1 right, 0 both
  bool burst{false};  ///< a scenario burst (true) or a mild default event
};

/// The geometry the truth actually moves with (drawn from the seed).
struct TrueWheelGeometry {
  double scale_error{0.0};      ///< true radius = nominal * (1 + scale_error)
  double side_asymmetry{0.0};   ///< right radius / left radius - 1
  double track_error{0.0};      ///< true effective track = nominal * (1 + track_error)
};

/// One logged scan.
struct ScanRecord {
  StampNs stamp_ns{0};
  std::uint32_t sequence{0};  ///< scan counter including dropped scans
  Pose2 map_T_base{};         ///< ground truth
  Pose2 odom_T_base{};        ///< wheel odometry interpolated at the stamp
  double v_mps{0.0};          ///< odometry twist at the stamp
  double w_radps{0.0};
  double roll_rad{0.0};       ///< true attitude and height of the base (0 on the ideal world)
  double pitch_rad{0.0};
  double z_m{0.0};
};

/// One IMU sample (realistic world), body frame = base frame, REP 103.
struct ImuSample {
  StampNs stamp_ns{0};
  std::array<double, 3> accel_mps2{};  ///< specific force (gravity reaction included)
  std::array<double, 4> q_wxyz{1.0, 0.0, 0.0, 0.0};  ///< orientation estimate (roll, pitch, drifting yaw)
  std::array<double, 3> gyro_radps{};
};

/// What a beam of the realistic world ended on: HitKind's values plus a random
/// short return.
enum class BeamKind : std::uint8_t { kNone = 0, kTrunk = 1, kGround = 2, kLow = 3, kClutter = 4 };

/// Beam counters over all logged scans.
struct BeamStats {
  std::int64_t beams{0};
  std::int64_t clutter{0};   ///< replaced by a short return
  std::int64_t dropouts{0};  ///< random no-return
  std::int64_t dynamic{0};   ///< nearest hit is a moving obstacle
  std::int64_t ground{0};    ///< realistic world: ends on the terrain
  std::int64_t low{0};       ///< realistic world: ends on undergrowth or a fallen frond
  std::int64_t mixed{0};     ///< realistic world: mixed pixel at a depth jump
};

struct SimRun {
  SimOptions options{};
  World world{};
  OccupancyGrid map{};                           ///< rasterised mapped_trunks
  Route route{};
  std::vector<TrueState> truth;                  ///< 200 Hz
  TrueWheelGeometry wheel_geometry{};
  std::vector<SlipEvent> slips;
  std::vector<can::WheelSpeedSample> wheels;     ///< 50 Hz, float32-exact values
  std::vector<OdometrySample> odometry;          ///< 50 Hz, integrated from `wheels`
  std::vector<ScanRecord> scans;                 ///< logged scans only
  std::vector<float> ranges_m;                   ///< scans.size() x beams, REP 117 (+inf no return)
  /// Realistic world: what each beam of `ranges_m` ended on (a BeamKind), for
  /// scoring beam classifiers; empty on the ideal world.
  std::vector<std::uint8_t> beam_kinds;
  std::int64_t dropped_scans{0};
  BeamStats beam_stats{};
  bool kidnapped{false};
  double kidnap_time_s{0.0};                     ///< actual jump time (a 200 Hz step)
  Pose2 kidnap_from{};
  Pose2 kidnap_to{};
  bool odometry_fault{false};                    ///< the reversing manoeuvre with its odometry sign fault
  double fault_start_s{0.0};
  double fault_end_s{0.0};
  std::vector<ImuSample> imu;                    ///< realistic world, 100 Hz
  SlamMapStats slam{};                           ///< MapStyle::kSlam

  [[nodiscard]] std::size_t beams() const noexcept {
    return static_cast<std::size_t>(options.laser.beams);
  }
  /// Scan `i` as a core LaserScan (stamp, geometry, ranges). Cheap (no allocation).
  void fill_scan(std::size_t i, LaserScan& out) const noexcept;
  /// Distance driven by the truth [m] (jumps excluded).
  [[nodiscard]] double distance_m() const noexcept;
};

/// Run the simulation. Throws std::invalid_argument if options are invalid.
[[nodiscard]] SimRun simulate(const SimOptions& options);

/// Write DIR/map.yaml + map.pgm, DIR/run.clf, DIR/gt.tum and DIR/can.log
/// (creating DIR); on the realistic world also DIR/gt_6dof.tum (the true
/// base pose in 3D: x y z and the quaternion of roll, pitch, yaw) and IMU
/// records in run.clf. Throws io::IoError / std::runtime_error naming the file.
void write_run(const SimRun& run, const std::string& dir);

/// Motion of the robot during one laser sweep: beam i is measured i * beam_dt_s
/// after the first one while the base moves with the constant twist (v, w).
struct SweepMotion {
  double v_mps{0.0};
  double w_radps{0.0};
  double beam_dt_s{0.0};  ///< UTM-30LX: 1 / (40 Hz * 1440 steps) = 17.4 us
  Pose2 base_T_laser{};
};

/// Ideal ranges (no noise) of one scan from `map_T_laser` (the pose of the
/// first beam) at time `t_s` since the start (for the moving obstacles), into
/// `out` (beams entries, +inf = no return, -inf closer than range_min).
/// `dynamic_hit` (optional, same size) is set to 1 for beams ending on a mover,
/// 0 otherwise. With `motion`, every beam is cast from the laser pose at its
/// own time (motion skew); without, all from `map_T_laser`. No allocation.
void cast_scan(const World& world, const TrunkIndex& index, const LaserParams& laser,
               const Pose2& map_T_laser, double t_s, float* out, std::uint8_t* dynamic_hit,
               const SweepMotion* motion = nullptr) noexcept;

}  // namespace agriloc::sim
