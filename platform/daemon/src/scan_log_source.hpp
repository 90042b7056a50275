#pragma once
// ScanLogSource (daemon.scan_source log): the daemon reads the laser records
// (FLASER, RAWLASER, ROBOTLASER1) of daemon.replay_log (CARMEN) itself
// instead of talking SCIP, on the "scip" thread. The odometry must come
// from a candump log too (checked by the wiring).
//
// Paced (daemon.replay_realtime true): scans are queued at their log stamps
// scaled by replay_speed, anchored at the thread's first scan; the candump
// replay puts its first frame at its own start, so the scans are paced on
// the candump log's first stamp when that comes first (a log whose laser
// starts later than its wheels keeps its offset). Unpaced: Lockstep with
// the odometry source. Scans get sequence numbers 0, 1, ...; received and
// arrival times are the moment of queueing. A read error ends the log (logged).
//
// Thread rules and allocation: see source.hpp. The reader sizes its line and
// token buffers on the first record, read before h.mark_started().

#include <atomic>
#include <cstdint>
#include <memory>

#include "agriloc/config/config.hpp"
#include "agriloc/io/carmen.hpp"
#include "lockstep.hpp"
#include "source.hpp"

namespace agriloc::daemon {

class ScanLogSource final : public Source {
 public:
  /// Start-up: opens the log (throws std::runtime_error naming it if it is
  /// unreadable or has no laser record). `lockstep` nullptr: paced.
  ScanLogSource(const config::Config& cfg, ScanOutlet& out, Lockstep* lockstep, const RunControl& run);
  [[nodiscard]] runtime::ThreadId thread() const noexcept override { return runtime::ThreadId::kScip; }
  void run(runtime::Heartbeat& h) noexcept override;
  void fill(DaemonReport& r) const override;
  [[nodiscard]] bool ended(std::int64_t) const noexcept override { return finished_.load(); }

 private:
  bool next_laser() noexcept;
  bool wait_until_due(StampNs stamp, runtime::Heartbeat& h) noexcept;

  const runtime::RuntimeParams& d_;
  ScanOutlet& out_;
  Lockstep* lockstep_;
  const RunControl& run_;
  std::unique_ptr<io::CarmenReader> log_;
  std::unique_ptr<io::CarmenRecord> record_ = std::make_unique<io::CarmenRecord>();
  std::unique_ptr<ScanMsg> msg_ = std::make_unique<ScanMsg>();
  StampNs pace_origin_{0};  ///< paced: log time at the thread start (first odometry frame), 0 = first scan
  bool anchored_{false};
  std::int64_t mono0_{0};
  StampNs log0_{0};
  std::uint64_t read_errors_{0};
  std::atomic<bool> finished_{false};
};

}  // namespace agriloc::daemon
