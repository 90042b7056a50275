// agriloc bench-accuracy: the accuracy table over seeds on the simulator's
// worlds, AMCL against AMCL+NDT.
//
// Every run is simulated in memory (tools/sim, the same bytes `agriloc sim`
// writes) and localised with the same Localizer `agriloc replay` runs, from a
// start 0.36 m and 3 deg off the truth (direction turning with the seed),
// initial std 0.5 m / 0.5 m / 0.25 rad. Groups:
//   realistic  the realistic world (SLAM-built map) x --seeds, --minutes long
//   styles     map-style invariance: ideal and realistic world x every map
//              style x --style-seeds (the same run for every style: only the
//              map differs)
//   fault      realistic world, odometry sign fault at --event-time s (5 s of
//              reversing read as forward, 1 m/s of odometry error)
//   kidnap     realistic world, kidnap two rows over along the row, no
//              rotation, at --event-time s
// Metrics (translation errors against the simulator's truth at every scan):
//   APE RMSE / max   from kWarmupS after the start to the end
//   RPE 1 m          translation RMSE over pose pairs 1 m of path apart
//                    (agriloc eval --delta 1 --delta-unit m)
//   yaw RMSE         [deg], same scans as APE
//   NDT rejected     NDT rejected / (accepted + rejected)
//   fault: peak error, recovery = time from the fault start until the error
//          stays below kRecoveredM for kSustainScans scans (0 if it never
//          left), lost = time with error above kLostM
//   kidnap: detected = path driven from the kidnap until the estimator shows
//          it (state not kTracking, position std above kConfidentStdM, or the
//          multi-hypothesis search active); recovered = path driven until the
//          error stays below kRecoveredM for kSustainScans scans
// Runs are deterministic (fixed seeds); --jobs runs several at once.

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "agriloc/config/config.hpp"
#include "agriloc/eval/metrics.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/sim/map_styles.hpp"
#include "agriloc/sim/simulator.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr double kStartOffsetM = 0.36;
constexpr double kStartOffsetYawRad = 3.0 * std::numbers::pi / 180.0;
constexpr double kStartStdXY = 0.5;
constexpr double kStartStdYaw = 0.25;
constexpr double kWarmupS = 5.0;
constexpr double kRecoveredM = 0.15;
constexpr double kLostM = 0.5;
constexpr double kConfidentStdM = 0.5;
constexpr int kSustainScans = 40;  // 1 s at 40 Hz
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

enum class Kind { kTrack, kFault, kKidnap };

/// --oracle-beams: drop the beams the simulator knows ended on the ground,
/// undergrowth or a random short return (the bound a beam classifier can reach).
bool g_oracle_beams = false;  // set once before the worker threads start

struct Case {
  std::string group;
  sim::WorldPreset world{sim::WorldPreset::kRealistic};
  double slope_deg{-1.0};  ///< < 0: the preset's terrain
  Kind kind{Kind::kTrack};
  double minutes{3.0};
  std::vector<sim::MapStyle> styles;
};

struct Metrics {
  double ape_rmse{NAN};
  double ape_max{NAN};
  double rpe_rmse{NAN};
  double yaw_rmse_deg{NAN};
  double ndt_reject{NAN};
  double peak_m{NAN};
  double recovery_s{NAN};
  double lost_s{NAN};
  double detect_m{NAN};
  double recover_m{NAN};
  double alarmed{NAN};  ///< fraction of scans (after the warm-up, before any event) flagged not tracking
};

struct Result {
  sim::MapStyle style{sim::MapStyle::kDisk};
  std::string mode;
  Metrics m{};
};

struct Job {
  const Case* c{nullptr};
  std::uint64_t seed{0};
  std::vector<Result> results;
  std::string error;
  double sim_s{0.0};
};

