#pragma once
// The AMCL+NDT loop. Owner: estimator/localizer. Keep visit() in sync.
// Defaults were chosen by measurement (README, section "ndt").

#include <array>
#include <cstdint>
#include <string_view>

#include "agriloc/core/params.hpp"
#include "agriloc/global/global_params.hpp"
#include "agriloc/localizer/covariance.hpp"

namespace agriloc::localizer {

/// localizer.mode: the estimator pipeline.
enum class Mode : std::uint8_t { kAmcl = 0, kAmclNdt = 1 };
constexpr std::array<std::string_view, 2> enum_names(Mode) { return {"amcl", "amcl-ndt"}; }

/// localizer.fusion: how an accepted NDT pose is fed back (LocalizerParams::fusion).
enum class Fusion : std::uint8_t { kPaper = 0, kObservable = 1, kInject = 2, kNone = 3 };
constexpr std::array<std::string_view, 4> enum_names(Fusion) { return {"paper", "observable", "inject", "none"}; }

/// localizer.ndt_guess: where NDT's initial guess comes from.
enum class NdtGuess : std::uint8_t { kTracking = 0, kAmcl = 1 };
constexpr std::array<std::string_view, 2> enum_names(NdtGuess) { return {"tracking", "amcl"}; }

/// localizer.search.on_lost: what a lost belief starts.
enum class OnLost : std::uint8_t { kSearch = 0, kNone = 1 };
constexpr std::array<std::string_view, 2> enum_names(OnLost) { return {"search", "none"}; }

/// Multi-hypothesis search (hypothesis_search.hpp): section localizer.search.
/// The matcher's keys (global::GlobalMatcherParams) sit in the same section.
struct SearchParams {
  /// Global localisation (init_global) by search instead of uniform particles.
  bool global{true};
  /// A lost belief (AMCL kLost) starts a search: kSearch (whole map, the
  /// current pose kept as one hypothesis) or kNone (AMCL's own recovery only).
  OnLost on_lost{OnLost::kSearch};
  /// init_gaussian with a position std above wide_init_std_m (or a yaw std
  /// above wide_init_std_rad) searches the window_sigmas window of the prior
  /// instead of spreading particles over it.
  double wide_init_std_m{1.0};
  double wide_init_std_rad{0.35};
  double window_sigmas{3.0};
  std::int64_t max_hypotheses{8};
  /// Tempering of a hypothesis' scan log-likelihood (independent beams).
  double effective_beams{10.0};
  double evidence_decay{0.95};
  double decide_nats{15.0};
  std::int64_t min_updates{5};
  double min_decide_score{0.3};
  double drop_nats{40.0};
  double research_every_m{5.0};
  /// Once one hypothesis leads, a confirming search runs at most this often [m].
  double confirm_every_m{1.0};
  /// An untracked search candidate scoring this fraction of the best one
  /// makes the search inconclusive (no decision).
  double conclusive_ratio{0.9};
  double evidence_penalty_nats{15.0};
  /// A lost-belief search keeps the current pose as a hypothesis with this
  /// prior bonus: a kidnapping is rare, a false alarm (heavy clutter) common.
  double lost_prior_nats{40.0};
  double ambiguous_weight{0.05};
  /// Covariance the tracking filter starts with after a decision [m, rad].
  double decision_std_m{0.2};
  double decision_std_rad{0.05};
  /// Matcher nodes a running search evaluates per scan (bounded time per scan:
  /// 20000 nodes ~ 4 ms on a quiet core here, 8 ms loaded); 0 = a whole search at once.
  std::int64_t step_nodes{20000};
  global::GlobalMatcherParams matcher{};

