// agriloc bench-robustness: the field-robustness table of issue 9.
//
// For each condition and seed: simulate a run in memory (tools/sim), run the
// localiser over it (estimator/localizer) and score the per-scan estimate
// against the simulator's ground truth. Definitions (also in the README):
//   converged   the error stays below kConvergedErrorM for kSustainScans scans
//               in a row; the convergence time/distance is at the first of them
//               (tracking runs: from the start; kidnap: from the kidnap).
//   diverged    after convergence, the error exceeds kDivergedErrorM.
//   confident   the estimator reports kTracking with a translational std below
//               kConfidentStdM; "false confidence" = confident and more than
//               kWrongM wrong. Its rate is the fraction of runs with at least one
//               such scan (and, in brackets, the fraction of all scans).
//   detected    (kidnap) the estimator leaves kTracking, or reports a std above
//               kConfidentStdM, within kDetectWindowS of the kidnap.
//   APE RMSE    over all scans after convergence (to the end, or for kidnap runs
//               after recovery), translation only, no alignment.
// Runs are independent and deterministic (fixed seeds); --jobs runs several
// at once.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "agriloc/config/config.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/sim/simulator.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr double kConvergedErrorM = 0.5;
constexpr int kSustainScans = 40;  // 1 s at 40 Hz
constexpr double kDivergedErrorM = 1.0;
constexpr double kConfidentStdM = 0.5;
constexpr double kWrongM = 1.0;
constexpr double kDetectWindowS = 10.0;

enum class Start { kTracking, kGlobal };

struct Condition {
  std::string name;
  std::string description;
  Start start{Start::kTracking};
  sim::ScenarioOptions scenario{};
  bool kidnap{false};
};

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

struct RunResult {
  bool converged{false};
  bool diverged{false};
  double converge_time_s{0.0};
  double converge_dist_m{0.0};
  double ape_rmse_m{0.0};
  double ape_max_m{0.0};
  std::int64_t scans{0};
  std::int64_t false_confident_scans{0};
  bool detected{false};      // kidnap only
  double detect_delay_s{0.0};
  std::int64_t ambiguous_scans{0};
};

struct Job {
  const Condition* condition{nullptr};
  std::uint64_t seed{0};
  RunResult result{};
  std::string error;
};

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

