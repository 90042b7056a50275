#include "agriloc/amcl/nav2_models.hpp"

#include <algorithm>
#include <cmath>

namespace agriloc::amcl::nav2 {

bool update_due(const Pose2& odom_at_update, const Pose2& odom_now, double update_min_d_m,
                double update_min_a_rad) noexcept {
  const double dx = odom_now.x - odom_at_update.x;
  const double dy = odom_now.y - odom_at_update.y;
  const double dyaw = angle_diff(odom_now.yaw, odom_at_update.yaw);
  return std::abs(dx) > update_min_d_m || std::abs(dy) > update_min_d_m || std::abs(dyaw) > update_min_a_rad;
}

int beam_step(int range_count, std::int64_t max_beams) noexcept {
  if (range_count <= 1) return 1;
  if (max_beams < 2) return range_count;
  const auto step = static_cast<std::int64_t>(range_count - 1) / (max_beams - 1);
  return static_cast<int>(std::max<std::int64_t>(step, 1));
}

int beams_visited(int range_count, std::int64_t max_beams) noexcept {
  if (range_count <= 0) return 0;
  const int s = beam_step(range_count, max_beams);
  return (range_count + s - 1) / s;
}

double effective_range(double r_m, double range_min_m, double range_max_m) noexcept {
  return r_m <= range_min_m ? range_max_m : r_m;
}

double likelihood_field_pz(double d_m, const MixtureParams& p) noexcept {
  const double denom = 2.0 * p.sigma_hit_m * p.sigma_hit_m;
  return p.z_hit * std::exp(-(d_m * d_m) / denom) + p.z_rand / p.range_max_m;
}

double beam_pz(double obs_m, double map_range_m, const MixtureParams& p) noexcept {
  const double z = obs_m - map_range_m;
  double pz = p.z_hit * std::exp(-(z * z) / (2.0 * p.sigma_hit_m * p.sigma_hit_m));
  if (z < 0.0) pz += p.z_short * p.lambda_short * std::exp(-p.lambda_short * obs_m);
  if (obs_m == p.range_max_m) pz += p.z_max;
  if (obs_m < p.range_max_m) pz += p.z_rand / p.range_max_m;
  return pz;
}

void fill_key_tables(std::span<const float> distance_of_key, const MixtureParams& p, std::span<float> pz_cubed,
                     std::span<float> log_pz) noexcept {
  const std::size_t n = std::min({distance_of_key.size(), pz_cubed.size(), log_pz.size()});
  for (std::size_t k = 0; k < n; ++k) {
    const double pz = likelihood_field_pz(distance_of_key[k], p);
    pz_cubed[k] = static_cast<float>(pz * pz * pz);
    log_pz[k] = static_cast<float>(std::log(std::max(pz, 1e-300)));
  }
}

std::int64_t kld_limit(std::int64_t k, double pf_err, double pf_z, std::int64_t min_particles,
                       std::int64_t max_particles) noexcept {
  if (k <= 1) return max_particles;
  const auto km1 = static_cast<double>(k - 1);
  const double b = 2.0 / (9.0 * km1);
  const double x = 1.0 - b + std::sqrt(b) * pf_z;
  const double n = std::ceil(km1 / (2.0 * pf_err) * x * x * x);
  if (!(n < static_cast<double>(max_particles))) return max_particles;
  return std::max(static_cast<std::int64_t>(n), min_particles);
}

bool beam_explained(std::size_t explained, std::size_t particles, double beam_skip_threshold) noexcept {
  if (particles == 0) return false;
  return static_cast<double>(explained) / static_cast<double>(particles) > beam_skip_threshold;
}

bool beam_skip_fallback(int skipped, int beams, double beam_skip_error_threshold) noexcept {
  return beams > 0 && static_cast<double>(skipped) >= static_cast<double>(beams) * beam_skip_error_threshold;
}

}  // namespace agriloc::amcl::nav2
