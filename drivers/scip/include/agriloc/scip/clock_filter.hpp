#pragma once
// Maps the sensor's 24-bit millisecond clock to host time (spec 1.6, section 4
// "Time sync").
//
// Model: host_rx = sensor_time * (1 + drift) + offset + latency, where
// host_rx is when the first bytes of a scan frame reached the host and latency
// (rotation to the last step + transfer) is roughly constant with one-sided
// jitter. The filter
//   * unwraps the 24-bit timestamp (every 2^24 ms = 4 h 39.6 min), using the
//     host clock to count wraps missed across long gaps;
//   * runs an alpha-beta filter on d = host_rx - sensor_time (offset and drift);
//   * removes the mean latency: with a TM1 sample (seed_from_tm) stamps follow
//     the TM offset for the first bias_scans scans while the bias (filtered d
//     minus the TM offset) is learnt, then it is frozen; without TM it is the
//     configured default (set_default_latency);
//   * resets on a clock warp: kWarpScans consecutive residuals above
//     warp_threshold (sensor reset by RS or a reboot, host clock step). While
//     a warp is suspected, a frame whose sensor time advanced plausibly
//     (< 10 s) is stamped by the model (it merely arrived late); after a
//     jump of the sensor clock stamps fall back to host_rx - bias, never to a
//     model that just broke.
// stamp(step 0) = sensor_time + offset_estimate - bias.
// Pure arithmetic: no clocks read, no allocation; one thread.

#include <cstdint>

#include "agriloc/core/time.hpp"

namespace agriloc::scip {

struct ClockFilterConfig {
  double alpha{0.02};                          ///< offset gain per scan (time constant 50 scans)
  double beta{1e-5};                           ///< drift gain per scan (time constant alpha/beta = 2000 scans, 50 s:
                                               ///< long enough to average the 1 ms timestamp quantization)
  StampNs warp_threshold_ns{100'000'000};      ///< |residual| that suspects a warp (urg_node: 0.1 s)
  int warp_scans{3};                           ///< consecutive suspects that reset the filter
  int warmup_scans{50};                        ///< first scans: offset averaged (1/n), drift held
  int bias_scans{80};                          ///< scans to learn the latency bias after TM (then frozen)
  StampNs default_latency_ns{20'000'000};      ///< bias without TM (UTM: ~18.8 ms rotation + transfer)
};

class ClockFilter {
 public:
  explicit ClockFilter(ClockFilterConfig cfg = {}) noexcept : cfg_(cfg) {}

  /// Forget everything (new connection). Counters survive.
  void reset() noexcept;
  /// TM1 sample: the sensor read `sensor_ms` at host time `host_mid_ns`.
  void seed_from_tm(std::uint32_t sensor_ms, StampNs host_mid_ns) noexcept;
  void set_default_latency(StampNs ns) noexcept { cfg_.default_latency_ns = ns; }

  /// One scan: raw 24-bit timestamp and host receive time. Returns the host
  /// time of the sensor's step 0 for that scan.
  StampNs update(std::uint32_t raw_ms, StampNs host_rx_ns) noexcept;

  /// Unwrapped sensor time of the last update [ms].
  [[nodiscard]] std::int64_t unwrapped_ms() const noexcept { return sensor_ms_; }
  [[nodiscard]] double drift_ppm() const noexcept { return drift_ * 1e6; }
  /// Current estimate of host - sensor time without latency [ns].
  [[nodiscard]] StampNs offset_ns() const noexcept { return static_cast<StampNs>(offset_) - bias_ns_; }
  [[nodiscard]] StampNs latency_ns() const noexcept { return bias_ns_; }
  [[nodiscard]] std::uint64_t warps() const noexcept { return warps_; }
  [[nodiscard]] std::uint64_t wraps() const noexcept { return wraps_; }
  [[nodiscard]] bool has_tm() const noexcept { return tm_valid_; }

 private:
  ClockFilterConfig cfg_;
  bool started_{false};
  std::uint32_t last_raw_{0};
  StampNs last_host_ns_{0};
  std::int64_t sensor_ms_{0};  ///< unwrapped
  double offset_{0.0};         ///< filtered d at sensor_ms_ [ns]
  double drift_{0.0};          ///< d(d)/d(sensor time), dimensionless
  int suspects_{0};
  int updates_{0};
  bool suspect_jump_{false};
  bool tm_valid_{false};
  std::int64_t tm_sensor_ms_{0};  ///< TM sample, unwrapped on the first scan
  std::uint32_t tm_raw_{0};
  StampNs tm_host_ns_{0};
  StampNs bias_ns_{0};
  int bias_n_{0};
  std::uint64_t warps_{0};
  std::uint64_t wraps_{0};
};

}  // namespace agriloc::scip
