#include "merge_stage.hpp"

#include <algorithm>
#include <cstdlib>

#include "agriloc/runtime/clock.hpp"

namespace agriloc::daemon {
namespace {

constexpr std::int64_t kMinScanPeriodNs = 5 * kMs;  ///< periods outside [5, 200] ms: no prediction
constexpr std::int64_t kMaxScanPeriodNs = 200 * kMs;
constexpr std::int64_t kSpinStallNs = kMs / 2;      ///< taken this late while spinning: the CPU did not run

runtime::MergerConfig merger_config(const runtime::RuntimeParams& p) {
  runtime::MergerConfig m;
  m.max_odom_gap_ns = seconds_to_ns(p.max_odom_gap_s);
  m.max_extrapolation_ns = seconds_to_ns(p.max_extrapolation_s);
  m.max_scan_wait_ns = seconds_to_ns(p.max_scan_wait_s);
  m.scan_capacity = 8;
  m.odom_capacity = 512;
  return m;
}

}  // namespace

void ScanArrivals::note(std::int64_t t) noexcept {
  if (const std::int64_t due = predicted_ns(); due > 0) jitter_.add(std::llabs(t - due));
  if (last_arrival_ns_ > 0) {
    const auto dt = static_cast<double>(t - last_arrival_ns_);
    if (dt >= static_cast<double>(kMinScanPeriodNs) && dt <= static_cast<double>(kMaxScanPeriodNs))
      period_ewma_ns_ = period_ewma_ns_ == 0.0 ? dt : 0.95 * period_ewma_ns_ + 0.05 * dt;
  }
  last_arrival_ns_ = t;
}

void ScanArrivals::taken(std::int64_t arrival_ns, std::int64_t popped_ns) noexcept {
  if (spin_start_ns_ == 0 || arrival_ns < spin_start_ns_) return;
  const std::int64_t late = popped_ns - arrival_ns;
  if (late > kSpinStallNs) {
    ++spin_stalls_;
    spin_stall_max_ns_ = std::max(spin_stall_max_ns_, late);
  }
}

void ScanArrivals::fill(DaemonReport& r) const noexcept {
  r.arrival_jitter = jitter_.report();
  r.spin_stalls = spin_stalls_;
  r.spin_stall_max_ms = static_cast<double>(spin_stall_max_ns_) / 1e6;
}

MergeStage::MergeStage(const runtime::RuntimeParams& d, EstimatorInbox& in) : in_(in), merger_(merger_config(d)) {}

bool MergeStage::take_odometry() noexcept {
  bool any = false;
  OdometrySample s;
  while (in_.odometry.try_pop(s)) {
    merger_.add_odometry(s);
    any = true;
  }
  return any;
}

bool MergeStage::take() noexcept {
  bool work = take_odometry();
  bool scans = false;
  ScanMsg& m = *scan_in_;
  while (in_.scans.try_pop(m)) {
    ScanTimes& t = times_[m.scan.sequence % kArrivalRing];
    t = ScanTimes{m.received_ns, m.arrival_ns, runtime::monotonic_ns()};
    arrivals_.note(m.arrival_ns);
    arrivals_.taken(m.arrival_ns, t.popped_ns);
    merger_.add_scan(m.scan);
    scans = true;
  }
  // Odometry queued while the scans were taken: a scan source may have
  // queued a scan only after the odometry it needs (the unpaced replay's
  // Lockstep does), so without this a scan could meet its successor in the
  // merger before that odometry and be released extrapolated.
  if (scans) take_odometry();
  return work || scans;
}

void MergeStage::fill(DaemonReport& r) const noexcept {
  const runtime::MergerCounters& mc = merger_.counters();
  r.merger_late_scans = mc.scans_late + mc.scans_overflow;
  r.merger_out_of_order_odom = mc.odom_out_of_order;
  r.odom_extrapolated = mc.odom_extrapolated;
  r.odom_stale = mc.odom_stale;
  r.odom_interpolated = mc.scans_released - mc.odom_extrapolated - mc.odom_stale;
  arrivals_.fill(r);
}

}  // namespace agriloc::daemon
