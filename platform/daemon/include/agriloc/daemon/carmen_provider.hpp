#pragma once
// CarmenScanProvider: a CARMEN log's laser records as UTM-30LX scans for the
// SCIP fake (scip::FakeHokuyo's ScanProvider), so `agriloc replay-daemon`
// serves `agriloc sim`'s run.clf through the real SCIP driver.
//
// Each of the fake's 1081 steps (step i at (i - 540) * 0.25 deg) takes the
// log beam nearest in angle (within half a log beam spacing); steps outside
// the log's fan read SCIP code 1 (no object). Ranges become millimetres:
// +inf -> code 1 (no return), -inf -> code 2 (too close), NaN -> code 3.
// For a 1081-beam log over the same fan the mapping is the identity, so the
// driver delivers the logged ranges to the millimetre.
//
// Thread rules: used by the fake's thread only. next() reads the file
// sequentially (the reader reuses its buffers); a read error ends the log.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "agriloc/core/time.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/runtime/spsc_queue.hpp"
#include "agriloc/scip/fake.hpp"

namespace agriloc::daemon {

/// Which log scan went out in which frame: one entry per frame the fake
/// sends, pushed by the fake's thread as the frame is written (before its
/// bytes can reach the driver), popped by the daemon's scip thread (SPSC,
/// reject newest when full). The frame's SCIP time stamp names it, so an
/// in-process replay stamps every delivered scan with its exact log stamp,
/// whatever the arrival times: bursts of late frames, stalls, stream restarts.
struct ServedScan {
  std::uint32_t sensor_ms{0};  ///< the frame's SCIP time stamp (24-bit ms)
  StampNs log_stamp_ns{0};     ///< the record's stamp in the log
};
using ServedScanQueue = runtime::SpscQueue<ServedScan>;

/// The daemon's side of ServedScan (scip thread only, no allocation): which
/// log stamp a received frame carries.
class ServedScanMatcher {
 public:
  static constexpr std::size_t kCapacity = 256;  ///< entries kept while none matches

  /// Take every entry the fake has pushed so far.
  void take(ServedScanQueue& q) noexcept;
  /// The log stamp of the oldest pending entry whose frame had SCIP time
  /// stamp `sensor_ms`; it and the entries before it (frames that never
  /// arrived: truncated, corrupted, lost with a connection) are consumed.
  /// Several frames can share a millisecond at high replay speeds: they come
  /// in order, so each takes the next. False: no entry (the stamp must be
  /// mapped another way).
  [[nodiscard]] bool match(std::uint32_t sensor_ms, StampNs& log_stamp_ns) noexcept;
  [[nodiscard]] std::size_t pending() const noexcept { return n_; }

 private:
  std::array<ServedScan, kCapacity> ring_{};
  std::size_t n_{0};
};

class CarmenScanProvider final : public scip::ScanProvider {
 public:
  /// Start-up: opens the log (throws std::runtime_error naming the file).
  /// `served` (optional) receives one entry per frame sent (see sent()).
  CarmenScanProvider(const std::string& path, const io::LogParams& params, ServedScanQueue* served = nullptr);
  ~CarmenScanProvider() override;
  bool next(scip::FakeScan& out) noexcept override;
  void rewind() noexcept override;
  void sent(std::int64_t tag, std::uint32_t sensor_ms) noexcept override;
  [[nodiscard]] std::uint64_t served() const noexcept { return served_; }

  /// Convert one scan (metres, any fan) to the UTM-30LX's 1081 steps.
  static void to_fake_scan(const LaserScan& in, scip::FakeScan& out) noexcept;

 private:
  std::string path_;
  io::LogParams params_;
  std::unique_ptr<io::CarmenReader> reader_;
  std::unique_ptr<io::CarmenRecord> record_;
  std::uint64_t served_{0};
  ServedScanQueue* served_q_{nullptr};
};

/// Stamp of the first laser record of a CARMEN log (throws if it has none).
StampNs first_laser_stamp(const std::string& path, const io::LogParams& params);

}  // namespace agriloc::daemon
