#pragma once
// agrilocd runtime parameters (section `daemon`). Owner: platform/runtime.
// Keep visit() in sync with the fields.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::runtime {

/// daemon.scan_source: kScip (hardware or fake over tty/tcp), kLog (replay_log read directly)
/// or kDds (sensor_msgs/LaserScan on dds.scan_topic, e.g. from urg_node).
enum class ScanSource : std::uint8_t { kScip = 0, kLog = 1, kDds = 2 };
constexpr std::array<std::string_view, 3> enum_names(ScanSource) { return {"scip", "log", "dds"}; }

/// daemon.odom_source: kCan (SocketCAN), kCandump (log replay), kDdsOdom (nav_msgs/Odometry on
/// dds.odom_topic) or kDdsTf (the odom_frame_id -> base_frame_id transform on rt/tf).
enum class OdomSource : std::uint8_t { kCan = 0, kCandump = 1, kDdsOdom = 2, kDdsTf = 3 };
constexpr std::array<std::string_view, 4> enum_names(OdomSource) {
  return {"can", "candump", "dds_odom", "dds_tf"};
}

struct RuntimeParams {
  ScanSource scan_source{ScanSource::kScip};
  OdomSource odom_source{OdomSource::kCan};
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
  std::int64_t cpu_affinity{-1};         ///< CPU of the estimator thread, -1 = any CPU
  std::int64_t io_cpu_affinity{-1};      ///< CPU of scip, can, publish, main (and DDS's threads), -1 = any
  bool estimator_helper{true};           ///< est-helper thread shares AMCL's sensor update (>= 2 CPUs)
  // Queues (capacities fixed at start-up; overflow policies in README "daemon").
  std::int64_t scan_queue_capacity{4};   ///< scip -> estimator, drop oldest
  std::int64_t odom_queue_capacity{256}; ///< can -> estimator, reject newest
  std::int64_t pose_queue_capacity{16};  ///< estimator -> publish / supervisor, drop oldest
  std::int64_t log_queue_capacity{256};  ///< per thread, reject newest
  // Merger (time ordering of scans and odometry).
  double max_odom_gap_s{0.2};            ///< wider odometry brackets are a dropout
  double max_extrapolation_s{0.1};       ///< longest odometry extrapolation to a scan stamp
  double max_scan_wait_s{0.1};           ///< how long a scan waits for odometry (stamp time)
  // Health.
  double thread_stall_timeout_s{2.0};    ///< no heartbeat this long: watchdog ping withheld
  double status_rate_hz{1.0};            ///< STATUS= updates
  double scan_timeout_s{0.5};            ///< no scan this long: "scan LOST"
  double odom_timeout_s{0.5};            ///< no odometry this long: "odom STALE"
  bool adaptive_degradation{true};       ///< fewer beams / particles, NDT skipped when the deadline is tight
  // Outputs / replay.
  std::string trajectory_tum{""};        ///< write every pose to this TUM file ("" = off)
  bool exit_at_end_of_input{false};      ///< replay: exit 0 when every source has ended
  double end_of_input_timeout_s{2.0};    ///< replay: sources silent this long = ended
  std::string replay_log{""};            ///< replay: the CARMEN log the fake serves (scan stamps -> log time),
                                         ///< or, with scan_source log, the log the daemon reads itself
  double replay_speed{1.0};              ///< replay: speed the fake and the candump replay run at
  bool replay_realtime{true};            ///< scan_source log: pace by stamps (false: as fast as processed)

  void visit(ParamVisitor& v) {
    v.choice("scan_source", scan_source, "where scans come from");
    v.choice("odom_source", odom_source, "where wheel odometry comes from");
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
    v.integer("io_cpu_affinity", io_cpu_affinity, -1, 1023,
              "CPU for the scip, can, publish and main threads (and DDS's), -1 = any");
    v.boolean("estimator_helper", estimator_helper,
              "a helper thread (est-helper, on io_cpu_affinity) shares AMCL's sensor update; needs >= 2 CPUs");
    v.integer("scan_queue_capacity", scan_queue_capacity, 1, 1024, "scans queued for the estimator (drop oldest)");
    v.integer("odom_queue_capacity", odom_queue_capacity, 2, 65536, "odometry samples queued (reject newest)");
    v.integer("pose_queue_capacity", pose_queue_capacity, 1, 1024, "poses queued for publishing (drop oldest)");
    v.integer("log_queue_capacity", log_queue_capacity, 8, 65536, "log lines queued per thread (reject newest)");
    v.real("max_odom_gap_s", max_odom_gap_s, 0.001, 10.0, "odometry gap flagged as a dropout [s]");
    v.real("max_extrapolation_s", max_extrapolation_s, 0.0, 10.0, "longest odometry extrapolation [s]");
    v.real("max_scan_wait_s", max_scan_wait_s, 0.0, 10.0, "how long a scan waits for odometry [s]");
    v.real("thread_stall_timeout_s", thread_stall_timeout_s, 0.05, 600.0, "heartbeat timeout per thread [s]");
    v.real("status_rate_hz", status_rate_hz, 0.01, 100.0, "STATUS= update rate [Hz]");
    v.real("scan_timeout_s", scan_timeout_s, 0.01, 600.0, "no scan this long reports the laser lost [s]");
    v.real("odom_timeout_s", odom_timeout_s, 0.01, 600.0, "no odometry this long reports it stale [s]");
    v.boolean("adaptive_degradation", adaptive_degradation, "fewer beams, fewer particles, then NDT skipped when the scan deadline is tight");
    v.text("trajectory_tum", trajectory_tum, "write every pose to this TUM file, empty = off");
    v.boolean("exit_at_end_of_input", exit_at_end_of_input, "replay: exit when every source has ended");
    v.real("end_of_input_timeout_s", end_of_input_timeout_s, 0.1, 600.0, "replay: silence that ends the input [s]");
    v.text("replay_log", replay_log,
           "replay: CARMEN log served by the fake (scan stamps become its log time), or read by scan_source log");
    v.real("replay_speed", replay_speed, 0.01, 100.0, "replay: speed factor of the fake and the candump replay");
    v.boolean("replay_realtime", replay_realtime,
              "scan_source log: pace scans by their stamps at replay_speed (false: as fast as processed)");
  }
};

}  // namespace agriloc::runtime
