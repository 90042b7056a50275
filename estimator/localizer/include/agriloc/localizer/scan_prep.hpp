#pragma once
// Scan preparation before AMCL and NDT see a scan (Localizer, every scan):
//
// 1. Odometry delay: wheel odometry arrives `odom_delay_s` after the motion it
//    measures, so the odometry pose paired with a scan stamp is the pose of
//    that much earlier. delayed_odometry() moves it forward by the odometry
//    twist over the delay.
// 2. De-skew: a scanning laser takes its beams one after the other (UTM-30LX:
//    1081 of the 1440 steps of a 25 ms mirror turn, stamp = first beam). Each
//    beam's end point is moved into the laser frame at the stamp with the
//    base's motion over its own time offset (constant twist over the sweep),
//    then written back into the beam slot of its new angle (nearest slot; a
//    shared slot keeps the nearer point, an empty one is NaN). The slot
//    quantisation is under half a beam (0.125 deg on the UTM-30LX).
// 3. Extended-surface filter: on an uneven field a tilted scan plane hits the
//    ground 5-25 m ahead in long smooth arcs, and fallen fronds and
//    undergrowth give long low surfaces; none of them is in the map. The scan
//    is cut into segments of range-continuous beams, each segment into nearly
//    straight pieces (Douglas-Peucker on the end points); a piece at least
//    `extended_m` long is an extended surface. With a confident prior pose an
//    extended piece is kept only if at least `min_consistent` of its points
//    lie within the tolerance of an occupied map cell (a wall of a mapped
//    building passes, a ground arc or an unmapped object does not); the beams
//    of the others become NaN (invalid). The tolerance grows with the prior's
//    position std and, times the range, with its yaw uncertainty. Trunks (a convex arc under 2 m wide)
//    split into short pieces and are never tested. Without a confident prior
//    nothing is removed (the global search and lost-belief recovery see the
//    raw scan).
//
// Contract: construction allocates nothing beyond the object; prepare() is
// noexcept, allocation-free and deterministic. Not thread-safe.

#include <array>
#include <cstdint>

#include "agriloc/amcl/likelihood_field.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/localizer/localizer_params.hpp"

namespace agriloc::localizer {

/// The odometry sample moved forward by `delay_s` along its twist (vx, wz in
/// the base frame). delay_s <= 0 returns it unchanged (stamp kept).
[[nodiscard]] OdometrySample delayed_odometry(const OdometrySample& odom, double vx_mps, double wz_radps,
                                              double delay_s) noexcept;

/// De-skews `in` into `out` (see above): beam i was taken at stamp + i * dt_s
/// while the base moved with (vx, wz); `base_T_laser` is the mount. dt_s <= 0
/// or no motion copies the scan. Returns the number of beams whose slot changed.
int deskew_scan(const LaserScan& in, LaserScan& out, const Pose2& base_T_laser, double vx_mps, double wz_radps,
                double dt_s) noexcept;

struct ScanPrepStats {
  std::int32_t extended_pieces{0};   ///< pieces tested against the map
  std::int32_t removed_pieces{0};
  std::int32_t removed_beams{0};
  std::int32_t moved_beams{0};       ///< de-skew changed their slot
  bool filtered{false};              ///< the filter ran (a confident prior was given)
};

class ScanPrep {
 public:
  ScanPrep(const ScanParams& params, const amcl::LikelihoodField& field, const OccupancyGrid& map,
           const Pose2& base_T_laser) noexcept;

  /// Prepares `scan` (de-skew with the twist, then the extended-surface
  /// filter at `prior` when `have_prior`) into an internal buffer and returns it.
  /// `prior_std_m` widens the map tolerance, and `prior_yaw_tol_rad` widens it
  /// by that angle times the range (a yaw error moves far points more).
  const LaserScan& prepare(const LaserScan& scan, double vx_mps, double wz_radps, bool have_prior,
                           const Pose2& prior, double prior_std_m, double prior_yaw_tol_rad = 0.0) noexcept;
  [[nodiscard]] const ScanPrepStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const ScanParams& params() const noexcept { return params_; }
  [[nodiscard]] const LaserScan& prepared() const noexcept { return out_; }

 private:
  void filter(LaserScan& s, const Pose2& map_T_base, double tol_m, double tol_rad) noexcept;
  [[nodiscard]] bool near_map(const Pose2& map_T_laser, double lx, double ly, double tol_m) const noexcept;

  ScanParams params_;
  const amcl::LikelihoodField* field_;
  Pose2 origin_{};
  double inv_res_{1.0};
  Pose2 base_T_laser_{};
  ScanPrepStats stats_{};
  LaserScan out_{};
  std::array<float, kMaxBeams> px_{};
  std::array<float, kMaxBeams> py_{};
  std::array<std::int16_t, kMaxBeams> idx_{};   ///< beam index of each valid point
  std::array<std::int16_t, 2 * kMaxBeams> stack_{};
};

}  // namespace agriloc::localizer
