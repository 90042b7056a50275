#pragma once
// AMCL parameters. Names follow nav2_amcl; what they mean is set by `semantics`
// (agriloc's models by default, nav2_amcl's maths with kNav2, see Semantics);
// defaults are the paper's (§III.E) where it gives them (alpha1..4, update_min_d/a),
// nav2_amcl's otherwise, except sigma_hit, z_hit, z_rand and max_beams, which were
// tuned on the simulated plantation (README, section AMCL).
// Owner: estimator/amcl. Keep visit() in sync with the fields.

#include <array>
#include <cstdint>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::amcl {

/// amcl.robot_model_type: the odometry motion model.
enum class RobotModel : std::uint8_t { kDifferential = 0, kOmnidirectional = 1 };
constexpr std::array<std::string_view, 2> enum_names(RobotModel) { return {"differential", "omnidirectional"}; }

/// amcl.laser_model_type: the beam sensor model.
enum class LaserModel : std::uint8_t { kLikelihoodField = 0, kBeam = 1, kLikelihoodFieldProb = 2 };
constexpr std::array<std::string_view, 3> enum_names(LaserModel) {
  return {"likelihood_field", "beam", "likelihood_field_prob"};
}

/// amcl.semantics: what the nav2-named parameters mean.
/// - kAgriloc (default): agriloc's models under these names: laser models are
///   normalised log-likelihood sums (with tempering), pf_z is a probability
///   (its normal quantile is the KLD z), max_beams counts valid beams, the
///   update runs once |d(x, y)| >= update_min_d or |dyaw| >= update_min_a.
/// - kNav2: nav2_amcl's maths (nav2_models.hpp): likelihood_field weights by
///   1 + sum pz^3, beam by the same cube sum over its four-part mixture,
///   likelihood_field_prob by prod pz with nav2's beam skipping; pf_z is the
///   KLD z itself; max_beams steps over all beams; the update runs once
///   |dx| or |dy| (odom frame) > update_min_d or |dyaw| > update_min_a; no
///   tempering. A nav2 params file (amcl: ros__parameters:) selects it.
enum class Semantics : std::uint8_t { kAgriloc = 0, kNav2 = 1 };
constexpr std::array<std::string_view, 2> enum_names(Semantics) { return {"agriloc", "nav2"}; }

