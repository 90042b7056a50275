#include "agriloc/runtime/merger.hpp"

#include <stdexcept>

namespace agriloc::runtime {

Merger::Merger(const MergerConfig& cfg) : cfg_(cfg) {
  if (cfg_.odom_capacity < 2) throw std::invalid_argument("Merger: odom_capacity must be >= 2");
  if (cfg_.scan_capacity < 1) throw std::invalid_argument("Merger: scan_capacity must be >= 1");
  odom_ = std::make_unique<OdometrySample[]>(cfg_.odom_capacity);
  scans_ = std::make_unique<LaserScan[]>(cfg_.scan_capacity + 1);  // +1: the released scan
  order_ = std::make_unique<std::size_t[]>(cfg_.scan_capacity);
}

StampNs Merger::latest_odom_stamp() const noexcept {
  return n_odom_ == 0 ? StampNs{0} : odom_at(n_odom_ - 1).stamp_ns;
}

void Merger::add_odometry(const OdometrySample& s) noexcept {
  if (n_odom_ > 0 && s.stamp_ns <= latest_odom_stamp()) {
    ++counters_.odom_out_of_order;
    return;
  }
  ++counters_.odom_accepted;
  if (n_odom_ == cfg_.odom_capacity) {  // overwrite the oldest
    odom_head_ = (odom_head_ + 1) % cfg_.odom_capacity;
    --n_odom_;
  }
  odom_[(odom_head_ + n_odom_) % cfg_.odom_capacity] = s;
  ++n_odom_;
}

void Merger::add_scan(const LaserScan& scan) noexcept {
  flushing_ = false;
  if (has_released_ && scan.stamp_ns <= last_released_stamp_) {
    ++counters_.scans_late;
    return;
  }
  if (n_scans_ == cfg_.scan_capacity) {  // drop the oldest waiting scan
    for (std::size_t i = 1; i < n_scans_; ++i) order_[i - 1] = order_[i];
    --n_scans_;
    ++counters_.scans_overflow;
  }
  // A free storage slot: not waiting and not the released scan.
  std::size_t slot = 0;
  for (; slot <= cfg_.scan_capacity; ++slot) {
    bool used = has_released_ && slot == released_slot_;
    for (std::size_t i = 0; i < n_scans_ && !used; ++i) used = order_[i] == slot;
    if (!used) break;
  }
  scans_[slot] = scan;
  // Insert sorted by stamp (usually at the end).
  std::size_t pos = n_scans_;
  while (pos > 0 && scans_[order_[pos - 1]].stamp_ns > scan.stamp_ns) {
    order_[pos] = order_[pos - 1];
    --pos;
  }
  if (pos != n_scans_) ++counters_.scans_reordered;
  order_[pos] = slot;
  ++n_scans_;
  ++counters_.scans_accepted;
}

OdometrySample Merger::interpolate(const OdometrySample& a, const OdometrySample& b, StampNs t) noexcept {
  const StampNs span = b.stamp_ns - a.stamp_ns;
  const double f = span > 0 ? static_cast<double>(t - a.stamp_ns) / static_cast<double>(span) : 1.0;
  OdometrySample r = b;
  r.stamp_ns = t;
  r.odom_T_base.x = a.odom_T_base.x + f * (b.odom_T_base.x - a.odom_T_base.x);
  r.odom_T_base.y = a.odom_T_base.y + f * (b.odom_T_base.y - a.odom_T_base.y);
  r.odom_T_base.yaw = normalize_angle(a.odom_T_base.yaw + f * angle_diff(b.odom_T_base.yaw, a.odom_T_base.yaw));
  r.vx_mps = a.vx_mps + f * (b.vx_mps - a.vx_mps);
  r.wz_radps = a.wz_radps + f * (b.wz_radps - a.wz_radps);
  for (std::size_t i = 0; i < r.pose_cov.size(); ++i) r.pose_cov[i] = a.pose_cov[i] + f * (b.pose_cov[i] - a.pose_cov[i]);
  r.degraded = a.degraded || b.degraded;
  return r;
}

OdometrySample Merger::extrapolate(const OdometrySample& s, StampNs t) noexcept {
  const double dt = ns_to_seconds(t - s.stamp_ns);
  OdometrySample r = s;
  r.stamp_ns = t;
  r.odom_T_base = s.odom_T_base * se2_exp(s.vx_mps * dt, 0.0, s.wz_radps * dt);
  return r;
}

OdomQuality Merger::odometry_for(StampNs t, OdometrySample& out) const noexcept {
  if (n_odom_ == 0) {
    out = OdometrySample{};
    out.stamp_ns = t;
    out.degraded = true;
    return OdomQuality::kStale;
  }
  const OdometrySample& oldest = odom_at(0);
  const OdometrySample& newest = odom_at(n_odom_ - 1);
  if (t >= newest.stamp_ns || t <= oldest.stamp_ns) {
    const OdometrySample& near = t >= newest.stamp_ns ? newest : oldest;
    const StampNs d = t >= near.stamp_ns ? t - near.stamp_ns : near.stamp_ns - t;
    if (d == 0) {
      out = near;
      return OdomQuality::kInterpolated;
    }
    if (d <= cfg_.max_extrapolation_ns) {
      out = extrapolate(near, t);
      return OdomQuality::kExtrapolated;
    }
    out = near;
    out.stamp_ns = t;
    out.vx_mps = 0.0;
    out.wz_radps = 0.0;
    out.degraded = true;
    return OdomQuality::kStale;
  }
  // Binary search for the last sample with stamp <= t.
  std::size_t lo = 0;
  std::size_t hi = n_odom_ - 1;  // odom_at(lo) <= t < odom_at(hi)
  while (hi - lo > 1) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (odom_at(mid).stamp_ns <= t) lo = mid; else hi = mid;
  }
  const OdometrySample& a = odom_at(lo);
  const OdometrySample& b = odom_at(hi);
  out = interpolate(a, b, t);
  if (b.stamp_ns - a.stamp_ns > cfg_.max_odom_gap_ns) {
    out.degraded = true;
    return OdomQuality::kStale;
  }
  return OdomQuality::kInterpolated;
}