Pose2 start_pose(const Pose2& truth, std::uint64_t seed) {
  const double dir = 2.399963 * static_cast<double>(seed);  // golden angle: spread over seeds
  const double sign = seed % 2 == 0 ? -1.0 : 1.0;
  return {truth.x + kStartOffsetM * std::cos(dir), truth.y + kStartOffsetM * std::sin(dir),
          normalize_angle(truth.yaw + sign * kStartOffsetYawRad)};
}

Metrics localise(const sim::SimRun& run, const OccupancyGrid& map, config::Config cfg, const std::string& mode,
                 Kind kind, std::FILE* trace) {
  cfg.localizer.mode = mode == "amcl" ? localizer::Mode::kAmcl : localizer::Mode::kAmclNdt;
  localizer::Localizer loc(map, cfg.amcl, cfg.ndt, cfg.localizer, run.options.laser);
  Metrics m;
  if (run.scans.empty()) return m;
  const Pose2 s0 = start_pose(run.scans.front().map_T_base, run.options.seed);
  loc.init_gaussian(s0, Cov3{kStartStdXY * kStartStdXY, 0, 0, 0, kStartStdXY * kStartStdXY, 0, 0, 0,
                             kStartStdYaw * kStartStdYaw});
  const auto scan = std::make_unique<LaserScan>();
  const StampNs t0 = run.scans.front().stamp_ns;
  const StampNs t_warm = t0 + seconds_to_ns(kWarmupS);
  const StampNs t_event = run.truth.front().stamp_ns +
                          seconds_to_ns(kind == Kind::kFault ? run.fault_start_s : run.kidnap_time_s);
  std::vector<io::TumPose> gt;
  std::vector<io::TumPose> est;
  std::vector<double> err;
  std::vector<double> dist;
  std::vector<bool> alarm;
  std::vector<StampNs> stamps;
  double sse = 0.0, max_e = 0.0, sse_yaw = 0.0, d = 0.0;
  std::int64_t n = 0;
  Pose2 prev = run.scans.front().map_T_base;
  std::array<std::int64_t, 5> kind_seen{};
  std::array<std::int64_t, 5> kind_removed{};
  for (std::size_t i = 0; i < run.scans.size(); ++i) {
    const sim::ScanRecord& rec = run.scans[i];
    run.fill_scan(i, *scan);
    if (g_oracle_beams && !run.beam_kinds.empty()) {
      const std::size_t nb = run.beams();
      for (std::size_t b = 0; b < nb; ++b) {
        const auto k = static_cast<sim::BeamKind>(run.beam_kinds[i * nb + b]);
        if (k == sim::BeamKind::kGround || k == sim::BeamKind::kLow || k == sim::BeamKind::kClutter) {
          scan->ranges_m[b] = std::numeric_limits<float>::quiet_NaN();
        }
      }
    }
    OdometrySample odom;
    odom.stamp_ns = rec.stamp_ns;
    odom.odom_T_base = rec.odom_T_base;
    odom.vx_mps = rec.v_mps;
    odom.wz_radps = rec.w_radps;
    const localizer::LocalizerOutput& out = loc.process(odom, *scan);
    if (!run.beam_kinds.empty()) {
      const LaserScan& ps = loc.prepared_scan();
      const std::size_t nb = run.beams();
      for (std::size_t b = 0; b < nb; ++b) {
        if (!std::isfinite(scan->ranges_m[b])) continue;
        const auto k = std::min<std::size_t>(run.beam_kinds[i * nb + b], 4);
        ++kind_seen[k];
        if (!std::isfinite(ps.ranges_m[b])) ++kind_removed[k];
      }
    }
    const Pose2& e = out.pose.estimate.map_T_base;
    const double ex = std::hypot(e.x - rec.map_T_base.x, e.y - rec.map_T_base.y);
    const double step = std::hypot(rec.map_T_base.x - prev.x, rec.map_T_base.y - prev.y);
    if (step < 1.0) d += step;  // a kidnap jump is not driving
    prev = rec.map_T_base;
    err.push_back(ex);
    dist.push_back(d);
    stamps.push_back(rec.stamp_ns);
    if (trace != nullptr) {
      std::fprintf(trace, "%s,%.3f,%.4f,%.4f,%.4f,%d,%.4f,%d,%d\n", mode.c_str(),
                   ns_to_seconds(rec.stamp_ns - t0), rec.map_T_base.x, rec.map_T_base.y, ex,
                   static_cast<int>(out.pose.estimate.state), std::max(out.pose.std_dev[0], out.pose.std_dev[1]),
                   out.diag.ndt_accepted ? 1 : 0, out.diag.search_active ? 1 : 0);
    }
    alarm.push_back(out.pose.estimate.state != LocalizationState::kTracking || out.diag.search_active ||
                    std::max(out.pose.std_dev[0], out.pose.std_dev[1]) > kConfidentStdM);
    if (kind == Kind::kTrack && rec.stamp_ns >= t_warm) {
      sse += ex * ex;
      max_e = std::max(max_e, ex);
      const double ey = angle_diff(e.yaw, rec.map_T_base.yaw);
      sse_yaw += ey * ey;
      ++n;
      gt.push_back(io::TumPose::from_pose2(rec.stamp_ns, rec.map_T_base));
      est.push_back(io::TumPose::from_pose2(rec.stamp_ns, e));
    }
  }
  {
    std::int64_t judged_scans = 0, flagged = 0;
    for (std::size_t i = 0; i < stamps.size(); ++i) {
      if (stamps[i] < t_warm || (kind != Kind::kTrack && stamps[i] >= t_event)) continue;
      ++judged_scans;
      if (alarm[i]) ++flagged;
    }
    if (judged_scans > 0) m.alarmed = static_cast<double>(flagged) / static_cast<double>(judged_scans);
  }
  if (!run.beam_kinds.empty() && std::getenv("AGRILOC_BEAM_STATS") != nullptr) {
    std::fprintf(stderr, "seed %llu %s removed: trunk %.1f %% ground %.1f %% low %.1f %% clutter %.1f %%\n",
                 static_cast<unsigned long long>(run.options.seed), mode.c_str(),
                 100.0 * static_cast<double>(kind_removed[1]) / static_cast<double>(std::max<std::int64_t>(1, kind_seen[1])),
                 100.0 * static_cast<double>(kind_removed[2]) / static_cast<double>(std::max<std::int64_t>(1, kind_seen[2])),
                 100.0 * static_cast<double>(kind_removed[3]) / static_cast<double>(std::max<std::int64_t>(1, kind_seen[3])),
                 100.0 * static_cast<double>(kind_removed[4]) / static_cast<double>(std::max<std::int64_t>(1, kind_seen[4])));
  }
  const localizer::LocalizerOutput& last = loc.output();
  const auto judged = static_cast<double>(last.totals.ndt_accepted_total + last.totals.ndt_rejected_total);
  if (mode == "amcl-ndt" && judged > 0) m.ndt_reject = static_cast<double>(last.totals.ndt_rejected_total) / judged;
  if (kind == Kind::kTrack && n > 0) {
    m.ape_rmse = std::sqrt(sse / static_cast<double>(n));
    m.ape_max = max_e;
    m.yaw_rmse_deg = std::sqrt(sse_yaw / static_cast<double>(n)) * kRadToDeg;
    eval::EvalOptions eo;
    eo.delta = 1.0;
    eo.delta_unit = eval::DeltaUnit::kMeters;
    const eval::EvalResult r = eval::evaluate(gt, est, eo);
    m.rpe_rmse = r.rpe.stats.rmse;
    return m;
  }
  if ((kind == Kind::kFault && !run.odometry_fault) || (kind == Kind::kKidnap && !run.kidnapped)) return m;
  // Events: find the first scan at or after the event.
  std::size_t k0 = 0;
  while (k0 < stamps.size() && stamps[k0] < t_event) ++k0;
  if (k0 >= stamps.size()) return m;
  const auto sustained_below = [&](std::size_t from) -> std::size_t {
    int good = 0;
    for (std::size_t i = from; i < err.size(); ++i) {
      good = err[i] < kRecoveredM ? good + 1 : 0;
      if (good >= kSustainScans) return i + 1 - static_cast<std::size_t>(kSustainScans);
    }
    return err.size();
  };
  if (kind == Kind::kFault) {
    double peak = 0.0, lost = 0.0;
    for (std::size_t i = k0; i < err.size(); ++i) {
      peak = std::max(peak, err[i]);
      if (err[i] > kLostM) lost += 1.0 / run.options.laser.scan_rate_hz;
    }
    m.peak_m = peak;
    m.lost_s = lost;
    // Recovered: the first sustained good stretch that starts after the last bad scan
    // before it (a run that never leaves kRecoveredM recovers at once).
    std::size_t last_bad = k0;
    bool any_bad = false;
    for (std::size_t i = k0; i < err.size(); ++i) {
      if (err[i] >= kRecoveredM) {
        last_bad = i;
        any_bad = true;
      }
      if (any_bad && i >= last_bad + static_cast<std::size_t>(kSustainScans)) break;
    }
    const std::size_t rec = any_bad ? sustained_below(last_bad + 1) : k0;
    if (rec < err.size()) m.recovery_s = ns_to_seconds(stamps[rec] - stamps[k0]);
  } else {
    for (std::size_t i = k0; i < alarm.size(); ++i) {
      if (alarm[i]) {
        m.detect_m = dist[i] - dist[k0];
        break;
      }
    }
    // Recovered once the estimate follows the robot's new place.
    const std::size_t rec = sustained_below(k0);
    if (rec < err.size()) m.recover_m = dist[rec] - dist[k0];
  }
  return m;
}

