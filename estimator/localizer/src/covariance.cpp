#include "agriloc/localizer/covariance.hpp"

#include <algorithm>
#include <cmath>

namespace agriloc::localizer {
namespace {

constexpr double kDisagreementSigmas = 3.0;  // AMCL disagreement inside this is explained by the covariances

bool finite(const Cov3& c) noexcept {
  return std::all_of(c.begin(), c.end(), [](double v) { return std::isfinite(v); });
}

Cov3 add(const Cov3& a, const Cov3& b) noexcept {
  Cov3 r{};
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = a[i] + b[i];
  return r;
}

// Symmetric 3x3 inverse; false when singular.
bool inverse(const Cov3& m, Cov3& out) noexcept {
  const double a = m[0], b = m[1], c = m[2], d = m[4], e = m[5], f = m[8];
  const double c00 = d * f - e * e;
  const double c01 = c * e - b * f;
  const double c02 = b * e - c * d;
  const double det = a * c00 + b * c01 + c * c02;
  if (!(std::abs(det) > 1e-300) || !std::isfinite(det)) return false;
  const double k = 1.0 / det;
  out = {c00 * k, c01 * k, c02 * k, c01 * k, (a * f - c * c) * k, (b * c - a * e) * k,
         c02 * k, (b * c - a * e) * k, (a * d - b * b) * k};
  return true;
}

}  // namespace

CovarianceModel::CovarianceModel(const CovarianceParams& params, double resolution_m) noexcept
    : params_(params), resolution_m_(resolution_m > 0.0 ? resolution_m : 0.05) {}

void CovarianceModel::reset(const Cov3& cov) noexcept {
  State s;
  s.p = finite(cov) ? cov : Cov3{1e4, 0, 0, 0, 1e4, 0, 0, 0, 10.0};
  s.valid = true;
  prev_ = s;
  cur_ = s;
  cur_.stamp_ns = prev_.stamp_ns = -1;  // the next scan advances from the reset state
}

Cov3 CovarianceModel::bias_cov(double fitness_m2) const noexcept {
  const double f = std::max(0.0, fitness_m2);
  const double bm = std::max(params_.floor_cells * resolution_m_, params_.k_fitness * f);
  const double br = std::max(params_.floor_rad, params_.k_fitness_rad * f);
  return {bm * bm, 0, 0, 0, bm * bm, 0, 0, 0, br * br};
}

Cov3 CovarianceModel::registration_cov(const CovarianceInputs& in, std::int32_t confirmed) const noexcept {
  // Not yet confirmed by the next registrations: a wrong local minimum
  // after a re-initialisation looks as good as the right one for one scan.
  const double reinit = 1.0 + params_.reinit_gain / (1.0 + static_cast<double>(confirmed));
  Cov3 r{};
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = params_.hessian_scale * in.ndt_cov[i];
  r = add(r, bias_cov(in.fitness_m2));
  for (double& v : r) v *= reinit;
  return r;
}

Cov3 CovarianceModel::publish(const CovarianceInputs& in) noexcept {
  last_ = in;
  if (!cur_.valid) reset(Cov3{1e4, 0, 0, 0, 1e4, 0, 0, 0, 10.0});
  if (in.stamp_ns != cur_.stamp_ns) prev_ = cur_;  // a new scan: advance from the last one
  State s = prev_;
  s.stamp_ns = in.stamp_ns;
  double d = 0.0;
  double dyaw = 0.0;
  if (s.have_odom) {
    const Pose2 m = s.odom.between(in.odom_T_base);
    d = std::hypot(m.x, m.y);
    dyaw = std::abs(m.yaw);
  }
  s.odom = in.odom_T_base;
  s.have_odom = true;
  const double dt = s.have_stamp && in.stamp_ns > s.last_stamp_ns ? 1e-9 * static_cast<double>(in.stamp_ns - s.last_stamp_ns) : 0.0;
  s.last_stamp_ns = in.stamp_ns;
  s.have_stamp = true;
  // Odometry since the previous scan (every source but a fresh registration).
  const double q = params_.q_m2_per_m * d + params_.q_frac * params_.q_frac * d * d;
  s.p[0] += q;
  s.p[4] += q;
  s.p[8] += params_.q_rad2_per_rad * dyaw + params_.q_rad2_per_m * d;
  if (in.source == PoseSource::kRegistered) {
    if (finite(in.ndt_cov)) s.p = registration_cov(in, s.confirmed);
    ++s.confirmed;
    s.unconfirmed_s = 0.0;
  } else {
    // No registration confirms the pose: evidence dropped (rejected,
    // skipped) or AMCL stands in. The error can grow as fast as the robot
    // can move unseen: the std grows linearly with the time since the
    // last accepted registration.
    if (in.source == PoseSource::kAmcl || in.registration_failed) {
      const double before_m = params_.unconfirmed_mps * s.unconfirmed_s;
      const double before_rad = params_.unconfirmed_radps * s.unconfirmed_s;
      s.unconfirmed_s += dt;
      const double after_m = params_.unconfirmed_mps * s.unconfirmed_s;
      const double after_rad = params_.unconfirmed_radps * s.unconfirmed_s;
      s.p[0] += after_m * after_m - before_m * before_m;
      s.p[4] += after_m * after_m - before_m * before_m;
      s.p[8] += after_rad * after_rad - before_rad * before_rad;
    }
    if (in.source == PoseSource::kAmcl) {
      s.confirmed = 0;
      // AMCL's own cluster spread is a lower bound (its particles may have
      // converged around a wrong pose: they do not widen by themselves).
      if (finite(in.amcl_cov)) {
        s.p[0] = std::max(s.p[0], in.amcl_cov[0]);
        s.p[4] = std::max(s.p[4], in.amcl_cov[4]);
        s.p[8] = std::max(s.p[8], in.amcl_cov[8]);
      }
    }
    const double cap = params_.max_std_m * params_.max_std_m;
    s.p[0] = std::min(s.p[0], cap);
    s.p[4] = std::min(s.p[4], cap);
    s.p[8] = std::min(s.p[8], 10.0);
  }
  s.valid = true;
  cur_ = s;
  // AMCL's own estimate disagreeing beyond both covariances (published only:
  // the next scan starts again from the model's own state).
  Cov3 out = s.p;
  if (in.source != PoseSource::kAmcl && params_.disagreement_weight > 0.0 && finite(in.amcl_cov)) {
    const std::array<double, 3> dv{in.published.x - in.amcl_pose.x, in.published.y - in.amcl_pose.y,
                                   angle_diff(in.published.yaw, in.amcl_pose.yaw)};
    Cov3 inv{};
    if (inverse(add(s.p, in.amcl_cov), inv)) {
      double m2 = 0.0;
      for (std::size_t r = 0; r < 3; ++r) {
        for (std::size_t c = 0; c < 3; ++c) m2 += dv[r] * inv[r * 3 + c] * dv[c];
      }
      const double m = std::sqrt(std::max(0.0, m2));
      if (m > kDisagreementSigmas) {
        const double f = params_.disagreement_weight * (1.0 - kDisagreementSigmas / m) * (1.0 - kDisagreementSigmas / m);
        for (std::size_t r = 0; r < 3; ++r) {
          for (std::size_t c = 0; c < 3; ++c) out[r * 3 + c] += f * dv[r] * dv[c];
        }
      }
    }
  }
  return out;
}

}  // namespace agriloc::localizer