struct AmclParams {
  double alpha1{0.2};  ///< rotation noise from rotation
  double alpha2{0.2};  ///< rotation noise from translation
  double alpha3{0.2};  ///< translation noise from translation
  double alpha4{0.2};  ///< translation noise from rotation
  double alpha5{0.2};  ///< strafe noise (omni model only)
  RobotModel robot_model_type{RobotModel::kDifferential};
  std::int64_t min_particles{500};
  std::int64_t max_particles{2000};
  double pf_err{0.05};
  double pf_z{0.99};
  double update_min_d{0.2};  ///< [m]
  double update_min_a{0.5};  ///< [rad]
  std::int64_t resample_interval{1};
  LaserModel laser_model_type{LaserModel::kLikelihoodField};
  std::int64_t max_beams{100};  ///< tuned (nav2: 60), see README
  double z_hit{0.8};  ///< tuned (nav2: 0.5)
  double z_short{0.05};
  double z_max{0.05};
  double z_rand{0.2};  ///< tuned (nav2: 0.5)
  double sigma_hit{0.1};  ///< [m], tuned (nav2: 0.2)
  double lambda_short{0.1};
  double laser_likelihood_max_dist{2.0};  ///< [m]
  double laser_max_range{-1.0};  ///< [m], -1 = use the sensor's
  double laser_min_range{-1.0};  ///< [m], -1 = use the sensor's
  double recovery_alpha_slow{0.0};
  double recovery_alpha_fast{0.0};
  bool do_beamskip{false};
  double beam_skip_distance{0.5};
  double beam_skip_threshold{0.3};
  double beam_skip_error_threshold{0.9};
  std::int64_t seed{42};
  Semantics semantics{Semantics::kAgriloc};  ///< see Semantics
  // ---- agriloc extensions (no nav2 equivalent) ----
  /// Resample only when the effective sample size drops below
  /// resample_ess_fraction * N (on top of resample_interval). nav2 has no
  /// equivalent (it always resamples), so off by default.
  bool selective_resampling{false};
  double resample_ess_fraction{0.5};
  /// Tempering of the scan log-likelihood: the sum over beams is scaled by
  /// min(1, likelihood_effective_beams / beams_used), treating the beams as
  /// that many independent measurements (neighbouring beams are strongly
  /// correlated). 0 disables tempering (plain product over beams).
  double likelihood_effective_beams{0.0};
  /// The same tempering, used instead while the filter has not converged (the
  /// heaviest cluster's position std is above tracking_max_std_m, e.g. after a
  /// wide initial pose or global localisation): keeps several hypotheses alive
  /// until the robot has moved enough to tell them apart. 0 = off.
  double unconverged_effective_beams{10.0};
  /// Particles drawn by init_global() (global localisation and re-initialisation
  /// after a kidnapping). Buffers are sized max(max_particles, global_particles)
  /// at start-up; KLD sampling may keep up to this many while the filter is in
  /// kGlobal and shrinks the set to max_particles once it tracks. A plantation
  /// of ~1 ha needs tens of thousands to have particles near the true pose.
  /// 0 or less than max_particles = max_particles (nav2 behaviour).
  std::int64_t global_particles{0};
  /// After init_global() the filter stays in kGlobal (never kTracking) for at
  /// least this many sensor updates, whatever its clusters look like: after
  /// one scan of an aliased plantation a single lucky particle can hold most
  /// of the weight. At update_min_d 0.2 m, 25 updates are 5 m of travel.
  std::int64_t global_min_updates{25};
  /// ... and while the mean log-likelihood per beam is below this: a global
  /// belief that does not explain the scans well (a similar-looking wrong row)
  /// stays kGlobal instead of being reported as tracking. On the simulated
  /// plantation a tracked pose scores ~0.97 (median), wrong rows -1 .. 0.
  /// Plantation-specific (0.3 there), so off (-1e9) by default. Heavy clutter
  /// lowers the score: global localisation then stays undecided.
  double global_min_ll_per_beam{-1e9};
  /// Lost-belief detector (kidnapping, a wrong convergence): once the filter
  /// tracks, a slow average (~50 updates) of the mean log-likelihood per beam
  /// is the reference; when a fast average (~5 updates) falls more than
  /// lost_ll_drop [nats per beam] below it for lost_updates sensor updates in a
  /// row, the state is kLost (the reference freezes meanwhile) until the fast
  /// average is back within lost_ll_drop / 2 of the reference. The drop is
  /// relative, so a steadily cluttered scene (lower but stable likelihood)
  /// does not trigger it. 0 = off.
  double lost_ll_drop{0.8};
  std::int64_t lost_updates{5};
  /// A cluster holding at least this weight (and the set converged) means kTracking.
  double tracking_cluster_weight{0.8};
  /// ... and its position std below this [m] (a uniform set is one big cluster).
  double tracking_max_std_m{0.5};
  /// A second cluster holding at least this weight means kAmbiguous.
  double ambiguous_cluster_weight{0.2};

