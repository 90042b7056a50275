#include "agriloc/localizer/localizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace agriloc::localizer {
namespace {

constexpr double kGateRadPerM = 0.1;  // tracked-guess yaw gate growth per metre driven [rad/m]

// Bit for bit (both poses come out of the same arithmetic when they agree).
bool identical(const Pose2& a, const Pose2& b) noexcept { return a.x == b.x && a.y == b.y && a.yaw == b.yaw; }

std::array<double, 3> std_of(const Cov3& c) noexcept {
  return {std::sqrt(std::max(0.0, c[0])), std::sqrt(std::max(0.0, c[4])), std::sqrt(std::max(0.0, c[8]))};
}

// The per-scan registration and feedback fields, cleared before each scan.
void clear_scan_fields(LocalizerOutput& o) noexcept {
  o.diag.ndt_ran = o.diag.ndt_accepted = o.diag.ndt_converged = o.diag.ndt_reseeded = o.diag.feedback_applied = o.diag.ndt_skipped = false;
  o.diag.ndt_score = o.diag.ndt_fitness_m2 = o.diag.ndt_inlier_fraction = 0.0;
  o.diag.ndt_iterations = o.diag.ndt_points = o.diag.shifted_particles = 0;
  o.diag.ndt_weak_mask = 0;
  o.diag.ndt_correction = Pose2{};
}

void copy_amcl_fields(LocalizerOutput& o, const amcl::AmclEstimate& a) noexcept {
  o.diag.amcl_map_T_base = a.map_T_base;
  o.diag.amcl_std_dev = a.std_dev;
  o.diag.amcl_cluster_weight = a.cluster_weight;
  o.diag.particle_count = a.particle_count;
}

void copy_search_fields(LocalizerOutput& o, const SearchStatus& st) noexcept {
  o.diag.search_active = true;
  o.diag.search_decided = st.decided;
  o.diag.candidate_count = st.count;
  o.diag.candidates = st.candidates;
  o.diag.search_lead_nats = st.lead_nats;
  o.diag.search_travelled_m = st.travelled_m;
}

}  // namespace

Localizer::Localizer(const OccupancyGrid& map, const amcl::AmclParams& amcl_params,
                     const ndt::NdtParams& ndt_params, const LocalizerParams& params,
                     const LaserParams& laser)
    : params_(params), ndt_params_(ndt_params), laser_(laser), fusion_(params.fusion),
      early_matcher_(std::make_unique<global::GlobalMatcher>(map, params.search.matcher)),
      amcl_(map, amcl_params, laser), cov_model_(params.covariance, map.resolution()) {
  assert_params(params, "localizer");  // validated by the configuration loader
  ndt_enabled_ = params.mode == Mode::kAmclNdt;
  guess_tracking_ = params.ndt_guess == NdtGuess::kTracking;
  if (ndt_enabled_) {
    ndt_map_ = std::make_unique<ndt::NdtMap>(map, ndt_params);
    matcher_ = std::make_unique<ndt::NdtMatcher>(*ndt_map_, ndt_params);
    if (ndt_params.map_points == ndt::MapPoints::kAuto) {
      ndt::NdtParams surface = ndt_params;
      surface.map_points = ndt::MapPoints::kSurface;
      surface_map_ = std::make_unique<ndt::NdtMap>(map, surface);
      probe_ = std::make_unique<SurfaceProbe>(map);
    }
  }
  search_ = std::make_unique<HypothesisSearch>(std::move(early_matcher_), map, params.search, amcl_.likelihood_field(),
                                               matcher_.get(), laser, amcl_params.update_min_d, amcl_params.update_min_a);
  prep_ = std::make_unique<ScanPrep>(params.scan, amcl_.likelihood_field(), map, laser.base_T_laser_pose());
}

Localizer::~Localizer() = default;

void Localizer::set_covariance_params(const CovarianceParams& p) noexcept {
  cov_model_.set_params(p);
}

