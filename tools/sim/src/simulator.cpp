#include "agriloc/sim/simulator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "agriloc/sim/field.hpp"
#include "agriloc/sim/map_styles.hpp"
#include "agriloc/sim/rng.hpp"

namespace agriloc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kStepS = 0.005;              // truth integration step (200 Hz)
constexpr StampNs kStepNs = 5'000'000;
constexpr StampNs kScanOffsetNs = kStepNs;    // scans at t0 + 5 ms + j * period
constexpr double kBucketM = 3.0;              // ray-casting bucket size
constexpr std::size_t kMaxMovers = 64;
constexpr double kRouteMarginM = 400.0;       // route beyond the driven distance (kidnap jumps)
constexpr double kStandstillMps = 1e-6;
constexpr double kDropExitProb = 0.25;        // dropped-scan bursts: mean 4 scans
constexpr double kUtmStepsPerRev = 1440.0;    // UTM-30LX: 1440 steps per mirror turn

// Clutter blobs: consecutive beams returning short.
struct BlobType {
  double probability;
  int len_min;
  int len_max;
  double range_min_m;
  double range_max_m;
  double slope_max_m;  // range change per beam (ground strikes sweep across the terrain)
};
constexpr std::array<BlobType, 3> kBlobs{{
    {0.4, 4, 30, 0.4, 3.0, 0.01},    // fronds hanging into the scan plane
    {0.3, 2, 10, 0.3, 1.5, 0.01},    // weeds and undergrowth near the robot
    {0.3, 15, 60, 4.0, 12.0, 0.05},  // ground strikes on uneven terrain
}};
constexpr double kBlobNoiseM = 0.02;

double mean_blob_length() {
  double m = 0.0;
  for (const BlobType& b : kBlobs) m += b.probability * 0.5 * (b.len_min + b.len_max);
  return m;
}

