#pragma once
// agrilocd: the wiring of drivers, estimator, DDS and runtime into threads.
//
//   main thread (supervisor)  scip thread       can thread         estimator thread      publish thread
//   ------------------------  ----------------  -----------------  --------------------  ----------------
//   sd_notify READY/WATCHDOG  ScipDriver.poll   CanOdometry.poll   Merger (by stamp)     dds::Publisher
//   STATUS, logs, state file  -> scan queue     -> odom queue      Localizer.process     /initialpose ->
//   TUM trajectory            (drop oldest)     (reject newest)    deadline, degrade     re-init queue
//                                                                  -> pose queues
//
// Start-up (constructor): validate the configuration, load the map, build the
// Localizer (every particle buffer), the queues, the merger, the sources and
// the DDS publisher, resolve the start pose (state file / configured /
// global). Any failure throws std::runtime_error with a message that names
// the file, key or device; agrilocd prints it and exits 1 before READY=1.
//
// run(): starts the four threads, waits until each has finished its own
// start-up (heartbeat started), sends READY=1 and supervises until
// request_stop(), SIGTERM/SIGINT (when hooks.handle_signals), or, with
// daemon.exit_at_end_of_input, the end of the replayed input. After READY
// nothing on the scip, can and estimator threads allocates or throws.
//
// Per-scan deadline (daemon.deadline_ms, default 10 ms, from the moment the
// scip thread has the scan until the pose is queued for publishing): misses
// are counted; with adaptive_degradation the estimator feeds every 2nd / 4th
// beam when its compute time approaches the budget and returns to full scans
// when there is room again. Drivers never wait for the estimator: their
// queues overflow (counted) instead.
//
// Health: scan lost (no scan for scan_timeout_s), odometry stale
// (odom_timeout_s or degraded samples), localisation lost (Localizer state)
// are logged on each transition, shown in STATUS=, published in the DDS
// diagnostics; the daemon keeps running and recovers when input returns.
//
// DDS (dds.enabled; writes on the publish thread only): every pose goes to
// rt/amcl_pose + tf; every scan to rt/scan (publish_scan). Particle cloud: at
// most dds.particle_cloud_rate_hz (by scan stamp; 0 = off) the estimator copies
// the particles into one preallocated slot (max_particles) the publish thread
// sends as rt/particle_cloud; if the slot is still unread the snapshot is
// dropped and counted (particle_clouds_dropped), the estimator never waits.
// Diagnostics: once a second the publish thread sends rt/agriloc/diagnostics
// (state and pose std of the last pose, scan / odometry rates over that second,
// processed / dropped scans, deadline misses, NDT inlier fraction as ndt_score,
// observability = NDT weak-axis information / strong-axis information) and
// runs Publisher::check_matches().
//
// Replay (daemon.replay_log set): the SCIP driver talks to the fake over a
// pty or loopback TCP; scan stamps are mapped to the CARMEN log's time
// (anchored at the first scan, scaled by replay_speed) so they share a time
// base with the candump replay's recorded stamps. Everything else is the
// live code path.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "agriloc/config/config.hpp"
#include "agriloc/runtime/spsc_queue.hpp"
#include "agriloc/runtime/supervisor.hpp"

namespace agriloc::daemon {

struct ServedScan;

struct DaemonHooks {
  /// In-process replay: the fake's record of which log scan it served when
  /// (see carmen_provider.hpp). The scip thread stamps each scan with the log
  /// stamp of the served scan matching its emission time; without it (an
  /// external fake) stamps are mapped by the first scan and replay_speed.
  runtime::SpscQueue<ServedScan>* served_scans{nullptr};
  runtime::NotifySink* notify{nullptr};  ///< nullptr: sd_notify (NOTIFY_SOCKET)
  bool handle_signals{true};             ///< SIGTERM / SIGINT stop the daemon cleanly
  bool quiet{false};                     ///< log warnings and errors only
};

/// Scan-to-pose latency percentiles [ms] over every processed scan.
struct LatencyReport {
  std::uint64_t count{0};
  double p50_ms{0.0};
  double p99_ms{0.0};
  double p999_ms{0.0};
  double max_ms{0.0};
};

/// What a run did (read after run() returned).
struct DaemonReport {
  int exit_code{0};
  std::uint64_t scans_received{0};        ///< from the scan source
  std::uint64_t scans_processed{0};       ///< by the Localizer
  std::uint64_t scan_queue_dropped{0};    ///< drop-oldest overflow of the scan queue
  std::uint64_t odom_received{0};
  std::uint64_t odom_queue_rejected{0};
  std::uint64_t merger_late_scans{0};
  std::uint64_t merger_out_of_order_odom{0};
  std::uint64_t odom_interpolated{0};
  std::uint64_t odom_extrapolated{0};
  std::uint64_t odom_stale{0};
  std::uint64_t deadline_misses{0};
  std::uint64_t degraded_scans{0};        ///< processed with fewer beams
  std::uint64_t poses_written{0};         ///< TUM lines
  std::uint64_t scan_lost_events{0};      ///< transitions to "scan LOST"
  std::uint64_t scan_recovered_events{0};
  std::uint64_t odom_stale_events{0};
  std::uint64_t watchdog_pings{0};
  std::uint64_t state_file_writes{0};
  /// Heap allocations per worker thread after its start-up (needs
  /// runtime::set_allocation_probe, i.e. a test linking agriloc_test_alloc).
  std::array<std::uint64_t, 4> allocations_after_start{};  ///< scip, can, estimator, publish
  LatencyReport latency{};
  LatencyReport compute{};                ///< Localizer::process time alone
  std::int64_t vm_hwm_kib{0};             ///< peak resident memory (VmHWM)
  std::uint64_t particle_clouds_published{0};  ///< rt/particle_cloud samples written
  std::uint64_t particle_clouds_dropped{0};    ///< snapshots due while the previous one was unread
  std::uint64_t diagnostics_published{0};      ///< rt/agriloc/diagnostics samples handed to DDS
  LocalizationState final_state{LocalizationState::kUninitialized};
};

class Daemon {
 public:
  /// Start-up (see the file comment). Throws std::runtime_error.
  explicit Daemon(const config::Config& cfg, DaemonHooks hooks = {});
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Runs until stopped; returns the report (exit_code 0 on a clean stop).
  DaemonReport run();
  /// Ask run() to return (any thread; async-signal-safe).
  void request_stop() noexcept;
  /// Tell the daemon the replayed input has ended (in-process replay): the
  /// merger flushes, the queues drain, run() returns.
  void notify_end_of_input() noexcept;
  /// True once READY=1 was sent (for in-process tests).
  [[nodiscard]] bool ready() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// agrilocd's main(): `agrilocd --config FILE [--check] [--quiet]`.
int agrilocd_main(int argc, char** argv);

/// Render a report as a few human-readable lines (agrilocd --bench, replay-daemon).
std::string format_report(const DaemonReport& r);

}  // namespace agriloc::daemon