void Localizer::init_gaussian(const Pose2& mean, const Cov3& cov) noexcept {
  pending_ = false;  // a scan process_pose() left open is dropped
  early_blocked_ = false;
  amcl_.init_gaussian(mean, cov);
  cov_model_.reset(cov);
  tracker_.drop();
  search_->cancel();
  ndt_misses_in_row_ = 0;
  const SearchParams& sp = params_.search;
  const double sxy = std::sqrt(std::max({cov[0], cov[4], 0.0}));
  const double syaw = std::sqrt(std::max(cov[8], 0.0));
  if (sxy > sp.wide_init_std_m || syaw > sp.wide_init_std_rad) {
    search_->start_gaussian(mean, cov);
    ++out_.totals.searches_started;
  }
}

void Localizer::init_global() noexcept {
  pending_ = false;  // a scan process_pose() left open is dropped
  early_blocked_ = false;
  amcl_.init_global();
  cov_model_.reset(Cov3{1e4, 0, 0, 0, 1e4, 0, 0, 0, 10.0});
  tracker_.drop();
  search_->cancel();
  ndt_misses_in_row_ = 0;
  if (params_.search.global) {
    search_->start_global();
    ++out_.totals.searches_started;
  }
}

const LocalizerOutput& Localizer::process_search(const OdometrySample& odom, const LaserScan& scan) noexcept {
  LocalizerOutput& o = out_;
  amcl_.update_odometry(odom);  // keeps AMCL's odometry reference current for the decision
  const SearchStatus& st = search_->update(odom, scan);
  ++o.totals.scans;
  o.diag.filter_updated = false;
  clear_scan_fields(o);
  copy_search_fields(o, st);
  if (st.decided) {
    start_tracking_at(st.decision, scan.stamp_ns);
  } else {
    publish_search_pose({scan.stamp_ns, st.best, st.cov, st.state});
  }
  copy_amcl_fields(o, amcl_.estimate());
  return o;
}

void Localizer::publish_search_pose(const PoseEstimate& pub) noexcept {
  out_.pose.estimate = pub;
  out_.pose.std_dev = std_of(pub.cov);
  out_.pose.along_std_m = out_.pose.std_dev[0];
  out_.pose.cross_std_m = out_.pose.std_dev[1];
}

// A search decided: AMCL starts at the decision; the pose is published as
// kGlobal until AMCL has updated (then tracking is reported).
void Localizer::start_tracking_at(const PoseEstimate& decision, StampNs stamp_ns) noexcept {
  amcl_.init_gaussian(decision.map_T_base, decision.cov);
  cov_model_.reset(decision.cov);
  tracker_.drop();
  publish_search_pose({stamp_ns, decision.map_T_base, decision.cov, LocalizationState::kGlobal});
}

void Localizer::set_budget(const Budget& b) noexcept {
  budget_ = b;
  amcl_.set_particle_limit(static_cast<std::size_t>(std::max<std::int32_t>(b.particle_limit, 0)));
}

const LocalizerOutput& Localizer::process(const OdometrySample& odom, const LaserScan& scan) noexcept {
  process_pose(odom, scan);
  finish();
  return out_;
}

bool Localizer::can_publish_early(const OdometrySample& odom) const noexcept {
  if (!(publishes_before_update() && tracker_.tracking() && !early_blocked_ &&
        !budget_.skip_ndt && !search_->active() && amcl_.initialized() && have_last_odom_ && amcl_.update_due(odom)))
    return false;
  // The re-seed test against AMCL's prior (its last estimate moved by the
  // odometry since the previous scan), on a fraction of the gate: where
  // tracking and AMCL already drift apart, the update is likely to re-seed.
  const amcl::AmclEstimate& e = amcl_.estimate();
  const Pose2 prior = e.map_T_base * last_odom_.between(odom.odom_T_base);
  const Pose2 tracked = tracked_at(odom);
  double gate_m = 0.0;
  double gate_rad = 0.0;
  reseed_gate(e.std_dev, gate_m, gate_rad);
  gate_m *= params_.early_pose_gate_fraction;
  gate_rad *= params_.early_pose_gate_fraction;
  return std::hypot(tracked.x - prior.x, tracked.y - prior.y) <= gate_m &&
         std::abs(angle_diff(tracked.yaw, prior.yaw)) <= gate_rad;
}

Pose2 Localizer::tracked_at(const OdometrySample& odom) const noexcept { return tracker_.at(odom.odom_T_base); }