  void visit(ParamVisitor& v) {
    v.choice("semantics", semantics,
             "meaning of the nav2-named keys: agriloc's models, or nav2_amcl's maths (a nav2 params file selects nav2)");
    v.real("alpha1", alpha1, 0.0, 10.0, "rotation noise from rotation");
    v.real("alpha2", alpha2, 0.0, 10.0, "rotation noise from translation");
    v.real("alpha3", alpha3, 0.0, 10.0, "translation noise from translation");
    v.real("alpha4", alpha4, 0.0, 10.0, "translation noise from rotation");
    v.real("alpha5", alpha5, 0.0, 10.0, "strafe noise (omni model only)");
    v.choice("robot_model_type", robot_model_type,
             "motion model");
    v.integer("min_particles", min_particles, 1, 1000000, "minimum particle count");
    v.integer("max_particles", max_particles, 1, 1000000, "maximum particle count");
    v.real("pf_err", pf_err, 1e-6, 1.0, "KLD bound: maximum error between true and estimated distribution");
    v.real("pf_z", pf_z, 0.0, 10.0,
           "KLD bound: semantics agriloc: the probability of the upper standard-normal quantile; nav2: the quantile z itself");
    v.real("update_min_d", update_min_d, 0.0, 100.0, "translation before a filter update [m]");
    v.real("update_min_a", update_min_a, 0.0, 6.2832, "rotation before a filter update [rad]");
    v.integer("resample_interval", resample_interval, 1, 1000, "filter updates between resamplings");
    v.choice("laser_model_type", laser_model_type,
             "sensor model");
    v.integer("max_beams", max_beams, 2, 1081, "beams used per scan");
    v.real("z_hit", z_hit, 0.0, 1.0, "mixture weight of the hit component");
    v.real("z_short", z_short, 0.0, 1.0, "mixture weight of the short component (beam model)");
    v.real("z_max", z_max, 0.0, 1.0, "mixture weight of the max-range component (beam model)");
    v.real("z_rand", z_rand, 0.0, 1.0, "mixture weight of the random component");
    v.real("sigma_hit", sigma_hit, 1e-4, 10.0, "std dev of the hit component [m]");
    v.real("lambda_short", lambda_short, 1e-4, 100.0, "exponential rate of the short component");
    v.real("laser_likelihood_max_dist", laser_likelihood_max_dist, 0.01, 20.0,
           "distance-map saturation for the likelihood field [m]");
    v.real("laser_max_range", laser_max_range, -1.0, 200.0, "max range used, -1 = sensor's [m]");
    v.real("laser_min_range", laser_min_range, -1.0, 200.0, "min range used, -1 = sensor's [m]");
    v.real("recovery_alpha_slow", recovery_alpha_slow, 0.0, 1.0, "slow average rate, 0 disables recovery");
    v.real("recovery_alpha_fast", recovery_alpha_fast, 0.0, 1.0, "fast average rate, 0 disables recovery");
    v.boolean("do_beamskip", do_beamskip, "skip beams most particles cannot explain");
    v.real("beam_skip_distance", beam_skip_distance, 0.0, 10.0, "beam-skip distance [m]");
    v.real("beam_skip_threshold", beam_skip_threshold, 0.0, 1.0, "beam-skip particle fraction");
    v.real("beam_skip_error_threshold", beam_skip_error_threshold, 0.0, 1.0,
           "beam-skip: fall back to all beams above this fraction skipped");
    v.integer("seed", seed, 0, INT64_MAX, "random seed (deterministic replay)");
    v.boolean("selective_resampling", selective_resampling,
              "resample only when the effective sample size is low");
    v.real("resample_ess_fraction", resample_ess_fraction, 0.0, 1.0,
           "selective resampling: resample below this fraction of N");
    v.real("likelihood_effective_beams", likelihood_effective_beams, 0.0, 1081.0,
           "temper the scan log-likelihood to this many independent beams, 0 = off");
    v.real("unconverged_effective_beams", unconverged_effective_beams, 0.0, 1081.0,
           "tempering while not converged (cluster std > tracking_max_std_m), 0 = off");
    v.integer("global_particles", global_particles, 0, 10000000,
              "particles for global localisation / re-initialisation (0 = max_particles)");
    v.integer("global_min_updates", global_min_updates, 0, 1000000,
              "sensor updates after a global init before kTracking is possible");
    v.real("global_min_ll_per_beam", global_min_ll_per_beam, -1e9, 100.0,
           "mean log-likelihood per beam needed to leave kGlobal");
    v.real("lost_ll_drop", lost_ll_drop, 0.0, 100.0,
           "log-likelihood drop per beam (fast vs slow average) that means kLost, 0 = off");
    v.integer("lost_updates", lost_updates, 1, 100000, "sensor updates below the drop before kLost");
    v.real("tracking_cluster_weight", tracking_cluster_weight, 0.0, 1.0,
           "heaviest-cluster weight that counts as tracking");
    v.real("tracking_max_std_m", tracking_max_std_m, 0.0, 100.0,
           "heaviest-cluster position std below which the filter counts as converged [m]");
    v.real("ambiguous_cluster_weight", ambiguous_cluster_weight, 0.0, 1.0,
           "second-cluster weight that counts as ambiguous");
    v.rule(semantics != Semantics::kAgriloc || (pf_z >= 0.5 && pf_z <= 0.999999), {"pf_z", "semantics"},
           "with semantics agriloc pf_z must be a probability in [0.5, 0.999999] (semantics nav2 reads it as z)");
    v.rule(min_particles <= max_particles, {"min_particles", "max_particles"},
           "min_particles must not exceed max_particles");
    v.rule(laser_model_type != LaserModel::kBeam || z_hit + z_short + z_max + z_rand > 0.0,
           {"z_hit", "z_short", "z_max", "z_rand"}, "z_hit + z_short + z_max + z_rand must be > 0 for the beam model");
    v.rule(laser_model_type == LaserModel::kBeam || z_hit + z_rand > 0.0, {"z_hit", "z_rand"},
           "z_hit + z_rand must be > 0 for the likelihood-field models");
    v.rule(!(laser_min_range > 0.0 && laser_max_range > 0.0) || laser_min_range < laser_max_range,
           {"laser_min_range", "laser_max_range"}, "laser_min_range must be below laser_max_range when both are set");
  }
};

}  // namespace agriloc::amcl
