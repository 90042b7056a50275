#pragma once
// Histogram: latency percentiles of one daemon stage, 10 us bins up to
// 200 ms (longer times land in the last bin; max_ns keeps the true maximum).
//
// Thread rules: one writer thread (the stage that measures) calls add();
// report() is read after that thread has been joined.
// Allocation: the bins (80 kB) at construction (start-up); add() never
// allocates and costs one increment.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>

#include "agriloc/daemon/report.hpp"

namespace agriloc::daemon {

inline constexpr std::int64_t kHistBinNs = 10'000;
inline constexpr std::size_t kHistBins = 20'000;

struct Histogram {
  std::unique_ptr<std::uint32_t[]> bins = std::make_unique<std::uint32_t[]>(kHistBins);
  std::uint64_t count{0};
  std::int64_t max_ns{0};

  void add(std::int64_t ns) noexcept {
    const auto b = static_cast<std::size_t>(
        std::clamp<std::int64_t>(ns / kHistBinNs, 0, static_cast<std::int64_t>(kHistBins) - 1));
    ++bins[b];
    ++count;
    max_ns = std::max(max_ns, ns);
  }
  /// The upper edge of the bin holding quantile q [ms] (0 when empty).
  [[nodiscard]] double percentile_ms(double q) const noexcept {
    if (count == 0) return 0.0;
    const auto want = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count)));
    std::uint64_t acc = 0;
    for (std::size_t i = 0; i < kHistBins; ++i) {
      acc += bins[i];
      if (acc >= want) return static_cast<double>((static_cast<std::int64_t>(i) + 1) * kHistBinNs) * 1e-6;
    }
    return static_cast<double>(max_ns) * 1e-6;
  }
  [[nodiscard]] LatencyReport report() const noexcept {
    LatencyReport r;
    r.count = count;
    r.p50_ms = percentile_ms(0.5);
    r.p99_ms = percentile_ms(0.99);
    r.p999_ms = percentile_ms(0.999);
    r.max_ms = static_cast<double>(max_ns) * 1e-6;
    return r;
  }
};

}  // namespace agriloc::daemon