void Localizer::reseed_gate(const std::array<double, 3>& amcl_std, double& gate_m, double& gate_rad) const noexcept {
  gate_m = std::max(params_.reseed_min_m, params_.reseed_sigmas * std::max(amcl_std[0], amcl_std[1]));
  gate_rad = std::max(params_.reseed_min_rad, params_.reseed_sigmas * amcl_std[2]);
}

bool Localizer::accept_registration(const ndt::NdtResult& r, const Pose2& guess, bool reseed,
                                    const OdometrySample& odom) const noexcept {
  const Pose2 corr = guess.between(r.map_T_base);
  double gate_m = params_.max_correction_m;
  double gate_rad = params_.max_correction_rad;
  if (!reseed) {
    const Pose2 motion = tracker_.odom_reference().between(odom.odom_T_base);
    const double d = std::hypot(motion.x, motion.y);
    const double k = params_.tracking_gate_motion_fraction;
    gate_m = params_.max_tracking_correction_m + k * d;
    gate_rad = params_.max_tracking_correction_rad + k * std::abs(motion.yaw) + kGateRadPerM * d;
  }
  // Outlier-tolerant acceptance of a tracked registration: heavy clutter
  // inflates the mean-squared fitness while the trunks still match.
  const bool robust_ok = !reseed && r.ran && r.converged && r.inlier_fraction >= params_.robust_accept_inliers;
  return (r.accepted || robust_ok) && std::hypot(corr.x, corr.y) <= gate_m && std::abs(corr.yaw) <= gate_rad;
}

void Localizer::copy_registration(const ndt::NdtResult& r, const Pose2& guess, bool accepted) noexcept {
  LocalizerOutput& o = out_;
  o.diag.ndt_ran = r.ran;
  o.diag.ndt_accepted = accepted;
  o.diag.ndt_converged = r.converged;
  o.diag.ndt_score = r.score;
  o.diag.ndt_fitness_m2 = r.fitness_m2;
  o.diag.ndt_inlier_fraction = r.inlier_fraction;
  o.diag.ndt_iterations = r.iterations;
  o.diag.ndt_points = r.points;
  o.diag.ndt_weak_mask = r.weak_mask;
  o.diag.eig_along = r.eig_along;
  o.diag.eig_cross = r.eig_cross;
  o.diag.weak_axis_yaw_rad = r.weak_axis_yaw_rad;
  o.diag.ndt_correction = guess.between(r.map_T_base);
}

// The covariance model (covariance.cpp), then the published estimate and
// its derived fields.
void Localizer::set_published(PoseEstimate pub, const OdometrySample& odom) noexcept {
  LocalizerOutput& o = out_;
  const amcl::AmclEstimate& e = amcl_.estimate();
  CovarianceInputs in;
  in.stamp_ns = pub.stamp_ns;
  in.odom_T_base = odom.odom_T_base;
  in.published = pub.map_T_base;
  in.amcl_pose = e.map_T_base;
  in.amcl_cov = e.cov;
  if (o.diag.ndt_accepted) {
    in.source = PoseSource::kRegistered;
    in.ndt_cov = pub.cov;
    in.fitness_m2 = o.diag.ndt_fitness_m2;
    in.inlier_fraction = o.diag.ndt_inlier_fraction;
  } else if (ndt_enabled_ && !identical(pub.map_T_base, e.map_T_base)) {
    in.source = PoseSource::kPropagated;
    in.registration_failed = o.diag.ndt_ran || o.diag.ndt_skipped;
  } else {
    in.source = PoseSource::kAmcl;
  }
  pub.cov = cov_model_.publish(in);  // its own floors (covariance.floor_*); min_std_* floor the injection only
  o.pose.estimate = pub;
  o.pose.std_dev = std_of(pub.cov);
  const double c = std::cos(o.diag.weak_axis_yaw_rad);
  const double sn = std::sin(o.diag.weak_axis_yaw_rad);
  const double sxx = pub.cov[0], sxy = pub.cov[1], syy = pub.cov[4];
  o.pose.along_std_m = std::sqrt(std::max(0.0, c * c * sxx + 2.0 * c * sn * sxy + sn * sn * syy));
  o.pose.cross_std_m = std::sqrt(std::max(0.0, sn * sn * sxx - 2.0 * c * sn * sxy + c * c * syy));
}

