#pragma once
// Replay transport: delivers the frames of a `candump -l` log (grammar in
// candump_log.hpp) through the same FrameSource interface as the socket.
//
// Timing: with `realtime`, the first frame is delivered at once and each
// later one when (steady time since start) * speed >= (its stamp - first
// stamp); read() sleeps at most its timeout and returns kTimeout if the next
// frame is not due yet. Without `realtime`, frames come as fast as read() is
// called. Either way the frames keep their recorded stamps, and now_ns() is
// log time (never the wall clock mixed with log time, spec 8.6).
//
// Malformed lines are skipped and counted: read() returns kMalformedLine for
// each one (so a caller can report every one), with last_diagnostic() =
// "FILE:LINE: reason"; the next read() continues after it. Comment lines (not starting with
// '(') and frames of other interfaces (if `iface_filter` is non-empty) are
// skipped silently (the latter counted). Lines longer than kMaxLogLineChars
// are malformed.
//
// The file is streamed through a fixed buffer: memory does not grow with the
// log, and read() does not allocate. One owner thread.

#include <array>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include "agriloc/can/frame_source.hpp"

namespace agriloc::can {

inline constexpr std::size_t kMaxLogLineChars = 512;

/// The time realtime pacing follows. The default is the steady clock with
/// real sleeps; a test passes its own to step time deterministically.
class PacingClock {
 public:
  virtual ~PacingClock() = default;
  [[nodiscard]] virtual StampNs now_ns() const noexcept = 0;
  virtual void sleep_ns(StampNs ns) noexcept = 0;
};

struct ReplayOptions {
  std::string path;
  std::string iface_filter;  ///< deliver only this interface's frames; empty = all
  bool realtime{false};
  double speed{1.0};         ///< realtime pacing factor (2.0 = twice as fast)
  PacingClock* clock{nullptr};  ///< nullptr: the steady clock; must outlive the source
};

class ReplaySource final : public FrameSource {
 public:
  /// Start-up: open the log. Fails with "PATH: reason" if it cannot be read.
  [[nodiscard]] static tl::expected<std::unique_ptr<ReplaySource>, std::string> open(const ReplayOptions& options);
  ~ReplaySource() override;

  [[nodiscard]] tl::expected<void, CanError> read(CanFrame& out, int timeout_ms) noexcept override;
  [[nodiscard]] StampNs now_ns() const noexcept override;
  [[nodiscard]] TransportHealth health() const noexcept override { return health_; }
  [[nodiscard]] const char* last_diagnostic() const noexcept override { return diag_.data(); }
  /// 1-based number of the last line read.
  [[nodiscard]] std::size_t line_number() const noexcept { return line_no_; }

 private:
  explicit ReplaySource(const ReplayOptions& options);
  enum class Next : std::uint8_t { kFrame, kMalformed, kEnd };
  /// Next frame from the file (skipping comments and filtered lines).
  Next next_frame(CanFrame& out) noexcept;
  void report(std::string_view reason) noexcept;

  ReplayOptions options_;
  std::FILE* file_{nullptr};
  std::array<char, kMaxLogLineChars + 2> line_{};
  std::array<char, kMaxLogLineChars + 160> diag_{};
  std::size_t line_no_{0};
  bool have_pending_{false};
  CanFrame pending_{};
  bool started_{false};
  StampNs first_stamp_ns_{0};
  StampNs start_steady_ns_{0};
  StampNs last_stamp_ns_{0};
  bool finished_{false};
  TransportHealth health_{};
};

}  // namespace agriloc::can
