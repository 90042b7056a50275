#pragma once
// Supervision: the daemon's main thread once the workers run.
//
// Every kSupervisorTickNs (50 ms) step():
//   - takes the poses from the PoseRecordQueue (PoseRecorder: TUM
//     trajectory, periodic state file);
//   - health: scan lost (no scan for daemon.scan_timeout_s), odometry stale
//     (none for odom_timeout_s, or the last sample degraded), localisation
//     state changes: each transition is logged and counted; the daemon keeps
//     running and recovers when input returns;
//   - STATUS= (runtime::format_status: state, rates over the last second,
//     pose std, deadline misses, drops, degradation level) at most
//     daemon.status_rate_hz;
//   - stall detection and the systemd watchdog: WATCHDOG=1 every quarter of
//     WATCHDOG_USEC (250 ms without one) and only while every watched
//     heartbeat has progressed within daemon.thread_stall_timeout_s
//     (runtime::Supervisor);
//   - drains the log queue (the worker threads never write logs themselves).
// done() then tells whether the run is over: request_stop() / SIGTERM /
// SIGINT, or with daemon.exit_at_end_of_input the end of every source's
// replayed input (it sets RunControl::input_ended and rings the estimator),
// after which it waits until the estimator has drained and every pose is
// recorded (a hang guard: at most kDrainTimeoutNs without a scan processed, so
// a slow estimator, e.g. under a sanitizer, still drains a full queue).
//
// Thread rules: main thread only; it reads the links' counters (atomics) and
// the sources' ended(). Allocation: none after start-up apart from the TUM
// stream. Nothing here blocks longer than a state-file write.

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "agriloc/daemon/report.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/runtime_params.hpp"
#include "agriloc/runtime/supervisor.hpp"
#include "links.hpp"
#include "pose_recorder.hpp"
#include "source.hpp"

namespace agriloc::daemon {

inline constexpr std::int64_t kSupervisorTickNs = 50 * kMs;  ///< main loop period

class Supervision {
 public:
  /// Start-up (opens the TUM file: throws std::runtime_error naming it).
  /// `signal_stop`: set by the SIGTERM / SIGINT handler, nullptr = not handled.
  Supervision(const runtime::RuntimeParams& d, runtime::NotifySink& sink, PoseRecordQueue& records,
              const InputCounters& inputs, const EstimatorStatus& status, const EstimatorInbox& estimator,
              const std::vector<std::unique_ptr<Source>>& sources, const std::atomic<bool>* signal_stop);

  /// Start-up: watch a worker's heartbeat (name: a string literal).
  void watch(const char* name, const runtime::Heartbeat& hb, std::int64_t now_ns) noexcept;
  /// READY=1 with the first STATUS=; starts the rate and save clocks.
  void ready(std::int64_t now_ns) noexcept;
  /// One tick (see the file comment).
  void step(std::int64_t now_ns) noexcept;
  /// Whether the run is over (may set input_ended and ring the estimator).
  bool done(std::int64_t now_ns, RunControl& run, EstimatorInbox& estimator) noexcept;
  /// STOPPING=1.
  void stopping() noexcept { sup_.stopping(); }
  /// After the workers were joined: the last poses, the final state file.
  void finish() { recorder_.finish(records_); }
  void set_map_hash(std::uint64_t h) noexcept { recorder_.set_map_hash(h); }
  /// SIGHUP / SIGUSR1 (set by the signal handler): write the state file at the next step.
  void set_save_request(std::atomic<bool>* flag) noexcept { save_request_ = flag; }
  /// Health events, watchdog pings, pose record.
  void fill(DaemonReport& r) const noexcept;

 private:
  void update_health(std::int64_t now_ns) noexcept;
  void update_rates(std::int64_t now_ns) noexcept;
  void update_status(std::int64_t now_ns) noexcept;

  const runtime::RuntimeParams& d_;
  runtime::Supervisor sup_;
  PoseRecordQueue& records_;
  const InputCounters& inputs_;
  const EstimatorStatus& status_;
  const EstimatorInbox& estimator_;
  const std::vector<std::unique_ptr<Source>>& sources_;
  const std::atomic<bool>* signal_stop_;
  PoseRecorder recorder_;
  std::atomic<bool>* save_request_{nullptr};
  std::int64_t ping_period_ns_{0};
  std::int64_t next_ping_ns_{0};
  // Input rates over the last second (STATUS=).
  std::int64_t rate_t0_ns_{0};
  std::uint64_t rate_scans0_{0};
  std::uint64_t rate_odom0_{0};
  double scan_hz_{0.0};
  double odom_hz_{0.0};
  // Health state and transition counts.
  bool scan_lost_{false};
  bool odom_stale_{false};
  LocalizationState last_state_{LocalizationState::kUninitialized};
  std::uint64_t scan_lost_events_{0};
  std::uint64_t scan_recovered_events_{0};
  std::uint64_t odom_stale_events_{0};
  std::int64_t ended_since_ns_{0};       ///< end of input, or the estimator's last progress since
  std::uint64_t drain_processed_{0};     ///< scans_processed when ended_since_ns_ was set
};

}  // namespace agriloc::daemon
