#pragma once
// The agriloc sub-commands. Each lives in its own cmd_<name>.cpp, takes the
// arguments after the sub-command name (argv[0] = sub-command) and returns the
// process exit code: 0 success, 1 runtime failure, 2 usage error.

namespace agriloc::tools {

int cmd_sim(int argc, char** argv);
int cmd_replay(int argc, char** argv);
int cmd_eval(int argc, char** argv);
int cmd_fake_hokuyo(int argc, char** argv);
int cmd_scan(int argc, char** argv);
int cmd_can(int argc, char** argv);
int cmd_replay_daemon(int argc, char** argv);
int cmd_echo(int argc, char** argv);
int cmd_bench_robustness(int argc, char** argv);
int cmd_bench_accuracy(int argc, char** argv);
int cmd_bench_coverage(int argc, char** argv);    // covariance calibration (NEES, coverage)    // accuracy table on the simulator worlds
int cmd_config(int argc, char** argv);  // check / print configuration
int cmd_bag(int argc, char** argv);               // rosbag2: bag info
int cmd_map(int argc, char** argv);               // compiled maps: compile, info, verify, estate, bench

}  // namespace agriloc::tools