[[noreturn]] void bad(const std::string& field, double value, const std::string& range) {
  throw std::invalid_argument("sim option " + field + " = " + std::to_string(value) +
                              " is out of range (allowed: " + range + ")");
}
void check(const std::string& field, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) bad(field, v, "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}
/// Period of `rate_hz` in ns, which must be a multiple of the 5 ms truth step.
StampNs period_ns(const std::string& field, double rate_hz) {
  const StampNs p = seconds_to_ns(1.0 / rate_hz);
  if (p % kStepNs != 0) bad(field, rate_hz, "a rate whose period is a multiple of 5 ms, e.g. 40, 50, 20, 10");
  return p;
}

class SlipModel {
 public:
  explicit SlipModel(const std::vector<SlipEvent>& events) : events_(events) {}
  /// Extra wheel-speed ratio of the left and right side at t_s.
  void at(double t_s, double& left, double& right) const {
    left = 0.0;
    right = 0.0;
    for (const SlipEvent& e : events_) {
      if (t_s < e.start_s || t_s >= e.start_s + e.duration_s) continue;
      if (e.side <= 0) left += e.ratio;
      if (e.side >= 0) right += e.ratio;
    }
  }

 private:
  const std::vector<SlipEvent>& events_;
};

int random_side(Rng& rng) { return static_cast<int>(rng.below(3)) - 1; }

constexpr double kImuRateHz = 100.0;
constexpr double kImuAttitudeSdRad = 0.1 * std::numbers::pi / 180.0;
constexpr double kImuYawWalkRadPerSqrtS = 0.2 * std::numbers::pi / 180.0;
constexpr double kImuGyroSdRadps = 0.003;
constexpr double kImuGyroBiasMaxRadps = 0.002;
constexpr double kImuAccelSdMps2 = 0.05;
constexpr double kGravityMps2 = 9.80665;

/// One scan of the realistic world: every beam a 3D ray from the laser on the
/// tilted base (each from its own time in the sweep with `skew`), against the
/// field and the movers.
void cast_scan_field(const World& world, const FieldIndex& index, const SimOptions& o, const TrueState& s,
                     double t_s, bool skew, std::uint64_t scan_key, float* out, std::uint8_t* dyn,
                     std::uint8_t* kinds) {
  const LaserParams& laser = o.laser;
  const FieldOptions& fo = o.field;
  std::array<Pose2, kMaxMovers> mover_pose{};
  const std::size_t n_movers = std::min(world.movers.size(), kMaxMovers);
  for (std::size_t m = 0; m < n_movers; ++m) mover_pose[m] = world.movers[m].pose_at(t_s);
  const auto n = static_cast<int>(laser.beams);
  const double inc = (laser.angle_max_rad - laser.angle_min_rad) / static_cast<double>(n - 1);
  const double beam_dt = 1.0 / (laser.scan_rate_hz * kUtmStepsPerRev);
  const Vec3 mount{laser.base_T_laser[0], laser.base_T_laser[1], fo.laser_height_m};
  Pose3 base3{};
  for (int i = 0; i < n; ++i) {
    if (i == 0 || skew) {
      const double dt = skew ? i * beam_dt : 0.0;
      const Pose2 b2 = s.map_T_base * se2_exp(s.v_mps * dt, 0.0, s.w_radps * dt);
      const Attitude att = attitude_on(world.field.terrain, b2, fo.wheelbase_m, fo.track_m);
      base3 = pose3_from_rpy(att.roll_rad, att.pitch_rad, b2.yaw, {b2.x, b2.y, att.z_m});
    }
    const Vec3 origin = base3.apply(mount);
    const double a = laser.base_T_laser[2] + laser.angle_min_rad + i * inc;
    const Vec3 d = base3.rotate({std::cos(a), std::sin(a), 0.0});
    HitKind hk = HitKind::kNone;
    double r = index.cast(origin, d, laser.range_max_m, scan_key ^ (static_cast<std::uint64_t>(i) << 1), &hk);
    bool is_dyn = false;
    const double hd = std::hypot(d.x, d.y);
    if (n_movers > 0 && hd > 1e-9) {
      const Point2 o2{origin.x, origin.y};
      for (std::size_t m = 0; m < n_movers; ++m) {
        const MovingObstacle& mv = world.movers[m];
        const double u = mv.shape == MovingObstacle::Shape::kCircle
                             ? ray_circle(o2, d.x / hd, d.y / hd, {mover_pose[m].x, mover_pose[m].y}, mv.radius_m)
                             : ray_box(o2, d.x / hd, d.y / hd, mover_pose[m], mv.half_length_m, mv.half_width_m);
        if (u / hd < r && u / hd <= laser.range_max_m) {
          r = u / hd;
          is_dyn = true;
        }
      }
    }
    const auto ui = static_cast<std::size_t>(i);
    if (!(r <= laser.range_max_m)) {
      out[ui] = std::numeric_limits<float>::infinity();
    } else if (r < laser.range_min_m) {
      out[ui] = -std::numeric_limits<float>::infinity();
    } else {
      out[ui] = static_cast<float>(r);
    }
    dyn[ui] = is_dyn ? 1 : 0;
    kinds[ui] = static_cast<std::uint8_t>(hk);
  }
}

/// Mixed pixels: the beam on the far side of a depth jump returns somewhere
/// between the two surfaces with probability p (the footprint straddles the edge).
std::int64_t mix_pixels(float* r, std::size_t n, double p, double jump_m, Rng& rng) {
  std::int64_t mixed = 0;
  for (std::size_t i = 1; i < n; ++i) {
    const float a = r[i - 1];
    const float b = r[i];
    if (!std::isfinite(a) || !std::isfinite(b) || a <= 0.0F || b <= 0.0F) continue;
    if (std::abs(a - b) < jump_m) continue;
    const double u = rng.uniform();
    if (!rng.bernoulli(p)) continue;
    const std::size_t far = a > b ? i - 1 : i;
    const double near_r = std::min(a, b);
    const double far_r = std::max(a, b);
    r[far] = static_cast<float>(near_r + u * (far_r - near_r));
    ++mixed;
    ++i;  // the mixed beam is no longer a jump to its other neighbour
  }
  return mixed;
}

std::array<double, 4> quat_from_rpy(double roll, double pitch, double yaw) {
  const double cr = std::cos(roll / 2), sr = std::sin(roll / 2);
  const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  return {cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
          cr * cp * sy - sr * sp * cy};
}

}  // namespace

SimOptions preset_options(WorldPreset preset, std::uint64_t seed) {
  SimOptions o;
  o.seed = seed;
  if (preset == WorldPreset::kIdeal) return o;
  o.world = WorldPreset::kRealistic;
  o.map_style = MapStyle::kSlam;
  o.laser.base_T_laser = {0.35, 0.0, 0.0};
  o.laser_noise.motion_skew = true;
  o.timing.latency_s = 0.010;
  o.timing.jitter_s = 0.002;
  o.odometry.slip_rate_per_min = 3.0;
  o.scenario.slip_bursts = 2;
  o.scenario.clutter_fraction = 0.005;
  return o;
}

const char* to_string(WorldPreset p) noexcept { return p == WorldPreset::kRealistic ? "realistic" : "ideal"; }

const char* to_string(MapStyle s) noexcept {
  switch (s) {
    case MapStyle::kDisk: return "disk";
    case MapStyle::kThinRing: return "thin-ring";
    case MapStyle::kThickRing: return "thick-ring";
    case MapStyle::kOuterBand: return "outer-band";
    case MapStyle::kSlam: return "slam";
  }
  return "?";
}

bool parse_world_preset(const std::string& s, WorldPreset& out) noexcept {
  if (s == "ideal") out = WorldPreset::kIdeal;
  else if (s == "realistic") out = WorldPreset::kRealistic;
  else return false;
  return true;
}

