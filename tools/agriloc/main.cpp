// agriloc: the command-line tool. Dispatches to the sub-commands.

#include <cstdio>
#include <cstring>
#include <exception>

#include "cli.hpp"
#include "commands.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"sim", agriloc::tools::cmd_sim, "simulate a palm-oil plantation run (map, CARMEN log, candump log, ground truth)"},
    {"replay", agriloc::tools::cmd_replay, "run the estimator over a CARMEN log as fast as possible, write TUM"},
    {"eval", agriloc::tools::cmd_eval, "APE/RPE of a TUM trajectory against ground truth (evo's definitions)"},
    {"fake-hokuyo", agriloc::tools::cmd_fake_hokuyo, "serve a CARMEN log as a SCIP 2.0 UTM-30LX over TCP or a pty"},
    {"scan", agriloc::tools::cmd_scan, "connect to a Hokuyo and print its identity and live scan summary"},
    {"can", agriloc::tools::cmd_can, "decode Husky Lynx CAN frames (live or candump log) into odometry"},
    {"replay-daemon", agriloc::tools::cmd_replay_daemon, "run agrilocd end to end on a simulated directory through the fakes"},
    {"echo", agriloc::tools::cmd_echo, "subscribe to agriloc's ROS 2 topics over DDS and print what arrives"},
    {"bench-robustness", agriloc::tools::cmd_bench_robustness, "robustness table over seeds and field conditions"},
    {"bench-accuracy", agriloc::tools::cmd_bench_accuracy, "accuracy table over seeds on the simulator's worlds"},
    {"bench-coverage", agriloc::tools::cmd_bench_coverage, "covariance calibration: NEES and 95/99 % coverage"},
    {"config", agriloc::tools::cmd_config, "validate a configuration file or print the defaults"},
    {"map", agriloc::tools::cmd_map, "compile a map_server map into a tiled .agrimap; info, verify, estate bench"},
    {"bag", agriloc::tools::cmd_bag, "list a rosbag2 bag's topics, types, counts and duration (MCAP, sqlite3)"},
};

void usage(std::FILE* out) {
  std::fprintf(out, "usage: agriloc <command> [options]   (agriloc <command> --help for its options)\n\ncommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-17s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    try {
      return c.run(argc - 1, argv + 1);
    } catch (const agriloc::cli::CliError& e) {
      std::fprintf(stderr, "%s\n(run 'agriloc %s --help' for usage)\n", e.what(), c.name);
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "agriloc %s: error: %s\n", c.name, e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "agriloc: unknown command '%s'\n\n", argv[1]);
  usage(stderr);
  return 2;
}