  void visit(ParamVisitor& v) {
    v.boolean("global", global, "global localisation by multi-hypothesis search (else uniform particles)");
    v.choice("on_lost", on_lost, "what a lost belief (kLost) starts");
    v.real("wide_init_std_m", wide_init_std_m, 0.0, 1000.0,
           "initial position std above which the prior window is searched [m]");
    v.real("wide_init_std_rad", wide_init_std_rad, 0.0, 10.0,
           "initial yaw std above which the prior window is searched [rad]");
    v.real("window_sigmas", window_sigmas, 0.5, 10.0, "prior window half-size [std]");
    v.integer("max_hypotheses", max_hypotheses, 1, 16, "hypotheses tracked at once");
    v.real("decide_nats", decide_nats, 0.0, 1e6, "evidence lead over every other hypothesis to decide [nats]");
    v.integer("min_updates", min_updates, 0, 100000, "hypothesis updates before a decision");
    v.real("research_every_m", research_every_m, 0.0, 1e6, "travel between repeated searches [m], 0 = never");
    v.real("confirm_every_m", confirm_every_m, 0.0, 1e6, "travel between confirming searches once one leads [m]");
    {
      // Internal constants of the search: measured defaults, not site tuning.
      ParamSection a(v, "advanced");
      v.real("effective_beams", effective_beams, 0.1, 1081.0, "tempering: independent beams per scan");
      v.real("evidence_decay", evidence_decay, 0.0, 1.0, "evidence decay per hypothesis update");
      v.real("min_decide_score", min_decide_score, 0.0, 1.0, "matcher score the decided pose must reach");
      v.real("drop_nats", drop_nats, 0.0, 1e6, "hypotheses this far behind the best are dropped [nats]");
      v.real("conclusive_ratio", conclusive_ratio, 0.0, 1.0,
             "an untracked candidate scoring this fraction of the best blocks a decision");
      v.real("evidence_penalty_nats", evidence_penalty_nats, 0.0, 1e6,
             "a new hypothesis starts this far behind the best [nats]");
      v.real("lost_prior_nats", lost_prior_nats, 0.0, 1e6, "prior bonus of the current pose in a lost search [nats]");
      v.real("ambiguous_weight", ambiguous_weight, 0.0, 1.0,
             "runner-up weight that makes the state kAmbiguous");
      v.real("decision_std_m", decision_std_m, 0.001, 100.0, "tracking start std after a decision [m]");
      v.real("decision_std_rad", decision_std_rad, 0.0001, 10.0, "tracking start yaw std after a decision [rad]");
    }
    v.integer("step_nodes", step_nodes, 0, 2000000000, "matcher nodes a running search evaluates per scan, 0 = all at once");
    matcher.visit(v);
  }
};

/// Scan preparation before AMCL and NDT (scan_prep.hpp): section localizer.scan.
struct ScanParams {
  /// De-skew every scan with the odometry twist over its sweep.
  bool deskew{true};
  /// Time between beams when the scan does not carry it (CARMEN logs) [s];
  /// 0 = such scans are taken as instantaneous. UTM-30LX: 1 / (40 Hz * 1440).
  double time_increment_s{0.0};
  /// Wheel odometry arrives this long after the motion it measures [s]
  /// (Husky: about 10 ms); the odometry paired with a scan is moved forward
  /// by its twist over it. Default: the Husky's lag. With 0 the daemon's
  /// end-to-end replay through sensor gaps diverged (2 m against 0.21 m); on
  /// MIT CSAIL (odometry recorded at the laser stamp) 10 ms costs 4 mm of
  /// median APE (docs/estimator.md).
  double odom_delay_s{0.010};
  /// Remove extended surfaces not in the map (ground strikes of a tilted scan
  /// plane, fallen fronds, unmapped walls) before AMCL and NDT.
  bool extended_filter{true};
  /// A nearly straight piece of a segment at least this long is an extended surface [m].
  double extended_m{1.0};
  /// ... kept when this share of its points lies within the map tolerance of an occupied cell.
  double min_consistent{0.3};
  /// Map tolerance [m], plus twice the prior's position std.
  double map_tolerance_m{0.5};
  /// Also remove short segments (from 2 beams) with too few points near the
  /// map (undergrowth, pieces of ground arcs cut by gaps).
  bool short_segments{false};
  /// The filter runs only with a prior this confident (position std) [m].
  double max_prior_std_m{0.5};

