#pragma once
// ScipDriver: the daemon-facing Hokuyo driver. It owns the transport, the
// SCIP session and the clock filter, and turns the sensor into a stream of
// agriloc::LaserScan stamped in host time, plus health counters.
//
// Use (the daemon's scip thread):
//
//   ScipDriver drv(params, &log_sink);          // start-up: nothing opened yet
//   DriverScan out;                             // ~17 kB: keep it off the stack
//   while (running) {
//     if (drv.poll(out, 100)) queue.push(out.scan);   // a new scan
//     publish_health(drv.health());                    // counters, any time
//   }
//   drv.shutdown();                             // QT, close
//
// poll() connects on first use and after every failure (exponential backoff
// from reconnect_min_s to reconnect_max_s), runs the handshake (QT,
// SCIP2.0, VV, PP, II), measures the clock offset with TM (if supported),
// starts MD (or ME with intensity) and then returns scans. It returns within
// timeout_ms, except while (re)connecting, when the handshake may add a few
// reply timeouts (timeout_s each; QT is tried up to 3 times on a silent
// line). True iff `out` holds a new scan. It never throws, never blocks without a deadline, and after the
// first successful connection allocates nothing per scan (reconnecting
// re-opens the transport, which allocates once).
//
// Faults are counted in ScipHealth and logged once per burst through the
// LogSink (first occurrence, then a summary when the burst is over):
//   parser faults (checksum, garbage, overlong, truncated, malformed) ->
//     dropped frame, resync at the next reply;
//   no scan for timeout_s -> stream restart (QT, BM, MD); a second one ->
//     reconnect;
//   error status on the stream / status 10 (laser off) -> stream restart;
//   EOF / EIO / unplug -> reconnect with backoff; port held by another
//   process -> kBusy, counted as port_busy, retried with backoff.
// A corrupt frame is never delivered: only scans whose every line passed its
// checksum and whose value count matches the request reach `out`.
//
// Stamps: out.scan.stamp_ns is the host time (CLOCK_REALTIME by default) of
// the first delivered beam: clock_filter(sensor time of step 0) +
// start_step * step time. Beam i is at angle_min + i * angle_increment.
// Invalid beams follow REP 117: +inf "no return" (codes 1 no object,
// 3 measurement error, 4 out of range, 5 other, and > DMAX), -inf "too
// close" (code 2 and other values below DMIN); the raw code of every beam
// is kept in out.codes.
//
// Thread rules: one thread calls poll()/shutdown(); health() and identity()
// return copies and may be called from that same thread only (copy them into
// your own SPSC/seqlock to share).

#include <array>
#include <cstdint>
#include <memory>

#include "agriloc/core/types.hpp"
#include "agriloc/scip/clock_filter.hpp"
#include "agriloc/scip/scip_params.hpp"
#include "agriloc/scip/session.hpp"
#include "agriloc/scip/transport.hpp"
#include "agriloc/scip/usb_transport.hpp"

