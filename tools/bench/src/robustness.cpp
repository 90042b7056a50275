// Field-robustness runs and their scoring (see robustness.hpp).

#include "agriloc/bench/robustness.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

namespace agriloc::bench {
namespace {

double gauss(std::uint64_t& state) {
  // splitmix64 -> two uniforms -> Box-Muller (deterministic, seed-local).
  auto next = [&state]() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  const double u1 = next();
  const double u2 = next();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace

std::vector<Condition> all_conditions(double kidnap_time_s) {
  std::vector<Condition> c;
  auto add = [&c](std::string name, std::string description, Start start) -> Condition& {
    Condition& x = c.emplace_back();
    x.name = std::move(name);
    x.description = std::move(description);
    x.start = start;
    return x;
  };
  add("baseline", "default plantation, tracking from 0.5 m / 0.25 rad", Start::kTracking);
  add("clutter", "18 % of beams short (fronds, weeds, ground strikes)", Start::kTracking)
      .scenario.clutter_fraction = 0.18;
  add("dynamic", "12 people/vehicles moving, not in the map", Start::kTracking)
      .scenario.dynamic_objects = 12;
  add("map-change", "5 % of palms felled or replanted since mapping", Start::kTracking)
      .scenario.map_change_fraction = 0.05;
  add("slip", "4 odometry slip bursts (15-40 % for 1-3 s)", Start::kTracking)
      .scenario.slip_bursts = 4;
  add("drop-scans", "10 % of scans dropped in bursts", Start::kTracking)
      .scenario.drop_scan_fraction = 0.10;
  {
    Condition& k = add("kidnap", "carried elsewhere without odometry", Start::kTracking);
    k.scenario.kidnap_time_s = kidnap_time_s;
    k.kidnap = true;
  }
  add("global", "global localisation, irregular plantation, no prior", Start::kGlobal);
  add("global-perfect", "global localisation, near-perfect grid (aliasing)", Start::kGlobal)
      .scenario.perfect_grid = true;
  return c;
}

Condition condition(const std::string& name, double kidnap_time_s) {
  for (Condition& c : all_conditions(kidnap_time_s)) {
    if (c.name == name) return c;
  }
  throw std::invalid_argument("unknown robustness condition '" + name + "'");
}

RunResult run_one(const Condition& cond, std::uint64_t seed, double minutes, const config::Config& cfg,
                  std::FILE* trace, const ScanObserver& observer) {
  sim::SimOptions opt;
  opt.seed = seed;
  opt.minutes = minutes;
  opt.scenario = cond.scenario;
  opt.laser = cfg.laser;
  opt.can = cfg.can;
  const sim::SimRun run = sim::simulate(opt);

  localizer::Localizer loc(run.map, cfg.amcl, cfg.ndt, cfg.localizer, run.options.laser);
  if (run.scans.empty()) return {};
  const Pose2 truth0 = run.scans.front().map_T_base;
  constexpr double kStartStdXY = 0.5;
  constexpr double kStartStdYaw = 0.25;
  if (cond.start == Start::kGlobal) {
    loc.init_global();
  } else {
    std::uint64_t rs = seed * 7919U + 17U;
    const Pose2 start{truth0.x + kStartStdXY * gauss(rs), truth0.y + kStartStdXY * gauss(rs),
                      normalize_angle(truth0.yaw + kStartStdYaw * gauss(rs))};
    loc.init_gaussian(start, Cov3{kStartStdXY * kStartStdXY, 0, 0, 0, kStartStdXY * kStartStdXY,
                                  0, 0, 0, kStartStdYaw * kStartStdYaw});
  }

  const double t0 = ns_to_seconds(run.scans.front().stamp_ns);
  const double kidnap_t = cond.kidnap ? run.kidnap_time_s + opt.start_epoch_s : -1.0;
  auto scan = std::make_unique<LaserScan>();
  RunResult r;
  double dist = 0.0;
  double dist_at_ref = 0.0;  // distance at the start of the phase being timed
  double t_ref = t0;
  Pose2 prev_truth = truth0;
  int good_in_row = 0;
  bool after_kidnap = false;
  double sse = 0.0;
  std::int64_t n_after = 0;
  for (std::size_t i = 0; i < run.scans.size(); ++i) {
    const sim::ScanRecord& rec = run.scans[i];
    const double t = ns_to_seconds(rec.stamp_ns);
    if (cond.kidnap && !after_kidnap && t >= kidnap_t) {
      after_kidnap = true;
      // Re-time from the kidnap: the robot must notice and recover.
      r.converged = false;
      good_in_row = 0;
      sse = 0.0;
      n_after = 0;
      r.ape_max_m = 0.0;
      t_ref = t;
      dist_at_ref = dist;
    } else {
      const double step = std::hypot(rec.map_T_base.x - prev_truth.x, rec.map_T_base.y - prev_truth.y);
      if (step < 1.0) dist += step;  // the kidnap jump is not driving
    }
    prev_truth = rec.map_T_base;

    run.fill_scan(i, *scan);
    OdometrySample odom;
    odom.stamp_ns = rec.stamp_ns;
    odom.odom_T_base = rec.odom_T_base;
    odom.vx_mps = rec.v_mps;
    odom.wz_radps = rec.w_radps;
    const localizer::LocalizerOutput& out = loc.process(odom, *scan);
    if (observer) observer(rec, out);

    const Pose2& est = out.pose.estimate.map_T_base;
    const double err = std::hypot(est.x - rec.map_T_base.x, est.y - rec.map_T_base.y);
    const double std_xy = std::max(out.pose.std_dev[0], out.pose.std_dev[1]);
    const bool confident = out.pose.estimate.state == LocalizationState::kTracking && std_xy < kConfidentStdM;
    if (trace != nullptr) {
      const amcl::AmclEstimate& a = loc.amcl().estimate();
      std::fprintf(trace, "%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%d,%d,%d,%.3f,%.3f,%d,%d,%.1f,%d,%.3f\n",
                   t - t0, rec.map_T_base.x, rec.map_T_base.y, est.x, est.y, err, std_xy,
                   std::hypot(a.map_T_base.x - rec.map_T_base.x, a.map_T_base.y - rec.map_T_base.y),
                   static_cast<int>(out.pose.estimate.state), a.mean_log_likelihood_per_beam, a.w_slow, a.w_fast,
                   out.diag.ndt_fitness_m2, out.diag.ndt_inlier_fraction, a.cluster_weight, a.particle_count,
                   out.diag.ndt_accepted ? 1 : 0, a.cluster_count, a.second_cluster_weight, dist,
                   out.diag.search_active ? 1 : 0, out.diag.candidate_count, out.diag.search_lead_nats,
                   loc.search().status().conclusive ? 1 : 0, loc.search().status().best_score);
    }
    ++r.scans;
    if (confident && err > kWrongM) ++r.false_confident_scans;
    if (out.pose.estimate.state == LocalizationState::kAmbiguous) ++r.ambiguous_scans;
    if (after_kidnap && !r.detected && t - t_ref <= kDetectWindowS && !confident) {
      r.detected = true;
      r.detect_delay_s = t - t_ref;
    }
    if (!r.converged) {
      good_in_row = err < kConvergedErrorM ? good_in_row + 1 : 0;
      if (good_in_row >= kSustainScans) {
        r.converged = true;
        const std::size_t first = i + 1 - static_cast<std::size_t>(kSustainScans);
        r.converge_time_s = ns_to_seconds(run.scans[first].stamp_ns) - t_ref;
        r.converge_dist_m = std::max(0.0, dist - dist_at_ref);
      }
    } else {
      if (err > kDivergedErrorM) r.diverged = true;
      sse += err * err;
      ++n_after;
      r.ape_max_m = std::max(r.ape_max_m, err);
    }
  }
  r.ape_rmse_m = n_after > 0 ? std::sqrt(sse / static_cast<double>(n_after)) : 0.0;
  return r;
}

}  // namespace agriloc::bench