void Localizer::odometry_twist(const OdometrySample& odom, double& vx, double& wz) noexcept {
  vx = odom.vx_mps;
  wz = odom.wz_radps;
  constexpr double kMaxTwistGapS = 0.5;
  if (have_raw_prev_ && odom.stamp_ns > raw_prev_odom_.stamp_ns) {
    const double dt = ns_to_seconds(odom.stamp_ns - raw_prev_odom_.stamp_ns);
    if (dt <= kMaxTwistGapS) {
      const Pose2 d = raw_prev_odom_.odom_T_base.between(odom.odom_T_base);
      vx = d.x / dt;
      wz = d.yaw / dt;
    }
  }
  raw_prev_odom_ = odom;
  have_raw_prev_ = true;
  if (!std::isfinite(vx) || !std::isfinite(wz)) vx = wz = 0.0;
}

bool Localizer::filter_prior(const OdometrySample& odom, Pose2& prior, double& std_m, double& yaw_tol) const noexcept {
  if (search_->active() && !search_->lost_mode()) return false;
  // Odometry turns since the last scan leave the prior's yaw that uncertain (in
  // part): the tolerance for far points grows with it.
  const double turn = have_last_odom_ ? std::abs(last_odom_.between(odom.odom_T_base).yaw) : 0.0;
  // The doubt is AMCL's (the published covariance is a calibrated model for
  // consumers, not the tracker's own spread).
  if (!amcl_.initialized()) return false;
  const amcl::AmclEstimate& e = amcl_.estimate();
  if (ndt_enabled_ && tracker_.tracking()) {
    prior = tracked_at(odom);
    std_m = std::max(e.std_dev[0], e.std_dev[1]);
    yaw_tol = 2.0 * e.std_dev[2] + 0.5 * turn;
    return true;
  }
  if (!have_last_odom_) return false;
  if (e.state != LocalizationState::kTracking) return false;
  prior = e.map_T_base * last_odom_.between(odom.odom_T_base);
  std_m = std::max(e.std_dev[0], e.std_dev[1]);
  yaw_tol = 2.0 * e.std_dev[2] + 0.5 * turn;
  return true;
}

bool Localizer::process_pose(const OdometrySample& raw_odom, const LaserScan& raw_scan) noexcept {
  double vx = 0.0;
  double wz = 0.0;
  odometry_twist(raw_odom, vx, wz);
  const OdometrySample odom = delayed_odometry(raw_odom, vx, wz, params_.scan.odom_delay_s);
  Pose2 prior{};
  double prior_std = 0.0;
  double yaw_tol = 0.0;
  const bool have_prior = filter_prior(odom, prior, prior_std, yaw_tol);
  const LaserScan& scan = prep_->prepare(raw_scan, vx, wz, have_prior, prior, prior_std, yaw_tol);
  removed_beams_total_ += static_cast<std::uint64_t>(prep_->stats().removed_beams);
  beams_total_ += static_cast<std::uint64_t>(std::clamp(raw_scan.count, 0, kMaxBeams));
  return process_prepared(odom, scan);
}

bool Localizer::process_prepared(const OdometrySample& odom, const LaserScan& scan) noexcept {
  pending_ = false;
  const bool early_ok = can_publish_early(odom);
  early_blocked_ = false;  // a late correction holds back one scan only
  if (!early_ok) {
    run_scan(odom, scan, nullptr);
    return false;
  }
  // Register the tracked guess first: it does not depend on this scan's filter update.
  EarlyRegistration& x = early_;
  x.guess = tracked_at(odom);
  matcher_->set_scan(scan, laser_.base_T_laser_pose());
  x.result = matcher_->align(x.guess);
  if (!accept_registration(x.result, x.guess, false, odom)) {
    run_scan(odom, scan, &x);  // bridging or falling back needs AMCL's posterior: the paper order
    return false;
  }
  LocalizerOutput& o = out_;
  o.diag.search_active = o.diag.search_decided = false;
  o.diag.candidate_count = 0;
  clear_scan_fields(o);
  copy_registration(x.result, x.guess, true);
  set_published({scan.stamp_ns, x.result.map_T_base, x.result.cov, amcl_.estimate().state}, odom);
  pending_odom_ = odom;
  pending_scan_ = &scan;
  pending_ = true;
  return true;
}