void Merger::prune_odometry(StampNs before) noexcept {
  // Keep one sample at or before `before` so the next scan can be bracketed.
  while (n_odom_ >= 2 && odom_at(1).stamp_ns <= before) {
    odom_head_ = (odom_head_ + 1) % cfg_.odom_capacity;
    --n_odom_;
  }
}

bool Merger::next(MergedInput& out) noexcept {
  if (n_scans_ == 0) return false;
  const std::size_t slot = order_[0];
  const LaserScan& oldest = scans_[slot];
  const StampNs newest_stamp = scans_[order_[n_scans_ - 1]].stamp_ns;
  const bool covered = n_odom_ > 0 && latest_odom_stamp() >= oldest.stamp_ns;
  const bool waited_enough = newest_stamp - oldest.stamp_ns >= cfg_.max_scan_wait_ns;
  if (!covered && !waited_enough && !flushing_) return false;

  out.scan = &oldest;
  out.quality = odometry_for(oldest.stamp_ns, out.odom);
  if (out.quality == OdomQuality::kExtrapolated) ++counters_.odom_extrapolated;
  if (out.quality == OdomQuality::kStale) ++counters_.odom_stale;

  for (std::size_t i = 1; i < n_scans_; ++i) order_[i - 1] = order_[i];
  --n_scans_;
  released_slot_ = slot;
  has_released_ = true;
  last_released_stamp_ = oldest.stamp_ns;
  ++counters_.scans_released;
  prune_odometry(oldest.stamp_ns);
  return true;
}

}  // namespace agriloc::runtime
