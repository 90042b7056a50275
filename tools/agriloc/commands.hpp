#pragma once
// The agriloc sub-commands. Each lives in its own cmd_<name>.cpp, takes the
// arguments after the sub-command name (argv[0] = sub-command) and returns the
// process exit code: 0 success, 1 runtime failure, 2 usage error.

namespace agriloc::tools {

int cmd_sim(int argc, char** argv);               // issue 2 (+9 scenarios)
int cmd_replay(int argc, char** argv);            // issues 2, 3, 4
int cmd_eval(int argc, char** argv);              // issue 2
int cmd_fake_hokuyo(int argc, char** argv);       // issue 5
int cmd_scan(int argc, char** argv);              // issue 5
int cmd_can(int argc, char** argv);               // issue 6
int cmd_replay_daemon(int argc, char** argv);     // issue 7
int cmd_echo(int argc, char** argv);              // issue 8
int cmd_bench_robustness(int argc, char** argv);  // issue 9
int cmd_bench_accuracy(int argc, char** argv);    // accuracy table on the simulator worlds
int cmd_config(int argc, char** argv);            // issue 2: check / print configuration
int cmd_bag(int argc, char** argv);               // rosbag2: bag info

}  // namespace agriloc::tools
