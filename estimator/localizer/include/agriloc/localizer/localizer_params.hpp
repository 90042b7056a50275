#pragma once
// The AMCL+NDT loop. Owner: estimator/localizer (issue 4). Keep visit() in sync.
// Defaults were chosen by measurement (README, section "ndt").

#include <cstdint>
#include <string>

#include "agriloc/core/params.hpp"

namespace agriloc::localizer {

struct LocalizerParams {
  std::string mode{"amcl-ndt"};  ///< "amcl" or "amcl-ndt"
  /// How an accepted NDT pose is fed back into the particle filter (only on
  /// scans where the filter updated; see localizer.hpp):
  ///   "paper"      the paper's loop: the particles of the estimate's cluster
  ///                are moved rigidly so its mean becomes the NDT pose;
  ///   "observable" the same, but the correction is projected onto the
  ///                directions NDT observes well (Hessian/information
  ///                eigen-directions above the degeneracy ratio);
  ///   "inject"     replace inject_fraction of the lowest-weight particles
  ///                by draws from N(NDT pose, inflated NDT covariance);
  ///   "none"       NDT refines the output only, the filter is untouched.
  std::string fusion{"inject"};
  /// Refine every scan, not only on filter updates.
  bool ndt_every_scan{true};
  /// NDT initial guess: "tracking" (the previous published pose propagated by
  /// odometry, re-seeded from AMCL when they disagree) or "amcl" (AMCL's
  /// estimate every time, the paper's Algorithm 2 input x0).
  std::string ndt_guess{"tracking"};
  /// An NDT result is rejected if it moved the guess by more than this: when
  /// the guess came from AMCL (max_correction_*) or from tracking
  /// (max_tracking_correction_* + tracking_gate_motion_fraction * the odometry
  /// motion since the previous scan, in m and rad, plus 0.1 rad per metre: the
  /// odometry error between two scans is a fraction of the motion, so a larger
  /// jump is a bad registration, not a correction).
  double max_correction_m{0.5};
  double max_correction_rad{0.2};
  double max_tracking_correction_m{0.1};
  double max_tracking_correction_rad{0.05};
  double tracking_gate_motion_fraction{0.5};
  /// The tracked pose is abandoned (the guess comes from AMCL) when it is
  /// farther than max(reseed_min_m, reseed_sigmas * AMCL std) from AMCL's
  /// estimate; same test on yaw with reseed_min_rad.
  double reseed_min_m{0.5};
  double reseed_min_rad{0.15};
  double reseed_sigmas{4.0};
  /// After a rejected registration while tracking, keep publishing the
  /// odometry-propagated tracked pose for up to this many consecutive rejected
  /// scans before falling back to AMCL's estimate (a single bad scan then does
  /// not make the output jump to AMCL's coarser pose).
  std::int64_t max_tracking_rejections{20};
  /// Particles within this many cluster standard deviations (and at least
  /// cluster_min_radius_m) of the estimate count as its cluster for the shift.
  double cluster_sigmas{3.0};
  double cluster_min_radius_m{0.5};
  /// "inject": fraction of particles replaced and the covariance inflation.
  double inject_fraction{0.2};
  double inject_cov_scale{4.0};
  /// Standard-deviation floor of the published covariance [m, rad].
  double min_std_m{0.005};
  double min_std_rad{0.002};

  void visit(ParamVisitor& v) {
    v.choice("mode", mode, {"amcl", "amcl-ndt"}, "estimator pipeline");
    v.choice("fusion", fusion, {"paper", "observable", "inject", "none"},
             "how an accepted NDT pose is fed back into the particle filter");
    v.boolean("ndt_every_scan", ndt_every_scan, "refine every scan, not only on filter updates");
    v.choice("ndt_guess", ndt_guess, {"tracking", "amcl"}, "NDT initial guess");
    v.real("max_correction_m", max_correction_m, 0.0, 10.0, "largest accepted NDT correction [m]");
    v.real("max_correction_rad", max_correction_rad, 0.0, 3.1416, "largest accepted NDT correction [rad]");
    v.real("max_tracking_correction_m", max_tracking_correction_m, 0.0, 10.0,
           "largest accepted NDT correction of a tracked guess [m]");
    v.real("max_tracking_correction_rad", max_tracking_correction_rad, 0.0, 3.1416,
           "largest accepted NDT correction of a tracked guess [rad]");
    v.real("tracking_gate_motion_fraction", tracking_gate_motion_fraction, 0.0, 10.0,
           "tracked-guess correction gate growth per unit of odometry motion");
    v.real("reseed_min_m", reseed_min_m, 0.0, 100.0, "tracking vs AMCL distance that re-seeds NDT [m]");
    v.real("reseed_min_rad", reseed_min_rad, 0.0, 3.1416, "tracking vs AMCL yaw that re-seeds NDT [rad]");
    v.real("reseed_sigmas", reseed_sigmas, 0.0, 100.0, "tracking vs AMCL gate in AMCL standard deviations");
    v.integer("max_tracking_rejections", max_tracking_rejections, 0, 100000,
              "consecutive rejected scans bridged by odometry before falling back to AMCL");
    v.real("cluster_sigmas", cluster_sigmas, 0.1, 100.0, "cluster radius for the feedback shift [std]");
    v.real("cluster_min_radius_m", cluster_min_radius_m, 0.0, 100.0, "minimum cluster radius [m]");
    v.real("inject_fraction", inject_fraction, 0.0, 1.0, "fusion inject: fraction of particles replaced");
    v.real("inject_cov_scale", inject_cov_scale, 1.0, 1e6, "fusion inject: NDT covariance inflation");
    v.real("min_std_m", min_std_m, 0.0, 10.0, "published standard-deviation floor [m]");
    v.real("min_std_rad", min_std_rad, 0.0, 3.1416, "published standard-deviation floor [rad]");
  }
};

}  // namespace agriloc::localizer
