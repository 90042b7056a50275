#pragma once
// The published covariance of the localiser: a model of the error of the
// published pose, calibrated so that the true pose lies inside the published
// 95 % ellipse in about 95 % of the scans (docs/integrity.md, "Covariance").
//
// Per scan the published pose comes from one of three sources, and so does
// its covariance P (x, y, yaw; row-major 3x3):
//
//   registered  NDT accepted the scan: P = R, the registration's error model
//                 R = k_h * max(1, fitness / fitness_ref) * H^-1 / inliers
//                     + B,  B = diag(b_m^2, b_m^2, b_rad^2)
//               H^-1 is the matcher's inverse information matrix (its weak
//               eigen-directions along a row stay large), the factor is the
//               residual evidence (mean squared distance to the map, share of
//               inliers), B the part that does not average out over scans: the
//               map's own error, b_m = max(floor_cells * resolution,
//               k_residual * sqrt(fitness)). A registration shortly after a
//               (re)initialisation has not yet been confirmed by a second one:
//               R is inflated by reinit_gain / (1 + confirmed registrations)
//               until the track has been consistent for a few scans.
//   propagated  the tracked pose moved by odometry (NDT rejected, skipped or
//               not due): P grows with the odometry motion since the previous
//               scan, var += q_m2_per_m * d + (q_frac * d)^2 per axis and
//               var_yaw += q_rad2_per_rad * |dyaw| + q_rad2_per_m * d.
//   amcl        AMCL's estimate is published: its heaviest cluster's
//               covariance plus B.
// In every case the disagreement between the published pose and AMCL's own
// estimate, beyond what both covariances explain, is added (a second
// hypothesis or a drift that the particles see): P += w * d d^T for the part
// of d outside 3 sigma.
//
// Time without odometry is not modelled here (the estimator sees no clock):
// the daemon's integrity monitor inflates the covariance by the time since
// the last wheel sample (runtime/integrity.hpp).
//
// Contract: fixed-size, no allocation, noexcept, deterministic.
// Single-threaded (owned by the Localizer).

#include <array>
#include <cstdint>

#include "agriloc/core/params.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::localizer {

/// Calibration constants of the covariance model (measured, see docs/integrity.md).
struct CovarianceParams {
  double hessian_scale{6.0};        ///< k_h: scale of the matcher's H^-1
  double floor_cells{0.04};         ///< position std floor in map cells
  double k_fitness{0.022};          ///< map-error position std per unit fitness [m/m^2]
  double floor_rad{0.002};          ///< yaw std floor [rad]
  double k_fitness_rad{0.01};       ///< map-error yaw std per unit fitness [rad/m^2]
  double reinit_gain{4.0};          ///< R inflation right after a (re)initialisation
  double q_m2_per_m{1.0e-4};        ///< odometry random walk [m^2 per m driven]
  double q_frac{0.02};              ///< odometry scale error [m per m driven]
  double q_rad2_per_rad{2.5e-4};    ///< heading random walk [rad^2 per rad turned]
  double q_rad2_per_m{1.0e-4};      ///< heading random walk [rad^2 per m driven]
  double unconfirmed_mps{1.0};      ///< position std growth without a confirming registration [m/s]
  double unconfirmed_radps{0.5};    ///< yaw std growth without a confirming registration [rad/s]
  double disagreement_weight{1.0};  ///< w: weight of the AMCL disagreement beyond 3 sigma
  double max_std_m{50.0};           ///< cap of the position std [m]