namespace agriloc::scip {

enum class LogLevel : std::uint8_t { kDebug, kInfo, kWarning, kError };

/// Where the driver's messages go. log() is called from the driver's thread
/// with a NUL-terminated message (valid only during the call); it must not
/// block (the daemon queues it to its logging thread).
class LogSink {
 public:
  virtual ~LogSink() = default;
  virtual void log(LogLevel level, const char* message) noexcept = 0;
};

/// Counters since the driver was created (never reset) and current state.
struct ScipHealth {
  std::uint64_t scans{0};              ///< scans delivered
  std::uint64_t timeouts{0};           ///< no scan within timeout_s
  std::uint64_t checksum_errors{0};
  std::uint64_t garbage_lines{0};
  std::uint64_t overlong_lines{0};
  std::uint64_t truncated{0};          ///< replies cut short
  std::uint64_t malformed{0};          ///< wrong reply shape / value count
  std::uint64_t status_errors{0};      ///< error statuses (stream or commands)
  std::uint64_t laser_off{0};          ///< status 10
  std::uint64_t disconnects{0};        ///< EOF / EIO / unplug seen while connected
  std::uint64_t connects{0};           ///< successful connections (first + reconnects)
  std::uint64_t connect_failures{0};   ///< failed open / handshake / stream start
  std::uint64_t port_busy{0};          ///< open refused: another process holds the port
  std::uint64_t stream_restarts{0};
  std::uint64_t drained_frames{0};     ///< frames skipped while waiting for a command reply
  std::uint64_t unexpected_replies{0};
  std::uint64_t clock_warps{0};
  std::uint64_t clock_wraps{0};        ///< 24-bit timestamp wraps
  bool connected{false};
  bool streaming{false};
  std::array<char, 2> last_status{{'0', '0'}};
  double clock_drift_ppm{0.0};
  StampNs clock_latency_ns{0};         ///< learnt frame latency after step 0
  [[nodiscard]] std::uint64_t faults() const noexcept {
    return timeouts + checksum_errors + garbage_lines + overlong_lines + truncated + malformed + status_errors +
           laser_off + disconnects + connect_failures + port_busy;
  }
};
static_assert(std::is_trivially_copyable_v<ScipHealth>);

/// One poll() result: the scan in agriloc terms plus what only SCIP knows.
struct DriverScan {
  LaserScan scan{};
  std::array<StepCode, kMaxSteps> codes{};  ///< per beam, see StepCode
  std::uint32_t sensor_time_ms{0};          ///< raw 24-bit timestamp of step 0
  std::int64_t sensor_time_unwrapped_ms{0};
  StampNs receive_ns{0};                    ///< host time the frame began to arrive
  ScipHealth health{};                      ///< counters after this scan
};
static_assert(std::is_trivially_copyable_v<DriverScan>);

/// Driver options beyond ScipParams (timing policy), with defaults.
struct DriverOptions {
  StampNs burst_quiet_ns{2'000'000'000};  ///< a fault burst ends after this long without one
  HostClockFn clock{realtime_now_ns};
  std::string tty_dir{"/dev"};     ///< where to look for ttyACM* when selecting by serial
  std::string tty_prefix{"ttyACM"};
};

/// Convert a decoded scan to agriloc::LaserScan (REP 117, see above).
void to_laser_scan(const ScipScan& in, const SensorIdentity& id, StampNs step0_host_ns, LaserScan& out) noexcept;

class ScipDriver {
 public:
  /// Start-up only: copies and checks the parameters (std::invalid_argument
  /// naming the key, e.g. start_step > end_step); opens nothing. `sink` may be null.
  ScipDriver(const ScipParams& params, LogSink* sink, DriverOptions options = {});
  ~ScipDriver();
  ScipDriver(const ScipDriver&) = delete;
  ScipDriver& operator=(const ScipDriver&) = delete;

  /// See the file comment. True iff `out` holds a new scan.
  bool poll(DriverScan& out, int timeout_ms) noexcept;
  /// Stop the stream (QT, draining frames in flight) and close the transport.
  void shutdown() noexcept;

  [[nodiscard]] ScipHealth health() const noexcept;
  /// Valid once health().connects > 0 (the last sensor connected to).
  [[nodiscard]] const SensorIdentity& identity() const noexcept { return identity_; }
  [[nodiscard]] bool connected() const noexcept { return transport_ != nullptr; }

 private:
  bool connect() noexcept;
  Result<std::unique_ptr<Transport>> open_transport() noexcept;
  bool restart_stream() noexcept;
  void drop_connection(bool count_disconnect) noexcept;
  void note_failure(const char* what, Error e) noexcept;
  void log_bursts(StampNs now) noexcept;
  void logf(LogLevel level, const char* fmt, ...) noexcept __attribute__((format(printf, 3, 4)));

  ScipParams params_;
  DriverOptions opt_;
  LogSink* sink_;
  StreamConfig stream_{};
  std::unique_ptr<ScipScan> scan_;  ///< decode buffer (allocated once)
  ScipSession session_;
  ClockFilter clock_{};
  std::unique_ptr<Transport> transport_;
  UsbHotplug hotplug_;
  SensorIdentity identity_{};
  ScipHealth health_{};
  StampNs next_connect_ns_{0};  ///< monotonic
  int backoff_ms_{0};
  StampNs last_scan_ns_{0};     ///< monotonic time of the last delivered scan
  int timeouts_in_row_{0};
  std::uint32_t sequence_{0};
  struct Burst {
    std::uint64_t seen{0};
    std::uint64_t at_start{0};
    StampNs last_ns{0};
    bool active{false};
  };
  std::array<Burst, 12> bursts_{};
};

}  // namespace agriloc::scip
