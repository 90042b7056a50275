#pragma once
// Lockstep: an unpaced log replay (daemon.scan_source log with both logs
// unpaced, replay_realtime false). The scan source and the odometry source
// wait for each other by stamp, and for room in the estimator's queues, so a
// replay runs as fast as the estimator and drops nothing:
//   - a scan is queued once the odometry source has read up to its stamp (or
//     ended) and the scan queue has room;
//   - an odometry sample is queued at most kLockstepLeadNs ahead of the scan
//     the scan source holds (or any time once the scans ended), and once the
//     odometry queue has room.
// The estimator then sees the same inputs in the same order on every run.
//
// Thread rules: wait_scan() and scans_ended() on the scan source's thread,
// wait_odom() and odom_ended() on the odometry source's thread. Both waits
// poll every kLockstepPollNs, beat the caller's heartbeat and return false
// (wait_scan) or early (wait_odom) when `stop` is set. No allocation.

#include <atomic>
#include <cstdint>

#include "agriloc/core/time.hpp"
#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "links.hpp"

namespace agriloc::daemon {

inline constexpr std::int64_t kLockstepPollNs = 20'000;  ///< wait step of a source
inline constexpr StampNs kLockstepLeadNs = 200'000'000;  ///< odometry at most this ahead of scans

class Lockstep {
 public:
  /// False when stopping.
  bool wait_scan(StampNs stamp, const runtime::SpscQueue<ScanMsg>& q, runtime::Heartbeat& h,
                 const std::atomic<bool>& stop) noexcept {
    scan_pending_.store(stamp, std::memory_order_release);
    while (!odom_ended_.load(std::memory_order_acquire) && odom_next_.load(std::memory_order_acquire) < stamp) {
      if (stop.load(std::memory_order_relaxed)) return false;
      h.beat();
      runtime::sleep_ns(kLockstepPollNs);
    }
    while (!has_room(q)) {
      if (stop.load(std::memory_order_relaxed)) return false;
      h.beat();
      runtime::sleep_ns(kLockstepPollNs);
    }
    return true;
  }
  void wait_odom(StampNs stamp, const runtime::SpscQueue<OdometrySample>& q, runtime::Heartbeat& h,
                 const std::atomic<bool>& stop) noexcept {
    odom_next_.store(stamp, std::memory_order_release);
    for (;;) {
      if (stop.load(std::memory_order_relaxed) || scans_ended_.load(std::memory_order_acquire)) break;
      const StampNs pending = scan_pending_.load(std::memory_order_acquire);
      if (pending != INT64_MIN && stamp <= pending + kLockstepLeadNs) break;
      h.beat();
      runtime::sleep_ns(kLockstepPollNs);
    }
    while (!has_room(q) && !stop.load(std::memory_order_relaxed)) {
      h.beat();
      runtime::sleep_ns(kLockstepPollNs);
    }
  }
  void scans_ended() noexcept { scans_ended_.store(true, std::memory_order_release); }
  void odom_ended() noexcept { odom_ended_.store(true, std::memory_order_release); }

 private:
  std::atomic<StampNs> scan_pending_{INT64_MIN};  ///< stamp the scan source wants to push
  std::atomic<StampNs> odom_next_{INT64_MIN};     ///< stamp of the sample the odometry source holds
  std::atomic<bool> scans_ended_{false};
  std::atomic<bool> odom_ended_{false};
};

}  // namespace agriloc::daemon
