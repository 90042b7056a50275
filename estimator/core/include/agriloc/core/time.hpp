#pragma once
// Time in agriloc is an int64 count of nanoseconds. Which clock it refers to is
// part of the contract of the producer: drivers stamp data with the host's
// CLOCK_REALTIME-aligned time of acquisition (ROS convention), replay uses the
// log's stamps. The estimator never reads a clock.

#include <cmath>
#include <cstdint>

namespace agriloc {

using StampNs = std::int64_t;

inline constexpr StampNs kNsPerSecond = 1'000'000'000;

[[nodiscard]] constexpr double ns_to_seconds(StampNs t) noexcept {
  return static_cast<double>(t) * 1e-9;
}

/// Seconds (e.g. a CARMEN or TUM stamp) to nanoseconds, rounded to nearest.
[[nodiscard]] inline StampNs seconds_to_ns(double s) noexcept {
  return static_cast<StampNs>(std::llround(s * 1e9));
}

}  // namespace agriloc
