#pragma once
// The localisation health the daemon reports on rt/<ns>/agriloc/diagnostics
// (wire type agriloc_msgs::msg::dds_::LocalizationDiagnostics_, idl/agriloc_msgs.idl).
// Plain, trivially copyable: the estimator fills one and hands it to the publish thread
// through a queue like any pose.

#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::dds {

/// Candidate poses carried by one diagnostics message (the fixed arrays of the wire type;
/// the estimator's search may track more, the rest are not reported).
inline constexpr std::size_t kMaxDiagnosticsCandidates = 8;

struct LocalizationDiagnostics {
  StampNs stamp_ns{0};  ///< stamp of the last processed scan
  LocalizationState state{LocalizationState::kUninitialized};
  float scan_rate_hz{0.0F};   ///< scans received per second over the daemon's window
  float odom_rate_hz{0.0F};   ///< odometry samples per second over the window
  std::uint32_t scans_processed{0};
  std::uint32_t scans_dropped{0};    ///< queue overflow, stale or invalid scans
  std::uint32_t deadline_misses{0};  ///< scans that exceeded the processing budget
  /// NDT fitness of the last match in [0, 1] (1 = every point explained); NaN if NDT did not run.
  float ndt_score{std::numeric_limits<float>::quiet_NaN()};
  float std_x_m{0.0F};  ///< pose std in the map frame (sqrt of the covariance diagonal)
  float std_y_m{0.0F};
  float std_yaw_rad{0.0F};
  float std_along_m{0.0F};   ///< pose std along the robot heading (along a plantation row)
  float std_across_m{0.0F};  ///< pose std across the heading (across the row)
  /// How well the last scan match constrains each direction, in [0, 1] (1 = fully);
  /// the estimator derives it from the NDT Hessian. In a row, `along` is the weak one.
  float observability_along{0.0F};
  float observability_across{0.0F};
  // Filled in by the Publisher from its own counters (caller values are overwritten).
  std::uint32_t initial_pose_accepted{0};
  std::uint32_t initial_pose_rejected{0};
  // Multi-hypothesis search (fill with set_candidates). While the belief is global, lost or
  // ambiguous the estimator searches several poses at once; these are its best candidates,
  // best first. Entries [candidate_count, 8) are 0. candidate_count is 0 while tracking.
  std::uint8_t candidate_count{0};  ///< listed candidates, 0..kMaxDiagnosticsCandidates
  std::array<float, kMaxDiagnosticsCandidates> candidate_x_m{};      ///< map frame
  std::array<float, kMaxDiagnosticsCandidates> candidate_y_m{};      ///< map frame
  std::array<float, kMaxDiagnosticsCandidates> candidate_yaw_rad{};  ///< (-pi, pi]
  /// Normalised over the listed candidates: they sum to 1 when candidate_count > 0.
  std::array<float, kMaxDiagnosticsCandidates> candidate_weight{};
  bool search_active{false};     ///< the search, not the tracker, handled the last scan
  /// Evidence lead [nats] of the best candidate over the runner-up (log-likelihood ratio);
  /// +inf with a single candidate, 0 when no search runs.
  float search_lead_nats{0.0F};
  /// The daemon's integrity state (runtime::Integrity: 0 tracking, 1 degraded,
  /// 2 lost, 3 global search), the stale inputs while degraded
  /// (runtime::DegradedInput bits: 1 odometry, 2 laser, 4 clock) and the time
  /// in that state [s]. The pose's covariance is already inflated for them.
  std::uint8_t integrity{3};
  std::uint8_t degraded_inputs{0};
  float integrity_age_s{0.0F};
};
static_assert(std::is_trivially_copyable_v<LocalizationDiagnostics>);

/// Std deviations [m] of the position along and across a heading `yaw_rad` (map frame):
/// the covariance rotated into the heading frame, R^T * C_xy * R. Allocation-free.
struct AlongAcross {
  double along_m{0.0};
  double across_m{0.0};
};
[[nodiscard]] inline AlongAcross along_across_std(const Cov3& cov, double yaw_rad) noexcept {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  const double xx = cov[0];
  const double xy = 0.5 * (cov[1] + cov[3]);
  const double yy = cov[4];
  const double along = c * c * xx + 2.0 * c * s * xy + s * s * yy;
  const double across = s * s * xx - 2.0 * c * s * xy + c * c * yy;
  return {std::sqrt(std::max(along, 0.0)), std::sqrt(std::max(across, 0.0))};
}

