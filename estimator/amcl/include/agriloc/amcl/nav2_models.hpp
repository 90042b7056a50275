#pragma once
// nav2_amcl's sensor-model, trigger and KLD maths, for AmclParams::semantics
// kNav2 (a nav2 params file). Written from nav2_amcl's documented behaviour
// (its laser models, pf_resample_limit, the update check of amcl_node):
//
//   likelihood_field       p = 1 + sum_b pz_b^3,
//                          pz = z_hit exp(-d^2 / (2 sigma_hit^2)) + z_rand / range_max,
//                          d = distance of the beam endpoint to the nearest obstacle,
//                          saturated at laser_likelihood_max_dist (off the map: saturated);
//                          beams at or beyond range_max (and NaN) are skipped.
//   beam                   p = 1 + sum_b pz_b^3, pz of the four-part mixture (beam_pz());
//                          the Gaussian is not normalised and the short part has no eta,
//                          as in nav2.
//   likelihood_field_prob  p = prod_b pz_b (log domain), the likelihood-field pz; with
//                          do_beamskip, beams that fewer than beam_skip_threshold of the
//                          particles explain (endpoint within beam_skip_distance of an
//                          obstacle) are left out, unless beam_skip_error_threshold of
//                          the beams would be (then all are used).
//   particle weight        w *= p, then normalised; w_avg = sum(w_prev p) / N feeds the
//                          recovery averages; they reset to 0 after a resample that
//                          injected random particles.
//   beams                  indices 0, s, 2s, ... < n over ALL beams of the scan,
//                          s = max(1, (n - 1) / (max_beams - 1)) (integer division);
//                          readings at or below range_min count as range_max.
//   KLD                    n = ceil((k-1)/(2 pf_err) (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) pf_z)^3),
//                          pf_z used as the z value itself; k <= 1 gives max_particles;
//                          clamped to [min_particles, max_particles].
//   update trigger         |dx| > update_min_d or |dy| > update_min_d (odom frame, since
//                          the last filter update) or |dyaw| > update_min_a.
//
// Pure functions: no allocation (except fill_key_tables' caller-owned output),
// no state, noexcept. Units: metres, radians.

#include <cstdint>
#include <span>

#include "agriloc/core/se2.hpp"

namespace agriloc::amcl::nav2 {

/// The mixture of nav2's laser models.
struct MixtureParams {
  double z_hit{0.5};
  double z_short{0.05};
  double z_max{0.05};
  double z_rand{0.5};
  double sigma_hit_m{0.2};
  double lambda_short{0.1};
  double range_max_m{100.0};  ///< the z_rand density is 1 / range_max
};

/// nav2's update check between odom_T_base at the last filter update and now.
[[nodiscard]] bool update_due(const Pose2& odom_at_update, const Pose2& odom_now, double update_min_d_m,
                              double update_min_a_rad) noexcept;

/// nav2's beam step: max(1, (range_count - 1) / (max_beams - 1)), integer division.
/// max_beams < 2 (nav2 skips the update) gives range_count (one beam).
[[nodiscard]] int beam_step(int range_count, std::int64_t max_beams) noexcept;

/// Number of beams beam_step() visits: ceil(range_count / step).
[[nodiscard]] int beams_visited(int range_count, std::int64_t max_beams) noexcept;

/// nav2's range preprocessing: a reading at or below range_min counts as range_max.
[[nodiscard]] double effective_range(double r_m, double range_min_m, double range_max_m) noexcept;

/// pz of a likelihood-field endpoint at distance d_m from the nearest obstacle.
[[nodiscard]] double likelihood_field_pz(double d_m, const MixtureParams& p) noexcept;

/// pz of the beam model for an observed range and the range the map predicts.
[[nodiscard]] double beam_pz(double obs_m, double map_range_m, const MixtureParams& p) noexcept;

/// Per-key tables over LikelihoodField::distance_of_key(): pz^3 (likelihood_field)
/// and log pz (likelihood_field_prob). Spans of the same size as distance_of_key.
void fill_key_tables(std::span<const float> distance_of_key, const MixtureParams& p, std::span<float> pz_cubed,
                     std::span<float> log_pz) noexcept;

/// pf_resample_limit: the KLD sample count for k occupied bins.
[[nodiscard]] std::int64_t kld_limit(std::int64_t k, double pf_err, double pf_z, std::int64_t min_particles,
                                     std::int64_t max_particles) noexcept;

/// Beam skipping of likelihood_field_prob: a beam is integrated when more than
/// beam_skip_threshold of the particles explain it (`explained` of `particles`
/// put its endpoint within beam_skip_distance of an obstacle).
[[nodiscard]] bool beam_explained(std::size_t explained, std::size_t particles, double beam_skip_threshold) noexcept;
/// ... unless at least beam_skip_error_threshold of the `beams` would be
/// skipped: then the filter has probably converged to a wrong pose and every
/// beam is integrated.
[[nodiscard]] bool beam_skip_fallback(int skipped, int beams, double beam_skip_error_threshold) noexcept;

}  // namespace agriloc::amcl::nav2
