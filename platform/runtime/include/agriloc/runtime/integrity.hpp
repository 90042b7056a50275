#pragma once
// The integrity state machine: what the daemon may claim about its pose.
//
//                       estimator converged, inputs fresh
//        +-------------------------------------------------------+
//        v                                                       |
//   kTracking --odometry older than odom_limit_ns------> kDegraded(kOdometry, since)
//        |    --no scan for scan_limit_ns-------------> kDegraded(kLaser, since)
//        |    --a clock jump / outlier stamp----------> kDegraded(kClock, since) for clock_hold_ns
//        |                                                       |
//        +--estimator lost / ambiguous--> kLost <-----------------+ (any state)
//        +--global localisation running--> kGlobalSearch --converged--> kTracking
//
// kDegraded names every stale input (a bit mask) and the monotonic time the
// first of them went stale; it returns to kTracking as soon as all are fresh.
//
// Dead reckoning without odometry (the policy, see docs/integrity.md): the
// pose stays published, but its covariance grows with the time t since the
// odometry went stale, as if the robot could have moved at its top speed:
//   var_x += (max_speed_mps * t)^2, var_y likewise, var_yaw += (max_turn_radps * t)^2.
// So after 0.5 s without wheels at 2 m/s the published position std is >= 1 m:
// a consumer that gates on covariance stops trusting the pose by itself, and
// the diagnostics say why (degraded: odometry, since ...).
//
// Pure, noexcept, no allocation: update() takes the monotonic time and the
// last arrival times, so tests drive every transition with their own clock.

#include <cstdint>

#include "agriloc/core/types.hpp"

namespace agriloc::runtime {

enum class Integrity : std::uint8_t {
  kTracking = 0,      ///< converged and every input fresh: the pose can be trusted
  kDegraded = 1,      ///< converged, but an input is stale (see DegradedInput): covariance inflated
  kLost = 2,          ///< the estimator no longer explains the scans (or several hypotheses do)
  kGlobalSearch = 3,  ///< global localisation running (no pose yet)
};
[[nodiscard]] const char* to_string(Integrity s) noexcept;

/// Bits of IntegrityStatus::degraded.
enum DegradedInput : std::uint8_t {
  kDegradedNone = 0,
  kDegradedOdometry = 1,  ///< no wheel odometry for odom_limit_ns
  kDegradedLaser = 2,     ///< no scan for scan_limit_ns
  kDegradedClock = 4,     ///< a stamp jump or outlier within clock_hold_ns
};

struct IntegrityConfig {
  StampNs odom_limit_ns{200'000'000};    ///< odometry older than this is not dead-reckoning
  StampNs scan_limit_ns{500'000'000};    ///< scans older than this: laser stale
  StampNs clock_hold_ns{1'000'000'000};  ///< degraded this long after a clock fault
  double max_speed_mps{2.0};             ///< covariance growth without odometry (A300 top speed)
  double max_turn_radps{2.0};
};

struct IntegrityInputs {
  StampNs now_ns{0};                 ///< monotonic
  LocalizationState estimator{LocalizationState::kUninitialized};
  StampNs last_odom_ns{0};           ///< monotonic arrival of the last odometry sample (0: none yet)
  StampNs last_scan_ns{0};           ///< monotonic arrival of the last scan (0: none yet)
  StampNs last_clock_fault_ns{0};    ///< monotonic time of the last stamp jump / outlier (0: none)
};

struct IntegrityStatus {
  Integrity state{Integrity::kGlobalSearch};
  std::uint8_t degraded{kDegradedNone};  ///< DegradedInput bits (kDegraded only)
  StampNs since_ns{0};                   ///< monotonic time the current state began
  StampNs odom_age_ns{0};
  std::uint64_t transitions{0};
};

class IntegrityMonitor {
 public:
  explicit IntegrityMonitor(const IntegrityConfig& cfg = {}) noexcept : cfg_(cfg) {}

  /// Evaluate the state at in.now_ns; returns it (also status()).
  const IntegrityStatus& update(const IntegrityInputs& in) noexcept;
  [[nodiscard]] const IntegrityStatus& status() const noexcept { return s_; }

  /// Grow `cov` (3x3 over x, y, yaw) by the dead-reckoning policy above for
  /// the current odometry staleness; unchanged while odometry is fresh.
  void inflate(Cov3& cov) const noexcept;
  [[nodiscard]] const IntegrityConfig& config() const noexcept { return cfg_; }

 private:
  IntegrityConfig cfg_;
  IntegrityStatus s_{};
  bool started_{false};
};

}  // namespace agriloc::runtime
