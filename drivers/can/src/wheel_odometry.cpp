#include "agriloc/can/wheel_odometry.hpp"

#include <cmath>

namespace agriloc::can {
namespace {

using Mat3 = std::array<double, 9>;

Mat3 mul(const Mat3& a, const Mat3& b) noexcept {
  Mat3 c{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k) s += a[static_cast<std::size_t>(3 * i + k)] * b[static_cast<std::size_t>(3 * k + j)];
      c[static_cast<std::size_t>(3 * i + j)] = s;
    }
  }
  return c;
}

Mat3 transpose(const Mat3& a) noexcept {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}

}  // namespace

WheelOdometry::WheelOdometry(const CanParams& p) noexcept
    : radius_m_(p.wheel_radius_m),
      track_m_(p.wheel_separation_m * p.wheel_separation_multiplier),
      stale_timeout_ns_(p.stale_timeout_ns()),
      max_dt_ns_(seconds_to_ns(p.max_integration_dt_s)),
      var_forward_per_m_(p.var_forward_per_m),
      var_lateral_per_m_(p.var_lateral_per_m),
      var_yaw_per_rad_(p.var_yaw_per_rad),
      var_yaw_per_m_(p.var_yaw_per_m) {}

void WheelOdometry::mark_stale(StampNs now_ns) noexcept {
  for (WheelState& w : wheels_) {
    if (w.stale || now_ns - w.last_stamp_ns <= stale_timeout_ns_) continue;
    w.stale = true;
    w.has_reference = false;
    w.covered = false;
    w.pending = false;
    w.rotation_rad = 0.0;
    ++counters_.stale_events;
  }
}

bool WheelOdometry::update_time(StampNs now_ns) noexcept {
  if (!started_) return false;
  const std::uint64_t before = counters_.stale_events;
  mark_stale(now_ns);
  return counters_.stale_events != before;
}

bool WheelOdometry::add_velocity(int wheel, StampNs t, double v, OdometrySample& out) noexcept {
  if (wheel < 0 || wheel >= kWheelCount || !std::isfinite(v)) return false;
  ++counters_.velocity_frames;
  if (!started_) {
    // Grace period: wheels not heard from yet are given one stale timeout to report.
    started_ = true;
    for (WheelState& w : wheels_) {
      w.stale = false;
      w.last_stamp_ns = t;
    }
  }
  mark_stale(t);
  WheelState& ws = wheels_[static_cast<std::size_t>(wheel)];
  if (ws.stale) {
    ws.stale = false;
    ++counters_.recoveries;
  }
  if (!ws.has_reference) {
    ws.has_reference = true;
  } else {
    const StampNs dt = t - ws.last_stamp_ns;
    if (dt < 0) {
      ++counters_.backward_stamps;
    } else if (dt == 0) {
      ++counters_.zero_intervals;
    } else {
      StampNs dt_int = dt;
      if (dt_int > max_dt_ns_) {
        dt_int = max_dt_ns_;
        ++counters_.clamped_intervals;
      }
      ws.rotation_rad += 0.5 * (ws.last_velocity_radps + v) * ns_to_seconds(dt_int);
    }
  }
  ws.last_stamp_ns = t;
  ws.last_velocity_radps = v;
  ws.pending = true;

  for (const WheelState& w : wheels_) {
    if (!w.stale && !w.pending) return false;
  }
  bool any_covered = false;
  for (const WheelState& w : wheels_) any_covered = any_covered || w.covered;
  if (!any_covered && counters_.samples == 0) {
    // Initialisation cycle: every wheel now has a reference; start covering.
    for (WheelState& w : wheels_) {
      w.covered = !w.stale && w.has_reference;
      w.pending = false;
      w.rotation_rad = w.covered ? -w.last_velocity_radps * ns_to_seconds(t - w.last_stamp_ns) : 0.0;
    }
    last_.stamp_ns = t;
    return false;
  }
  emit(t, out);
  return true;
}

