#include "scan_latency.hpp"

namespace agriloc::daemon {
namespace {
constexpr std::int64_t kSlowScanNs = 1 * kMs;  ///< scans slower than this are broken down by stage
}

std::int64_t ScanLatency::add(const ScanTimes& tm, const ScanTiming& t) noexcept {
  const bool timed = tm.arrival_ns > 0;
  const std::int64_t compute = t.queued_ns - t.start_ns;
  const std::int64_t lat = timed ? t.queued_ns - tm.arrival_ns : compute;
  latency_.add(lat);
  compute_.add(compute);
  (t.filter_updated ? compute_update_ : compute_predict_).add(compute);
  if (t.finish_pending) stage_finish_.add(t.done_ns - t.queued_ns);
  if (timed) {
    stage_driver_.add(tm.arrival_ns - tm.received_ns);
    stage_handoff_.add(tm.popped_ns - tm.arrival_ns);
    stage_merge_.add(t.start_ns - tm.popped_ns);
  }
  if (lat > kSlowScanNs) {
    ++slow_.count;
    if (timed) {
      slow_.handoff_ms += static_cast<double>(tm.popped_ns - tm.arrival_ns) * 1e-6;
      slow_.merge_ms += static_cast<double>(t.start_ns - tm.popped_ns) * 1e-6;
    }
    slow_.compute_ms += static_cast<double>(compute) * 1e-6;
    if (t.filter_updated) ++slow_.filter_updates;
    if (t.ndt_ran) ++slow_.ndt_runs;
  }
  return lat;
}

void ScanLatency::fill(DaemonReport& r) const noexcept {
  r.latency = latency_.report();
  r.compute = compute_.report();
  r.compute_filter_update = compute_update_.report();
  r.compute_no_filter_update = compute_predict_.report();
  r.stage_finish = stage_finish_.report();
  r.stage_driver = stage_driver_.report();
  r.stage_handoff = stage_handoff_.report();
  r.stage_merge = stage_merge_.report();
  r.slow = slow_;
  if (slow_.count > 0) {
    const double n = static_cast<double>(slow_.count);
    r.slow.handoff_ms /= n;
    r.slow.merge_ms /= n;
    r.slow.compute_ms /= n;
  }
}

}  // namespace agriloc::daemon
