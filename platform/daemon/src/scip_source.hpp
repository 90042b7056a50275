#pragma once
// ScipSource: the Hokuyo UTM-30LX over SCIP 2.0 (scip::ScipDriver: serial,
// pty or TCP, reconnecting) on the "scip" thread; each scan goes to the
// ScanOutlet with the time its first byte came in (monotonic, from the
// driver's wall-clock receive stamp) and the time it was queued.
//
// Replay (daemon.replay_log set): the driver talks to the SCIP fake, and
// scan stamps are mapped to the CARMEN log's time base so they share one
// with the candump replay's recorded stamps. With DaemonHooks::served_scans
// (in-process replay) each frame gets the log stamp of the scan the fake sent
// in the frame with its SCIP time stamp (ServedScanMatcher); otherwise (an
// external fake, or no match) stamps are mapped from the first (or last
// matched) scan, scaled by replay_speed. A fake never says it ended: the source
// is ended() after daemon.end_of_input_timeout_s without a scan.
//
// Start-up of this thread includes the first connection (opening the
// transport allocates once), bounded by kFirstConnectTimeoutS so a missing
// sensor does not block READY: the daemon then starts with "scan LOST" and
// the driver keeps reconnecting.
// Thread rules and allocation: see source.hpp.

#include <array>
#include <cstdint>
#include <memory>

#include "agriloc/config/config.hpp"
#include "agriloc/daemon/carmen_provider.hpp"
#include "agriloc/scip/driver.hpp"
#include "source.hpp"

namespace agriloc::daemon {

class ScipSource final : public Source {
 public:
  /// Start-up: builds the driver (it connects on the thread).
  /// `served`: the in-process fake's record of served scans, or nullptr.
  ScipSource(const config::Config& cfg, ScanOutlet& out, runtime::SpscQueue<ServedScan>* served,
             const RunControl& run);
  ~ScipSource() override;
  [[nodiscard]] runtime::ThreadId thread() const noexcept override { return runtime::ThreadId::kScip; }
  void run(runtime::Heartbeat& h) noexcept override;
  void fill(DaemonReport& r) const override;
  [[nodiscard]] bool ended(std::int64_t now_ns) const noexcept override;

 private:
  class Log;
  void restamp(ScanMsg& m) noexcept;

  const runtime::RuntimeParams& d_;
  ScanOutlet& out_;
  runtime::SpscQueue<ServedScan>* served_q_;
  const RunControl& run_;
  std::unique_ptr<Log> log_;
  std::unique_ptr<scip::ScipDriver> scip_;
  std::unique_ptr<scip::DriverScan> driver_scan_ = std::make_unique<scip::DriverScan>();
  std::unique_ptr<ScanMsg> msg_ = std::make_unique<ScanMsg>();
  // Replay stamp mapping.
  bool replay_stamps_{false};
  StampNs replay_log0_{0};
  StampNs replay_host0_{0};
  bool replay_anchored_{false};
  ServedScanMatcher served_;  ///< frames the in-process fake sent
  std::uint64_t restamp_misses_{0};
  runtime::StampGuard stamps_{};  ///< live only (a replay's stamps are the log's)
};

}  // namespace agriloc::daemon
