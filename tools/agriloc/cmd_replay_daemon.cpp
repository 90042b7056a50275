// agriloc replay-daemon: run agrilocd end to end on a simulated directory through the fakes.
#include <cstdio>
#include <string>

#include "cli.hpp"
#include "commands.hpp"

#include "agriloc/config/config.hpp"
#include "agriloc/daemon/replay.hpp"

namespace agriloc::tools {

int cmd_replay_daemon(int argc, char** argv) {
  cli::Cli c("agriloc replay-daemon", argc, argv);
  if (c.help()) {
    std::printf(
        "usage: agriloc replay-daemon --dir SIMDIR --out EST.tum [--initial-pose X,Y,YAW] [--speed X]\n"
        "                             [--config FILE] [--pty] [--dds] [--direct] [--fast] [--state FILE]\n"
        "                             [--bench] [--quiet]\n"
        "Serves SIMDIR/run.clf with the SCIP fake (loopback TCP, or a pty with --pty) and SIMDIR/can.log\n"
        "with the candump replay (recorded timing), runs agrilocd's threads, drivers and queues on them,\n"
        "writes the trajectory to EST.tum and exits when the log ends. The initial pose defaults to the\n"
        "first pose of SIMDIR/gt.tum. --bench prints latency, memory and allocation figures.\n"
        "  --direct      the daemon reads run.clf itself (scan_source log) instead of the SCIP fake\n"
        "  --fast        --direct with both logs unpaced: as fast as the estimator, nothing dropped\n"
        "  --state FILE  persist the pose to FILE and resume from it when it is valid (initial pose = fallback)\n");
    return 0;
  }
  daemon::ReplayOptions o;
  o.dir = c.required("--dir", "SIMDIR");
  o.out_tum = c.required("--out", "EST.tum");
  if (auto p = c.real_list("--initial-pose", 3)) o.initial_pose = std::array<double, 3>{(*p)[0], (*p)[1], (*p)[2]};
  o.speed = c.real("--speed", 1.0);
  if (!(o.speed > 0.0 && o.speed <= 100.0)) throw cli::CliError("--speed: must be in (0, 100]");
  if (auto cfg = c.optional("--config")) {
    o.config = config::load_config(*cfg);
    for (const auto& n : o.config->notes) std::fprintf(stderr, "note: %s\n", n.c_str());
  }
  o.use_pty = c.flag("--pty");
  o.dds = c.flag("--dds");
  o.scan_from_log = c.flag("--direct");
  o.fast = c.flag("--fast");
  if (auto st = c.optional("--state")) o.state_file = *st;
  if ((o.scan_from_log || o.fast) && o.use_pty) throw cli::CliError("--pty: not with --direct / --fast (no fake)");
  const bool bench = c.flag("--bench");
  o.hooks.quiet = c.flag("--quiet");
  o.hooks.handle_signals = true;
  c.finish();
  const daemon::DaemonReport r = daemon::run_replay(o);
  if (bench) std::printf("%s", daemon::format_report(r).c_str());
  std::fprintf(stderr, "agriloc replay-daemon: %llu scans processed, %llu poses -> %s\n",
               static_cast<unsigned long long>(r.scans_processed), static_cast<unsigned long long>(r.poses_written),
               o.out_tum.c_str());
  return r.exit_code;
}

}  // namespace agriloc::tools