  void visit(ParamVisitor& v) {
    v.boolean("deskew", deskew, "de-skew each scan with the odometry twist over its sweep");
    v.real("time_increment_s", time_increment_s, 0.0, 0.01,
           "time between beams for scans that do not carry it [s], 0 = instantaneous");
    v.real("odom_delay_s", odom_delay_s, 0.0, 0.5, "odometry latency behind the motion it measures [s]");
    v.boolean("extended_filter", extended_filter,
              "remove extended surfaces not in the map (ground strikes, fallen fronds) before AMCL and NDT");
    v.real("extended_m", extended_m, 0.2, 100.0, "length of a straight scan piece that counts as extended [m]");
    v.real("min_consistent", min_consistent, 0.0, 1.0, "share of an extended piece that must match the map");
    v.real("map_tolerance_m", map_tolerance_m, 0.0, 10.0, "map distance a matching point may have [m]");
    v.boolean("short_segments", short_segments, "also remove short scan segments that do not lie on the map");
    v.real("max_prior_std_m", max_prior_std_m, 0.0, 100.0, "the filter runs with a prior at most this uncertain [m]");
  }
};

struct LocalizerParams {
  Mode mode{Mode::kAmclNdt};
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
  Fusion fusion{Fusion::kInject};
  /// Refine every scan, not only on filter updates.
  bool ndt_every_scan{true};
  /// NDT initial guess: "tracking" (the previous published pose propagated by
  /// odometry, re-seeded from AMCL when they disagree) or "amcl" (AMCL's
  /// estimate every time, the paper's Algorithm 2 input x0).
  NdtGuess ndt_guess{NdtGuess::kTracking};
  /// With ndt_guess "tracking": on a scan with an AMCL filter update, register
  /// the tracked guess first and, if NDT accepts it, publish that pose before
  /// AMCL's sensor update and resampling run (Localizer::process_pose, then
  /// finish()). The pose is the one the paper order gives, except on a scan
  /// where the update then puts AMCL's estimate outside the reseed gate or
  /// reports kLost: that correction is published one scan later
  /// (LocalizerOutput::late_corrections_total). The filter's own state is the
  /// same either way. false = strictly update, then register.
  bool publish_before_update{true};
  /// ... only while the tracked pose lies within this fraction of the reseed
  /// gate (reseed_min_* / reseed_sigmas) of AMCL's prior, its last estimate
  /// moved by odometry: where the two already drift apart the update tends to
  /// re-seed, and the scan is done in the paper order. MIT CSAIL (5 Hz, poor
  /// odometry), 40 AMCL seeds: late corrections per run 28 at 1.0, 17 at 0.25,
  /// 9 at 0.1; APE median 0.0453 / 0.0420 / 0.0420 m (paper order 0.0401).
  /// The simulated plantation: 1043 of 1045 updates early at 0.25, none late.
  double early_pose_gate_fraction{0.25};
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
  /// A registration from a tracked guess whose fitness is above the NDT
  /// threshold is still accepted when it converged with at least this inlier
  /// fraction (and passes the tracking gate): 18 % short beams push the
  /// mean-squared fitness over 2.0 m^2 while the trunks still match (worst
  /// clutter run 0.103 -> 0.007 m; MIT unchanged). Above 1 = off (the paper's test only).
  double robust_accept_inliers{0.3};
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
  /// Lost belief in mode amcl-ndt: this many registrations in a row rejected
  /// with an inlier fraction below lost_max_inlier_fraction (the scan does not
  /// fit the map where we think we are), or AMCL's kLost (its likelihood-drop
  /// detector, amcl.lost_ll_drop), except within lost_cooldown_m of travel
  /// after a search found the belief right. The search then runs beside the
  /// tracker (see Localizer::check_lost_belief), so a false alarm costs CPU
  /// (one whole-map search, ~0.2 s on the paper map), not accuracy. In mode amcl, AMCL's kLost. Starts
  /// a search (search.on_lost). 0 = never (amcl-ndt).
  std::int64_t lost_ndt_scans{20};
  double lost_max_inlier_fraction{0.3};
  double lost_cooldown_m{10.0};
  SearchParams search{};
  /// The published covariance's calibration (covariance.hpp).
  CovarianceParams covariance{};
  ScanParams scan{};

