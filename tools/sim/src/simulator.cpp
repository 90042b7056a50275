#include "agriloc/sim/simulator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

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

}  // namespace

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
  run.map = rasterize(world.mapped_trunks, world.width_m, world.height_m, o.plantation.resolution_m);

  const double duration_s = o.minutes * 60.0;
  const StampNs t0 = seconds_to_ns(o.start_epoch_s);
  run.route = plan_route(world, o.seed, duration_s * o.speed_mps + kRouteMarginM);
  DriveOptions dopt;
  dopt.cruise_mps = o.speed_mps;
  dopt.kidnap_time_s = o.scenario.kidnap_time_s;
  DriveResult dr = drive(run.route, dopt, t0, duration_s, o.seed);
  run.truth = std::move(dr.states);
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
    const double wl = (s.v_mps - s.w_radps * track_true / 2.0) / r_left * (1.0 + sl);
    const double wr = (s.v_mps + s.w_radps * track_true / 2.0) / r_right * (1.0 + sr);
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

  // --- scans (40 Hz) ------------------------------------------------------------
  const StampNs scan_period = period_ns("laser.scan_rate_hz", o.laser.scan_rate_hz);
  const auto scan_ticks = static_cast<std::size_t>(scan_period / kStepNs);
  const auto offset_ticks = static_cast<std::size_t>(kScanOffsetNs / kStepNs);
  const std::size_t beams = run.beams();
  const TrunkIndex index(world.trunks, kBucketM);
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
    const std::size_t k = ti / odom_ticks;
    const OdometrySample& a = run.odometry[k];
    if (k + 1 < run.odometry.size()) {
      const OdometrySample& b = run.odometry[k + 1];
      const double u = static_cast<double>(ti - k * odom_ticks) / static_cast<double>(odom_ticks);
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
    cast_scan(world, index, o.laser, s.map_T_base * base_T_laser, t_s, ideal.data(), dyn.data(),
              ln.motion_skew ? &sweep : nullptr);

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
  out.time_increment_s = out.scan_time_s / kUtmStepsPerRev;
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
