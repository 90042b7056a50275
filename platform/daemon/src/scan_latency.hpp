#pragma once
// ScanLatency: where each scan's time went, on the estimator thread
// (DaemonReport's latency, compute and stage_* figures, the slow-scan
// breakdown). Stages (monotonic clock, per scan):
//   first byte at the driver -> queued by the scan source (driver) -> taken
//   by the estimator (handoff) -> released by the merger (merge: waiting for
//   odometry to cover the stamp) -> pose computed and queued (compute); then,
//   with publish_before_update, Localizer::finish() (finish, not in the
//   latency). The publish stage times the step to the wire itself.
//
// Thread rules: estimator thread; fill() after it was joined.
// Allocation: the histograms at construction (start-up); add() never.

#include <cstdint>

#include "agriloc/daemon/report.hpp"
#include "latency_histogram.hpp"
#include "merge_stage.hpp"

namespace agriloc::daemon {

/// One processed scan, as measured by the estimator stage.
struct ScanTiming {
  std::int64_t start_ns{0};   ///< released by the merger: compute starts
  std::int64_t queued_ns{0};  ///< pose queued for publishing
  std::int64_t done_ns{0};    ///< the scan's work finished (after finish() if pending)
  bool finish_pending{false}; ///< the pose went out before the filter update
  bool filter_updated{false};
  bool ndt_ran{false};
};

class ScanLatency {
 public:
  /// Account one scan; returns its scan-to-pose latency [ns] (from queued by
  /// the source; from compute start when the stage times are unknown).
  std::int64_t add(const ScanTimes& tm, const ScanTiming& t) noexcept;
  void fill(DaemonReport& r) const noexcept;

 private:
  Histogram latency_;
  Histogram compute_;
  Histogram compute_update_;   ///< scans with an AMCL filter update
  Histogram compute_predict_;  ///< scans without one (odometry + NDT)
  Histogram stage_finish_;     ///< Localizer::finish() after the pose was queued
  Histogram stage_driver_;
  Histogram stage_handoff_;
  Histogram stage_merge_;
  SlowScans slow_{};           ///< sums until fill() makes them means
};

}  // namespace agriloc::daemon