void run_job(Job& j, const config::Config& cfg, double event_time_s, std::FILE* trace) {
  const Case& c = *j.c;
  sim::SimOptions o = sim::preset_options(c.world, j.seed);
  o.minutes = c.minutes;
  o.map_style = c.styles.front();
  if (c.slope_deg >= 0.0) o.field.slope_rms_deg = c.slope_deg;
  if (c.kind == Kind::kFault) o.timing.fault_start_s = event_time_s;
  if (c.kind == Kind::kKidnap) {
    o.scenario.kidnap_time_s = event_time_s;
    o.scenario.kidnap_two_rows = true;
  }
  const auto a = std::chrono::steady_clock::now();
  const sim::SimRun run = sim::simulate(o);
  j.sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
  for (sim::MapStyle style : c.styles) {
    OccupancyGrid other;
    if (style != o.map_style) other = sim::make_map(o, run.world, style, nullptr);
    const OccupancyGrid& map = style == o.map_style ? run.map : other;
    for (const char* mode : {"amcl", "amcl-ndt"}) j.results.push_back({style, mode, localise(run, map, cfg, mode, c.kind, trace)});
  }
}

std::string fmt(double v, const char* f = "%.3f") {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double worst(const std::vector<double>& v) {
  double w = NAN;
  for (double x : v) {
    if (!std::isnan(x) && (std::isnan(w) || x > w)) w = x;
  }
  return w;
}

std::string json_line(const Job& j, const Result& r) {
  std::ostringstream js;
  js << "{\"group\": \"" << j.c->group << "\", \"seed\": " << j.seed << ", \"style\": \"" << sim::to_string(r.style)
     << "\", \"mode\": \"" << r.mode << "\"";
  const auto f = [&js](const char* k, double v) {
    if (!std::isnan(v)) js << ", \"" << k << "\": " << fmt(v, "%.5f");
  };
  f("ape_rmse_m", r.m.ape_rmse);
  f("ape_max_m", r.m.ape_max);
  f("rpe_1m_rmse_m", r.m.rpe_rmse);
  f("yaw_rmse_deg", r.m.yaw_rmse_deg);
  f("ndt_rejected", r.m.ndt_reject);
  f("peak_m", r.m.peak_m);
  f("recovery_s", r.m.recovery_s);
  f("lost_s", r.m.lost_s);
  f("detect_m", r.m.detect_m);
  f("recover_m", r.m.recover_m);
  f("flagged", r.m.alarmed);
  js << "}";
  return js.str();
}

const Metrics* find(const Job& j, sim::MapStyle style, const std::string& mode) {
  for (const Result& r : j.results) {
    if (r.style == style && r.mode == mode) return &r.m;
  }
  return nullptr;
}

constexpr const char* kUsage = R"(usage: agriloc bench-accuracy [options]

Accuracy of AMCL and AMCL+NDT on the simulator's worlds (see docs/simulator.md):
realistic world x seeds, map-style invariance on the ideal and realistic worlds,
odometry-fault recovery and kidnap (two rows over) detection and recovery.
Every run starts 0.36 m / 3 deg off the truth; APE/yaw skip the first 5 s.

options:
  --groups a,b,...     realistic,styles,fault,kidnap (default: these four), realistic-flat
                       (the realistic world on flat ground: the tilt's share of the error)
  --seeds N            seeds of the realistic group (default 3)
  --first-seed S       first seed (default 1)
  --minutes M          length of the realistic runs (default 3)
  --style-seeds K      seeds of the styles group (default 1)
  --style-minutes M    length of the styles runs (default 2)
  --event-seeds E      seeds of the fault and kidnap groups (default 3)
  --event-minutes M    length of the fault and kidnap runs (default 2)
  --event-time T       fault / kidnap time [s] (default 60)
  --map-style S        map of the realistic, fault and kidnap groups (default slam)
  --trace OUT.csv      per-scan error of the first run (t, error, state, NDT accepted), both modes
  --config FILE        agriloc.yaml for the estimator (default: built-in defaults)
  --oracle-beams       drop the beams the simulator knows ended on the ground, undergrowth or a
                       random short return (the bound a beam classifier can reach)
  --jobs J             runs in parallel (default 2)
  --markdown OUT.md    write the tables
  --json OUT.json      write every run's metrics
)";

}  // namespace

