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
// starts MD (or ME with intensity) and then returns scans. Every step is
// non-blocking with its own deadline (TCP connect kConnectTimeoutMs, each
// reply timeout_s), and poll() returns by timeout_ms in every state (plus at
// most a millisecond): a sensor fault never stalls the calling thread, so its
// heartbeat (and the systemd watchdog) keeps going. True iff `out` holds a
// new scan. It never throws, and after the first successful connection
// allocates nothing per scan (reconnecting re-opens the transport, which
// allocates once). Exception: selecting a sensor by `serial` probes every
// candidate with a blocking handshake when (re)connecting.
//
// A sensor that says nothing for kSilenceReportNs while the driver waits for
// it (connect, any reply, the stream) is reported at once (warning, counted in
// `silences`, `silent` set) long before timeout_s; the line names the phase.
// An error status, a laser-off or a no-scan timeout restarts the stream; when
// they persist without a good scan in between, each restart waits a doubling
// delay from reconnect_min_s up to reconnect_max_s (health.backoff_ms). The
// log names the sensor's real error status (last_status keeps the last error
// code, never the 00 of a later QT).
//
// shutdown() returns within kShutdownBudgetNs in every state: it sends QT if
// streaming, waits for it at most that long, and closes.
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

/// Silence while waiting for the sensor that is reported (0.5 s is the
/// promise; one poll slice of margin).
inline constexpr StampNs kSilenceReportNs = 400'000'000;
/// The most shutdown() waits for the sensor's QT reply.
inline constexpr StampNs kShutdownBudgetNs = 150'000'000;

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
  std::uint64_t silences{0};           ///< episodes of kSilenceReportNs without a byte while waiting
  std::int64_t backoff_ms{0};          ///< current delay before the next restart / reconnect
  bool connected{false};
  bool streaming{false};
  bool silent{false};                  ///< in a silence episode now
  std::array<char, 2> last_status{{'0', '0'}};  ///< last error status ("00": none yet)
  double clock_drift_ppm{0.0};
  StampNs clock_latency_ns{0};         ///< learnt frame latency after step 0
  [[nodiscard]] std::uint64_t faults() const noexcept {
    return timeouts + checksum_errors + garbage_lines + overlong_lines + truncated + malformed + status_errors +
           laser_off + disconnects + connect_failures + port_busy + silences;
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
  [[nodiscard]] bool connected() const noexcept { return link_ != Link::kDown && link_ != Link::kOpening; }

 private:
  /// Where the connection is; poll() advances it one non-blocking step at a time.
  enum class Link : std::uint8_t {
    kDown,         ///< no transport; waiting for next_connect_ns_
    kOpening,      ///< TCP connect in progress (deadline connect_deadline_ns_)
    kHandshake,    ///< QT, SCIP2.0, VV, PP, II in progress
    kStarting,     ///< TM, BM, MD/ME in progress after the handshake
    kStreaming,    ///< frames expected
    kWaitRestart,  ///< stream fault: restart at restart_due_ns_
    kRestarting,   ///< QT, BM, MD/ME in progress
  };
  void step_link(StampNs now, StampNs until) noexcept;
  bool read_stream(DriverScan& out, StampNs now, StampNs until) noexcept;
  Status start_plan(bool stop, bool handshake, int tm_samples, bool stream) noexcept;
  void on_handshake_done() noexcept;
  void on_started(StampNs now) noexcept;
  void schedule_restart(const char* why, StampNs now) noexcept;
  /// Report a silence episode once; returns when the next report would be due.
  StampNs check_silence(StampNs now) noexcept;
  [[nodiscard]] const char* link_name() const noexcept;
  Result<std::unique_ptr<Transport>> open_transport() noexcept;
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
  Link link_{Link::kDown};
  StampNs connect_deadline_ns_{0};
  StampNs restart_due_ns_{0};
  int restart_backoff_ms_{0};
  int errors_in_row_{0};          ///< stream faults since the last good scan
  bool laser_off_retried_{false};
  bool silent_{false};
  StampNs silent_since_ns_{0};
  StampNs silent_mark_ns_{0};
  StampNs heard_ns_{0};           ///< monotonic time the sensor last sent bytes (see check_silence)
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
