#pragma once
// SCIP 2.0 session state machine over a Transport (spec 1.7).
//
//   kIdle --handshake()--> kIdle(identified) --start_stream()--> kStreaming
//   kStreaming --read_scan()--> kStreaming  (frames decoded into the bound ScipScan)
//   kStreaming --stop()--> kIdle            (QT; frames still in flight are drained)
//   any --measure_clock()--> TM0, TM1 x n, TM2 --> kIdle
//
// handshake(): discard input, QT (retried, leaves TM mode with TM2 if QT is
// refused), SCIP2.0 (00, the native-sensor 0E and a SCIP 1.1 "0" are all
// fine), VV, PP (required), II (optional: third-party simulators may lack it).
// Commands are sent with a bare LF terminator (some simulators do not strip
// CR). Every wait has a deadline; nothing blocks longer than the configured
// reply timeout. One session per transport, driven by one thread; after
// attach() no call allocates.
//
// Sliced operation (what the driver uses, so that no call outlives the
// caller's period): begin(plan) arms a sequence of commands (stop, handshake,
// clock measurement, stream start, in that order, each part optional), and
// step(until) advances it, waiting at most until `until` (monotonic). step()
// returns kPending while the sequence is unfinished at `until`, an Error when a
// command failed (failed_command() names it) or {} when done. Each command
// still has its own reply deadline, so a silent sensor fails the sequence after
// one reply timeout (QT: kQtAttempts of them), however the caller slices time.
// The blocking calls (handshake, measure_clock, start_stream, stop) are
// begin() + step() until done.

#include <array>
#include <cstdint>
#include <string_view>

#include "agriloc/core/time.hpp"
#include "agriloc/scip/parser.hpp"
#include "agriloc/scip/transport.hpp"
#include "agriloc/scip/types.hpp"

namespace agriloc::scip {

/// A fixed-capacity NUL-terminated string (trivially copyable).
template <std::size_t N>
struct FixedString {
  std::array<char, N> data{};
  void assign(std::string_view s) noexcept {
    const std::size_t n = s.size() < N - 1 ? s.size() : N - 1;
    for (std::size_t i = 0; i < n; ++i) data[i] = s[i];
    data[n] = '\0';
  }
  [[nodiscard]] std::string_view view() const noexcept { return {data.data()}; }
  [[nodiscard]] const char* c_str() const noexcept { return data.data(); }
};

/// What the sensor told us about itself (VV, PP, II) and derived geometry.
struct SensorIdentity {
  // VV
  FixedString<64> vendor;
  FixedString<64> product;
  FixedString<64> firmware;
  FixedString<32> protocol;
  FixedString<32> serial;
  // PP
  FixedString<64> model;
  std::uint32_t dmin_mm{23};
  std::uint32_t dmax_mm{60000};
  std::uint32_t ares{1440};   ///< steps per full revolution
  std::uint32_t amin{0};      ///< first measurable step
  std::uint32_t amax{1080};   ///< last measurable step
  std::uint32_t afrt{540};    ///< step that points forward (laser x axis)
  std::uint32_t scan_rpm{2400};
  // II (empty if the sensor does not implement II)
  FixedString<32> laser_state;  ///< LASR
  FixedString<64> sensor_state; ///< STAT, e.g. "Stable 000 no error."
  bool scip2_native{true};      ///< SCIP2.0 answered 0E/00 (false: was in SCIP 1.1)

  /// Angle of sensor step `step` [rad], counter-clockwise, 0 = forward.
  [[nodiscard]] double step_angle_rad(double step) const noexcept;
  [[nodiscard]] double angle_increment_rad() const noexcept;
  [[nodiscard]] double scan_period_s() const noexcept { return 60.0 / scan_rpm; }
  /// Time between two adjacent steps [s] (UTM-30LX: 60/(2400*1440) = 17.4 us).
  [[nodiscard]] double step_time_s() const noexcept { return 60.0 / (static_cast<double>(scan_rpm) * ares); }
};

/// Scan request parameters (MD/ME).
struct StreamConfig {
  int start_step{0};
  int end_step{1080};
  int cluster{1};
  int skip{0};          ///< scans skipped between frames (0..9)
  bool intensity{false};  ///< ME instead of MD
};

/// One TM1 round trip, the best (lowest round-trip) of measure_clock().
struct ClockSample {
  std::uint32_t sensor_ms{0};  ///< raw 24-bit TM1 time
  StampNs host_mid_ns{0};      ///< host time halfway between request and reply
  StampNs round_trip_ns{0};
};

/// Host clock used for stamps (CLOCK_REALTIME by default; tests inject their own).
using HostClockFn = StampNs (*)() noexcept;
[[nodiscard]] StampNs realtime_now_ns() noexcept;
[[nodiscard]] StampNs monotonic_now_ns() noexcept;

/// What begin() runs, in this order: QT (drain a stream), the handshake, TM
/// clock measurement, BM + MD/ME.
struct SessionPlan {
  bool stop{false};
  bool handshake{false};
  int tm_samples{0};   ///< 0: no TM
  bool stream{false};
  StreamConfig stream_cfg{};
};

class ScipSession {
 public:
  enum class State : std::uint8_t { kDetached, kIdle, kStreaming, kTimeAdjust };
  /// The command a sliced sequence is at (kNone: no sequence armed).
  enum class Phase : std::uint8_t { kNone, kStopQt, kQt, kQtTm2, kScip2, kVv, kPp, kIi, kTm0, kTm1, kTm2, kBm, kMd };

  /// Scans are decoded into `scan`, which must outlive the session.
  explicit ScipSession(ScipScan& scan, HostClockFn clock = realtime_now_ns) noexcept
      : parser_(scan), scan_(&scan), clock_(clock) {}