void Localizer::finish() noexcept {
  if (!pending_) return;
  pending_ = false;
  LocalizerOutput& o = out_;
  const PoseEstimate published = o.pose.estimate;
  const std::array<double, 3> std_dev = o.pose.std_dev;
  const double along = o.pose.along_std_m;
  const double cross = o.pose.cross_std_m;
  run_scan(pending_odom_, *pending_scan_, &early_);
  ++o.totals.early_poses_total;
  // The paper order would have published something else (AMCL's update moved
  // its estimate out of the reseed gate, or reported kLost): publish that
  // from the next scan on, in the paper order.
  early_blocked_ = !identical(o.pose.estimate.map_T_base, published.map_T_base) || o.pose.estimate.state != published.state;
  if (early_blocked_) ++o.totals.late_corrections_total;
  // Same pose: the paper order's covariance (it saw AMCL's update) is kept,
  // so the output equals the paper order's; else the early pose stays whole.
  if (early_blocked_) {
    o.pose.estimate = published;
    o.pose.std_dev = std_dev;
    o.pose.along_std_m = along;
    o.pose.cross_std_m = cross;
  }
  pending_scan_ = nullptr;
}

const LocalizerOutput& Localizer::run_scan(const OdometrySample& odom, const LaserScan& scan,
                                           const EarlyRegistration* early) noexcept {
  if (search_->active() && !search_->lost_mode()) return process_search(odom, scan);
  LocalizerOutput& o = out_;
  o.diag.search_active = o.diag.search_decided = false;
  o.diag.candidate_count = 0;
  const bool updated = amcl_.update(odom, scan);
  ++o.totals.scans;
  if (updated) ++o.totals.filter_updates;
  o.diag.filter_updated = updated;
  clear_scan_fields(o);

  PoseEstimate pub = amcl_.estimate().to_pose_estimate();
  pub.stamp_ns = scan.stamp_ns;
  if (ndt_enabled_ && amcl_.initialized()) track(odom, scan, early, updated, pub);
  set_published(pub, odom);
  copy_amcl_fields(o, amcl_.estimate());
  if (o.diag.ndt_ran) {
    const bool miss = !o.diag.ndt_accepted && o.diag.ndt_inlier_fraction < params_.lost_max_inlier_fraction;
    ndt_misses_in_row_ = miss ? ndt_misses_in_row_ + 1 : 0;
  }
  advance_odometry(odom);
  watch_belief(odom, scan, updated);
  return o;
}

Localizer::Guess Localizer::choose_guess(const amcl::AmclEstimate& e, const OdometrySample& odom) noexcept {
  if (!guess_tracking_) tracker_.drop();
  if (!tracker_.tracking()) return {e.map_T_base, true};
  const Pose2 tracked = tracked_at(odom);
  double gate_m = 0.0;
  double gate_rad = 0.0;
  reseed_gate(e.std_dev, gate_m, gate_rad);
  const bool far = std::hypot(tracked.x - e.map_T_base.x, tracked.y - e.map_T_base.y) > gate_m ||
                   std::abs(angle_diff(tracked.yaw, e.map_T_base.yaw)) > gate_rad;
  if (!far) return {tracked, false};
  ++out_.totals.reseeds_total;
  return {e.map_T_base, true};
}

ndt::NdtResult Localizer::register_guess(const Guess& g, const LaserScan& scan,
                                         const EarlyRegistration* early) noexcept {
  if (early != nullptr && !g.reseed && identical(g.pose, early->guess)) {
    return early->result;  // registered before the filter update: same scan, same guess
  }
  matcher_->set_scan(scan, laser_.base_T_laser_pose());
  // Always coarse to fine: at 5 Hz with poor odometry (MIT CSAIL) even a
  // tracked guess can be beyond the finest level's capture range.
  return matcher_->align(g.pose);
}

