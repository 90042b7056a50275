#pragma once
// The CAN frame source interface: the SocketCAN transport and the candump
// replay transport both implement it, so the decoder and odometry above it
// cannot tell a live bus from a log (the ros2_control mock_components idea:
// the fake is another implementation chosen by configuration).
//
// Thread rules: a FrameSource is owned and used by one thread (the daemon's
// `can` thread). read() may block up to its timeout; nothing else blocks.
// After open, every member is noexcept and allocation-free.

#include <cstdint>
#include <memory>
#include <string>

#include <tl/expected.hpp>

#include "agriloc/can/can_frame.hpp"
#include "agriloc/can/can_params.hpp"

namespace agriloc::can {

/// Why read() produced no frame, or why opening failed.
enum class CanError : std::uint8_t {
  kTimeout = 1,       ///< nothing within the timeout (not a fault)
  kEndOfLog,          ///< replay: the log is exhausted
  kLinkDown,          ///< ENETDOWN: interface down; the socket is kept, frames resume when it is up
  kNoDevice,          ///< ENODEV / interface missing: re-resolving the name and re-binding with backoff
  kNotSupported,      ///< EAFNOSUPPORT / EPROTONOSUPPORT: the kernel has no AF_CAN / CAN_RAW
  kPermission,        ///< EPERM / EACCES
  kBadFrame,          ///< read() returned a size that is neither CAN_MTU nor CANFD_MTU
  kFileOpen,          ///< replay: the log file could not be opened
  kMalformedLine,     ///< replay: a line was rejected (last_diagnostic() says FILE:LINE: why); skipped
  kIo,                ///< any other errno
};
[[nodiscard]] const char* to_string(CanError e) noexcept;

/// Transport-side health counters (cumulative since open).
struct TransportHealth {
  std::uint64_t frames{0};           ///< frames delivered
  std::uint64_t kernel_drops{0};     ///< SO_RXQ_OVFL: frames the kernel dropped (receive queue full)
  std::uint64_t link_down_events{0}; ///< ENETDOWN seen
  std::uint64_t reopen_attempts{0};  ///< ENODEV recovery: open attempts
  std::uint64_t reopens{0};          ///< successful re-binds after ENODEV
  std::uint64_t io_errors{0};        ///< other errors (kIo, kBadFrame)
  std::uint64_t missing_stamps{0};   ///< frames without a kernel stamp (host clock used)
  std::uint64_t malformed_lines{0};  ///< replay: log lines rejected (reported with file:line)
  std::uint64_t skipped_lines{0};    ///< replay: frames of another interface
  bool link_up{false};               ///< last known link state (socket) / not exhausted (replay)
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  FrameSource() = default;
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  /// Wait up to `timeout_ms` (>= 0) for the next frame. On success `out`
  /// holds it with its receive stamp. Recoverable conditions (timeout, link
  /// down, device gone and being re-bound) are reported as errors and the
  /// source keeps trying on the next call; kEndOfLog is final.
  [[nodiscard]] virtual tl::expected<void, CanError> read(CanFrame& out, int timeout_ms) noexcept = 0;

  /// Current time in the frames' time base [ns]: CLOCK_REALTIME for the
  /// socket; for replay the log time that corresponds to now (paced) or the
  /// stamp of the last frame delivered (as fast as possible). Used for
  /// staleness when no frame arrives.
  [[nodiscard]] virtual StampNs now_ns() const noexcept = 0;

  [[nodiscard]] virtual TransportHealth health() const noexcept = 0;

  /// A human-readable description of the last problem, e.g.
  /// "run.log:17: bad CAN id ..." or "vcan0: recvmsg: Network is down";
  /// empty if none. Points into the source's fixed buffer.
  [[nodiscard]] virtual const char* last_diagnostic() const noexcept = 0;
};

/// Start-up: build the source CanParams::source names ("socket" or
/// "replay"). Fails with a message naming the interface / file and the reason.
[[nodiscard]] tl::expected<std::unique_ptr<FrameSource>, std::string> make_frame_source(const CanParams& params);

}  // namespace agriloc::can