int cmd_bench_accuracy(int argc, char** argv) {
  cli::Cli cli("agriloc bench-accuracy", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const std::string groups = cli.string("--groups", "realistic,styles,fault,kidnap");
  const auto seeds = cli.integer("--seeds", 3);
  const auto first_seed = cli.integer("--first-seed", 1);
  const double minutes = cli.real("--minutes", 3.0);
  const auto style_seeds = cli.integer("--style-seeds", 1);
  const double style_minutes = cli.real("--style-minutes", 2.0);
  const auto event_seeds = cli.integer("--event-seeds", 3);
  const double event_minutes = cli.real("--event-minutes", 2.0);
  const double event_time = cli.real("--event-time", 60.0);
  const auto config_path = cli.optional("--config");
  const auto jobs_n = cli.integer("--jobs", 2);
  const std::string style_name = cli.string("--map-style", "slam");
  const auto markdown = cli.optional("--markdown");
  const auto json = cli.optional("--json");
  const auto trace_path = cli.optional("--trace");
  g_oracle_beams = cli.flag("--oracle-beams");
  cli.finish();
  const auto bad = [](const std::string& what) { throw cli::CliError("agriloc bench-accuracy: " + what); };
  if (seeds < 1 || seeds > 1000 || style_seeds < 1 || style_seeds > 1000 || event_seeds < 1 || event_seeds > 1000) {
    bad("--seeds, --style-seeds and --event-seeds must be in [1, 1000]");
  }
  if (first_seed < 0) bad("--first-seed must be >= 0");
  if (!(minutes > 0.2 && minutes <= 60.0) || !(event_minutes > 0.2 && event_minutes <= 60.0) ||
      !(style_minutes > 0.2 && style_minutes <= 60.0)) {
    bad("--minutes, --style-minutes and --event-minutes must be in (0.2, 60]");
  }
  if (!(event_time >= 10.0 && event_time < event_minutes * 60.0 - 20.0)) {
    bad("--event-time must be >= 10 s and leave 20 s of the event run after it");
  }
  if (jobs_n < 1 || jobs_n > 64) bad("--jobs must be in [1, 64]");
  sim::MapStyle event_style = sim::MapStyle::kSlam;
  if (!sim::parse_map_style(style_name, event_style)) bad("unknown --map-style '" + style_name + "'");
  const config::Config cfg = config_path ? config::load_config(*config_path) : config::Config{};

  const std::vector<sim::MapStyle> all_styles{sim::MapStyle::kDisk, sim::MapStyle::kThinRing,
                                              sim::MapStyle::kThickRing, sim::MapStyle::kOuterBand,
                                              sim::MapStyle::kSlam};
  std::vector<Case> cases;
  std::stringstream gs(groups);
  std::string g;
  while (std::getline(gs, g, ',')) {
    if (g == "realistic") {
      cases.push_back({"realistic", sim::WorldPreset::kRealistic, -1.0, Kind::kTrack, minutes, {event_style}});
    } else if (g == "realistic-flat") {
      cases.push_back({"realistic-flat", sim::WorldPreset::kRealistic, 0.0, Kind::kTrack, minutes, {event_style}});
    } else if (g == "styles") {
      cases.push_back({"styles-ideal", sim::WorldPreset::kIdeal, -1.0, Kind::kTrack, style_minutes, all_styles});
      cases.push_back({"styles-realistic", sim::WorldPreset::kRealistic, -1.0, Kind::kTrack, style_minutes, all_styles});
    } else if (g == "fault") {
      cases.push_back({"fault", sim::WorldPreset::kRealistic, -1.0, Kind::kFault, event_minutes, {event_style}});
    } else if (g == "kidnap") {
      cases.push_back({"kidnap", sim::WorldPreset::kRealistic, -1.0, Kind::kKidnap, event_minutes, {event_style}});
    } else {
      bad("unknown group '" + g + "' (realistic, realistic-flat, styles, fault, kidnap)");
    }
  }
  std::vector<Job> jobs;
  for (const Case& c : cases) {
    const std::int64_t n = c.group.rfind("realistic", 0) == 0 ? seeds : (c.kind == Kind::kTrack ? style_seeds : event_seeds);
    for (std::int64_t s = 0; s < n; ++s) {
      Job j;
      j.c = &c;
      j.seed = static_cast<std::uint64_t>(first_seed + s);
      jobs.push_back(std::move(j));
    }
  }
  std::FILE* trace = nullptr;
  if (trace_path) {
    trace = std::fopen(trace_path->c_str(), "w");
    if (trace == nullptr) throw std::runtime_error(*trace_path + ": cannot write");
    std::fputs("mode,t_s,true_x,true_y,err_m,state,std_m,ndt_accepted,search_active\n", trace);
  }
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex mu;
  auto worker = [&]() {
    for (std::size_t k = next++; k < jobs.size(); k = next++) {
      Job& j = jobs[k];
      try {
        run_job(j, cfg, event_time, k == 0 ? trace : nullptr);
      } catch (const std::exception& e) {
        j.error = e.what();
      }
      const std::lock_guard<std::mutex> lock(mu);
      std::fprintf(stderr, "[%zu/%zu] %s seed %llu%s%s (simulated in %.1f s)\n", ++done, jobs.size(),
                   j.c->group.c_str(), static_cast<unsigned long long>(j.seed), j.error.empty() ? "" : ": ",
                   j.error.c_str(), j.sim_s);
      for (const Result& r : j.results) std::fprintf(stderr, "  %s\n", json_line(j, r).c_str());
    }
  };
  std::vector<std::thread> pool;
  for (std::int64_t t = 0; t < jobs_n; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (trace != nullptr) std::fclose(trace);

  std::ostringstream md;
  std::ostringstream js;
  js << "{\"runs\": [";
  bool first_js = true;
  bool any_error = false;
  for (const Job& j : jobs) {
    if (!j.error.empty()) {
      any_error = true;
      continue;
    }
    for (const Result& r : j.results) {
      js << (first_js ? "" : ",") << "\n  " << json_line(j, r);
      first_js = false;
    }
  }
  js << "\n]}\n";

  const auto jobs_of = [&](const std::string& group) {
    std::vector<const Job*> v;
    for (const Job& j : jobs) {
      if (j.c->group == group && j.error.empty()) v.push_back(&j);
    }
    return v;
  };
  for (const char* rg : {"realistic", "realistic-flat"}) {
    const auto v = jobs_of(rg);
    if (v.empty()) continue;
    md << (rg[9] == '-' ? "Realistic world on flat ground (" : "Realistic world (") << style_name << " map), " << fmt(minutes, "%.0f") << "-minute runs, start 0.36 m / 3 deg off\n\n"
       << "| seed | APE RMSE AMCL | APE RMSE AMCL+NDT | APE max AMCL | APE max AMCL+NDT | RPE 1 m AMCL | "
          "RPE 1 m AMCL+NDT | yaw RMSE AMCL [deg] | yaw RMSE AMCL+NDT [deg] | NDT rejected | flagged not tracking AMCL / AMCL+NDT |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    std::vector<std::vector<double>> cols(9);
    for (const Job* j : v) {
      const Metrics* a = find(*j, j->c->styles.front(), "amcl");
      const Metrics* b = find(*j, j->c->styles.front(), "amcl-ndt");
      const double vals[9] = {a->ape_rmse, b->ape_rmse, a->ape_max, b->ape_max, a->rpe_rmse, b->rpe_rmse,
                              a->yaw_rmse_deg, b->yaw_rmse_deg, 100.0 * b->ndt_reject};
      md << "| " << j->seed;
      for (int c = 0; c < 9; ++c) {
        md << " | " << fmt(vals[c], c >= 6 ? (c == 8 ? "%.1f %%" : "%.2f") : "%.4f");
        cols[static_cast<std::size_t>(c)].push_back(vals[c]);
      }
      md << " | " << fmt(100.0 * a->alarmed, "%.1f %%") << " / " << fmt(100.0 * b->alarmed, "%.1f %%") << " |\n";
    }
    for (const char* agg : {"median", "worst"}) {
      md << "| **" << agg << "**";
      for (int c = 0; c < 9; ++c) {
        const auto& col = cols[static_cast<std::size_t>(c)];
        const double x = agg[0] == 'm' ? median(col) : worst(col);
        md << " | " << fmt(x, c >= 6 ? (c == 8 ? "%.1f %%" : "%.2f") : "%.4f");
      }
      md << " | |\n";
    }
    md << "\n";
  }
  for (const char* group : {"styles-ideal", "styles-realistic"}) {
    const auto v = jobs_of(group);
    if (v.empty()) continue;
    md << "Map-style invariance, " << (group[7] == 'i' ? "ideal" : "realistic") << " world, "
       << fmt(style_minutes, "%.0f") << "-minute runs (APE RMSE [m], median over " << v.size() << " seed(s))\n\n"
       << "| map style | AMCL | AMCL+NDT | AMCL+NDT APE max | AMCL+NDT RPE 1 m | NDT rejected |\n|---|---|---|---|---|---|\n";
    double lo = NAN, hi = NAN;
    for (sim::MapStyle st : all_styles) {
      std::vector<double> a, b, bm, br, rj;
      for (const Job* j : v) {
        a.push_back(find(*j, st, "amcl")->ape_rmse);
        const Metrics* n = find(*j, st, "amcl-ndt");
        b.push_back(n->ape_rmse);
        bm.push_back(n->ape_max);
        br.push_back(n->rpe_rmse);
        rj.push_back(100.0 * n->ndt_reject);
      }
      const double mb = median(b);
      lo = std::isnan(lo) ? mb : std::min(lo, mb);
      hi = std::isnan(hi) ? mb : std::max(hi, mb);
      md << "| " << sim::to_string(st) << " | " << fmt(median(a), "%.4f") << " | " << fmt(mb, "%.4f") << " | "
         << fmt(median(bm), "%.4f") << " | " << fmt(median(br), "%.4f") << " | " << fmt(median(rj), "%.1f %%") << " |\n";
    }
    md << "\nAMCL+NDT spread over the styles: " << fmt(hi - lo, "%.4f") << " m\n\n";
  }
  if (const auto v = jobs_of("fault"); !v.empty()) {
    md << "Odometry fault at " << fmt(event_time, "%.0f") << " s (5 s reversing read as forward): peak error, "
       << "recovery (error < " << fmt(kRecoveredM, "%.2f") << " m for 1 s, from the fault start), time lost (> "
       << fmt(kLostM, "%.1f") << " m)\n\n"
       << "| seed | peak AMCL | peak AMCL+NDT | recovery AMCL | recovery AMCL+NDT | lost AMCL | lost AMCL+NDT |\n"
       << "|---|---|---|---|---|---|---|\n";
    for (const Job* j : v) {
      const Metrics* a = find(*j, j->c->styles.front(), "amcl");
      const Metrics* b = find(*j, j->c->styles.front(), "amcl-ndt");
      md << "| " << j->seed << " | " << fmt(a->peak_m, "%.2f m") << " | " << fmt(b->peak_m, "%.2f m") << " | "
         << fmt(a->recovery_s, "%.1f s") << " | " << fmt(b->recovery_s, "%.1f s") << " | " << fmt(a->lost_s, "%.1f s")
         << " | " << fmt(b->lost_s, "%.1f s") << " |\n";
    }
    md << "\n";
  }
  if (const auto v = jobs_of("kidnap"); !v.empty()) {
    md << "Kidnap two rows over along the row at " << fmt(event_time, "%.0f")
       << " s: path driven until detected / recovered (error < " << fmt(kRecoveredM, "%.2f") << " m for 1 s)\n\n"
       << "| seed | detected AMCL | detected AMCL+NDT | recovered AMCL | recovered AMCL+NDT | flagged before the kidnap AMCL / AMCL+NDT |\n|---|---|---|---|---|---|\n";
    for (const Job* j : v) {
      const Metrics* a = find(*j, j->c->styles.front(), "amcl");
      const Metrics* b = find(*j, j->c->styles.front(), "amcl-ndt");
      md << "| " << j->seed << " | " << fmt(a->detect_m, "%.1f m") << " | " << fmt(b->detect_m, "%.1f m") << " | "
         << fmt(a->recover_m, "%.1f m") << " | " << fmt(b->recover_m, "%.1f m") << " | "
         << fmt(100.0 * a->alarmed, "%.1f %%") << " / " << fmt(100.0 * b->alarmed, "%.1f %%") << " |\n";
    }
    md << "\n(- = not within the run. Detected: the first scan after the kidnap flagged not tracking (state not\n"
          "kTracking, std above 0.5 m or the search active); it reads 0 m when the estimator was flagging already.)\n";
  }
  for (const Job& j : jobs) {
    if (!j.error.empty()) {
      std::fprintf(stderr, "agriloc bench-accuracy: %s seed %llu failed: %s\n", j.c->group.c_str(),
                   static_cast<unsigned long long>(j.seed), j.error.c_str());
    }
  }
  std::fputs(md.str().c_str(), stdout);
  if (markdown) {
    std::ofstream f(*markdown);
    f << md.str();
    if (!f) throw std::runtime_error(*markdown + ": cannot write");
  }
  if (json) {
    std::ofstream f(*json);
    f << js.str();
    if (!f) throw std::runtime_error(*json + ": cannot write");
  }
  return any_error ? 1 : 0;
}

}  // namespace agriloc::tools
