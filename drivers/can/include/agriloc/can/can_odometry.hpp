#pragma once
// CanOdometry: the daemon-facing wheel-odometry source of the Husky A300.
//
// Owns a FrameSource (SocketCAN or candump replay, chosen by
// CanParams::source), the Lynx decoder and the wheel odometry, and turns
// frames into agriloc::OdometrySample, one per feedback cycle:
//
//   auto odo = CanOdometry::open(params);           // start-up: may fail with a message
//   if (!odo) { fprintf(stderr, "%s\n", odo.error().c_str()); return 1; }
//   OdometrySample s;
//   while (running) {
//     if ((*odo)->poll(s, 50)) queue.push(s);       // the daemon's `can` thread
//     if ((*odo)->finished()) break;                // replay exhausted
//   }
//
// poll() reads and decodes frames until one completes an odometry cycle
// (returns true with `out` filled) or `timeout_ms` elapses (false; also
// after each malformed replay line, so callers can report every one). On
// timeouts and transport faults it advances the staleness clock with the
// source's now_ns(), so a silent bus marks wheels stale and the next samples
// degraded. `out.degraded` is also set while any Lynx reports error flags or
// protection ERROR. Transport faults never escape: they are counted in
// health() and described by last_diagnostic().
//
// Deadlines: poll() returns by timeout_ms in every state. A bus that sends no
// accepted wheel speed for kCanSilenceReportNs (live: by the source's clock
// while waiting; replay: a gap between two frames) opens a silence episode,
// counted once in `silences` (`silent` while it lasts). Transport errors in a
// row (link down, I/O) back off: the next read waits a delay doubling from
// kCanErrorBackoffMinMs to kCanErrorBackoffMaxMs (slept in poll-sized
// slices), reset by the next good frame.
//
// Thread rules: one thread calls poll(); health() and the accessors must be
// called from that same thread (copy health() into your own telemetry).
// After open(): noexcept, no heap allocation per frame (tested with
// AllocCounter).

#include <chrono>
#include <memory>
#include <string>

#include "agriloc/can/frame_source.hpp"
#include "agriloc/can/lynx_decoder.hpp"
#include "agriloc/can/wheel_odometry.hpp"

namespace agriloc::can {

/// A bus without an accepted wheel speed for this long is reported silent.
inline constexpr StampNs kCanSilenceReportNs = 400'000'000;
inline constexpr int kCanErrorBackoffMinMs = 10;
inline constexpr int kCanErrorBackoffMaxMs = 5000;

/// Everything a health monitor needs, as plain counters.
struct CanHealth {
  TransportHealth transport{};
  DecoderCounters decoder{};
  OdometryCounters odometry{};
  std::uint8_t stale_mask{0x0F};   ///< bit w: wheel w stale
  bool degraded{true};             ///< the odometry is not trustworthy right now
  bool estopped{false};            ///< some Lynx reports ESTOPPED
  bool faulted{false};             ///< some Lynx reports error flags / protection ERROR
  bool finished{false};            ///< replay exhausted
  std::uint64_t link_down_reads{0};
  std::uint64_t no_device_reads{0};
  std::uint64_t io_error_reads{0};
  std::uint8_t last_error{0};      ///< last non-timeout CanError (0 = none)
  std::uint64_t silences{0};       ///< silence episodes (see the file comment)
  bool silent{false};              ///< in a silence episode now
  StampNs longest_silence_ns{0};   ///< longest gap between accepted wheel speeds
  std::int64_t backoff_ms{0};      ///< current error backoff (0: none)
};

class CanOdometry {
 public:
  /// Start-up: build the configured source and wrap it.
  [[nodiscard]] static tl::expected<std::unique_ptr<CanOdometry>, std::string> open(const CanParams& params);

  /// Wrap an already opened source (tests, tools).
  CanOdometry(std::unique_ptr<FrameSource> source, const CanParams& params) noexcept;

  /// See the file comment. `timeout_ms` >= 0; 0 = do not wait.
  [[nodiscard]] bool poll(OdometrySample& out, int timeout_ms) noexcept;

  [[nodiscard]] CanHealth health() const noexcept;
  [[nodiscard]] bool finished() const noexcept { return finished_; }
  [[nodiscard]] const LynxDecoder& decoder() const noexcept { return decoder_; }
  /// The configured max_wheel_speed_radps.
  [[nodiscard]] double decoder_limit_radps() const noexcept { return max_speed_radps_; }
  [[nodiscard]] const WheelOdometry& odometry() const noexcept { return odometry_; }
  [[nodiscard]] const FrameSource& source() const noexcept { return *source_; }
  [[nodiscard]] const char* last_diagnostic() const noexcept { return source_->last_diagnostic(); }

 private:
  std::unique_ptr<FrameSource> source_;
  LynxDecoder decoder_;
  WheelOdometry odometry_;
  bool finished_{false};
  double max_speed_radps_{0.0};
  std::uint64_t link_down_reads_{0};
  std::uint64_t no_device_reads_{0};
  std::uint64_t io_error_reads_{0};
  CanError last_error_{CanError::kTimeout};
  bool had_error_{false};
  void note_speed(StampNs t) noexcept;
  void check_silence(StampNs now) noexcept;
  StampNs last_speed_ns_{0};
  std::uint64_t silences_{0};
  bool silent_{false};
  StampNs longest_silence_ns_{0};
  int errors_in_row_{0};
  int backoff_ms_{0};
  std::chrono::steady_clock::time_point retry_at_{};
};

}  // namespace agriloc::can
