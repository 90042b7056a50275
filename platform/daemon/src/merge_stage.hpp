#pragma once
// MergeStage: the estimator thread's intake. It moves the queued odometry and
// scans from the EstimatorInbox into runtime::Merger, which releases each
// scan, strictly in stamp order, with the odometry interpolated at its stamp
// (extrapolated or held when odometry is late or lost: counted), so live and
// replay runs feed the estimator the same inputs in the same order.
//
// It also keeps, per scan (by sequence number), when it was received, queued
// and taken (the latency stages), and ScanArrivals: the scan period measured
// from the arrivals, from which the estimator predicts when the next scan is
// due (its wait policy and est-helper's window).
//
// Thread rules: runs on the estimator thread (it has none of its own);
// constructed at start-up, fill() after that thread was joined.
// Allocation: the merger's rings (daemon.max_*) and one scan buffer at
// construction; none after.
// Time: scan and odometry stamps on the sensor time base; arrival times on
// the monotonic clock.

#include <array>
#include <cstdint>
#include <memory>

#include "agriloc/daemon/report.hpp"
#include "agriloc/runtime/merger.hpp"
#include "agriloc/runtime/runtime_params.hpp"
#include "latency_histogram.hpp"
#include "links.hpp"

namespace agriloc::daemon {

/// Per-scan stage times (monotonic).
struct ScanTimes {
  std::int64_t received_ns{0};  ///< first byte at the driver (log source: record read)
  std::int64_t arrival_ns{0};   ///< queued by the scan source
  std::int64_t popped_ns{0};    ///< taken from the queue by the estimator
};

/// Scan arrivals on the estimator: the period EWMA (periods outside
/// [kMinScanPeriodNs, kMaxScanPeriodNs] are ignored), the next arrival due,
/// how far arrivals were from the prediction, and steal evidence: a scan that
/// arrived while the estimator was spinning for it yet was taken more than
/// kSpinStallNs later means the estimator's CPU did not run (the guest saw no
/// preemption: the hypervisor did not run the virtual CPU).
class ScanArrivals {
 public:
  void note(std::int64_t arrival_ns) noexcept;
  /// When the next scan is due (monotonic), 0 while the rate is not known.
  [[nodiscard]] std::int64_t predicted_ns() const noexcept {
    if (period_ewma_ns_ == 0.0 || last_arrival_ns_ == 0) return 0;
    return last_arrival_ns_ + static_cast<std::int64_t>(period_ewma_ns_);
  }
  /// The measured scan period [ns], 0 while unknown.
  [[nodiscard]] double period_ns() const noexcept { return period_ewma_ns_; }
  /// The estimator's wait policy: spinning since t (0 = it slept).
  void set_spin_start(std::int64_t t) noexcept { spin_start_ns_ = t; }
  /// A scan queued at arrival_ns was taken at popped_ns.
  void taken(std::int64_t arrival_ns, std::int64_t popped_ns) noexcept;
  void fill(DaemonReport& r) const noexcept;

 private:
  std::int64_t last_arrival_ns_{0};
  double period_ewma_ns_{0.0};
  Histogram jitter_;  ///< |arrival - predicted arrival|
  std::int64_t spin_start_ns_{0};
  std::uint64_t spin_stalls_{0};
  std::int64_t spin_stall_max_ns_{0};
};

class MergeStage {
 public:
  MergeStage(const runtime::RuntimeParams& d, EstimatorInbox& in);

  /// Move the queued odometry, then the queued scans, then the odometry
  /// queued meanwhile, into the merger. True when anything was taken.
  bool take() noexcept;
  /// End of input: release the waiting scans without waiting for odometry.
  void flush() noexcept { merger_.flush(); }
  /// The next scan with its odometry, in stamp order (valid until the next call).
  bool next(runtime::MergedInput& out) noexcept { return merger_.next(out); }
  [[nodiscard]] std::size_t waiting_scans() const noexcept { return merger_.waiting_scans(); }
  /// Stage times of the scan with this sequence number (the last kArrivalRing).
  [[nodiscard]] const ScanTimes& times(std::uint32_t sequence) const noexcept {
    return times_[sequence % kArrivalRing];
  }
  [[nodiscard]] const ScanArrivals& arrivals() const noexcept { return arrivals_; }
  [[nodiscard]] ScanArrivals& arrivals() noexcept { return arrivals_; }
  /// Odometry coverage and merger drops, arrival jitter, spin stalls.
  void fill(DaemonReport& r) const noexcept;

 private:
  static constexpr std::size_t kArrivalRing = 64;
  bool take_odometry() noexcept;

  EstimatorInbox& in_;
  runtime::Merger merger_;
  std::unique_ptr<ScanMsg> scan_in_ = std::make_unique<ScanMsg>();
  std::array<ScanTimes, kArrivalRing> times_{};
  ScanArrivals arrivals_;
};

}  // namespace agriloc::daemon