void WheelOdometry::emit(StampNs t, OdometrySample& out) noexcept {
  double rot[2] = {0.0, 0.0};
  double vel[2] = {0.0, 0.0};
  int n[2] = {0, 0};
  bool degraded = false;
  // Each wheel is integrated up to its own last frame; extrapolate it to the
  // cycle stamp with its last velocity so both sides cover the same interval,
  // and pre-charge the next cycle with the negative amount (telescopes).
  std::array<double, kWheelCount> extra{};
  for (int i = 0; i < kWheelCount; ++i) {
    const WheelState& w = wheels_[static_cast<std::size_t>(i)];
    if (w.stale || !w.has_reference) continue;
    StampNs lead = t - w.last_stamp_ns;
    if (lead > max_dt_ns_) lead = max_dt_ns_;
    if (lead < -max_dt_ns_) lead = -max_dt_ns_;
    extra[static_cast<std::size_t>(i)] = w.last_velocity_radps * ns_to_seconds(lead);
  }
  for (int i = 0; i < kWheelCount; ++i) {
    const WheelState& w = wheels_[static_cast<std::size_t>(i)];
    if (w.stale || !w.covered) {
      degraded = true;
      continue;
    }
    const int side = is_left(i) ? 0 : 1;
    rot[side] += w.rotation_rad + extra[static_cast<std::size_t>(i)];
    vel[side] += w.last_velocity_radps;
    ++n[side];
  }
  OdometrySample s = last_;
  s.stamp_ns = t;
  s.degraded = degraded;
  if (n[0] > 0 && n[1] > 0) {
    const double dl = radius_m_ * rot[0] / n[0];
    const double dr = radius_m_ * rot[1] / n[1];
    const double ds = 0.5 * (dl + dr);
    const double dyaw = (dr - dl) / track_m_;
    const Pose2 inc = se2_exp(ds, 0.0, dyaw);
    const double c = std::cos(s.odom_T_base.yaw);
    const double sn = std::sin(s.odom_T_base.yaw);
    const Mat3 f{1.0, 0.0, -(sn * inc.x + c * inc.y), 0.0, 1.0, c * inc.x - sn * inc.y, 0.0, 0.0, 1.0};
    const double qf = var_forward_per_m_ * std::abs(ds);
    const double ql = var_lateral_per_m_ * std::abs(ds);
    const double qy = var_yaw_per_rad_ * std::abs(dyaw) + var_yaw_per_m_ * std::abs(ds);
    // R Q R^T for the xy block (Q diagonal in the base frame), yaw separate.
    const Mat3 rq{c * c * qf + sn * sn * ql, c * sn * (qf - ql), 0.0,
                  c * sn * (qf - ql), sn * sn * qf + c * c * ql, 0.0,
                  0.0, 0.0, qy};
    const Mat3 fp = mul(mul(f, s.pose_cov), transpose(f));
    for (std::size_t k = 0; k < 9; ++k) s.pose_cov[k] = fp[k] + rq[k];
    s.odom_T_base = s.odom_T_base * inc;
    distance_m_ += std::abs(ds);
    const double vl = radius_m_ * vel[0] / n[0];
    const double vr = radius_m_ * vel[1] / n[1];
    s.vx_mps = 0.5 * (vl + vr);
    s.wz_radps = (vr - vl) / track_m_;
  } else {
    s.vx_mps = 0.0;
    s.wz_radps = 0.0;
  }
  for (std::size_t i = 0; i < kWheelCount; ++i) {
    WheelState& w = wheels_[i];
    w.pending = false;
    w.covered = !w.stale && w.has_reference;
    w.rotation_rad = w.covered ? -extra[i] : 0.0;
  }
  ++counters_.samples;
  if (degraded) ++counters_.degraded_samples;
  last_ = s;
  out = s;
}

std::uint8_t WheelOdometry::stale_mask() const noexcept {
  std::uint8_t m = 0;
  for (int i = 0; i < kWheelCount; ++i) {
    if (wheels_[static_cast<std::size_t>(i)].stale) m = static_cast<std::uint8_t>(m | (1U << i));
  }
  return m;
}

bool WheelOdometry::degraded() const noexcept {
  if (!started_) return true;
  for (const WheelState& w : wheels_) {
    if (w.stale) return true;
  }
  return last_.degraded;
}

Twist2 se2_log(const Pose2& p) noexcept {
  const double th = p.yaw;
  double a = 1.0;
  double b = 0.0;
  if (std::abs(th) > 1e-9) {
    a = std::sin(th) / th;
    b = (1.0 - std::cos(th)) / th;
  } else {
    a = 1.0 - th * th / 6.0;
    b = th / 2.0;
  }
  const double det = a * a + b * b;
  return {(a * p.x + b * p.y) / det, (-b * p.x + a * p.y) / det, th};
}

bool interpolate_odometry(const OdometrySample& a, const OdometrySample& b, StampNs t,
                          OdometrySample& out) noexcept {
  if (b.stamp_ns <= a.stamp_ns || t < a.stamp_ns || t > b.stamp_ns) return false;
  const double f = static_cast<double>(t - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  const Twist2 tw = se2_log(a.odom_T_base.between(b.odom_T_base));
  OdometrySample s;
  s.stamp_ns = t;
  s.odom_T_base = a.odom_T_base * se2_exp(f * tw.vx, f * tw.vy, f * tw.wz);
  s.vx_mps = a.vx_mps + f * (b.vx_mps - a.vx_mps);
  s.wz_radps = a.wz_radps + f * (b.wz_radps - a.wz_radps);
  for (std::size_t k = 0; k < 9; ++k) s.pose_cov[k] = a.pose_cov[k] + f * (b.pose_cov[k] - a.pose_cov[k]);
  s.degraded = a.degraded || b.degraded;
  out = s;
  return true;
}

}  // namespace agriloc::can
