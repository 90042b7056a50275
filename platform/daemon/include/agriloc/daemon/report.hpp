#pragma once
// DaemonReport: what a run of the daemon did, read after Daemon::run()
// returned (agrilocd --bench, `agriloc replay-daemon --bench`, the tests).
//
// Each stage fills its own part when the run has ended (the sources their
// received counts, the merger its odometry coverage, the estimator stage the
// latency, deadline and degradation figures, the publish stage the DDS
// counts, the supervision the health events and the pose record); the
// wiring (daemon.cpp) adds the queue counters. Times are monotonic-clock
// milliseconds; latency figures come from fixed 10 us histograms
// (latency_histogram.hpp). Nothing here is read while the daemon runs.

#include <array>
#include <cstdint>
#include <string>

#include "agriloc/core/types.hpp"
#include "agriloc/runtime/state_file.hpp"

namespace agriloc::daemon {

/// Latency percentiles [ms] (10 us resolution: a percentile is the upper edge of its bin).
struct LatencyReport {
  std::uint64_t count{0};
  double p50_ms{0.0};
  double p99_ms{0.0};
  double p999_ms{0.0};
  double max_ms{0.0};
};

/// Where the time of the slow scans (scan-to-pose above 1 ms) went: means [ms].
struct SlowScans {
  std::uint64_t count{0};
  double handoff_ms{0.0};
  double merge_ms{0.0};
  double compute_ms{0.0};
  std::uint64_t filter_updates{0};  ///< of them, scans with an AMCL sensor update
  std::uint64_t ndt_runs{0};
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
  std::uint64_t degraded_scans{0};        ///< processed at a degradation level > 0
  std::uint64_t beam_reduced_scans{0};    ///< ... with fewer beams
  std::uint64_t particle_limited_scans{0};///< ... with a particle cap
  std::uint64_t ndt_skipped_scans{0};     ///< NDT due but skipped (LocalizerOutput::ndt_skipped)
  /// localizer.publish_before_update: poses queued before their scan's AMCL
  /// filter update, which finish() ran afterwards (see stage_finish).
  std::uint64_t early_poses{0};
  std::uint64_t late_corrections{0};      ///< LocalizerOutput::late_corrections_total
  std::uint64_t degrade_steps_up{0};
  std::uint64_t degrade_steps_down{0};
  int degrade_max_level{0};
  int final_degrade_level{0};
  std::array<std::uint64_t, 5> scans_at_level{};     ///< scans processed at degradation level 0..4
  std::array<double, 5> mean_particles_at_level{};   ///< mean AMCL particle count at each level
  std::uint64_t poses_written{0};         ///< TUM lines
  std::string input_skipped;              ///< per source: what its reader skipped and why (one line each)
  std::uint64_t integrity_degraded_scans{0};  ///< poses published degraded (stale odometry), covariance inflated
  std::array<std::uint64_t, 4> integrity_scans{};  ///< poses per runtime::Integrity (tracking, degraded, lost, global)
  std::int64_t last_tracking_stamp_ns{0};     ///< stamp of the last pose published with integrity tracking
  std::uint64_t scan_lost_events{0};      ///< transitions to "scan LOST"
  std::uint64_t scan_recovered_events{0};
  std::uint64_t odom_stale_events{0};
  std::uint64_t watchdog_pings{0};
  std::uint64_t state_file_writes{0};
  /// Heap allocations per worker thread after its start-up (needs
  /// runtime::set_allocation_probe, i.e. a test linking agriloc_test_alloc).
  std::array<std::uint64_t, 4> allocations_after_start{};  ///< scip, can, estimator, publish
  // est-helper (daemon.estimator_helper): AMCL sensor updates it shared, the
  // chunks it ran of all chunks of those updates, its allocations.
  bool helper_running{false};
  std::uint64_t helper_jobs{0};
  std::uint64_t helper_chunks{0};
  std::uint64_t helper_chunks_total{0};
  std::uint64_t helper_allocations_after_start{0};
  std::uint64_t helper_long_waits{0};  ///< estimator waited > 0.1 ms for a chunk the helper had taken
  double helper_max_wait_ms{0.0};
  LatencyReport latency{};                ///< queued by the scip thread -> pose queued
  LatencyReport compute{};                ///< Localizer::process_pose time (the pose's compute)
  LatencyReport compute_filter_update{};  ///< ... on scans with an AMCL sensor update
  LatencyReport compute_no_filter_update{};
  /// Localizer::finish() after the pose was queued (publish_before_update:
  /// the filter update of scans whose pose went out first); not in the latency.
  LatencyReport stage_finish{};
  LatencyReport stage_driver{};           ///< first byte -> queued (SCIP read and parse)
  LatencyReport stage_handoff{};          ///< queued -> taken by the estimator
  LatencyReport stage_merge{};            ///< taken -> released by the merger
  LatencyReport stage_publish{};          ///< pose queued -> written by the publish thread
  LatencyReport end_to_end{};             ///< first byte -> pose written (DDS when enabled)
  /// |scan queued - predicted| (the spin window is +-1 ms around the prediction).
  LatencyReport arrival_jitter{};
  /// Scans that arrived while the estimator spun for them but were taken more
  /// than 0.5 ms later: its CPU did not run (a virtual machine's steal).
  std::uint64_t spin_stalls{0};
  double spin_stall_max_ms{0.0};
  SlowScans slow{};
  /// Estimator thread after its start-up (getrusage RUSAGE_THREAD).
  std::uint64_t estimator_minor_faults{0};
  std::uint64_t estimator_major_faults{0};
  std::uint64_t estimator_involuntary_switches{0};  ///< preemptions
  std::uint64_t estimator_voluntary_switches{0};    ///< sleeps (waiting for input)
  std::int64_t vm_hwm_kib{0};             ///< peak resident memory (VmHWM)
  std::uint64_t particle_clouds_published{0};  ///< rt/particle_cloud samples written
  std::uint64_t particle_clouds_dropped{0};    ///< snapshots due while the previous one was unread
  std::uint64_t diagnostics_published{0};      ///< rt/agriloc/diagnostics samples handed to DDS
  LocalizationState final_state{LocalizationState::kUninitialized};
  runtime::StartPoseSource start_source{runtime::StartPoseSource::kConfigured};
  std::string start_reason;               ///< the start-up log line about the start pose
};

/// Render a report as a few human-readable lines (agrilocd --bench, replay-daemon).
std::string format_report(const DaemonReport& r);

}  // namespace agriloc::daemon
