#include "agriloc/runtime/stamp_guard.hpp"

namespace agriloc::runtime {
namespace {

StampNs abs_ns(StampNs v) noexcept { return v < 0 ? -v : v; }

}  // namespace

const char* to_string(StampVerdict v) noexcept {
  switch (v) {
    case StampVerdict::kOk: return "ok";
    case StampVerdict::kOutlier: return "outlier";
    case StampVerdict::kJump: return "jump";
  }
  return "?";
}

StampVerdict StampGuard::check(StampNs stamp_ns, StampNs mono_ns, StampNs& out) noexcept {
  ++c_.samples;
  const StampNs offset = stamp_ns - mono_ns;
  if (!started_) {
    started_ = true;
    offset_ns_ = offset;
  }
  const StampNs dev = offset - offset_ns_;
  if (abs_ns(dev) <= tolerance_ns_) {
    offset_ns_ = offset;  // follow jitter and drift
    candidate_ = false;
    out = stamp_ns - correction_ns_;
    return StampVerdict::kOk;
  }
  if (candidate_ && abs_ns(offset - candidate_offset_ns_) <= tolerance_ns_) {
    // Two samples in a row agree on the new offset: the clock jumped.
    const StampNs jump = offset - offset_ns_;
    correction_ns_ += jump;
    offset_ns_ = offset;
    candidate_ = false;
    c_.last_jump_ns = jump;
    ++(jump > 0 ? c_.forward_jumps : c_.backward_jumps);
    out = stamp_ns - correction_ns_;
    return StampVerdict::kJump;
  }
  candidate_ = true;
  candidate_offset_ns_ = offset;
  ++c_.outliers;
  if (abs_ns(dev) > abs_ns(c_.largest_outlier_ns)) c_.largest_outlier_ns = dev;
  return StampVerdict::kOutlier;
}

}  // namespace agriloc::runtime
