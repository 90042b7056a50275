// ClockFilter on synthetic sensor clocks: drift, latency jitter, the 24-bit
// wrap, long gaps, and a clock warp (sensor reset).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "agriloc/scip/clock_filter.hpp"

namespace agriloc::scip {
namespace {

constexpr StampNs kMs = 1'000'000;
constexpr StampNs kScanNs = 25 * kMs;

/// A sensor whose clock runs (1 + drift) fast, started at raw value `start_ms`
/// when the host clock read `host0_ns`.
struct SimSensor {
  double drift_ppm;
  std::uint32_t start_ms;
  StampNs host0_ns;
  [[nodiscard]] std::uint32_t raw_at(StampNs host_ns) const {
    const double ms = static_cast<double>(host_ns - host0_ns) / 1e6 * (1.0 + drift_ppm * 1e-6);
    return static_cast<std::uint32_t>((static_cast<std::int64_t>(start_ms) + static_cast<std::int64_t>(std::floor(ms))) &
                                      0xFFFFFF);
  }
};

struct SimResult {
  double max_err_ms{0.0};
  double drift_ppm{0.0};
  std::uint64_t wraps{0};
  std::uint64_t warps{0};
};

// Scans every 25 ms; the frame arrives 19 ms + U(0, 3) ms after step 0.
SimResult simulate(ClockFilter& f, const SimSensor& s, StampNs t0, int scans, int skip_first, std::mt19937& rng) {
  std::uniform_real_distribution<double> jitter(0.0, 3.0);
  SimResult r;
  for (int k = 0; k < scans; ++k) {
    const StampNs step0 = t0 + k * kScanNs;
    const StampNs rx = step0 + 19 * kMs + static_cast<StampNs>(jitter(rng) * 1e6);
    const StampNs est = f.update(s.raw_at(step0), rx);
    if (k >= skip_first) r.max_err_ms = std::max(r.max_err_ms, std::fabs(static_cast<double>(est - step0)) / 1e6);
  }
  r.drift_ppm = f.drift_ppm();
  r.wraps = f.wraps();
  r.warps = f.warps();
  return r;
}

TEST(ScipClockFilter, TracksDriftAndWrapWithTmSeed) {
  std::mt19937 rng(7);
  const StampNs host0 = 1'700'000'000LL * 1'000'000'000LL;
  const SimSensor s{80.0, 0xFFFFFF - 3000, host0};  // wraps after 3 s
  ClockFilter f;
  f.seed_from_tm(s.raw_at(host0 + 10 * kMs), host0 + 10 * kMs);
  const SimResult r = simulate(f, s, host0 + 50 * kMs, 12000, 200, rng);  // 300 s
  EXPECT_LT(r.max_err_ms, 2.5);
  // host - sensor shrinks as the sensor runs fast. The 1 ms timestamp
  // quantization limits the drift estimate to a few ppm.
  EXPECT_NEAR(r.drift_ppm, -80.0, 12.0);
  EXPECT_EQ(r.wraps, 1u);
  EXPECT_EQ(r.warps, 0u);
  EXPECT_TRUE(f.has_tm());
  EXPECT_NEAR(static_cast<double>(f.latency_ns()) / 1e6, 20.5, 1.5);  // 19 + mean jitter
}

TEST(ScipClockFilter, WithoutTmUsesDefaultLatency) {
  std::mt19937 rng(3);
  const SimSensor s{-30.0, 12345, 0};
  ClockFilterConfig cfg;
  cfg.default_latency_ns = 20 * kMs;
  ClockFilter f(cfg);
  f.reset();
  const SimResult r = simulate(f, s, 100 * kMs, 8000, 200, rng);
  EXPECT_LT(r.max_err_ms, 3.0);  // bounded by |mean latency - default| + jitter
  EXPECT_NEAR(r.drift_ppm, 30.0, 12.0);
}

TEST(ScipClockFilter, UnwrapsAcrossLongGapsWithHostClock) {
  ClockFilter f;
  const SimSensor s{0.0, 100, 0};
  f.update(s.raw_at(0), 20 * kMs);
  // 5 h later (more than one 2^24 ms wrap) the raw value alone is ambiguous.
  const StampNs later = 5LL * 3600 * 1'000'000'000LL;
  f.update(s.raw_at(later), later + 20 * kMs);
  EXPECT_EQ(f.unwrapped_ms(), 100 + later / kMs);
  EXPECT_EQ(f.warps(), 0u);
}

TEST(ScipClockFilter, ResetsOnClockWarp) {
  std::mt19937 rng(11);
  ClockFilter f;
  const SimSensor a{0.0, 5'000'000, 0};
  f.seed_from_tm(a.raw_at(0), 0);
  simulate(f, a, 10 * kMs, 400, 0, rng);
  // The sensor is reset (RS / reboot): its clock restarts at 0.
  const StampNs t_reset = 10 * kMs + 400 * kScanNs;
  const SimSensor b{0.0, 0, t_reset};
  std::uniform_real_distribution<double> jitter(0.0, 3.0);
  double worst_ms = 0.0;
  for (int k = 0; k < 400; ++k) {
    const StampNs step0 = t_reset + k * kScanNs;
    const StampNs rx = step0 + 19 * kMs + static_cast<StampNs>(jitter(rng) * 1e6);
    const StampNs est = f.update(b.raw_at(step0), rx);
    // Never a wild stamp, even during the warp itself.
    worst_ms = std::max(worst_ms, std::fabs(static_cast<double>(est - step0)) / 1e6);
  }
  EXPECT_EQ(f.warps(), 1u);
  EXPECT_LT(worst_ms, 5.0);
}

TEST(ScipClockFilter, SingleOutlierDoesNotWarp) {
  ClockFilter f;
  const SimSensor s{0.0, 1000, 0};
  for (int k = 0; k < 100; ++k) {
    const StampNs step0 = k * kScanNs;
    // One frame delayed by 300 ms (a USB hiccup).
    const StampNs rx = step0 + 20 * kMs + (k == 50 ? 300 * kMs : 0);
    const StampNs est = f.update(s.raw_at(step0), rx);
    if (k > 10) {
      EXPECT_LT(std::llabs(est - step0), 2 * kMs) << k;
    }
  }
  EXPECT_EQ(f.warps(), 0u);
}

}  // namespace
}  // namespace agriloc::scip