  void visit(ParamVisitor& v) {
    v.real("hessian_scale", hessian_scale, 0.0, 1e9, "scale of the registration's inverse information matrix");
    v.real("floor_cells", floor_cells, 0.0, 100.0, "position std floor in map cells");
    v.real("k_fitness", k_fitness, 0.0, 100.0, "map-error position std per unit NDT fitness [m/m^2]");
    v.real("floor_rad", floor_rad, 0.0, 3.1416, "yaw std floor [rad]");
    v.real("k_fitness_rad", k_fitness_rad, 0.0, 100.0, "map-error yaw std per unit NDT fitness [rad/m^2]");
    v.real("reinit_gain", reinit_gain, 0.0, 1e6, "registration covariance inflation right after a (re)initialisation");
    v.real("q_m2_per_m", q_m2_per_m, 0.0, 100.0, "propagated position variance per metre driven [m^2/m]");
    v.real("q_frac", q_frac, 0.0, 10.0, "propagated position std per metre driven [m/m]");
    v.real("q_rad2_per_rad", q_rad2_per_rad, 0.0, 100.0, "propagated yaw variance per radian turned [rad]");
    v.real("q_rad2_per_m", q_rad2_per_m, 0.0, 100.0, "propagated yaw variance per metre driven [rad^2/m]");
    v.real("unconfirmed_mps", unconfirmed_mps, 0.0, 100.0, "position std growth without a confirming registration [m/s]");
    v.real("unconfirmed_radps", unconfirmed_radps, 0.0, 100.0, "yaw std growth without a confirming registration [rad/s]");
    v.real("disagreement_weight", disagreement_weight, 0.0, 100.0, "weight of AMCL's disagreement beyond 3 sigma");
    v.real("max_std_m", max_std_m, 0.01, 1e6, "cap of the position std [m]");
  }
};

/// Where the published pose of one scan came from.
enum class PoseSource : std::uint8_t { kRegistered, kPropagated, kAmcl };

/// Everything the model reads for one scan.
struct CovarianceInputs {
  StampNs stamp_ns{0};
  Pose2 odom_T_base{};     ///< odometry at the scan
  PoseSource source{PoseSource::kAmcl};
  Pose2 published{};       ///< the published pose
  Cov3 ndt_cov{};          ///< registered: the matcher's covariance (H^-1 scaled by ndt.covariance_scale)
  double fitness_m2{0.0};  ///< registered: NdtResult::fitness_m2
  double inlier_fraction{1.0};
  bool registration_failed{false};  ///< propagated: NDT was due and rejected or skipped
  Pose2 amcl_pose{};       ///< AMCL's estimate for this scan
  Cov3 amcl_cov{};         ///< its heaviest cluster's covariance
};

class CovarianceModel {
 public:
  CovarianceModel() = default;
  CovarianceModel(const CovarianceParams& params, double resolution_m) noexcept;

  /// New calibration constants (the map resolution and the state are kept).
  void set_params(const CovarianceParams& params) noexcept { params_ = params; }
  /// A (re)initialisation at a pose known with covariance `cov`.
  void reset(const Cov3& cov) noexcept;
  /// The covariance to publish for one scan. Called again for the same
  /// stamp (the early-publish path runs the scan twice), it recomputes from
  /// the previous scan's state, so each scan advances the model once.
  [[nodiscard]] Cov3 publish(const CovarianceInputs& in) noexcept;

  [[nodiscard]] const CovarianceParams& params() const noexcept { return params_; }
  [[nodiscard]] std::int32_t confirmed() const noexcept { return cur_.confirmed; }
  /// The inputs of the last publish() (diagnostics, calibration tools).
  [[nodiscard]] const CovarianceInputs& last_inputs() const noexcept { return last_; }

 private:
  struct State {
    Cov3 p{};
    Pose2 odom{};
    bool have_odom{false};
    std::int32_t confirmed{0};  ///< registrations since the last reset
    StampNs stamp_ns{0};
    StampNs last_stamp_ns{0};
    bool have_stamp{false};
    double unconfirmed_s{0.0};  ///< time since the last accepted registration with evidence lost [s]
    bool valid{false};
  };
  [[nodiscard]] Cov3 registration_cov(const CovarianceInputs& in, std::int32_t confirmed) const noexcept;
  [[nodiscard]] Cov3 bias_cov(double fitness_m2) const noexcept;

  CovarianceParams params_{};
  double resolution_m_{0.05};
  CovarianceInputs last_{};
  State prev_{};
  State cur_{};
};

}  // namespace agriloc::localizer