bool parse_map_style(const std::string& s, MapStyle& out) noexcept {
  for (MapStyle m : {MapStyle::kDisk, MapStyle::kThinRing, MapStyle::kThickRing, MapStyle::kOuterBand, MapStyle::kSlam}) {
    if (s == to_string(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

void SimOptions::validate() const {
  check("minutes", minutes, 0.01, 60.0);
  check("speed_mps", speed_mps, 0.1, 2.0);
  check("start_epoch_s", start_epoch_s, 0.0, 4e9);
  const PlantationOptions& p = plantation;
  check("plantation.spacing_m", p.spacing_m, 3.0, 20.0);
  check("plantation.width_m", p.width_m, 2.0 * p.headland_m + p.spacing_m, 2000.0);
  check("plantation.height_m", p.height_m, 3.0 * p.spacing_m, 2000.0);
  check("plantation.resolution_m", p.resolution_m, 0.01, 1.0);
  check("plantation.trunk_diameter_m", p.trunk_diameter_m, 0.1, p.spacing_m / 3.0);
  check("plantation.trunk_diameter_sd_m", p.trunk_diameter_sd_m, 0.0, 0.3);
  check("plantation.jitter_sd_m", p.jitter_sd_m, 0.0, 0.5);
  check("plantation.missing_fraction", p.missing_fraction, 0.0, 0.5);
  check("plantation.headland_m", p.headland_m, 10.0, 100.0);
  check("map cells (width/resolution * height/resolution)",
        (p.width_m / p.resolution_m) * (p.height_m / p.resolution_m), 1.0, 1e8);
  const ScenarioOptions& s = scenario;
  check("scenario.clutter_fraction (--clutter)", s.clutter_fraction, 0.0, 0.2);
  check("scenario.dynamic_objects (--dynamic)", static_cast<double>(s.dynamic_objects), 0.0,
        static_cast<double>(kMaxMovers));
  check("scenario.map_change_fraction (--map-change)", s.map_change_fraction, 0.0, 0.5);
  if (s.kidnap_time_s >= 0.0) {
    check("scenario.kidnap_time_s (--kidnap)", s.kidnap_time_s, 1.0, minutes * 60.0 - 1.0);
  }
  check("scenario.slip_bursts (--slip-bursts)", static_cast<double>(s.slip_bursts), 0.0, 100.0);
  check("scenario.drop_scan_fraction (--drop-scans)", s.drop_scan_fraction, 0.0, 0.5);
  check("odometry.scale_error_max", odometry.scale_error_max, 0.0, 0.1);
  check("odometry.track_error_max", odometry.track_error_max, 0.0, 0.5);
  check("odometry.side_asymmetry_max", odometry.side_asymmetry_max, 0.0, 0.05);
  check("odometry.wheel_noise_radps", odometry.wheel_noise_radps, 0.0, 1.0);
  check("odometry.slip_rate_per_min", odometry.slip_rate_per_min, 0.0, 30.0);
  check("laser_noise.range_sd_m", laser_noise.range_sd_m, 0.0, 0.5);
  check("laser_noise.range_sd_per_m", laser_noise.range_sd_per_m, 0.0, 0.05);
  check("laser_noise.dropout_prob", laser_noise.dropout_prob, 0.0, 0.5);
  check("laser_noise.far_dropout_prob", laser_noise.far_dropout_prob, 0.0, 0.5);
  check("laser.beams", static_cast<double>(laser.beams), 2.0, static_cast<double>(kMaxBeams));
  check("laser.angle_max_rad", laser.angle_max_rad, laser.angle_min_rad + 1e-6, 3.1416);
  check("laser.range_max_m", laser.range_max_m, laser.range_min_m + 0.1, 200.0);
  check("can.wheel_radius_m", can.wheel_radius_m, 0.01, 2.0);
  check("can.wheel_separation_m * multiplier", can.wheel_separation_m * can.wheel_separation_multiplier,
        0.05, 10.0);
  const FieldOptions& f = field;
  check("field.slope_rms_deg", f.slope_rms_deg, 0.0, 10.0);
  check("field.terrain_cell_m", f.terrain_cell_m, 0.05, 2.0);
  check("field.laser_height_m", f.laser_height_m, 0.05, 3.0);
  check("field.core_radius_m", f.core_radius_m, 0.1, 1.0);
  check("field.frond_protrusion_max_m", f.frond_protrusion_max_m, f.frond_protrusion_min_m, 1.0);
  check("field.frond_protrusion_min_m", f.frond_protrusion_min_m, 0.0, 1.0);
  check("field.frond_pitch_m", f.frond_pitch_m, 0.02, 2.0);
  check("field.frond_present", f.frond_present, 0.0, 1.0);
  check("field.lean_sd_deg", f.lean_sd_deg, 0.0, 10.0);
  check("field.trunk_height_max_m", f.trunk_height_max_m, f.trunk_height_min_m, 20.0);
  check("field.trunk_height_min_m", f.trunk_height_min_m, 1.0, 20.0);
  check("field.bushes_per_palm", f.bushes_per_palm, 0.0, 10.0);
  check("field.fronds_per_palm", f.fronds_per_palm, 0.0, 10.0);
  check("field.mixed_pixel_prob", f.mixed_pixel_prob, 0.0, 1.0);
  check("field.slam_xy_sd_m", f.slam_xy_sd_m, 0.0, 1.0);
  check("field.slam_yaw_sd_deg", f.slam_yaw_sd_deg, 0.0, 5.0);
  check("field.slam_error_tau_s", f.slam_error_tau_s, 0.1, 1000.0);
  check("field.slam_scan_rate_hz", f.slam_scan_rate_hz, 0.5, 40.0);
  check("field.slam_speed_mps", f.slam_speed_mps, 0.2, 2.0);
  check("timing.latency_s (--odom-latency)", timing.latency_s, 0.0, 0.2);
  check("timing.jitter_s (--odom-jitter)", timing.jitter_s, 0.0, 0.05);
  if (timing.fault_start_s >= 0.0) {
    check("timing.fault_start_s (--odom-fault)", timing.fault_start_s, 1.0, minutes * 60.0 - 1.0);
    check("timing.fault_duration_s", timing.fault_duration_s, 0.5, 60.0);
    check("timing.fault_reverse_mps", timing.fault_reverse_mps, 0.05, 2.0);
  }
  (void)period_ns("laser.scan_rate_hz", laser.scan_rate_hz);
  (void)period_ns("can.feedback_rate_hz", can.feedback_rate_hz);
}

void cast_scan(const World& world, const TrunkIndex& index, const LaserParams& laser,
               const Pose2& map_T_laser, double t_s, float* out, std::uint8_t* dynamic_hit,
               const SweepMotion* motion) noexcept {
  std::array<Pose2, kMaxMovers> mover_pose{};
  const std::size_t n_movers = std::min(world.movers.size(), kMaxMovers);
  for (std::size_t m = 0; m < n_movers; ++m) mover_pose[m] = world.movers[m].pose_at(t_s);
  const auto n = static_cast<int>(laser.beams);
  const double inc = (laser.angle_max_rad - laser.angle_min_rad) / static_cast<double>(n - 1);
  const Pose2 map_T_base = motion != nullptr ? map_T_laser * motion->base_T_laser.inverse() : Pose2{};
  for (int i = 0; i < n; ++i) {
    Pose2 beam_pose = map_T_laser;
    if (motion != nullptr && i > 0) {
      const double dt = i * motion->beam_dt_s;
      beam_pose = map_T_base * se2_exp(motion->v_mps * dt, 0.0, motion->w_radps * dt) * motion->base_T_laser;
    }
    const Point2 o{beam_pose.x, beam_pose.y};
    const double a = beam_pose.yaw + laser.angle_min_rad + i * inc;
    double r = index.cast(o, a, laser.range_max_m);
    bool dyn = false;
    if (n_movers > 0) {
      const double dx = std::cos(a);
      const double dy = std::sin(a);
      for (std::size_t m = 0; m < n_movers; ++m) {
        const MovingObstacle& mv = world.movers[m];
        const double t = mv.shape == MovingObstacle::Shape::kCircle
                             ? ray_circle(o, dx, dy, {mover_pose[m].x, mover_pose[m].y}, mv.radius_m)
                             : ray_box(o, dx, dy, mover_pose[m], mv.half_length_m, mv.half_width_m);
        if (t < r && t <= laser.range_max_m) {
          r = t;
          dyn = true;
        }
      }
    }
    const auto ui = static_cast<std::size_t>(i);
    if (!(r <= laser.range_max_m)) {
      out[ui] = std::numeric_limits<float>::infinity();
    } else if (r < laser.range_min_m) {
      out[ui] = -std::numeric_limits<float>::infinity();
    } else {
      out[ui] = static_cast<float>(r);
    }
    if (dynamic_hit != nullptr) dynamic_hit[ui] = dyn ? 1 : 0;
  }
}

SimRun simulate(const SimOptions& o) {
  o.validate();
  SimRun run;
  run.options = o;
  run.world = build_world(o);
  const World& world = run.world;
  run.map = make_map(o, world, o.map_style, &run.slam);

  const double duration_s = o.minutes * 60.0;
  const StampNs t0 = seconds_to_ns(o.start_epoch_s);
  run.route = plan_route(world, o.seed, duration_s * o.speed_mps + kRouteMarginM);
  DriveOptions dopt;
  dopt.cruise_mps = o.speed_mps;
  dopt.kidnap_time_s = o.scenario.kidnap_time_s;
  dopt.kidnap_two_rows = o.scenario.kidnap_two_rows;
  dopt.reverse_start_s = o.timing.fault_start_s;
  dopt.reverse_duration_s = o.timing.fault_duration_s;
  dopt.reverse_mps = o.timing.fault_reverse_mps;
  DriveResult dr = drive(run.route, dopt, t0, duration_s, o.seed);
  run.truth = std::move(dr.states);
  if (dr.reverse_step >= 0) {
    run.odometry_fault = true;
    run.fault_start_s = static_cast<double>(dr.reverse_step) * kStepS;
    run.fault_end_s = static_cast<double>(dr.reverse_end_step) * kStepS;
  }
  const auto in_fault = [&](std::size_t step) {
    return run.odometry_fault && static_cast<std::int64_t>(step) >= dr.reverse_step &&
           static_cast<std::int64_t>(step) < dr.reverse_end_step;
  };
  if (dr.kidnap_step >= 0) {
    run.kidnapped = true;
    run.kidnap_time_s = static_cast<double>(dr.kidnap_step) * kStepS;
    run.kidnap_from = dr.kidnap_from;
    run.kidnap_to = dr.kidnap_to;
  }

  // --- wheel geometry and slip events ---------------------------------------
  Rng odo = make_rng(o.seed, Stream::kOdometry);
  const auto signed_draw = [&odo](double max) {
    const double mag = odo.uniform(0.3, 1.0) * max;
    return odo.bernoulli(0.5) ? mag : -mag;
  };
  run.wheel_geometry.scale_error = signed_draw(o.odometry.scale_error_max);
  run.wheel_geometry.track_error = signed_draw(o.odometry.track_error_max);
  run.wheel_geometry.side_asymmetry = odo.uniform(-1.0, 1.0) * o.odometry.side_asymmetry_max;
  if (o.odometry.slip_rate_per_min > 0.0) {
    const double mean_gap_s = 60.0 / o.odometry.slip_rate_per_min;
    for (double t = -std::log(1.0 - odo.uniform()) * mean_gap_s; t < duration_s;
         t += -std::log(1.0 - odo.uniform()) * mean_gap_s) {
      SlipEvent e;
      e.start_s = t;
      e.ratio = odo.uniform(0.03, 0.08);
      e.duration_s = odo.uniform(0.3, 1.0);
      e.side = random_side(odo);
      run.slips.push_back(e);
    }
  }
  Rng slip = make_rng(o.seed, Stream::kSlip);
  for (std::int64_t i = 0; i < o.scenario.slip_bursts; ++i) {
    SlipEvent e;
    e.start_s = duration_s > 20.0 ? slip.uniform(10.0, duration_s - 5.0) : slip.uniform(0.0, duration_s);
    e.duration_s = slip.uniform(1.0, 3.0);
    e.ratio = slip.uniform(0.15, 0.4);
    e.side = random_side(slip);
    e.burst = true;
    run.slips.push_back(e);
  }
  std::stable_sort(run.slips.begin(), run.slips.end(),
                   [](const SlipEvent& a, const SlipEvent& b) { return a.start_s < b.start_s; });

  // --- wheel speeds (50 Hz) and odometry -------------------------------------
  const StampNs odom_period = period_ns("can.feedback_rate_hz", o.can.feedback_rate_hz);
  const auto odom_ticks = static_cast<std::size_t>(odom_period / kStepNs);
  const double odom_dt = ns_to_seconds(odom_period);
  const double r_nom = o.can.wheel_radius_m;
  const double track_nom = o.can.wheel_separation_m * o.can.wheel_separation_multiplier;
  const TrueWheelGeometry& g = run.wheel_geometry;
  const double track_true = track_nom * (1.0 + g.track_error);
  const double r_left = r_nom * (1.0 + g.scale_error) * (1.0 - g.side_asymmetry / 2.0);
  const double r_right = r_nom * (1.0 + g.scale_error) * (1.0 + g.side_asymmetry / 2.0);
  const SlipModel slips(run.slips);
  const auto as_float = [](double x) { return static_cast<double>(static_cast<float>(x)); };
  Pose2 odom_pose{};
  for (std::size_t i = 0; i < run.truth.size(); i += odom_ticks) {
    const TrueState& s = run.truth[i];
    const double t_s = static_cast<double>(i) * kStepS;
    double sl = 0.0;
    double sr = 0.0;
    slips.at(t_s, sl, sr);
    // On a slope the wheels roll the 3D path: 1 / cos(pitch) longer.
    const double v_ground =
        world.realistic
            ? s.v_mps / std::cos(attitude_on(world.field.terrain, s.map_T_base, o.field.wheelbase_m, o.field.track_m)
                                     .pitch_rad)
            : s.v_mps;
    double wl = (v_ground - s.w_radps * track_true / 2.0) / r_left * (1.0 + sl);
    double wr = (v_ground + s.w_radps * track_true / 2.0) / r_right * (1.0 + sr);
    if (in_fault(i) && s.v_mps < 0.0) {  // encoder sign fault: reversing reads as forward
      wl = -wl;
      wr = -wr;
    }
    const bool standing = std::abs(s.v_mps) < kStandstillMps && std::abs(s.w_radps) < kStandstillMps;
    const double sd = standing ? 0.0 : o.odometry.wheel_noise_radps;
    can::WheelSpeedSample ws;
    ws.stamp_ns = s.stamp_ns;
    // Order rear-left, front-left, front-right, rear-right (positive = forward).
    ws.wheel_radps[0] = as_float(wl + sd * odo.normal());
    ws.wheel_radps[1] = as_float(wl + sd * odo.normal());
    ws.wheel_radps[2] = as_float(wr + sd * odo.normal());
    ws.wheel_radps[3] = as_float(wr + sd * odo.normal());
    OdometrySample os;
    os.stamp_ns = s.stamp_ns;
    if (!run.wheels.empty()) {
      const can::WheelSpeedSample& prev = run.wheels.back();
      double rot[4];
      for (int w = 0; w < 4; ++w) rot[w] = 0.5 * (prev.wheel_radps[w] + ws.wheel_radps[w]) * odom_dt;
      const double dl = r_nom * 0.5 * (rot[0] + rot[1]);
      const double dright = r_nom * 0.5 * (rot[2] + rot[3]);
      const double ds = 0.5 * (dl + dright);
      const double dyaw = (dright - dl) / track_nom;
      odom_pose = odom_pose * se2_exp(ds, 0.0, dyaw);
      os.vx_mps = ds / odom_dt;
      os.wz_radps = dyaw / odom_dt;
    }
    os.odom_T_base = odom_pose;
    run.wheels.push_back(ws);
    run.odometry.push_back(os);
  }

  // Odometry latency and jitter: every sample (ODOM and its CAN frames) is
  // stamped when it arrives, later than the motion it measures.
  const bool late_odometry = o.timing.latency_s > 0.0 || o.timing.jitter_s > 0.0;
  if (late_odometry) {
    Rng tr = make_rng(o.seed, Stream::kTiming);
    StampNs prev = 0;
    for (std::size_t k = 0; k < run.odometry.size(); ++k) {
      const double delay = o.timing.latency_s + o.timing.jitter_s * std::abs(tr.normal());
      StampNs st = run.odometry[k].stamp_ns + seconds_to_ns(delay);
      if (k > 0 && st <= prev) st = prev + 1000;
      prev = st;
      run.odometry[k].stamp_ns = st;
      run.wheels[k].stamp_ns = st;
    }
  }

  // --- IMU (realistic world, 100 Hz) --------------------------------------------
  if (world.realistic) {
    Rng ir = make_rng(o.seed, Stream::kImu);
    const std::array<double, 3> bias{ir.uniform(-kImuGyroBiasMaxRadps, kImuGyroBiasMaxRadps),
                                     ir.uniform(-kImuGyroBiasMaxRadps, kImuGyroBiasMaxRadps),
                                     ir.uniform(-kImuGyroBiasMaxRadps, kImuGyroBiasMaxRadps)};
    const auto every = static_cast<std::size_t>(std::llround(1.0 / (kImuRateHz * kStepS)));
    const double dt = static_cast<double>(every) * kStepS;
    double yaw_drift = 0.0;
    Attitude prev_att{};
    double prev_yaw = 0.0;
    double prev_v = 0.0;
    run.imu.reserve(run.truth.size() / every + 1);
    for (std::size_t i = 0; i < run.truth.size(); i += every) {
      const TrueState& s = run.truth[i];
      const Attitude att = attitude_on(world.field.terrain, s.map_T_base, o.field.wheelbase_m, o.field.track_m);
      if (i == 0) {
        prev_att = att;
        prev_yaw = s.map_T_base.yaw;
        prev_v = s.v_mps;
      }
      const double rd = (att.roll_rad - prev_att.roll_rad) / dt;
      const double pd = (att.pitch_rad - prev_att.pitch_rad) / dt;
      const double yd = angle_diff(s.map_T_base.yaw, prev_yaw) / dt;
      const double cr = std::cos(att.roll_rad), sr = std::sin(att.roll_rad);
      const double cp = std::cos(att.pitch_rad), sp = std::sin(att.pitch_rad);
      ImuSample m;
      m.stamp_ns = s.stamp_ns;
      const std::array<double, 3> body{rd - sp * yd, cr * pd + sr * cp * yd, -sr * pd + cr * cp * yd};
      for (std::size_t a = 0; a < 3; ++a) m.gyro_radps[a] = body[a] + bias[a] + kImuGyroSdRadps * ir.normal();
      const Pose3 r3 = pose3_from_rpy(att.roll_rad, att.pitch_rad, s.map_T_base.yaw, {});
      const double vdot = (s.v_mps - prev_v) / dt;
      const double cy = std::cos(s.map_T_base.yaw), sy = std::sin(s.map_T_base.yaw);
      const Vec3 f_world{vdot * cy - s.v_mps * s.w_radps * sy, vdot * sy + s.v_mps * s.w_radps * cy, kGravityMps2};
      // body = R^T * world
      const Vec3 f_body{r3.r[0] * f_world.x + r3.r[3] * f_world.y + r3.r[6] * f_world.z,
                        r3.r[1] * f_world.x + r3.r[4] * f_world.y + r3.r[7] * f_world.z,
                        r3.r[2] * f_world.x + r3.r[5] * f_world.y + r3.r[8] * f_world.z};
      m.accel_mps2 = {f_body.x + kImuAccelSdMps2 * ir.normal(), f_body.y + kImuAccelSdMps2 * ir.normal(),
                      f_body.z + kImuAccelSdMps2 * ir.normal()};
      yaw_drift += kImuYawWalkRadPerSqrtS * std::sqrt(dt) * ir.normal();
      m.q_wxyz = quat_from_rpy(att.roll_rad + kImuAttitudeSdRad * ir.normal(),
                               att.pitch_rad + kImuAttitudeSdRad * ir.normal(),
                               normalize_angle(s.map_T_base.yaw + yaw_drift));
      run.imu.push_back(m);
      prev_att = att;
      prev_yaw = s.map_T_base.yaw;
      prev_v = s.v_mps;
    }
  }

  // --- scans (40 Hz) ------------------------------------------------------------
  const StampNs scan_period = period_ns("laser.scan_rate_hz", o.laser.scan_rate_hz);
  const auto scan_ticks = static_cast<std::size_t>(scan_period / kStepNs);
  const auto offset_ticks = static_cast<std::size_t>(kScanOffsetNs / kStepNs);
  const std::size_t beams = run.beams();
  const TrunkIndex index(world.trunks, kBucketM);
  const FieldIndex field_index = world.realistic ? FieldIndex(world.field, kBucketM) : FieldIndex();
  std::vector<std::uint8_t> kinds(beams);
  std::size_t odom_cursor = 0;
  const Pose2 base_T_laser = o.laser.base_T_laser_pose();
  std::vector<float> ideal(beams);
  std::vector<std::uint8_t> dyn(beams);
  Rng drop = make_rng(o.seed, Stream::kDrop);
  const double f_drop = o.scenario.drop_scan_fraction;
  const double drop_enter = f_drop > 0.0 ? f_drop * kDropExitProb / (1.0 - f_drop) : 0.0;
  bool dropping = false;
  const double f_clutter = o.scenario.clutter_fraction;
  const double e_len = mean_blob_length();
  const double p_start = f_clutter > 0.0 ? f_clutter / (f_clutter + e_len * (1.0 - f_clutter)) : 0.0;
  const LaserNoiseOptions& ln = o.laser_noise;
  const std::size_t n_scans_max = run.truth.size() / scan_ticks + 1;
  run.scans.reserve(n_scans_max);
  run.ranges_m.reserve(n_scans_max * beams);
  static_assert(static_cast<int>(BeamKind::kGround) == static_cast<int>(HitKind::kGround) &&
                static_cast<int>(BeamKind::kLow) == static_cast<int>(HitKind::kLow));
  if (world.realistic) run.beam_kinds.reserve(n_scans_max * beams);

  std::uint32_t seq = 0;
  for (std::size_t ti = offset_ticks; ti < run.truth.size(); ti += scan_ticks, ++seq) {
    if (seq > 0) dropping = dropping ? !drop.bernoulli(kDropExitProb) : drop.bernoulli(drop_enter);
    if (dropping) {
      ++run.dropped_scans;
      continue;
    }
    const TrueState& s = run.truth[ti];
    ScanRecord rec;
    rec.stamp_ns = s.stamp_ns;
    rec.sequence = seq;
    rec.map_T_base = s.map_T_base;
    std::size_t k = ti / odom_ticks;
    double u_late = -1.0;
    if (late_odometry) {  // interpolate the odometry at the scan stamp by the odometry's own stamps
      while (odom_cursor + 1 < run.odometry.size() && run.odometry[odom_cursor + 1].stamp_ns <= s.stamp_ns) {
        ++odom_cursor;
      }
      k = odom_cursor;
      if (k + 1 < run.odometry.size()) {
        const StampNs sa = run.odometry[k].stamp_ns;
        const StampNs sb = run.odometry[k + 1].stamp_ns;
        u_late = std::clamp(static_cast<double>(s.stamp_ns - sa) / static_cast<double>(sb - sa), 0.0, 1.0);
      }
    }
    const OdometrySample& a = run.odometry[k];
    if (k + 1 < run.odometry.size()) {
      const OdometrySample& b = run.odometry[k + 1];
      const double u = late_odometry ? u_late
                                     : static_cast<double>(ti - k * odom_ticks) / static_cast<double>(odom_ticks);
      rec.odom_T_base = a.odom_T_base * se2_exp(u * b.vx_mps * odom_dt, 0.0, u * b.wz_radps * odom_dt);
      rec.v_mps = b.vx_mps;
      rec.w_radps = b.wz_radps;
    } else {
      rec.odom_T_base = a.odom_T_base;
      rec.v_mps = a.vx_mps;
      rec.w_radps = a.wz_radps;
    }
    const double t_s = static_cast<double>(ti) * kStepS;
    SweepMotion sweep;
    sweep.v_mps = s.v_mps;
    sweep.w_radps = s.w_radps;
    sweep.beam_dt_s = 1.0 / (o.laser.scan_rate_hz * kUtmStepsPerRev);
    sweep.base_T_laser = base_T_laser;
    if (world.realistic) {
      const Attitude att = attitude_on(world.field.terrain, s.map_T_base, o.field.wheelbase_m, o.field.track_m);
      rec.roll_rad = att.roll_rad;
      rec.pitch_rad = att.pitch_rad;
      rec.z_m = att.z_m;
      const std::uint64_t key = (o.seed * 0x9E3779B97F4A7C15ULL) ^ (static_cast<std::uint64_t>(seq) << 20);
      cast_scan_field(world, field_index, o, s, t_s, ln.motion_skew, key, ideal.data(), dyn.data(), kinds.data());
      Rng mr = make_rng(o.seed, Stream::kMixedPixel, seq);
      run.beam_stats.mixed += mix_pixels(ideal.data(), beams, o.field.mixed_pixel_prob, o.field.mixed_pixel_jump_m, mr);
      for (std::size_t i = 0; i < beams; ++i) {
        if (kinds[i] == static_cast<std::uint8_t>(HitKind::kGround)) ++run.beam_stats.ground;
        if (kinds[i] == static_cast<std::uint8_t>(HitKind::kLow)) ++run.beam_stats.low;
      }
    } else {
      cast_scan(world, index, o.laser, s.map_T_base * base_T_laser, t_s, ideal.data(), dyn.data(),
                ln.motion_skew ? &sweep : nullptr);
    }

    Rng nr = make_rng(o.seed, Stream::kLaser, 2ULL * seq);
    Rng cr = make_rng(o.seed, Stream::kLaser, 2ULL * seq + 1ULL);
    int remaining = 0;
    int pos = 0;
    double r0 = 0.0;
    double slope = 0.0;
    const auto start_blob = [&](bool stationary) {
      const double u = cr.uniform();
      std::size_t t = 0;
      for (double acc = kBlobs[0].probability; t + 1 < kBlobs.size() && u >= acc;) acc += kBlobs[++t].probability;
      const BlobType& b = kBlobs[t];
      const int len = b.len_min + static_cast<int>(cr.below(static_cast<std::uint64_t>(b.len_max - b.len_min + 1)));
      remaining = stationary ? 1 + static_cast<int>(cr.below(static_cast<std::uint64_t>(len))) : len;
      r0 = cr.uniform(b.range_min_m, b.range_max_m);
      slope = cr.uniform(-b.slope_max_m, b.slope_max_m);
      pos = 0;
    };
    if (f_clutter > 0.0 && cr.bernoulli(f_clutter)) start_blob(true);
    for (std::size_t i = 0; i < beams; ++i) {
      double r = ideal[i];
      if (remaining == 0 && p_start > 0.0 && cr.bernoulli(p_start)) start_blob(false);
      const double u_drop = nr.uniform();
      const double gauss = nr.normal();
      bool clutter = false;
      if (remaining > 0) {
        double rc = std::max(r0 + slope * pos + kBlobNoiseM * cr.normal(), o.laser.range_min_m + 0.05);
        if (std::isfinite(r) && r > 0.0) rc = std::min(rc, r * cr.uniform(0.5, 0.95));
        r = rc;
        ++pos;
        --remaining;
        clutter = true;
        ++run.beam_stats.clutter;
      } else if (std::isfinite(r) && r > 0.0 &&
                 u_drop < ln.dropout_prob + ln.far_dropout_prob * r / o.laser.range_max_m) {
        r = kInf;
        ++run.beam_stats.dropouts;
      } else if (dyn[i] != 0) {
        ++run.beam_stats.dynamic;
      }
      if (std::isfinite(r) && !clutter) r += gauss * (ln.range_sd_m + ln.range_sd_per_m * r);
      if (std::isfinite(r) && r < o.laser.range_min_m) r = -kInf;
      if (std::isfinite(r) && r > o.laser.range_max_m) r = kInf;
      run.ranges_m.push_back(static_cast<float>(r));
      if (world.realistic) {
        run.beam_kinds.push_back(clutter ? static_cast<std::uint8_t>(BeamKind::kClutter) : kinds[i]);
      }
    }
    run.beam_stats.beams += static_cast<std::int64_t>(beams);
    run.scans.push_back(rec);
  }
  return run;
}

void SimRun::fill_scan(std::size_t i, LaserScan& out) const noexcept {
  const LaserParams& l = options.laser;
  const std::size_t n = beams();
  out.stamp_ns = scans[i].stamp_ns;
  out.angle_min_rad = l.angle_min_rad;
  out.angle_increment_rad = (l.angle_max_rad - l.angle_min_rad) / static_cast<double>(n - 1);
  out.scan_time_s = 1.0 / l.scan_rate_hz;
  // Beams from one pose (no motion skew) are an instantaneous scan.
  out.time_increment_s = options.laser_noise.motion_skew ? out.scan_time_s / kUtmStepsPerRev : 0.0;
  out.range_min_m = l.range_min_m;
  out.range_max_m = l.range_max_m;
  out.count = static_cast<std::int32_t>(n);
  out.has_intensities = false;
  out.sequence = scans[i].sequence;
  std::copy_n(ranges_m.begin() + static_cast<std::ptrdiff_t>(i * n), n, out.ranges_m.begin());
}

double SimRun::distance_m() const noexcept {
  double d = 0.0;
  for (const TrueState& s : truth) d += std::abs(s.v_mps) * kStepS;
  return d;
}

}  // namespace agriloc::sim