  /// Use `t` (not owned) from now on; resets the parser state (not its stats).
  void attach(Transport* t) noexcept;
  void detach() noexcept;
  void set_reply_timeout_ms(int ms) noexcept { reply_timeout_ms_ = ms; }

  /// Arm a sliced sequence (see the file comment); `id` receives the
  /// handshake's results and must outlive the sequence.
  Status begin(const SessionPlan& plan, SensorIdentity* id) noexcept;
  /// Advance the armed sequence until it ends or `until_ns` (monotonic) passes
  /// (kPending). Errors as the blocking calls; kTimeout when a reply deadline passed.
  Status step(StampNs until_ns) noexcept;
  [[nodiscard]] Phase phase() const noexcept { return phase_; }
  /// The command the last failed sequence stopped at ("QT", "PP", "MD", ...).
  [[nodiscard]] const char* failed_command() const noexcept { return failed_; }
  /// The best TM1 sample of the last sequence with tm_samples > 0, if any.
  [[nodiscard]] const ClockSample* clock_sample() const noexcept { return have_tm_ ? &tm_best_ : nullptr; }
  /// Monotonic time bytes last arrived (0: none since attach()).
  [[nodiscard]] StampNs last_rx_mono_ns() const noexcept { return last_rx_mono_ns_; }

  Status handshake(SensorIdentity& out) noexcept;
  /// TM0, `samples` x TM1, TM2. kUnsupported if the sensor refuses TM0.
  Result<ClockSample> measure_clock(int samples) noexcept;
  /// BM then MD/ME. kLaserOff for status 10, kStatus for any other error.
  Status start_stream(const StreamConfig& cfg) noexcept;
  /// Wait up to timeout_ms for the next frame of the stream. On success the
  /// bound ScipScan holds it and last_frame_host_ns() is the host time at which
  /// its first bytes arrived. kStatus/kLaserOff: the sensor sent an error
  /// status for the stream; kTimeout: nothing complete in time.
  Status read_scan(int timeout_ms) noexcept;
  /// QT, draining frames in flight (counted in drained_frames()).
  Status stop() noexcept;
  /// Send `cmd` + LF and wait for the reply whose echo equals `cmd`, skipping
  /// scan frames and unrelated replies. The reply stays valid until the next call.
  Result<const Reply*> command(std::string_view cmd, int timeout_ms) noexcept;
  /// Drop a partially received reply (after a timeout).
  void abort_reply() noexcept { parser_.abort_reply(); }

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] const ParserStats& parser_stats() const noexcept { return parser_.stats(); }
  /// The last error status the sensor sent (any status but 00 / 99); "00"
  /// until one came. A later successful reply (e.g. the QT of a restart) does
  /// not overwrite it, so logs name the code that caused the trouble.
  [[nodiscard]] std::array<char, 2> last_status() const noexcept { return last_status_; }
  [[nodiscard]] StampNs last_frame_host_ns() const noexcept { return frame_host_ns_; }
  [[nodiscard]] std::uint64_t drained_frames() const noexcept { return drained_; }
  [[nodiscard]] std::uint64_t unexpected_replies() const noexcept { return unexpected_; }
  [[nodiscard]] ScipParser& parser() noexcept { return parser_; }

 private:
  /// Next parser event before `deadline_ns` (monotonic); kTimeout otherwise.
  Result<ParseEvent> next_event(StampNs deadline_ns) noexcept;
  Status send(std::string_view cmd) noexcept;
  /// Send `cmd` and arm its reply deadline.
  Status begin_command(std::string_view cmd, int timeout_ms) noexcept;
  /// The reply to the pending command; kPending if `until_ns` passed first,
  /// kTimeout if the command's own deadline did.
  Result<const Reply*> await_reply(StampNs until_ns) noexcept;
  void note_status(const Reply& r) noexcept;
  /// The first command of the plan from phase `from` on (kNone: nothing left).
  [[nodiscard]] Phase next_phase(Phase from) const noexcept;
  Status enter(Phase p) noexcept;
  Status on_reply(const Reply& r) noexcept;
  Status run_to_end() noexcept;

  ScipParser parser_;
  ScipScan* scan_;
  HostClockFn clock_;
  Transport* transport_{nullptr};
  State state_{State::kDetached};
  int reply_timeout_ms_{1000};
  std::array<std::uint8_t, 4096> rx_{};
  std::size_t rx_pos_{0};
  std::size_t rx_len_{0};
  StampNs rx_host_ns_{0};     ///< host time of the chunk in rx_
  StampNs reply_host_ns_{0};  ///< host time of the chunk where the current reply began
  StampNs frame_host_ns_{0};
  std::array<char, 16> stream_cmd_{};  ///< "MDsssseeeecci" prefix of our frames
  std::size_t stream_cmd_len_{0};
  std::array<char, 2> last_status_{{'0', '0'}};
  std::uint64_t drained_{0};
  std::uint64_t unexpected_{0};
  StampNs last_rx_mono_ns_{0};
  // Pending command.
  std::array<char, 24> cmd_{};
  std::size_t cmd_len_{0};
  bool cmd_pending_{false};
  StampNs cmd_deadline_ns_{0};
  StampNs cmd_sent_host_ns_{0};
  // Sliced sequence.
  SessionPlan plan_{};
  SensorIdentity* id_{nullptr};
  SensorIdentity scratch_id_{};
  Phase phase_{Phase::kNone};
  const char* failed_{""};
  int qt_attempts_{0};
  int tm_left_{0};
  bool have_tm_{false};
  ClockSample tm_best_{};
};

}  // namespace agriloc::scip
