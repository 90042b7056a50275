// agriloc sim: simulate a palm-oil plantation run.
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "agriloc/config/config.hpp"
#include "agriloc/sim/simulator.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc sim --out DIR [options]

Simulates a Clearpath Husky with a Hokuyo UTM-30LX driving through a palm-oil
plantation (126.75 m x 100.7 m, 1.5 m trunks on a 9 m triangular grid) and writes
  DIR/map.yaml, DIR/map.pgm   the map (0.05 m cells) rasterised from the surveyed palms
  DIR/run.clf                 CARMEN log: PARAM, ODOM (50 Hz), ROBOTLASER1 + TRUEPOS (40 Hz)
  DIR/gt.tum                  ground truth, one pose per logged scan (TUM)
  DIR/can.log                 the same wheel speeds as Lynx FEEDBACK frames (candump -l)
Same options and seed, same bytes.

options:
  --out DIR            output directory (created)
  --seed N             random seed (default 1)
  --world ideal|realistic
                       ideal (default): flat ground, circular trunks, laser at the base origin,
                       every beam from the stamp pose, the map drawn from the survey as disks.
                       realistic: terrain with 2.5 deg RMS slope, oil palms with frond bases in a
                       spiral and leaning trunks, undergrowth and fallen fronds not in the map,
                       ground strikes and mixed pixels, laser 0.35 m ahead and 0.45 m up, motion
                       skew, odometry 10 ms late with jitter, slip, an IMU, and a SLAM-built map;
                       also writes DIR/gt_6dof.tum (true x y z and roll/pitch/yaw quaternion)
  --map-style disk|thin-ring|thick-ring|outer-band|slam
                       how the map is made (default: disk on ideal, slam on realistic)
  --minutes M          driving time (default 4)
  --speed V            cruise speed [m/s] (default 1.0)
  --config FILE        take the laser (base_T_laser, beams, angles, ranges, rate) and wheel (can)
                       parameters from an agriloc.yaml (default: built-in defaults)
scenario options (each reproducible with the seed):
  --grid irregular|perfect   planting grid: jitter + 5 % missing palms (default), or perfect (aliasing)
  --clutter F          fraction of beams returning short: fronds, weeds, ground strikes (0..0.2, default 0.02)
  --dynamic N          N moving people / vehicles not in the map (default 0)
  --map-change F       fraction of palms felled or replanted since mapping (0..0.5, default 0)
  --kidnap T           at T seconds the robot is carried elsewhere (odometry sees nothing)
  --slip-bursts N      N strong odometry slip bursts (default 0)
  --drop-scans F       fraction of scans dropped, in bursts (0..0.5, default 0)
  --motion-skew        take every beam from the pose at its own time in the 25 ms sweep
  --kidnap-two-rows    with --kidnap: move the robot two rows over along the row, no rotation
  --odom-fault T       at T s (first lane pass after it) reverse for 5 s at 0.5 m/s while the
                       wheel odometry reads forward (a sign fault: 1 m/s of odometry error)
  --odom-latency S     ODOM stamped S seconds after the motion (default 0; realistic 0.010)
  --odom-jitter S      plus |N(0, S)| per sample (default 0; realistic 0.002)
  --slope-deg D        realistic: RMS terrain slope [deg] (default 2.5; 0 = flat)
)";

}  // namespace

