#include "agriloc/runtime/integrity.hpp"

namespace agriloc::runtime {

const char* to_string(Integrity s) noexcept {
  switch (s) {
    case Integrity::kTracking: return "tracking";
    case Integrity::kDegraded: return "degraded";
    case Integrity::kLost: return "lost";
    case Integrity::kGlobalSearch: return "global search";
  }
  return "?";
}

const IntegrityStatus& IntegrityMonitor::update(const IntegrityInputs& in) noexcept {
  Integrity next = Integrity::kTracking;
  std::uint8_t bits = kDegradedNone;
  switch (in.estimator) {
    case LocalizationState::kUninitialized:
    case LocalizationState::kGlobal: next = Integrity::kGlobalSearch; break;
    case LocalizationState::kLost:
    case LocalizationState::kAmbiguous: next = Integrity::kLost; break;
    case LocalizationState::kTracking: {
      const StampNs odom_age = in.now_ns - in.last_odom_ns;
      if (in.last_odom_ns == 0 || odom_age > cfg_.odom_limit_ns) bits |= kDegradedOdometry;
      if (in.last_scan_ns == 0 || in.now_ns - in.last_scan_ns > cfg_.scan_limit_ns) bits |= kDegradedLaser;
      if (in.last_clock_fault_ns > 0 && in.now_ns - in.last_clock_fault_ns <= cfg_.clock_hold_ns) {
        bits |= kDegradedClock;
      }
      if (bits != kDegradedNone) next = Integrity::kDegraded;
      break;
    }
  }
  s_.odom_age_ns = in.last_odom_ns > 0 ? in.now_ns - in.last_odom_ns : 0;
  if (!started_ || next != s_.state) {
    if (started_) ++s_.transitions;
    s_.since_ns = in.now_ns;
    started_ = true;
  }
  s_.state = next;
  s_.degraded = bits;
  return s_;
}

void IntegrityMonitor::inflate(Cov3& cov) const noexcept {
  if ((s_.degraded & kDegradedOdometry) == 0) return;
  const double t = static_cast<double>(s_.odom_age_ns) * 1e-9;  // the whole time since the last sample
  const double dxy = cfg_.max_speed_mps * t;
  const double dyaw = cfg_.max_turn_radps * t;
  cov[0] += dxy * dxy;
  cov[4] += dxy * dxy;
  cov[8] += dyaw * dyaw;
}

}  // namespace agriloc::runtime
