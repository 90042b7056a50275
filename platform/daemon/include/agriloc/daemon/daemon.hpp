#pragma once
// agrilocd: the wiring of drivers, estimator, DDS and runtime into threads.
//
//   main thread (supervisor)  scip thread       can thread         estimator thread      publish thread
//   ------------------------  ----------------  -----------------  --------------------  ----------------
//   sd_notify READY/WATCHDOG  ScipDriver.poll   CanOdometry.poll   Merger (by stamp)     dds::Publisher
//   STATUS, logs, state file  -> scan queue     -> odom queue      Localizer.process     /initialpose ->
//   TUM trajectory            (drop oldest)     (reject newest)    deadline, degrade     re-init queue
//                                                                  -> pose queues
//   Supervision               ScipSource /      CanSource          MergeStage,           PublishStage
//   (supervision.hpp)         ScanLogSource                        EstimatorStage
//
// Each column is one stage class in src/ whose header states its threads,
// allocation and frames; src/links.hpp holds the queues between them and
// src/daemon.cpp the wiring (docs/daemon.md).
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
// are counted. With adaptive_degradation the estimator walks a ladder when
// the EWMA of its compute time (kept apart for scans with and without an AMCL
// filter update; the costlier kind decides) exceeds 60 % of the budget, one level per
// 40 scans: 1 = every 2nd beam, 2 = + max_particles / 2, 3 = every 4th beam
// and max_particles / 4, 4 = + NDT skipped (localizer::Budget); it steps back
// down when the EWMA is under 1/8 of the budget. Every scan is still
// processed and published. Counted in the report, shown in STATUS=.
// Drivers never wait for the estimator: their queues overflow (counted).
//
// Latency stages (monotonic clock, per scan; DaemonReport::stage_*): first
// byte at the driver -> queued by the scip thread (driver) -> taken by the
// estimator (handoff: it sleeps on its doorbell until 1 ms before the next
// scan is due by the measured period and spins until 2 ms after it) ->
// released by the merger (merge: waiting for odometry to cover the stamp) ->
// pose computed and queued (compute) -> written by the publish thread
// (publish: it sleeps on its own doorbell, rung by the estimator).
// realtime: SCHED_FIFO, mlockall after every buffer exists, 1 MiB default
// thread stacks before DDS starts its threads. cpu_affinity pins the
// estimator, io_cpu_affinity every other thread including the main thread
// before the DDS participant exists (so Cyclone's threads follow it).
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
// scan_source log: the scip thread reads daemon.replay_log (CARMEN) itself
// instead of talking SCIP; the odometry must come from a candump log too.
// replay_realtime true: scans paced by their stamps at replay_speed (the
// candump replay paces itself, can.replay_realtime true); false (both logs
// unpaced): the two sources wait for each other by stamp (odometry at most
// 0.2 s ahead of the next scan) and for queue room, so a replay runs as fast
// as the estimator and drops nothing. exit_at_end_of_input then ends the run
// as soon as both logs have ended and every scan is processed.
//
// Replay (daemon.replay_log set, scan_source scip): the SCIP driver talks to the fake over a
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
#include "agriloc/daemon/report.hpp"
#include "agriloc/runtime/spsc_queue.hpp"
#include "agriloc/runtime/state_file.hpp"
#include "agriloc/runtime/supervisor.hpp"

namespace agriloc::daemon {

struct ServedScan;

struct DaemonHooks {
  /// In-process replay: the fake's record of which log scan it sent in which
  /// frame (see carmen_provider.hpp). The scip thread stamps each scan with the
  /// log stamp of the frame's SCIP time stamp; without it (an
  /// external fake) stamps are mapped by the first scan and replay_speed.
  runtime::SpscQueue<ServedScan>* served_scans{nullptr};
  runtime::NotifySink* notify{nullptr};  ///< nullptr: sd_notify (NOTIFY_SOCKET)
  bool handle_signals{true};             ///< SIGTERM / SIGINT stop the daemon cleanly
  bool quiet{false};                     ///< log warnings and errors only
  /// Fault injection (watchdog test): once this many scans are processed,
  /// the estimator thread hangs for stall_estimator_ms without beating its
  /// heartbeat (0 = off).
  std::uint64_t stall_estimator_after_scans{0};
  std::int64_t stall_estimator_ms{0};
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
  /// Change the per-scan budget at run time (any thread; clamped to
  /// [0.1, 1000] ms; tests use it to starve and restore the estimator).
  void set_deadline_ms(double ms) noexcept;
  /// Scans processed so far (any thread).
  [[nodiscard]] std::uint64_t scans_processed() const noexcept;
  /// Current degradation level, 0 = full quality (any thread).
  [[nodiscard]] int degrade_level() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// agrilocd's main(): `agrilocd --config FILE [--check] [--quiet]`.
int agrilocd_main(int argc, char** argv);


}  // namespace agriloc::daemon
