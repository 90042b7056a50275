#include "agriloc/scip/clock_filter.hpp"

#include <algorithm>
#include <cmath>

namespace agriloc::scip {

namespace {
constexpr std::int64_t kWrapMs = std::int64_t{1} << 24;
constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::int64_t kPlausibleGapMs = 10'000;  // sensor time between frames that is not a jump
}  // namespace

void ClockFilter::reset() noexcept {
  started_ = false;
  suspects_ = 0;
  tm_valid_ = false;
  bias_n_ = 0;
  bias_ns_ = cfg_.default_latency_ns;
  offset_ = 0.0;
  drift_ = 0.0;
}

void ClockFilter::seed_from_tm(std::uint32_t sensor_ms, StampNs host_mid_ns) noexcept {
  tm_valid_ = true;
  tm_raw_ = sensor_ms & 0xFFFFFFu;
  tm_host_ns_ = host_mid_ns;
  bias_n_ = 0;
}

StampNs ClockFilter::update(std::uint32_t raw_ms, StampNs host_rx_ns) noexcept {
  raw_ms &= 0xFFFFFFu;
  if (!started_) {
    started_ = true;
    sensor_ms_ = raw_ms;
    last_raw_ = raw_ms;
    last_host_ns_ = host_rx_ns;
    offset_ = static_cast<double>(host_rx_ns - sensor_ms_ * kNsPerMs);
    drift_ = 0.0;
    updates_ = 0;
    if (bias_n_ == 0 && !tm_valid_) bias_ns_ = cfg_.default_latency_ns;
    if (tm_valid_) {
      // Place the TM sample on the same unwrapped axis (it was taken just before).
      const std::int64_t back = (static_cast<std::int64_t>(raw_ms) - tm_raw_ + kWrapMs) % kWrapMs;
      tm_sensor_ms_ = sensor_ms_ - back;
      bias_ns_ = static_cast<StampNs>(offset_) - (tm_host_ns_ - tm_sensor_ms_ * kNsPerMs);
    }
    return sensor_ms_ * kNsPerMs + static_cast<StampNs>(offset_) - bias_ns_;
  }
  // Unwrap: the raw delta modulo 2^24, plus whole wraps the host clock says we missed.
  std::int64_t delta = (static_cast<std::int64_t>(raw_ms) - last_raw_ + kWrapMs) % kWrapMs;
  const std::int64_t host_dt_ms = (host_rx_ns - last_host_ns_) / kNsPerMs;
  if (host_dt_ms > kWrapMs / 2) {
    delta += kWrapMs * static_cast<std::int64_t>(std::llround(static_cast<double>(host_dt_ms - delta) /
                                                              static_cast<double>(kWrapMs)));
  }
  if (raw_ms < last_raw_ && delta < kWrapMs / 2) ++wraps_;
  const double dt_ns = static_cast<double>(delta * kNsPerMs);
  const std::int64_t new_sensor_ms = sensor_ms_ + delta;
  const double d = static_cast<double>(host_rx_ns - new_sensor_ms * kNsPerMs);
  const double predicted = offset_ + drift_ * dt_ns;
  const double residual = d - predicted;
  last_raw_ = raw_ms;
  last_host_ns_ = host_rx_ns;
  if (std::fabs(residual) > static_cast<double>(cfg_.warp_threshold_ns)) {
    if (++suspects_ >= cfg_.warp_scans) {
      // A clock warp: restart the model on this scan, keep the learnt latency.
      ++warps_;
      suspects_ = 0;
      tm_valid_ = false;  // the TM sample belongs to the old clock
      sensor_ms_ = raw_ms;
      offset_ = static_cast<double>(host_rx_ns - sensor_ms_ * kNsPerMs);
      drift_ = 0.0;
      updates_ = 0;
      return host_rx_ns - bias_ns_;
    }
    // A suspect: a frame that arrived late (the sensor time advanced normally:
    // trust the model) or a jumped sensor clock (fall back to the host clock).
    if (suspects_ == 1) suspect_jump_ = delta > kPlausibleGapMs;
    sensor_ms_ = new_sensor_ms;
    offset_ = predicted;
    return suspect_jump_ ? host_rx_ns - bias_ns_ : sensor_ms_ * kNsPerMs + static_cast<StampNs>(predicted) - bias_ns_;
  }
  suspects_ = 0;
  sensor_ms_ = new_sensor_ms;
  // Warm-up: average the first scans (1/n gain) and hold the drift, so the
  // initial offset error does not wind up the drift estimate.
  ++updates_;
  const bool warm = updates_ > cfg_.warmup_scans;
  const double gain = warm ? cfg_.alpha : std::max(cfg_.alpha, 1.0 / static_cast<double>(updates_ + 1));
  offset_ = predicted + gain * residual;
  if (warm && dt_ns > 0.0) drift_ += cfg_.beta * residual / dt_ns;
  if (tm_valid_ && bias_n_ < cfg_.bias_scans) {
    // Learning: stamps follow the TM offset (carried forward by the drift) exactly,
    // and the bias is whatever the filtered d exceeds it by; frozen afterwards.
    const double tm_offset = static_cast<double>(tm_host_ns_ - tm_sensor_ms_ * kNsPerMs) +
                             drift_ * static_cast<double>((sensor_ms_ - tm_sensor_ms_) * kNsPerMs);
    bias_ns_ = static_cast<StampNs>(offset_ - tm_offset);
    ++bias_n_;
  }
  return sensor_ms_ * kNsPerMs + static_cast<StampNs>(offset_) - bias_ns_;
}

}  // namespace agriloc::scip
