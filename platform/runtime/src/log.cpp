#include "agriloc/runtime/log.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <memory>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/spsc_queue.hpp"

namespace agriloc::runtime {
namespace {

struct LogState {
  std::array<std::unique_ptr<SpscQueue<LogRecord>>, kWorkerThreadCount> queues;
  std::atomic<int> fd{2};
  std::atomic<int> max_level{static_cast<int>(LogLevel::kInfo)};
  std::atomic<std::uint64_t> dropped_reported{0};
};

LogState& state() noexcept {
  static LogState s;
  return s;
}

thread_local SpscQueue<LogRecord>* t_queue = nullptr;
thread_local char t_name[16] = {};

void write_all(int fd, const char* p, std::size_t n) noexcept {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w <= 0) return;  // stderr closed or full: logging must never fail the daemon
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

void emit(const LogRecord& r) noexcept {
  char line[kLogTextMax + 48];
  const int n = r.thread[0] != '\0'
                    ? std::snprintf(line, sizeof(line), "<%d>%s: %s\n", static_cast<int>(r.level), r.thread, r.text)
                    : std::snprintf(line, sizeof(line), "<%d>%s\n", static_cast<int>(r.level), r.text);
  if (n > 0) write_all(state().fd.load(std::memory_order_relaxed), line, std::min(static_cast<std::size_t>(n), sizeof(line) - 1));
}

}  // namespace

void log_init(std::size_t capacity_per_thread) {
  for (auto& q : state().queues) q = std::make_unique<SpscQueue<LogRecord>>(capacity_per_thread);
}

void log_attach(ThreadId id) noexcept {
  current_thread_name(t_name);
  t_queue = state().queues[static_cast<std::size_t>(id)].get();
}
void log_detach() noexcept { t_queue = nullptr; }
void log_set_output_fd(int fd) noexcept { state().fd.store(fd, std::memory_order_relaxed); }
void log_set_max_level(LogLevel level) noexcept {
  state().max_level.store(static_cast<int>(level), std::memory_order_relaxed);
}

std::uint64_t log_dropped() noexcept {
  std::uint64_t n = 0;
  for (const auto& q : state().queues)
    if (q) n += q->rejected();
  return n;
}

std::size_t log_drain() noexcept {
  std::size_t n = 0;
  LogRecord r;
  for (const auto& q : state().queues) {
    if (!q) continue;
    while (q->try_pop(r)) {
      emit(r);
      ++n;
    }
  }
  const std::uint64_t dropped = log_dropped();
  const std::uint64_t reported = state().dropped_reported.exchange(dropped);
  if (dropped > reported) {
    LogRecord d;
    d.level = LogLevel::kWarning;
    std::snprintf(d.text, sizeof(d.text), "%llu log lines dropped (log queue full)",
                  static_cast<unsigned long long>(dropped - reported));
    emit(d);
  }
  return n;
}

void vlog(LogLevel level, const char* fmt, va_list ap) noexcept {
  if (static_cast<int>(level) > state().max_level.load(std::memory_order_relaxed)) return;
  LogRecord r;
  r.stamp_ns = monotonic_ns();
  r.level = level;
  std::vsnprintf(r.text, sizeof(r.text), fmt, ap);
  if (t_queue != nullptr) {
    std::memcpy(r.thread, t_name, sizeof(r.thread));
    t_queue->try_push(r);  // full: rejected and counted, reported by log_drain()
    return;
  }
  emit(r);
}

void log(LogLevel level, const char* fmt, ...) noexcept {
  va_list ap;
  va_start(ap, fmt);
  vlog(level, fmt, ap);
  va_end(ap);
}

}  // namespace agriloc::runtime
