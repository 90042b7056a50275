#pragma once
// Logging to stderr with sd-daemon priority prefixes ("<3>" = error, ...),
// which journald turns into priorities. Real-time threads never do log I/O:
//
//   * a worker thread calls log_attach(ThreadId) once at its start; from then
//     on log() formats into a fixed 256-byte record and pushes it onto that
//     thread's own SPSC queue (policy: reject newest when full, counted and
//     reported as "N log lines dropped");
//   * the supervisor (main thread) calls log_drain() every tick and writes the
//     records to the output fd (stderr by default) with write(2);
//   * any thread that is not attached (main, start-up, tools) writes directly.
//
// Hot paths add a RateLimit so a fault repeating at 40 Hz logs once per
// interval with the count of suppressed lines.
//
// log_init() allocates the queues (start-up). log() is noexcept and does not
// allocate (vsnprintf into a stack buffer; no %ls, no huge widths).

#include <cstdarg>
#include <cstdint>

#include "agriloc/runtime/threads.hpp"

namespace agriloc::runtime {

/// syslog / sd-daemon priorities.
enum class LogLevel : std::uint8_t {
  kCrit = 2,
  kErr = 3,
  kWarning = 4,
  kNotice = 5,
  kInfo = 6,
  kDebug = 7,
};

inline constexpr std::size_t kLogTextMax = 224;

struct LogRecord {
  std::int64_t stamp_ns{0};  ///< monotonic
  LogLevel level{LogLevel::kInfo};
  char thread[16]{};
  char text[kLogTextMax]{};
};

/// Start-up: allocate one queue of `capacity` records per worker thread.
/// Safe to call again (re-initialises; only while no worker thread runs).
void log_init(std::size_t capacity_per_thread);
/// Called by a worker thread: route its log() calls through its queue.
void log_attach(ThreadId id) noexcept;
/// Called by a worker thread before it returns (direct writes again).
void log_detach() noexcept;
/// Where direct writes and drained records go (default 2 = stderr).
void log_set_output_fd(int fd) noexcept;
/// Lowest priority written (default kInfo; kDebug shows everything).
void log_set_max_level(LogLevel level) noexcept;

/// Supervisor: write every queued record; returns how many were written.
std::size_t log_drain() noexcept;
/// Records refused because a thread's queue was full (all threads).
[[nodiscard]] std::uint64_t log_dropped() noexcept;

void log(LogLevel level, const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));
void vlog(LogLevel level, const char* fmt, va_list ap) noexcept;

/// At most one message per interval; counts what it suppressed.
///   if (limit.allow(now_ns)) log(kWarning, "bad frame (%u more)", limit.take_suppressed());
class RateLimit {
 public:
  explicit constexpr RateLimit(std::int64_t interval_ns) noexcept : interval_ns_(interval_ns) {}
  bool allow(std::int64_t now_ns) noexcept {
    if (armed_ && now_ns - last_ns_ < interval_ns_) {
      ++suppressed_;
      return false;
    }
    armed_ = true;
    last_ns_ = now_ns;
    return true;
  }
  /// Lines suppressed since the last allowed one (and reset).
  std::uint32_t take_suppressed() noexcept {
    const std::uint32_t s = suppressed_;
    suppressed_ = 0;
    return s;
  }

 private:
  std::int64_t interval_ns_;
  std::int64_t last_ns_{0};
  std::uint32_t suppressed_{0};
  bool armed_{false};
};

}  // namespace agriloc::runtime
