#pragma once
// Where platform/dds reports what it rejects or drops. The library never prints.

namespace agriloc::dds {

enum class LogLevel : unsigned char { kInfo, kWarn, kError };

/// Receives one complete, NUL-terminated line (no trailing newline) per event.
/// Called on the thread that calls into the Publisher (the publish thread), so an
/// implementation must not block: the daemon's sink enqueues into its logger; tests
/// collect the lines. `message` is only valid during the call.
class LogSink {
 public:
  virtual ~LogSink() = default;
  virtual void log(LogLevel level, const char* message) noexcept = 0;
};

}  // namespace agriloc::dds