/// Fill stamp, state and the std_* fields of `d` from a pose estimate (map-frame std from the
/// covariance diagonal, along/across from along_across_std at the estimate's heading). The
/// rates, counters, NDT score and observability stay as the caller set them.
inline void set_pose_fields(LocalizationDiagnostics& d, const PoseEstimate& e) noexcept {
  d.stamp_ns = e.stamp_ns;
  d.state = e.state;
  d.std_x_m = static_cast<float>(std::sqrt(std::max(e.cov[0], 0.0)));
  d.std_y_m = static_cast<float>(std::sqrt(std::max(e.cov[4], 0.0)));
  d.std_yaw_rad = static_cast<float>(std::sqrt(std::max(e.cov[8], 0.0)));
  const AlongAcross aa = along_across_std(e.cov, e.map_T_base.yaw);
  d.std_along_m = static_cast<float>(aa.along_m);
  d.std_across_m = static_cast<float>(aa.across_m);
}

namespace detail {
// Shared body of the set_candidates overloads: pose_at(i) / weight_at(i) for i < n.
template <class PoseAt, class WeightAt>
void fill_candidates(LocalizationDiagnostics& d, std::size_t n, PoseAt pose_at, WeightAt weight_at,
                     bool search_active, double lead_nats) noexcept {
  d.candidate_x_m.fill(0.0F);
  d.candidate_y_m.fill(0.0F);
  d.candidate_yaw_rad.fill(0.0F);
  d.candidate_weight.fill(0.0F);
  std::array<double, kMaxDiagnosticsCandidates> w{};
  std::size_t k = 0;
  double max_w = 0.0;
  for (std::size_t i = 0; i < n && k < kMaxDiagnosticsCandidates; ++i) {
    const Pose2& p = pose_at(i);
    const double wi = weight_at(i);
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.yaw) || !std::isfinite(wi) || wi < 0.0) {
      continue;
    }
    d.candidate_x_m[k] = static_cast<float>(p.x);
    d.candidate_y_m[k] = static_cast<float>(p.y);
    d.candidate_yaw_rad[k] = static_cast<float>(normalize_angle(p.yaw));
    w[k] = wi;
    max_w = std::max(max_w, wi);
    ++k;
  }
  // Scaled by the largest first, so weights near DBL_MAX cannot overflow the sum.
  double sum = 0.0;
  for (std::size_t i = 0; i < k; ++i) {
    w[i] = max_w > 0.0 ? w[i] / max_w : 1.0;
    sum += w[i];
  }
  for (std::size_t i = 0; i < k; ++i) d.candidate_weight[i] = static_cast<float>(w[i] / sum);
  d.candidate_count = static_cast<std::uint8_t>(k);
  d.search_active = search_active;
  d.search_lead_nats = std::isnan(lead_nats) ? 0.0F : static_cast<float>(lead_nats);
}
}  // namespace detail

/// Fill the candidate fields of `d` from the search's candidates, given best first as
/// parallel arrays (pairs beyond min(poses.size(), weights.size()) are ignored):
/// * copies the first kMaxDiagnosticsCandidates (8) usable pairs, keeping their order;
/// * skips a pair whose pose has a NaN/inf component or whose weight is NaN/inf/negative;
/// * renormalises the copied weights to sum to 1 (equal weights if they sum to 0);
/// * zeroes every unused slot (a reused message carries no stale candidates);
/// * sets search_active, and search_lead_nats (float; +inf kept, NaN stored as 0).
/// Yaw is normalised to (-pi, pi]. Allocation-free, O(8 + skipped entries).
inline void set_candidates(LocalizationDiagnostics& d, std::span<const Pose2> poses,
                           std::span<const double> weights, bool search_active,
                           double lead_nats) noexcept {
  detail::fill_candidates(
      d, std::min(poses.size(), weights.size()), [&](std::size_t i) -> const Pose2& { return poses[i]; },
      [&](std::size_t i) { return weights[i]; }, search_active, lead_nats);
}

/// The same from an array of candidate structs with members `Pose2 map_T_base` and a
/// floating-point `weight` (e.g. the estimator's PoseCandidate, without this library
/// depending on the estimator), const or not: `set_candidates(d, std::span(out.candidates.data(),
/// count), out.search_active, out.search_lead_nats)`. Same rules as above.
template <class Candidate, std::size_t Extent>
  requires requires(const Candidate& c) {
    { c.map_T_base } -> std::convertible_to<const Pose2&>;
    { c.weight } -> std::convertible_to<double>;
  }
void set_candidates(LocalizationDiagnostics& d, std::span<Candidate, Extent> candidates, bool search_active,
                    double lead_nats) noexcept {
  detail::fill_candidates(
      d, candidates.size(), [&](std::size_t i) -> const Pose2& { return candidates[i].map_T_base; },
      [&](std::size_t i) { return static_cast<double>(candidates[i].weight); }, search_active, lead_nats);
}

}  // namespace agriloc::dds
