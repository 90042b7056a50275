#pragma once
// Source: one input of the daemon's data path (a laser, the wheels, a log,
// later DDS topics), run on its own thread, pushing timestamped samples into
// the estimator's inbox through an outlet.
//
//   ScipSource     SCIP 2.0 laser (or the SCIP fake in a replay)  -> ScanOutlet
//   ScanLogSource  a CARMEN log read by the daemon itself         -> ScanOutlet
//   CanSource      Lynx CAN wheel odometry (SocketCAN or candump) -> OdomOutlet
//
// A new source (e.g. scans and odometry from DDS topics) is one more class
// behind this interface, built in daemon.cpp's make_sources() and pushing
// through the same outlets; it names the thread-table entry it runs as.
//
// Thread rules: the constructor runs at start-up on the main thread and may
// throw std::runtime_error naming the file, device or key. run() is the
// source thread's body: it does its own start-up (first connection, first
// record), calls h.mark_started(), then loops until RunControl::stop,
// beating h at least every 50 ms (also while waiting), and ends with
// h.mark_finished(). ended() is called by the supervision (main thread).
// Allocation: none in run() after h.mark_started() (counted by the
// heartbeat's allocation probe in the tests).
// Frames and time: scans in the laser frame, stamped at acquisition on the
// sensor's time base (a replay maps them to the log's); odometry
// odom_T_base, stamped by the frames' receive time (candump: the recorded
// stamps).

#include <atomic>
#include <cstdint>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/stamp_guard.hpp"
#include "agriloc/runtime/threads.hpp"
#include "agriloc/daemon/report.hpp"
#include "links.hpp"

namespace agriloc::daemon {

class Source {
 public:
  virtual ~Source() = default;
  /// After the thread was joined: what the source's reader skipped and why,
  /// one line appended to r.input_skipped (default: nothing to say).
  virtual void fill(DaemonReport& /*r*/) const {}
  /// The thread-table entry this source runs as (name, priority, CPU).
  [[nodiscard]] virtual runtime::ThreadId thread() const noexcept = 0;
  /// The source thread's body (see the file comment).
  virtual void run(runtime::Heartbeat& h) noexcept = 0;
  /// True once this source's replayed input is over (a log ended, or no scan
  /// for daemon.end_of_input_timeout_s from a fake that cannot say it ended);
  /// with daemon.exit_at_end_of_input the run ends when every source is over.
  [[nodiscard]] virtual bool ended(std::int64_t now_ns) const noexcept = 0;
};

/// Where a scan source puts each scan: the estimator's scan queue (drop
/// oldest), with dds.publish_scan also the publish thread's scan queue, the
/// received count and time, and both doorbells. Used by one source thread.
class ScanOutlet {
 public:
  ScanOutlet(EstimatorInbox& estimator, PublishInbox* publish_scans, InputCounters& counters) noexcept
      : estimator_(estimator), publish_(publish_scans), counters_(counters) {}
  void push(const ScanMsg& m) noexcept {
    estimator_.scans.push_drop_oldest(m);
    if (publish_ != nullptr) {
      publish_->scans.push_drop_oldest(m.scan);
      publish_->bell.ring();
    }
    counters_.scans_received.fetch_add(1, std::memory_order_relaxed);
    counters_.last_scan_ns.store(m.arrival_ns, std::memory_order_relaxed);
    estimator_.bell.ring();
  }
  [[nodiscard]] const runtime::SpscQueue<ScanMsg>& queue() const noexcept { return estimator_.scans; }
  /// A stamp jump or outlier seen by this source's StampGuard.
  void clock_fault() noexcept { estimator_.clock_faults.fetch_add(1, std::memory_order_relaxed); }
  [[nodiscard]] const InputCounters& counters() const noexcept { return counters_; }

 private:
  EstimatorInbox& estimator_;
  PublishInbox* publish_;
  InputCounters& counters_;
};

/// Where an odometry source puts each sample: the estimator's odometry queue
/// (full: rejected and counted, the estimator stalled), with dds.publish_odom
/// also the publish thread's odometry queue (drop oldest), the received count,
/// time and degraded flag. It rings the estimator only when a scan waits for
/// odometry in the merger; otherwise the sample is merged when the next scan
/// wakes it (this spares a futex call here and a wake-up of its CPU 50 times
/// a second). Used by one source thread.
class OdomOutlet {
 public:
  OdomOutlet(EstimatorInbox& estimator, PublishInbox* publish_odom, InputCounters& counters) noexcept
      : estimator_(estimator), publish_(publish_odom), counters_(counters) {}
  void push(const OdometrySample& s) noexcept {
    estimator_.odometry.try_push(s);
    if (publish_ != nullptr) {
      publish_->odometry.push_drop_oldest(s);
      publish_->bell.ring();
    }
    counters_.odom_received.fetch_add(1, std::memory_order_relaxed);
    counters_.last_odom_ns.store(runtime::monotonic_ns(), std::memory_order_relaxed);
    counters_.last_odom_degraded.store(s.degraded, std::memory_order_relaxed);
    if (estimator_.wants_odom.load(std::memory_order_seq_cst)) estimator_.bell.ring();
    else estimator_.bell.poke();
  }
  [[nodiscard]] const runtime::SpscQueue<OdometrySample>& queue() const noexcept { return estimator_.odometry; }
  /// A stamp jump or outlier seen by this source's StampGuard.
  void clock_fault() noexcept { estimator_.clock_faults.fetch_add(1, std::memory_order_relaxed); }

 private:
  EstimatorInbox& estimator_;
  PublishInbox* publish_;
  InputCounters& counters_;
};


/// Log a StampGuard verdict once, with its figures (outliers: the first of a
/// burst and then every 100th, so a broken clock cannot flood the journal).
inline void log_stamp_verdict(const char* sensor, runtime::StampVerdict v, const runtime::StampGuard& g) noexcept {
  const runtime::StampGuardCounters& c = g.counters();
  if (v == runtime::StampVerdict::kJump) {
    runtime::log(runtime::LogLevel::kWarning,
                 "%s: clock jump of %+.3f s (confirmed on the next sample against the monotonic clock): stamps "
                 "rebased, total correction %+.3f s, one sample dropped",
                 sensor, static_cast<double>(c.last_jump_ns) * 1e-9, static_cast<double>(g.correction_ns()) * 1e-9);
  } else if (v == runtime::StampVerdict::kOutlier && (c.outliers == 1 || c.outliers % 100 == 0)) {
    runtime::log(runtime::LogLevel::kWarning,
                 "%s: stamp off by more than %.2f s against the monotonic clock: sample dropped (%llu dropped, "
                 "worst %+.3f s)",
                 sensor, static_cast<double>(runtime::StampGuard::kDefaultToleranceNs) * 1e-9,
                 static_cast<unsigned long long>(c.outliers), static_cast<double>(c.largest_outlier_ns) * 1e-9);
  }
}

}  // namespace agriloc::daemon