  void visit(ParamVisitor& v) {
    v.choice("mode", mode, "estimator pipeline");
    v.choice("fusion", fusion, "how an accepted NDT pose is fed back into the particle filter");
    v.boolean("ndt_every_scan", ndt_every_scan, "refine every scan, not only on filter updates");
    v.choice("ndt_guess", ndt_guess, "NDT initial guess");
    v.boolean("publish_before_update", publish_before_update,
              "publish an accepted tracked registration before AMCL's filter update runs");
    v.real("max_correction_m", max_correction_m, 0.0, 10.0, "largest accepted NDT correction [m]");
    v.real("max_correction_rad", max_correction_rad, 0.0, 3.1416, "largest accepted NDT correction [rad]");
    v.real("max_tracking_correction_m", max_tracking_correction_m, 0.0, 10.0,
           "largest accepted NDT correction of a tracked guess [m]");
    v.real("max_tracking_correction_rad", max_tracking_correction_rad, 0.0, 3.1416,
           "largest accepted NDT correction of a tracked guess [rad]");
    v.real("reseed_min_m", reseed_min_m, 0.0, 100.0, "tracking vs AMCL distance that re-seeds NDT [m]");
    v.real("reseed_min_rad", reseed_min_rad, 0.0, 3.1416, "tracking vs AMCL yaw that re-seeds NDT [rad]");
    v.real("reseed_sigmas", reseed_sigmas, 0.0, 100.0, "tracking vs AMCL gate in AMCL standard deviations");
    v.integer("max_tracking_rejections", max_tracking_rejections, 0, 100000,
              "consecutive rejected scans bridged by odometry before falling back to AMCL");
    v.real("inject_fraction", inject_fraction, 0.0, 1.0, "fusion inject: fraction of particles replaced");
    v.real("min_std_m", min_std_m, 0.0, 10.0, "published standard-deviation floor [m]");
    v.real("min_std_rad", min_std_rad, 0.0, 3.1416, "published standard-deviation floor [rad]");
    v.integer("lost_ndt_scans", lost_ndt_scans, 0, 1000000,
              "rejected low-inlier registrations in a row that mean a lost belief, 0 = never");
    v.real("lost_max_inlier_fraction", lost_max_inlier_fraction, 0.0, 1.0,
           "inlier fraction below which a rejected registration counts towards lost");
    v.real("lost_cooldown_m", lost_cooldown_m, 0.0, 1e6,
           "travel after a false alarm before AMCL's kLost starts another search [m]");
    {
      // Internal constants of the loop: measured defaults, not site tuning.
      ParamSection a(v, "advanced");
      v.real("early_pose_gate_fraction", early_pose_gate_fraction, 0.0, 1.0,
             "publish_before_update only while tracking is within this share of the reseed gate of AMCL's prior");
      v.real("robust_accept_inliers", robust_accept_inliers, 0.0, 2.0,
             "inlier fraction that accepts a converged tracked registration above the fitness threshold, > 1 = off");
      v.real("tracking_gate_motion_fraction", tracking_gate_motion_fraction, 0.0, 10.0,
             "tracked-guess correction gate growth per unit of odometry motion");
      v.real("cluster_sigmas", cluster_sigmas, 0.1, 100.0, "cluster radius for the feedback shift [std]");
      v.real("cluster_min_radius_m", cluster_min_radius_m, 0.0, 100.0, "minimum cluster radius [m]");
      v.real("inject_cov_scale", inject_cov_scale, 1.0, 1e6, "fusion inject: NDT covariance inflation");
    }
    {
      ParamSection c(v, "covariance");
      covariance.visit(v);
    }
    {
      ParamSection sc(v, "scan");
      scan.visit(v);
    }
    ParamSection s(v, "search");
    search.visit(v);
  }
};

}  // namespace agriloc::localizer
