// agriloc replay: run the estimator over a CARMEN log as fast as possible and
// write one TUM pose per processed scan.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "agriloc/bag/replay_source.hpp"
#include "agriloc/bench/coverage.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/mapstore/map_source.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "agriloc/config/config.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc replay --map MAP.yaml --log RUN.clf --out EST.tum [options]
       agriloc replay --map MAP.yaml --bag PATH --out EST.tum [options]

Runs the estimator over a CARMEN log or a rosbag2 bag as fast as it can and
writes one TUM pose per processed laser scan, stamped with the scan's stamp.

options:
  --map FILE              map_server YAML, or a compiled .agrimap (agriloc map compile)
  --log FILE              CARMEN log (FLASER / ROBOTLASER1 / RAWLASER + ODOM)
  --bag PATH              rosbag2 bag: a folder with metadata.yaml, or one
                          .mcap (chunks none/lz4/zstd) or .db3 file
  --scan-topic T          bag: sensor_msgs/LaserScan topic (default /scan, or
                          the only LaserScan topic)
  --odom-topic T          bag: nav_msgs/Odometry topic, or a TFMessage topic
                          (/tf) holding odom -> base transforms (default /odom
                          if present, else /tf)
  --odom-frame F          bag, odometry from tf: parent frame (default odom)
  --base-frame F          bag: robot frame (default: the Odometry child frame,
                          base_link for tf)
  --imu-topic T           bag: sensor_msgs/Imu topic; each odometry step takes
                          its heading change from the gyro (angular_velocity.z)
  --out FILE              TUM trajectory to write
  --cov-out FILE          covariance sidecar: per scan the pose, the upper
                          triangle of its x, y, yaw covariance and the state
                          (for agriloc bench-coverage)
  --initial-pose X,Y,YAW  start pose [m, m, rad]
  --initial-std SX,SY,SYAW  its standard deviation (default 0.5,0.5,0.25)
  --global                global localisation instead of an initial pose
  --config FILE           agriloc.yaml (laser, amcl, ndt, localizer, log sections)
  --mode amcl|amcl-ndt    estimator pipeline (default amcl-ndt, or the config's)
  --fusion NAME           paper|observable|inject|none (default: the config's)
  --seed N                AMCL random seed (default: the config's, 42)
  --skip-until T          ignore scans stamped before T [s]
  --start-at-gt GT.tum    skip scans before the first reference pose and start
                          there (unless --initial-pose / --global)
  --max-scans N           stop after N processed scans
  --stats-json FILE       write a JSON summary
  --quiet                 no summary on stderr

Without --initial-pose, --global or --start-at-gt the first TRUEPOS record of
the log is the start pose. Odometry is the robot pose carried by the laser
records (FLASER odom pose, ROBOTLASER1 robot pose); for RAWLASER records the
ODOM records are interpolated at the scan stamp.

From a bag, each LaserScan is paired with the odometry at its header stamp
(interpolated between samples), the laser mount comes from /tf_static, and a
start pose must be given (--initial-pose, --start-at-gt or --global).
)";

struct OdomPoint {
  StampNs stamp_ns{0};
  Pose2 pose{};
  double tv{0.0};
  double rv{0.0};
};

std::optional<OdomPoint> interpolate(const std::vector<OdomPoint>& v, StampNs t) {
  if (v.empty() || t < v.front().stamp_ns || t > v.back().stamp_ns) return std::nullopt;
  const auto it = std::lower_bound(v.begin(), v.end(), t,
                                   [](const OdomPoint& p, StampNs s) { return p.stamp_ns < s; });
  if (it->stamp_ns == t || it == v.begin()) return *it;
  const OdomPoint& b = *it;
  const OdomPoint& a = *(it - 1);
  const double u = static_cast<double>(t - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  OdomPoint r;
  r.stamp_ns = t;
  r.pose = {a.pose.x + u * (b.pose.x - a.pose.x), a.pose.y + u * (b.pose.y - a.pose.y),
            normalize_angle(a.pose.yaw + u * angle_diff(b.pose.yaw, a.pose.yaw))};
  r.tv = a.tv + u * (b.tv - a.tv);
  r.rv = a.rv + u * (b.rv - a.rv);
  return r;
}

struct Settings {
  LaserParams laser{};
  amcl::AmclParams amcl{};
  ndt::NdtParams ndt{};
  localizer::LocalizerParams localizer{};
  io::LogParams log{};
  std::int64_t max_cells{100'000'000};
};

}  // namespace

int cmd_replay(int argc, char** argv) {
  cli::Cli cli("agriloc replay", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const std::string map_path = cli.required("--map", "MAP.yaml");
  const auto log_opt = cli.optional("--log");
  const auto bag_path = cli.optional("--bag");
  bag::BagReplayOptions bag_options;
  bag_options.scan_topic = cli.string("--scan-topic", "");
  bag_options.odom_topic = cli.string("--odom-topic", "");
  bag_options.odom_frame = cli.string("--odom-frame", bag_options.odom_frame);
  bag_options.base_frame = cli.string("--base-frame", "");
  bag_options.imu_topic = cli.string("--imu-topic", "");
  const std::string out_path = cli.required("--out", "EST.tum");
  const auto cov_out = cli.optional("--cov-out");
  const auto initial_pose = cli.real_list("--initial-pose", 3);
  const auto initial_std = cli.real_list("--initial-std", 3);
  const bool global = cli.flag("--global");
  const auto config_path = cli.optional("--config");
  const auto mode = cli.optional("--mode");
  const auto fusion = cli.optional("--fusion");
  const auto seed = cli.optional("--seed");
  const auto skip_until = cli.optional("--skip-until");
  const auto start_at_gt = cli.optional("--start-at-gt");
  const std::int64_t max_scans = cli.integer("--max-scans", -1);
  const auto stats_json = cli.optional("--stats-json");
  const bool quiet = cli.flag("--quiet");
  cli.finish();

  if (!log_opt && !bag_path) throw cli::CliError("agriloc replay: give --log RUN.clf or --bag PATH");
  if (log_opt && bag_path) throw cli::CliError("agriloc replay: --log and --bag exclude each other");
  const std::string log_path = log_opt.value_or("");
  if (global && initial_pose) throw cli::CliError("agriloc replay: --global and --initial-pose exclude each other");
  const auto mode_value = mode ? parse_name<localizer::Mode>(*mode) : std::nullopt;
  if (mode && !mode_value) {
    throw cli::CliError("agriloc replay: --mode must be amcl or amcl-ndt, not '" + *mode + "'");
  }
  const auto fusion_value = fusion ? parse_name<localizer::Fusion>(*fusion) : std::nullopt;
  if (fusion && !fusion_value) {
    throw cli::CliError("agriloc replay: --fusion must be one of " + names_text<localizer::Fusion>() + ", not '" +
                        *fusion + "'");
  }

  Settings s;
  if (config_path) {
    const config::Config c = config::load_config(*config_path);
    for (const auto& n : c.notes) std::fprintf(stderr, "note: %s\n", n.c_str());
    s.laser = c.laser;
    s.amcl = c.amcl;
    s.ndt = c.ndt;
    s.localizer = c.localizer;
    s.log = c.log;
    s.max_cells = c.map.max_cells;
  }
  if (mode_value) s.localizer.mode = *mode_value;
  if (fusion_value) s.localizer.fusion = *fusion_value;
  if (seed) s.amcl.seed = cli::parse_integer(*seed, "--seed");
  std::array<double, 3> sd{0.5, 0.5, 0.25};
  if (initial_std) {
    for (std::size_t i = 0; i < 3; ++i) {
      if (!((*initial_std)[i] > 0.0)) throw cli::CliError("agriloc replay: --initial-std values must be > 0");
      sd[i] = (*initial_std)[i];
    }
  }
  StampNs skip_ns = std::numeric_limits<StampNs>::min();
  if (skip_until) {
    if (!io::parse_stamp_ns(*skip_until, skip_ns)) {
      throw cli::CliError("agriloc replay: --skip-until: '" + *skip_until + "' is not a time in seconds");
    }
  }
  std::optional<Pose2> start_pose;
  if (initial_pose) start_pose = Pose2{(*initial_pose)[0], (*initial_pose)[1], (*initial_pose)[2]};
  if (start_at_gt) {
    const std::vector<io::TumPose> gt = io::read_tum(*start_at_gt);
    if (gt.empty()) throw std::runtime_error(*start_at_gt + ": no poses");
    skip_ns = std::max(skip_ns, gt.front().stamp_ns);
    if (!start_pose && !global) start_pose = gt.front().pose();
  }

  const OccupancyGrid map = mapstore::load_occupancy(map_path, s.max_cells);  // YAML or .agrimap

  // Pre-pass: ODOM records (for lasers without odometry), the first TRUEPOS,
  // the laser mounting, and the scan count for progress.
  std::vector<OdomPoint> odoms;
  std::optional<Pose2> first_truth;
  std::optional<Pose2> base_T_laser;
  std::int64_t total_scans = 0;
  std::optional<bag::BagReplaySource> bag_src;
  if (bag_path) {
    bag_src.emplace(*bag_path, bag_options);
    total_scans = bag_src->scan_count();
    if (bag_src->base_T_laser()) {
      const Pose2& m = *bag_src->base_T_laser();
      s.laser.base_T_laser = {m.x, m.y, m.yaw};
    } else if (!quiet) {
      std::fprintf(stderr, "replay: /tf_static does not link %s to %s: laser mount from the configuration\n",
                   bag_src->base_frame().c_str(), bag_src->laser_frame().c_str());
    }
  } else {
    io::CarmenReader pre(log_path, s.log);
    auto rec = std::make_unique<io::CarmenRecord>();
    while (pre.next(*rec)) {
      if (rec->kind == io::CarmenKind::kOdom) {
        odoms.push_back({rec->stamp_ns, rec->odom_pose, rec->tv_mps, rec->rv_radps});
      } else if (rec->kind == io::CarmenKind::kTruePos) {
        if (!first_truth && rec->stamp_ns >= skip_ns) first_truth = rec->true_pose;
      } else if (rec->is_laser() && rec->stamp_ns >= skip_ns) {
        ++total_scans;
        if (!base_T_laser && rec->kind != io::CarmenKind::kRawLaser) {
          base_T_laser = rec->odom_pose.between(rec->laser_pose);
        }
      }
    }
    for (const auto& d : pre.diagnostics()) std::fprintf(stderr, "warning: %s\n", pre.format(d).c_str());
    std::stable_sort(odoms.begin(), odoms.end(),
                     [](const OdomPoint& a, const OdomPoint& b) { return a.stamp_ns < b.stamp_ns; });
  }
  if (!bag_src && base_T_laser && std::hypot(base_T_laser->x, base_T_laser->y) < 5.0) {
    s.laser.base_T_laser = {base_T_laser->x, base_T_laser->y, base_T_laser->yaw};
  }
  if (!start_pose && !global) {
    if (bag_src) {
      throw cli::CliError("agriloc replay: a bag carries no reference pose: give --initial-pose, --start-at-gt or --global");
    }
    if (!first_truth) {
      throw cli::CliError("agriloc replay: the log has no TRUEPOS record: give --initial-pose, --start-at-gt or --global");
    }
    start_pose = first_truth;
  }

  localizer::Localizer loc(map, s.amcl, s.ndt, s.localizer, s.laser);
  if (global) {
    loc.init_global();
  } else {
    loc.init_gaussian(*start_pose, Cov3{sd[0] * sd[0], 0, 0, 0, sd[1] * sd[1], 0, 0, 0, sd[2] * sd[2]});
  }

  io::TumWriter out(out_path);
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> cov_file(nullptr, &std::fclose);
  if (cov_out) {
    cov_file.reset(std::fopen(cov_out->c_str(), "w"));
    if (!cov_file) throw std::runtime_error(*cov_out + ": cannot open for writing");
    std::fputs("# agriloc covariance sidecar: stamp_s x y yaw var_x cov_xy cov_xyaw var_y cov_yyaw var_yaw state\n",
               cov_file.get());
  }
  std::int64_t no_odometry = 0;
  std::optional<io::CarmenReader> reader;
  if (!bag_src) reader.emplace(log_path, s.log);
  auto rec = std::make_unique<io::CarmenRecord>();
  auto bag_scan = std::make_unique<LaserScan>();
  // The next scan to process (at or after --skip-until) and its odometry.
  auto next_input = [&](OdometrySample& odom, const LaserScan*& scan) -> bool {
    if (bag_src) {
      while (bag_src->next(odom, *bag_scan)) {
        if (bag_scan->stamp_ns < skip_ns) continue;
        scan = bag_scan.get();
        return true;
      }
      return false;
    }
    while (reader->next(*rec)) {
      if (!rec->is_laser() || rec->stamp_ns < skip_ns) continue;
      odom = OdometrySample{};
      odom.stamp_ns = rec->stamp_ns;
      if (rec->kind == io::CarmenKind::kRawLaser) {
        const auto o = interpolate(odoms, rec->stamp_ns);
        if (!o) {
          ++no_odometry;
          continue;
        }
        odom.odom_T_base = o->pose;
        odom.vx_mps = o->tv;
        odom.wz_radps = o->rv;
      } else {
        odom.odom_T_base = rec->odom_pose;
        odom.vx_mps = rec->tv_mps;
        odom.wz_radps = rec->rv_radps;
      }
      scan = &rec->scan;
      return true;
    }
    return false;
  };
  const bool tty = isatty(STDERR_FILENO) != 0 && !quiet;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_progress = t0;
  double process_s = 0.0;
  double process_max_s = 0.0;
  std::int64_t scans = 0;
  OdometrySample odom;
  const LaserScan* scan = nullptr;
  while (next_input(odom, scan)) {
    if (max_scans >= 0 && scans >= max_scans) break;
    const auto a = std::chrono::steady_clock::now();
    const localizer::LocalizerOutput& o = loc.process(odom, *scan);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    process_s += dt;
    process_max_s = std::max(process_max_s, dt);
    out.write(scan->stamp_ns, o.pose.estimate.map_T_base);
    if (cov_file) {
      const bench::CovRecord r{scan->stamp_ns, o.pose.estimate.map_T_base, o.pose.estimate.cov, o.pose.estimate.state};
      const localizer::CovarianceInputs& ci = loc.covariance_model().last_inputs();
      // Trailing columns for calibration work: the model's inputs.
      std::fprintf(cov_file.get(), "%s %d %.6g %.4f %.6g %.6g %.6g %.6g %.6g %.6g %.6g\n",
                   bench::format_cov_record(r).c_str(), static_cast<int>(ci.source), ci.fitness_m2,
                   ci.inlier_fraction, ci.ndt_cov[0], ci.ndt_cov[4], ci.ndt_cov[8], ci.amcl_cov[0], ci.amcl_cov[4],
                   ci.amcl_cov[8], std::hypot(ci.published.x - ci.amcl_pose.x, ci.published.y - ci.amcl_pose.y));
    }
    ++scans;
    if (tty && std::chrono::steady_clock::now() - last_progress > std::chrono::milliseconds(250)) {
      last_progress = std::chrono::steady_clock::now();
      std::fprintf(stderr, "\rreplay: %lld / %lld scans (%.0f%%)", static_cast<long long>(scans),
                   static_cast<long long>(total_scans),
                   total_scans > 0 ? 100.0 * static_cast<double>(scans) / static_cast<double>(total_scans) : 0.0);
    }
  }
  out.close();
  if (cov_file && std::fclose(cov_file.release()) != 0) throw std::runtime_error(*cov_out + ": write failed");
  if (bag_src) no_odometry = bag_src->stats().skipped_no_odometry;
  // What the reader skipped and why, always (also with --quiet): a log that
  // lost lines must never look clean.
  if (reader) {
    std::fprintf(stderr, "replay: input skipped: %s; %lld laser records without odometry\n",
                 reader->stats().summary().c_str(), static_cast<long long>(no_odometry));
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (tty) std::fputs("\r\033[K", stderr);
  const localizer::LocalizerOutput& o = loc.output();
  const double rate = wall_s > 0.0 ? static_cast<double>(scans) / wall_s : 0.0;
  const double mean_ms = scans > 0 ? 1e3 * process_s / static_cast<double>(scans) : 0.0;
  if (!quiet) {
    std::fprintf(stderr,
                 "replay: %s (%s, fusion %s): %lld scans in %.2f s (%.0f scans/s), estimator %.3f ms/scan mean, "
                 "%.3f ms max; %llu filter updates; NDT accepted %llu, rejected %llu, re-seeded %llu; "
                 "poses before their filter update %llu, late corrections %llu\n",
                 out_path.c_str(), name_of(s.localizer.mode).data(), name_of(s.localizer.fusion).data(),
                 static_cast<long long>(scans), wall_s, rate, mean_ms, 1e3 * process_max_s,
                 static_cast<unsigned long long>(o.totals.filter_updates),
                 static_cast<unsigned long long>(o.totals.ndt_accepted_total),
                 static_cast<unsigned long long>(o.totals.ndt_rejected_total),
                 static_cast<unsigned long long>(o.totals.reseeds_total),
                 static_cast<unsigned long long>(o.totals.early_poses_total),
                 static_cast<unsigned long long>(o.totals.late_corrections_total));
    std::fprintf(stderr, "replay: scan filter removed %.2f %% of the beams (extended surfaces not in the map)\n",
                 loc.beams_total() > 0 ? 100.0 * static_cast<double>(loc.removed_beams_total()) /
                                             static_cast<double>(loc.beams_total())
                                       : 0.0);
    if (bag_src && (bag_src->stats().bad_scans > 0 || bag_src->stats().bad_odometry > 0)) {
      std::fprintf(stderr, "replay: %lld scan and %lld odometry messages could not be decoded (first: %s)\n",
                   static_cast<long long>(bag_src->stats().bad_scans),
                   static_cast<long long>(bag_src->stats().bad_odometry), bag_src->stats().first_fault.c_str());
    }
    if (no_odometry > 0) {
      std::fprintf(stderr, "replay: %lld scans skipped (no odometry at their stamp)\n",
                   static_cast<long long>(no_odometry));
    }
  }
  if (stats_json) {
    std::FILE* f = std::fopen(stats_json->c_str(), "w");
    if (f == nullptr) throw std::runtime_error(*stats_json + ": cannot open for writing");
    std::fprintf(f,
                 "{\"mode\": \"%s\", \"fusion\": \"%s\", \"scans\": %lld, \"wall_s\": %.6f, \"scans_per_s\": %.3f, "
                 "\"estimator_mean_ms\": %.6f, \"estimator_max_ms\": %.6f, \"filter_updates\": %llu, "
                 "\"ndt_accepted\": %llu, \"ndt_rejected\": %llu, \"reseeds\": %llu, \"early_poses\": %llu, "
                 "\"late_corrections\": %llu, \"skipped_no_odometry\": %lld}\n",
                 name_of(s.localizer.mode).data(), name_of(s.localizer.fusion).data(), static_cast<long long>(scans), wall_s, rate,
                 mean_ms, 1e3 * process_max_s, static_cast<unsigned long long>(o.totals.filter_updates),
                 static_cast<unsigned long long>(o.totals.ndt_accepted_total),
                 static_cast<unsigned long long>(o.totals.ndt_rejected_total),
                 static_cast<unsigned long long>(o.totals.reseeds_total),
                 static_cast<unsigned long long>(o.totals.early_poses_total),
                 static_cast<unsigned long long>(o.totals.late_corrections_total), static_cast<long long>(no_odometry));
    if (std::fclose(f) != 0) throw std::runtime_error(*stats_json + ": write failed");
  }
  if (scans == 0) {
    // A start-up failure like any other: say why, naming the input (the
    // trajectory file is written, empty).
    const std::string input = bag_path ? *bag_path : log_path;
    throw std::runtime_error(input + ": no scan processed (" + std::to_string(no_odometry) +
                             " skipped without odometry at their stamp; check --skip-until, --start-at-gt and "
                             "--max-scans)");
  }
  return 0;
}

}  // namespace agriloc::tools
