#pragma once
// LogLimiter: a token bucket for log lines triggered from outside the robot
// (rt/initialpose rejections: any DDS peer on the LAN can send thousands a
// second). Up to `burst` lines pass at once; after that one line per
// `period_ns`. Lines held back are counted, and the next line that passes
// says how many were suppressed, so nothing is lost silently while the
// journal stays bounded (burst + elapsed / period lines, whatever the peer sends).
//
// Pure, allocation-free, noexcept; the caller passes its monotonic clock, so
// tests drive time directly. One instance per log site, used from one thread.

#include <cstdint>

#include "agriloc/core/types.hpp"

namespace agriloc::dds {

class LogLimiter {
 public:
  static constexpr int kDefaultBurst = 5;
  static constexpr StampNs kDefaultPeriodNs = 10'000'000'000;  ///< one line per 10 s once the burst is spent

  LogLimiter() noexcept : LogLimiter(kDefaultBurst, kDefaultPeriodNs) {}
  LogLimiter(int burst, StampNs period_ns) noexcept
      : burst_(burst < 1 ? 1 : burst), period_ns_(period_ns < 1 ? 1 : period_ns), tokens_(burst_) {}

  /// True if a line may be written at `now_ns`. When true, suppressed() is the
  /// number of lines held back since the previous line that passed.
  bool allow(StampNs now_ns) noexcept {
    if (!started_) {
      started_ = true;
      refill_ns_ = now_ns;
    }
    if (now_ns > refill_ns_) {
      const StampNs gained = (now_ns - refill_ns_) / period_ns_;
      if (gained > 0) {
        tokens_ = tokens_ + gained >= burst_ ? burst_ : tokens_ + static_cast<int>(gained);
        refill_ns_ += gained * period_ns_;
      }
    }
    if (tokens_ == 0) {
      ++pending_;
      ++suppressed_total_;
      return false;
    }
    --tokens_;
    suppressed_ = pending_;
    pending_ = 0;
    return true;
  }
  [[nodiscard]] std::uint64_t suppressed() const noexcept { return suppressed_; }
  [[nodiscard]] std::uint64_t suppressed_total() const noexcept { return suppressed_total_; }

 private:
  int burst_;
  StampNs period_ns_;
  int tokens_;
  bool started_{false};
  StampNs refill_ns_{0};
  std::uint64_t pending_{0};
  std::uint64_t suppressed_{0};
  std::uint64_t suppressed_total_{0};
};

}  // namespace agriloc::dds