void Localizer::track(const OdometrySample& odom, const LaserScan& scan, const EarlyRegistration* early,
                      bool updated, PoseEstimate& pub) noexcept {
  LocalizerOutput& o = out_;
  const amcl::AmclEstimate& e = amcl_.estimate();
  const Guess g = choose_guess(e, odom);
  o.diag.ndt_reseeded = g.reseed;
  pub.map_T_base = g.pose;
  const bool ndt_due = updated || params_.ndt_every_scan;
  o.diag.ndt_skipped = ndt_due && budget_.skip_ndt;
  if (ndt_due && !budget_.skip_ndt) {
    const ndt::NdtResult r = register_guess(g, scan, early);
    const bool accepted = accept_registration(r, g.pose, g.reseed, odom);
    copy_registration(r, g.pose, accepted);
    if (accepted) {
      ++o.totals.ndt_accepted_total;
      pub.map_T_base = r.map_T_base;
      pub.cov = r.cov;
      tracker_.lock(r.map_T_base, odom.odom_T_base);
      if (updated && probe_ != nullptr) probe_map_surface(r.map_T_base, scan);
      if (updated && fusion_ != Fusion::kNone) feed_back(r.map_T_base, r);
      return;
    }
    ++o.totals.ndt_rejected_total;
    bridge_or_drop(g, e.map_T_base, odom, pub);
  } else if (o.diag.ndt_skipped) {
    bridge_or_drop(g, e.map_T_base, odom, pub);  // a skipped registration bridges like a rejected one
  } else if (tracker_.tracking() && !g.reseed) {
    tracker_.coast(g.pose, odom.odom_T_base);
  } else {
    pub.map_T_base = e.map_T_base;  // degraded to AMCL; tracking restarts from it
    tracker_.drop();
  }
}

void Localizer::probe_map_surface(const Pose2& map_T_base, const LaserScan& scan) noexcept {
  probe_->add_scan(scan, map_T_base * laser_.base_T_laser_pose());
  if (++probe_scans_ < kProbeScans) return;
  // Half way between the edge reading (0) and the centre reading (half a cell).
  if (probe_->mean_offset_m() > 0.25 * probe_->resolution_m()) {
    matcher_->set_map(*surface_map_);
    surface_convention_ = true;
  } else {
    surface_map_.reset();
  }
  probe_.reset();  // decided once; no more casting
}

void Localizer::bridge_or_drop(const Guess& g, const Pose2& amcl_map_T_base, const OdometrySample& odom,
                               PoseEstimate& pub) noexcept {
  if (tracker_.can_bridge(g.reseed, params_.max_tracking_rejections)) {
    ++out_.totals.bridged_total;
    tracker_.bridge(g.pose, odom.odom_T_base);  // AMCL untouched
  } else {
    pub.map_T_base = amcl_map_T_base;  // AMCL untouched; tracking restarts from it
    tracker_.drop();
  }
}

void Localizer::advance_odometry(const OdometrySample& odom) noexcept {
  if (have_last_odom_) {
    const Pose2 d = last_odom_.between(odom.odom_T_base);
    travelled_m_ += std::hypot(d.x, d.y);
  }
  last_odom_ = odom.odom_T_base;
  have_last_odom_ = true;
}

// Lost belief: NDT registrations rejected with few inliers for lost_ndt_scans
// in a row, or AMCL's likelihood-drop detector (kLost). AMCL's kLost alone is
// trusted again lost_cooldown_m after a search found the belief right (the
// search runs beside the tracker, so a false alarm costs only CPU).
void Localizer::watch_belief(const OdometrySample& odom, const LaserScan& scan, bool updated) noexcept {
  LocalizerOutput& o = out_;
  const bool amcl_lost = updated && amcl_.estimate().state == LocalizationState::kLost &&
                         travelled_m_ - false_alarm_at_m_ >= params_.lost_cooldown_m;
  bool lost = amcl_lost;
  if (ndt_enabled_) {
    const std::int64_t n = params_.lost_ndt_scans;
    lost = amcl_lost || (n > 0 && ndt_misses_in_row_ >= n);
  }
  if (search_->active()) {
    check_lost_belief(odom, scan, updated);
  } else if (lost) {
    ndt_misses_in_row_ = 0;
    o.pose.estimate.state = LocalizationState::kLost;
    ++o.totals.lost_total;
    if (params_.search.on_lost == OnLost::kSearch) {
      ++o.totals.searches_started;
      search_->start_lost(o.pose.estimate.map_T_base);
    }
  }
}

