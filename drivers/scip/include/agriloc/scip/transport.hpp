#pragma once
// Byte transports for a SCIP sensor: tty (USB CDC-ACM /dev/ttyACM*), TCP
// (UTM-30LX-EW) and raw USB through libusb (usb_transport.hpp).
//
// Contract for every Transport:
//   * read() waits at most timeout_ms for at least one byte and returns how
//     many were read (>= 1), Error::kTimeout if none came, Error::kDisconnected
//     on EOF/hang-up/device gone. It never blocks longer than the timeout.
//   * write() sends all bytes or fails (kDisconnected, kTimeout after
//     kWriteTimeoutMs, kIo).
//   * close() is idempotent; the destructor closes.
//   * errno is mapped to Error only through error_from_errno (types.hpp).
//   * read/write/close are noexcept, allocation-free, and called from one
//     thread (the driver's). Opening may allocate (start-up / reconnect only).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/scip/types.hpp"

namespace agriloc::scip {

inline constexpr int kWriteTimeoutMs = 1000;
/// TCP connect timeout (urg_c uses 2 s).
inline constexpr int kConnectTimeoutMs = 2000;

class Transport {
 public:
  virtual ~Transport() = default;
  virtual Result<std::size_t> read(std::span<std::uint8_t> buf, int timeout_ms) noexcept = 0;
  virtual Status write(std::span<const std::uint8_t> bytes) noexcept = 0;
  virtual void close() noexcept = 0;
  /// For a transport opened with a connection still in progress (TCP from
  /// start_tcp()): wait at most timeout_ms for it. {} once connected,
  /// kTimeout while still pending, the error if it failed. Others: {} at once.
  virtual Status finish_connect(int /*timeout_ms*/) noexcept { return {}; }
  /// Discard whatever input is already buffered (tcflush on a tty, a quick
  /// drain elsewhere).
  virtual void discard_input() noexcept = 0;
  /// Human-readable endpoint ("/dev/ttyACM0", "127.0.0.1:10940", "usb 1-4").
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

/// Open a tty in raw mode (cfmakeraw, 115200 baud, no flow control) with an
/// exclusive lock: TIOCEXCL (refused opens by non-root processes) plus a
/// non-blocking flock(LOCK_EX) that detects a second process even as root.
/// A held lock fails with Error::kBusy. The lock is released on close.
[[nodiscard]] Result<std::unique_ptr<Transport>> open_tty(const std::string& path);

/// Connect to host:port (numeric IPv4 or a name) within kConnectTimeoutMs.
[[nodiscard]] Result<std::unique_ptr<Transport>> open_tcp(const std::string& host, int port);

/// Start a non-blocking connect to host:port and return at once; complete it
/// with finish_connect(). Name resolution is numeric-first (a name may block
/// in getaddrinfo: configure an address on a robot).
[[nodiscard]] Result<std::unique_ptr<Transport>> start_tcp(const std::string& host, int port);

/// The tty devices a USB Hokuyo may appear as: `dir`/`prefix`* sorted
/// (default /dev/ttyACM*). Tests point this at a temporary directory.
[[nodiscard]] std::vector<std::string> list_tty_candidates(const std::string& dir = "/dev",
                                                           const std::string& prefix = "ttyACM");

/// Wrap an already-open file descriptor (a socket or tty). Takes ownership.
[[nodiscard]] std::unique_ptr<Transport> fd_transport(int fd, std::string name, bool is_tty);

}  // namespace agriloc::scip