RunResult run_one(const Condition& cond, std::uint64_t seed, double minutes,
                  const config::Config& cfg, std::FILE* trace) {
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

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string fmt(double v, const char* f = "%.3f") {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

void usage() {
  std::puts(
      "usage: agriloc bench-robustness [--seeds N] [--first-seed S] [--minutes M] [--jobs J]\n"
      "                                [--conditions a,b,...] [--config FILE] [--mode amcl|amcl-ndt]\n"
      "                                [--kidnap-time T] [--markdown OUT.md] [--json OUT.json]\n"
      "                                [--trace OUT.csv]\n"
      "Simulates each field condition for N seeds (default 10, minutes 2), localises, and prints\n"
      "convergence rate, time/distance to converge or recover, APE RMSE after convergence and the\n"
      "false-confidence rate. Conditions: baseline clutter dynamic map-change slip drop-scans kidnap\n"
      "global global-perfect (default: all). --trace writes a per-scan CSV of the first run only.");
}

}  // namespace

int cmd_bench_robustness(int argc, char** argv) {
  cli::Cli cli("agriloc bench-robustness", argc, argv);
  if (cli.help()) {
    usage();
    return 0;
  }
  const auto seeds = cli.integer("--seeds", 10);
  const auto first_seed = cli.integer("--first-seed", 1);
  const double minutes = cli.real("--minutes", 2.0);
  const auto jobs_n = cli.integer("--jobs", static_cast<std::int64_t>(std::max(1u, std::thread::hardware_concurrency())));
  const double kidnap_time = cli.real("--kidnap-time", 50.0);
  const auto only = cli.optional("--conditions");
  const auto config_path = cli.optional("--config");
  const auto mode = cli.optional("--mode");
  const auto markdown = cli.optional("--markdown");
  const auto json = cli.optional("--json");
  const auto trace_path = cli.optional("--trace");
  cli.finish();
  if (seeds < 1 || seeds > 1000) throw cli::CliError("agriloc bench-robustness: --seeds must be in [1, 1000]");
  if (minutes <= 0.0 || minutes > 60.0) throw cli::CliError("agriloc bench-robustness: --minutes must be in (0, 60]");
  if (jobs_n < 1 || jobs_n > 64) throw cli::CliError("agriloc bench-robustness: --jobs must be in [1, 64]");
  if (kidnap_time <= 0.0 || kidnap_time >= minutes * 60.0) {
    throw cli::CliError("agriloc bench-robustness: --kidnap-time must be inside the run");
  }

  config::Config cfg = config_path ? config::load_config(*config_path) : config::Config{};
  if (mode) {
    if (*mode != "amcl" && *mode != "amcl-ndt") throw cli::CliError("agriloc bench-robustness: --mode must be amcl or amcl-ndt");
    cfg.localizer.mode = *mode;
  }

  std::vector<Condition> conditions = all_conditions(kidnap_time);
  if (only) {
    std::vector<Condition> picked;
    std::stringstream ss(*only);
    std::string name;
    while (std::getline(ss, name, ',')) {
      auto it = std::find_if(conditions.begin(), conditions.end(), [&](const Condition& c) { return c.name == name; });
      if (it == conditions.end()) throw cli::CliError("agriloc bench-robustness: unknown condition '" + name + "'");
      picked.push_back(*it);
    }
    conditions = std::move(picked);
  }

  std::vector<Job> jobs;
  for (const auto& c : conditions) {
    for (std::int64_t s = 0; s < seeds; ++s) {
      Job j;
      j.condition = &c;
      j.seed = static_cast<std::uint64_t>(first_seed + s);
      jobs.push_back(j);
    }
  }
  // --trace: per-scan CSV of the first job only (debugging a condition).
  std::FILE* trace = nullptr;
  if (trace_path) {
    trace = std::fopen(trace_path->c_str(), "w");
    if (trace == nullptr) throw std::runtime_error("cannot write " + *trace_path);
    std::fputs("t_s,true_x,true_y,est_x,est_y,err_m,std_m,amcl_err_m,state,ll_per_beam,w_slow,w_fast,"
               "ndt_fitness,ndt_inliers,cluster_w,particles,ndt_accepted,clusters,second_w,dist_m,search_active,candidates,lead_nats,conclusive,best_score\n", trace);
    jobs.resize(1);
  }
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex print_mu;
  auto worker = [&]() {
    for (std::size_t k = next++; k < jobs.size(); k = next++) {
      Job& j = jobs[k];
      try {
        j.result = run_one(*j.condition, j.seed, minutes, cfg, trace);
      } catch (const std::exception& e) {
        j.error = e.what();
      }
      const std::size_t d = ++done;
      std::lock_guard<std::mutex> lock(print_mu);
      std::fprintf(stderr, "[%zu/%zu] %-15s seed %-4llu %s conv=%d t=%.1fs d=%.1fm rmse=%.3f fc=%lld%s\n", d,
                   jobs.size(), j.condition->name.c_str(), static_cast<unsigned long long>(j.seed),
                   j.error.empty() ? "" : j.error.c_str(), j.result.converged ? 1 : 0, j.result.converge_time_s,
                   j.result.converge_dist_m, j.result.ape_rmse_m,
                   static_cast<long long>(j.result.false_confident_scans),
                   j.condition->kidnap ? (j.result.detected ? " detected" : " NOT detected") : "");
    }
  };
  std::vector<std::thread> pool;
  for (std::int64_t t = 0; t < jobs_n; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (trace != nullptr) std::fclose(trace);

  std::ostringstream md;
  md << "| condition | runs | converged | diverged | time to converge/recover (median) "
        "| distance (median) | APE RMSE after convergence (mean / worst) | false confidence: runs (scans) "
        "| kidnap detected |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream js;
  js << "{\"seeds\": " << seeds << ", \"minutes\": " << minutes << ", \"mode\": \"" << cfg.localizer.mode
     << "\", \"conditions\": [";
  bool any_error = false;
  for (std::size_t ci = 0; ci < conditions.size(); ++ci) {
    const Condition& c = conditions[ci];
    int n = 0, conv = 0, div = 0, fc_runs = 0, det = 0;
    std::int64_t fc_scans = 0, scans = 0;
    std::vector<double> times, dists, rmses;
    for (const auto& j : jobs) {
      if (j.condition->name != c.name) continue;
      if (!j.error.empty()) {
        any_error = true;
        std::fprintf(stderr, "agriloc bench-robustness: %s seed %llu failed: %s\n", c.name.c_str(),
                     static_cast<unsigned long long>(j.seed), j.error.c_str());
        continue;
      }
      ++n;
      const RunResult& r = j.result;
      scans += r.scans;
      fc_scans += r.false_confident_scans;
      if (r.false_confident_scans > 0) ++fc_runs;
      if (r.detected) ++det;
      if (r.converged) {
        ++conv;
        times.push_back(r.converge_time_s);
        dists.push_back(r.converge_dist_m);
        rmses.push_back(r.ape_rmse_m);
        if (r.diverged) ++div;
      }
    }
    double mean_rmse = std::nan("");
    double worst_rmse = std::nan("");
    if (!rmses.empty()) {
      mean_rmse = 0.0;
      for (double v : rmses) mean_rmse += v;
      mean_rmse /= static_cast<double>(rmses.size());
      worst_rmse = *std::max_element(rmses.begin(), rmses.end());
    }
    const double fc_scan_rate = scans > 0 ? static_cast<double>(fc_scans) / static_cast<double>(scans) : 0.0;
    md << "| " << c.name << " | " << n << " | " << conv << "/" << n << " | " << div << "/" << conv << " | "
       << fmt(median(times), "%.1f s") << " | " << fmt(median(dists), "%.1f m") << " | "
       << fmt(mean_rmse) << " / " << fmt(worst_rmse) << " m | " << fc_runs << "/" << n << " ("
       << fmt(100.0 * fc_scan_rate, "%.2f %%") << ") | "
       << (c.kidnap ? std::to_string(det) + "/" + std::to_string(n) : std::string("-")) << " |\n";
    js << (ci ? ", " : "") << "{\"name\": \"" << c.name << "\", \"runs\": " << n << ", \"converged\": " << conv
       << ", \"diverged\": " << div << ", \"median_time_s\": " << fmt(median(times), "%.3f")
       << ", \"median_distance_m\": " << fmt(median(dists), "%.3f") << ", \"mean_ape_rmse_m\": "
       << fmt(mean_rmse, "%.4f") << ", \"worst_ape_rmse_m\": " << fmt(worst_rmse, "%.4f")
       << ", \"false_confident_runs\": " << fc_runs << ", \"false_confident_scan_rate\": " << fc_scan_rate
       << ", \"kidnap_detected\": " << det << "}";
  }
  js << "]}\n";
  std::printf("agriloc bench-robustness: %lld seeds x %zu conditions, %.1f min each, mode %s\n\n",
              static_cast<long long>(seeds), conditions.size(), minutes, cfg.localizer.mode.c_str());
  std::fputs(md.str().c_str(), stdout);
  for (const auto& c : conditions) std::printf("- %s: %s\n", c.name.c_str(), c.description.c_str());
  if (markdown) {
    std::ofstream f(*markdown);
    f << md.str();
    if (!f) throw std::runtime_error("cannot write " + *markdown);
  }
  if (json) {
    std::ofstream f(*json);
    f << js.str();
    if (!f) throw std::runtime_error("cannot write " + *json);
  }
  return any_error ? 1 : 0;
}

}  // namespace agriloc::tools
