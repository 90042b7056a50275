#pragma once
// agrilocd runtime parameters (section `daemon`). Owner: platform/runtime (issue 7).
// Keep visit() in sync with the fields.

#include <array>
#include <cstdint>
#include <string>

#include "agriloc/core/params.hpp"

namespace agriloc::runtime {

struct RuntimeParams {
  std::string scan_source{"scip"};       ///< "scip" (hardware or fake over tty/tcp) or "log"
  std::string odom_source{"can"};        ///< "can" (SocketCAN) or "candump" (log replay)
  std::string candump_log{""};           ///< for odom_source candump
  double deadline_ms{10.0};              ///< per-scan processing budget
  std::string state_file{"/var/lib/agriloc/pose.yaml"};
  double save_pose_rate_hz{0.5};
  bool initialize_at_saved_pose{true};
  double saved_pose_max_age_s{3600.0};
  std::array<double, 3> initial_pose{0.0, 0.0, 0.0};       ///< [x m, y m, yaw rad]
  std::array<double, 3> initial_pose_std{0.5, 0.5, 0.25};  ///< [m, m, rad]
  bool global_localization{false};
  bool realtime{false};                  ///< SCHED_FIFO + mlockall
  std::int64_t estimator_priority{40};
  std::int64_t driver_priority{50};
  std::int64_t cpu_affinity{-1};         ///< -1 = any CPU

  void visit(ParamVisitor& v) {
    v.choice("scan_source", scan_source, {"scip", "log"}, "where scans come from");
    v.choice("odom_source", odom_source, {"can", "candump"}, "where wheel odometry comes from");
    v.text("candump_log", candump_log, "candump -l log for odom_source candump");
    v.real("deadline_ms", deadline_ms, 0.1, 1000.0, "processing budget per scan [ms]");
    v.text("state_file", state_file, "where the last good pose is persisted");
    v.real("save_pose_rate_hz", save_pose_rate_hz, 0.0, 100.0, "pose persistence rate [Hz], 0 = off");
    v.boolean("initialize_at_saved_pose", initialize_at_saved_pose, "resume from the state file");
    v.real("saved_pose_max_age_s", saved_pose_max_age_s, 0.0, 1e9, "oldest saved pose resumed [s]");
    v.real_list("initial_pose", initial_pose, -1e6, 1e6, "initial pose [x m, y m, yaw rad]");
    v.real_list("initial_pose_std", initial_pose_std, 0.0, 1e3, "initial pose std dev [m, m, rad]");
    v.boolean("global_localization", global_localization, "start with global localisation");
    v.boolean("realtime", realtime, "SCHED_FIFO priorities and mlockall (needs CAP_SYS_NICE, CAP_IPC_LOCK)");
    v.integer("estimator_priority", estimator_priority, 1, 99, "SCHED_FIFO priority of the estimator");
    v.integer("driver_priority", driver_priority, 1, 99, "SCHED_FIFO priority of the drivers");
    v.integer("cpu_affinity", cpu_affinity, -1, 1023, "CPU for the estimator thread, -1 = any");
  }
};

}  // namespace agriloc::runtime