int cmd_sim(int argc, char** argv) {
  cli::Cli cli("agriloc sim", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const std::string out = cli.required("--out", "DIR");
  const std::int64_t seed = cli.integer("--seed", 1);
  if (seed < 0) throw cli::CliError("agriloc sim: --seed must be >= 0");
  const std::string world = cli.string("--world", "ideal");
  sim::WorldPreset preset = sim::WorldPreset::kIdeal;
  if (!sim::parse_world_preset(world, preset)) {
    throw cli::CliError("agriloc sim: --world must be 'ideal' or 'realistic', got '" + world + "'");
  }
  sim::SimOptions o = sim::preset_options(preset, static_cast<std::uint64_t>(seed));
  if (const auto style = cli.optional("--map-style")) {
    if (!sim::parse_map_style(*style, o.map_style)) {
      throw cli::CliError("agriloc sim: --map-style must be disk, thin-ring, thick-ring, outer-band or slam, got '" +
                          *style + "'");
    }
  }
  if (const auto cfg = cli.optional("--config")) {
    const config::Config c = config::load_config(*cfg);
    const auto mount = o.laser.base_T_laser;
    o.laser = c.laser;
    o.can = c.can;
    if (preset == sim::WorldPreset::kRealistic) o.laser.base_T_laser = mount;
  }
  o.minutes = cli.real("--minutes", o.minutes);
  o.speed_mps = cli.real("--speed", o.speed_mps);
  const std::string grid = cli.string("--grid", "irregular");
  if (grid != "irregular" && grid != "perfect") {
    throw cli::CliError("agriloc sim: --grid must be 'irregular' or 'perfect', got '" + grid + "'");
  }
  o.scenario.perfect_grid = grid == "perfect";
  o.scenario.clutter_fraction = cli.real("--clutter", o.scenario.clutter_fraction);
  o.scenario.dynamic_objects = cli.integer("--dynamic", o.scenario.dynamic_objects);
  o.scenario.map_change_fraction = cli.real("--map-change", o.scenario.map_change_fraction);
  o.scenario.kidnap_time_s = cli.real("--kidnap", o.scenario.kidnap_time_s);
  o.scenario.slip_bursts = cli.integer("--slip-bursts", o.scenario.slip_bursts);
  o.scenario.drop_scan_fraction = cli.real("--drop-scans", o.scenario.drop_scan_fraction);
  if (cli.flag("--motion-skew")) o.laser_noise.motion_skew = true;
  o.scenario.kidnap_two_rows = cli.flag("--kidnap-two-rows");
  o.timing.fault_start_s = cli.real("--odom-fault", o.timing.fault_start_s);
  o.timing.latency_s = cli.real("--odom-latency", o.timing.latency_s);
  o.timing.jitter_s = cli.real("--odom-jitter", o.timing.jitter_s);
  o.field.slope_rms_deg = cli.real("--slope-deg", o.field.slope_rms_deg);
  cli.finish();
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw cli::CliError(std::string("agriloc sim: ") + e.what());
  }

  const auto t_start = std::chrono::steady_clock::now();
  const sim::SimRun run = sim::simulate(o);
  const auto t_sim = std::chrono::steady_clock::now();
  sim::write_run(run, out);
  const auto t_end = std::chrono::steady_clock::now();
  const auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };

  std::printf("agriloc sim: seed %llu, %.1f min, %.1f m driven\n", static_cast<unsigned long long>(o.seed),
              o.minutes, run.distance_m());
  std::printf("  plantation %.2f x %.2f m, %zu palms standing, %zu mapped (%lld felled, %lld replanted), %zu movers\n",
              run.world.width_m, run.world.height_m, run.world.trunks.size(), run.world.mapped_trunks.size(),
              static_cast<long long>(run.world.felled), static_cast<long long>(run.world.replanted),
              run.world.movers.size());
  std::printf("  map %d x %d cells at %.3f m\n", run.map.width(), run.map.height(), run.map.resolution());
  std::printf("  %zu scans logged (%lld dropped), %zu odometry samples\n", run.scans.size(),
              static_cast<long long>(run.dropped_scans), run.odometry.size());
  const double nb = static_cast<double>(std::max<std::int64_t>(1, run.beam_stats.beams));
  std::printf("  beams: %.2f %% clutter, %.2f %% dropouts, %.2f %% on movers\n",
              100.0 * static_cast<double>(run.beam_stats.clutter) / nb,
              100.0 * static_cast<double>(run.beam_stats.dropouts) / nb,
              100.0 * static_cast<double>(run.beam_stats.dynamic) / nb);
  if (run.world.realistic) {
    std::printf("  realistic: %.2f %% ground strikes, %.2f %% on undergrowth/fronds, %.2f %% mixed pixels, %zu IMU samples\n",
                100.0 * static_cast<double>(run.beam_stats.ground) / nb,
                100.0 * static_cast<double>(run.beam_stats.low) / nb,
                100.0 * static_cast<double>(run.beam_stats.mixed) / nb, run.imu.size());
  }
  if (preset != sim::WorldPreset::kIdeal || o.map_style != sim::MapStyle::kDisk) {
    std::printf("  map style %s", sim::to_string(o.map_style));
  }
  if (o.map_style == sim::MapStyle::kSlam) {
    std::printf(" (mapping drive %.0f m, %lld scans, SLAM error RMS %.3f m / %.3f deg)", run.slam.distance_m,
                static_cast<long long>(run.slam.scans), run.slam.xy_error_rms_m,
                run.slam.yaw_error_rms_rad * 180.0 / 3.14159265358979);
  }
  if (preset != sim::WorldPreset::kIdeal || o.map_style != sim::MapStyle::kDisk) std::printf("\n");
  if (run.odometry_fault) {
    std::printf("  odometry fault from %.3f s to %.3f s (reversing, odometry reads forward)\n", run.fault_start_s,
                run.fault_end_s);
  }
  if (run.kidnapped) {
    std::printf("  kidnapped at %.3f s: (%.2f, %.2f, %.2f) -> (%.2f, %.2f, %.2f)\n", run.kidnap_time_s,
                run.kidnap_from.x, run.kidnap_from.y, run.kidnap_from.yaw, run.kidnap_to.x, run.kidnap_to.y,
                run.kidnap_to.yaw);
  }
  const Pose2& p0 = run.truth.front().map_T_base;
  std::printf("  initial pose %.3f,%.3f,%.4f (for agriloc replay --initial-pose)\n", p0.x, p0.y, p0.yaw);
  std::printf("  simulated in %.2f s, written in %.2f s to %s/\n", secs(t_start, t_sim), secs(t_sim, t_end),
              out.c_str());
  return 0;
}

}  // namespace agriloc::tools
