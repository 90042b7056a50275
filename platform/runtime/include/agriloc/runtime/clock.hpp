#pragma once
// Clocks used by the platform layer (the estimator never reads a clock).
//   monotonic_ns(): CLOCK_MONOTONIC, for deadlines, timeouts, heartbeats, latency.
//   wall_ns():      CLOCK_REALTIME, for stamps (drivers) and the state file's age.
// Both are vDSO calls: no syscall, no allocation, noexcept.

#include <cstdint>
#include <ctime>

namespace agriloc::runtime {

[[nodiscard]] inline std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + static_cast<std::int64_t>(ts.tv_nsec);
}
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }
[[nodiscard]] inline std::int64_t wall_ns() noexcept { return clock_ns(CLOCK_REALTIME); }

/// Sleep for `ns` (monotonic, restarts on EINTR until elapsed).
void sleep_ns(std::int64_t ns) noexcept;

}  // namespace agriloc::runtime