// A lost-belief search runs beside the tracker: AMCL+NDT keep tracking and
// publishing, the search's challengers compete with the published pose (the
// incumbent). A challenger that wins re-initialises AMCL there (kidnapping);
// if the incumbent wins, or the tracker explains the scans again while the
// incumbent is the best hypothesis, the search ends (false alarm).
void Localizer::check_lost_belief(const OdometrySample& odom, const LaserScan& scan, bool updated) noexcept {
  LocalizerOutput& o = out_;
  search_->set_incumbent(o.pose.estimate.map_T_base);
  const SearchStatus& st = search_->update(odom, scan);
  copy_search_fields(o, st);
  const bool recovered = st.incumbent_best && st.updates >= params_.search.min_updates && updated &&
                         amcl_.estimate().state == LocalizationState::kTracking && (!ndt_enabled_ || o.diag.ndt_accepted);
  if (st.decided && !st.decided_incumbent) {
    start_tracking_at(st.decision, o.pose.estimate.stamp_ns);
  } else if (st.decided || recovered) {
    search_->cancel();
    false_alarm_at_m_ = travelled_m_;
  } else {
    o.pose.estimate.state = st.state == LocalizationState::kAmbiguous ? LocalizationState::kAmbiguous
                                                                 : LocalizationState::kLost;
  }
}

void Localizer::feed_back(const Pose2& refined, const ndt::NdtResult& r) noexcept {
  const amcl::AmclEstimate& e = amcl_.estimate();
  const Pose2 est = e.map_T_base;
  if (fusion_ == Fusion::kInject) {
    Cov3 cov = r.cov;
    for (double& c : cov) c *= params_.inject_cov_scale;
    const double fm = params_.min_std_m * params_.min_std_m;
    const double fr = params_.min_std_rad * params_.min_std_rad;
    cov[0] = std::max(cov[0], fm);
    cov[4] = std::max(cov[4], fm);
    cov[8] = std::max(cov[8], fr);
    amcl_.inject_gaussian(refined, cov, params_.inject_fraction);
    out_.diag.feedback_applied = true;
    return;
  }
  Pose2 target = refined;
  if (fusion_ == Fusion::kObservable) {
    // Project the correction (scaled coordinates x, y, L*yaw) onto the
    // well-observed eigen-directions of the NDT information matrix.
    const double l = r.scale_length_m;
    std::array<double, 3> d{refined.x - est.x, refined.y - est.y, l * angle_diff(refined.yaw, est.yaw)};
    for (int i = 0; i < 3; ++i) {
      if ((r.weak_mask & (1U << i)) == 0U) continue;
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += r.eigenvectors[static_cast<std::size_t>(k * 3 + i)] * d[static_cast<std::size_t>(k)];
      for (int k = 0; k < 3; ++k) d[static_cast<std::size_t>(k)] -= dot * r.eigenvectors[static_cast<std::size_t>(k * 3 + i)];
    }
    target = {est.x + d[0], est.y + d[1], normalize_angle(est.yaw + d[2] / l)};
  }
  const Pose2 shift = target * est.inverse();
  const double radius = std::max(params_.cluster_min_radius_m,
                                 params_.cluster_sigmas * std::max(e.std_dev[0], e.std_dev[1]));
  const double yaw_gate = std::max(params_.max_correction_rad, params_.cluster_sigmas * e.std_dev[2]);
  std::int32_t moved = 0;
  for (amcl::Particle& p : amcl_.particles()) {
    if (std::hypot(p.pose.x - est.x, p.pose.y - est.y) > radius ||
        std::abs(angle_diff(p.pose.yaw, est.yaw)) > yaw_gate) {
      continue;  // another hypothesis: left alone so AMCL can still recover
    }
    p.pose = shift * p.pose;
    ++moved;
  }
  if (moved > 0) amcl_.recompute_estimate();
  out_.diag.shifted_particles = moved;
  out_.diag.feedback_applied = moved > 0;
}

}  // namespace agriloc::localizer
