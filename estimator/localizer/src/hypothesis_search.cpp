#include "agriloc/localizer/hypothesis_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace agriloc::localizer {
namespace {

constexpr double kMergeM = 0.5;     // hypotheses closer than this (and kMergeRad) are one
constexpr double kMergeRad = 0.2;
constexpr int kLikelihoodBeams = 120;  // beams of a scan scored per hypothesis
constexpr double kMinInliers = 0.3;    // a rejected NDT result still refines a hypothesis above this

double total(double evidence, double prior) { return evidence + prior; }

/// Two poses within scale x (kMergeM, kMergeRad) of each other count as one.
bool same_pose(const Pose2& a, const Pose2& b, double scale) noexcept {
  return std::hypot(a.x - b.x, a.y - b.y) < kMergeM * scale && std::abs(angle_diff(a.yaw, b.yaw)) < kMergeRad * scale;
}

}  // namespace

HypothesisSearch::HypothesisSearch(const OccupancyGrid& map, const SearchParams& p,
                                   const amcl::LikelihoodField& field, ndt::NdtMatcher* ndt,
                                   const LaserParams& laser, double update_min_d, double update_min_a)
    : HypothesisSearch(std::make_unique<global::GlobalMatcher>(map, p.matcher), map, p, field, ndt, laser,
                       update_min_d, update_min_a) {}

HypothesisSearch::HypothesisSearch(std::unique_ptr<global::GlobalMatcher> matcher, const OccupancyGrid& map,
                                   const SearchParams& p, const amcl::LikelihoodField& field, ndt::NdtMatcher* ndt,
                                   const LaserParams& laser, double update_min_d, double update_min_a)
    : p_(p), field_(field), ndt_(ndt), laser_(laser), update_min_d_(update_min_d), update_min_a_(update_min_a),
      map_origin_(map.origin()), map_res_(map.resolution()), matcher_(std::move(matcher)),
      max_n_(static_cast<int>(std::clamp<std::int64_t>(p.max_hypotheses, 1, kMaxHypotheses))) {
  if (!matcher_) throw std::invalid_argument("localizer.search: no global matcher");
}

HypothesisSearch::~HypothesisSearch() = default;

std::size_t HypothesisSearch::memory_bytes() const noexcept { return matcher_->memory_bytes() + sizeof(*this); }

void HypothesisSearch::start_global() noexcept {
  pending_ = Pending::kGlobal;
  status_ = SearchStatus{};
  status_.active = true;
}

void HypothesisSearch::start_gaussian(const Pose2& mean, const Cov3& cov) noexcept {
  pending_ = Pending::kGaussian;
  prior_mean_ = mean;
  // Inverse of the (regularised) covariance by cofactors.
  Cov3 c = cov;
  for (int i = 0; i < 3; ++i) c[static_cast<std::size_t>(i * 4)] = std::max(c[static_cast<std::size_t>(i * 4)], 1e-6);
  const double a = c[0], b = c[1], cc = c[2], d = c[3], e = c[4], f = c[5], g = c[6], h = c[7], k = c[8];
  const double A = e * k - f * h, B = -(d * k - f * g), C = d * h - e * g;
  const double det = a * A + b * B + cc * C;
  if (!(std::abs(det) > 1e-18) || !std::isfinite(det)) {
    prior_info_ = {1.0 / c[0], 0, 0, 0, 1.0 / c[4], 0, 0, 0, 1.0 / c[8]};
  } else {
    prior_info_ = {A / det, -(b * k - cc * h) / det, (b * f - cc * e) / det,
                   B / det, (a * k - cc * g) / det, -(a * f - cc * d) / det,
                   C / det, -(a * h - b * g) / det, (a * e - b * d) / det};
  }
  prior_half_xy_m_ = p_.window_sigmas * std::sqrt(std::max(c[0], c[4]));
  prior_half_yaw_rad_ = std::min(std::numbers::pi, p_.window_sigmas * std::sqrt(c[8]));
  status_ = SearchStatus{};
  status_.active = true;
}

void HypothesisSearch::start_lost(const Pose2& current) noexcept {
  pending_ = Pending::kLost;
  incumbent_pose_ = current;
  status_ = SearchStatus{};
  status_.active = true;
}

double HypothesisSearch::log_prior(const Pose2& q) const noexcept {
  if (mode_ != Pending::kGaussian) return 0.0;
  const std::array<double, 3> d{q.x - prior_mean_.x, q.y - prior_mean_.y, angle_diff(q.yaw, prior_mean_.yaw)};
  double m = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) m += d[i] * prior_info_[i * 3 + j] * d[j];
  }
  return -0.5 * m;
}

void HypothesisSearch::set_beams(const LaserScan& scan) noexcept {
  beams_ = 0;
  const int n = std::clamp(scan.count, 0, kMaxBeams);
  const int stride = std::max(1, n / kLikelihoodBeams);
  const double rmax = field_.params().range_max_m;
  const Pose2 base_T_laser = laser_.base_T_laser_pose();
  for (int i = 0; i < n; i += stride) {
    const float r = scan.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r) || r < scan.range_min_m || r >= rmax || r >= scan.range_max_m) continue;
    const double a = scan.angle(i);
    const Point2 pb = base_T_laser * Point2{r * std::cos(a), r * std::sin(a)};
    bx_[static_cast<std::size_t>(beams_)] = static_cast<float>(pb.x);
    by_[static_cast<std::size_t>(beams_)] = static_cast<float>(pb.y);
    ++beams_;
  }
}

double HypothesisSearch::mean_log_likelihood(const Pose2& map_T_base) const noexcept {
  if (beams_ == 0) return static_cast<double>(field_.saturated_log_likelihood());
  const Pose2 g = map_origin_.inverse() * map_T_base;
  const double c = std::cos(g.yaw);
  const double s = std::sin(g.yaw);
  const double inv = 1.0 / map_res_;
  double sum = 0.0;
  for (int i = 0; i < beams_; ++i) {
    const double x = bx_[static_cast<std::size_t>(i)];
    const double y = by_[static_cast<std::size_t>(i)];
    const int col = static_cast<int>(std::floor((g.x + c * x - s * y) * inv));
    const int row = static_cast<int>(std::floor((g.y + s * x + c * y) * inv));
    sum += static_cast<double>(field_.log_likelihood(col, row));
  }
  return sum / beams_;
}

void HypothesisSearch::refine_and_score(Hypothesis& h, double moved_m, double turned_rad) noexcept {
  // Registration gates: odometry between updates is good to a fraction of the motion.
  const double gate_m = 0.3 + 0.5 * moved_m;
  const double gate_rad = 0.1 + 0.5 * turned_rad + 0.05 * moved_m;
  bool refined = false;
  if (ndt_ != nullptr) {
    // The fitness threshold is for publishing; a hypothesis only needs a
    // plausible, bounded correction (heavy clutter raises the fitness).
    const ndt::NdtResult r = ndt_->align(h.pose);
    const Pose2 corr = h.pose.between(r.map_T_base);
    if (r.ran && (r.accepted || r.inlier_fraction >= kMinInliers) && std::hypot(corr.x, corr.y) <= gate_m &&
        std::abs(corr.yaw) <= gate_rad) {
      h.pose = r.map_T_base;
      refined = true;
    }
  }
  // Mode "amcl": a small window search instead (not while a global search
  // runs on the matcher: it would abandon it; odometry only meanwhile).
  if (!refined && ndt_ == nullptr && !matcher_->searching()) {
    const global::SearchResult& r = matcher_->search_window(h.pose, std::min(gate_m, 0.5), std::min(gate_rad, 0.2));
    if (r.count > 0) h.pose = r.candidates[0].map_T_base;
  }
  h.score = matcher_->score(h.pose);
}

void HypothesisSearch::add_candidates(const global::SearchResult& r, double total_evidence) noexcept {
  for (int i = 0; i < r.count; ++i) {
    const Pose2& q = r.candidates[static_cast<std::size_t>(i)].map_T_base;
    if (nearest_hypothesis(q, 2.0) >= 0) continue;
    if (n_ >= max_n_) break;  // candidates come best first
    Hypothesis h;
    h.pose = q;
    h.prior = log_prior(q);
    h.evidence = std::isfinite(total_evidence) ? total_evidence - h.prior : 0.0;
    hyp_[static_cast<std::size_t>(n_++)] = h;
  }
}

int HypothesisSearch::nearest_hypothesis(const Pose2& q, double scale) const noexcept {
  for (int j = 0; j < n_; ++j) {
    if (same_pose(q, hyp_[static_cast<std::size_t>(j)].pose, scale)) return j;
  }
  return -1;
}

bool HypothesisSearch::conclusive(const global::SearchResult& r) const noexcept {
  // The search of the current scan agrees with the tracked belief: the best
  // hypothesis explains this scan nearly as well as the search's best
  // candidate, and every candidate nearly as good is tracked (on an aliased
  // grid an alias that was never tracked could be the truth, so a lead over
  // the tracked ones alone proves nothing).
  if (!r.complete || r.count == 0 || n_ == 0) return false;
  const double bar = p_.conclusive_ratio * r.candidates[0].score;
  if (hyp_[0].score < bar) return false;
  if (r.saturated && r.candidates[static_cast<std::size_t>(r.count - 1)].score >= bar) return false;
  for (int i = 0; i < r.count; ++i) {
    const global::Candidate& c = r.candidates[static_cast<std::size_t>(i)];
    if (c.score >= bar && nearest_hypothesis(c.map_T_base, 2.0) < 0 && !refuted(c.map_T_base)) return false;
  }
  return true;
}

void HypothesisSearch::remember_refuted(const Pose2& q) noexcept {
  refuted_[static_cast<std::size_t>(refuted_head_)] = q;
  refuted_head_ = (refuted_head_ + 1) % kMaxRefuted;
  n_refuted_ = std::min(n_refuted_ + 1, kMaxRefuted);
}

bool HypothesisSearch::refuted(const Pose2& q) const noexcept {
  for (int k = 0; k < n_refuted_; ++k) {
    if (same_pose(q, refuted_[static_cast<std::size_t>(k)], 2.0)) return true;
  }
  return false;
}

void HypothesisSearch::seed(const OdometrySample& odom, const LaserScan& scan) noexcept {
  mode_ = pending_;
  pending_ = Pending::kNone;
  shown_ = incumbent_pose_;
  shown_valid_ = mode_ == Pending::kLost;
  n_ = 0;
  n_refuted_ = 0;
  refuted_head_ = 0;
  odom_ref_ = odom.odom_T_base;
  since_search_m_ = 0.0;
  complete_ = false;
  seeding_ = true;
  search_ready_ = false;
  matcher_->set_scan(scan, laser_.base_T_laser_pose());
  set_beams(scan);
  if (ndt_ != nullptr) ndt_->set_scan(scan, laser_.base_T_laser_pose());
  if (mode_ == Pending::kLost) {
    Hypothesis h;
    h.pose = incumbent_pose_;
    h.prior = p_.lost_prior_nats;
    h.incumbent = true;
    h.score = matcher_->score(h.pose);
    h.evidence = p_.effective_beams * mean_log_likelihood(h.pose);
    hyp_[0] = h;
    n_ = 1;
  }
  begin_search(odom);
  if (search_ready_) integrate_search();
}

void HypothesisSearch::begin_search(const OdometrySample& odom) noexcept {
  if (mode_ == Pending::kGaussian) {
    matcher_->begin_window(prior_mean_, prior_half_xy_m_, prior_half_yaw_rad_);
  } else {
    matcher_->begin_global();
  }
  search_odom_ = odom.odom_T_base;
  since_search_m_ = 0.0;
  ++status_.searches;
  step_search();
}

void HypothesisSearch::step_search() noexcept {
  if (!matcher_->searching()) return;
  const std::int64_t budget = p_.step_nodes > 0 ? p_.step_nodes : std::numeric_limits<std::int64_t>::max() / 4;
  if (matcher_->step(budget)) search_ready_ = true;
}

void HypothesisSearch::integrate_search() noexcept {
  // Candidates refer to the odometry of the scan the search ran on: move them
  // to odom_ref_ (the current scan, which the matcher, NDT and beams hold).
  global::SearchResult r = matcher_->result();
  search_ready_ = false;
  const Pose2 since = search_odom_.between(odom_ref_);
  for (int i = 0; i < r.count; ++i) {
    global::Candidate& c = r.candidates[static_cast<std::size_t>(i)];
    c.map_T_base = c.map_T_base * since;
    c.map_T_base.yaw = normalize_angle(c.map_T_base.yaw);
  }
  const int before = n_;
  if (seeding_) {
    seeding_ = false;
    add_candidates(r, std::numeric_limits<double>::quiet_NaN());
    for (int i = before; i < n_; ++i) {
      Hypothesis& h = hyp_[static_cast<std::size_t>(i)];
      refine_and_score(h, 0.0, 0.0);
      h.prior = log_prior(h.pose);
      h.evidence = p_.effective_beams * mean_log_likelihood(h.pose);
    }
    prune_and_merge();
    complete_ = conclusive(r);
    return;
  }
  complete_ = conclusive(r);
  const double best = n_ > 0 ? total(hyp_[0].evidence, hyp_[0].prior) - p_.evidence_penalty_nats
                             : std::numeric_limits<double>::quiet_NaN();
  add_candidates(r, best);
  for (int i = before; i < n_; ++i) {
    Hypothesis& h = hyp_[static_cast<std::size_t>(i)];
    refine_and_score(h, 0.0, 0.0);
    if (before == 0) h.evidence = p_.effective_beams * mean_log_likelihood(h.pose);
  }
  prune_and_merge();
}

void HypothesisSearch::prune_and_merge() noexcept {
  // Sort by total evidence, best first (insertion sort: n <= 16).
  for (int i = 1; i < n_; ++i) {
    const Hypothesis v = hyp_[static_cast<std::size_t>(i)];
    int j = i;
    for (; j > 0 && total(hyp_[static_cast<std::size_t>(j - 1)].evidence, hyp_[static_cast<std::size_t>(j - 1)].prior) <
                        total(v.evidence, v.prior);
         --j) {
      hyp_[static_cast<std::size_t>(j)] = hyp_[static_cast<std::size_t>(j - 1)];
    }
    hyp_[static_cast<std::size_t>(j)] = v;
  }
  if (n_ == 0) return;
  const double best = total(hyp_[0].evidence, hyp_[0].prior);
  int m = 0;
  for (int i = 0; i < n_; ++i) {
    const Hypothesis& h = hyp_[static_cast<std::size_t>(i)];
    if (total(h.evidence, h.prior) < best - p_.drop_nats) {  // sorted: the rest are dropped too
      for (int k = i; k < n_; ++k) remember_refuted(hyp_[static_cast<std::size_t>(k)].pose);
      break;
    }
    int dup = -1;
    for (int j = 0; j < m && dup < 0; ++j) {
      if (same_pose(h.pose, hyp_[static_cast<std::size_t>(j)].pose, 1.0)) dup = j;
    }
    if (dup < 0) {
      hyp_[static_cast<std::size_t>(m++)] = h;
    } else if (h.incumbent) {
      hyp_[static_cast<std::size_t>(dup)].incumbent = true;  // the survivor follows the caller from now on
    }
  }
  n_ = m;
}

void HypothesisSearch::report(const Pose2& since) noexcept {
  SearchStatus& s = status_;
  s.count = n_;
  if (n_ == 0) {
    s.state = LocalizationState::kGlobal;
    s.cov = {1e4, 0, 0, 0, 1e4, 0, 0, 0, std::numbers::pi * std::numbers::pi};
    s.lead_nats = 0.0;
    return;
  }
  const double t0 = total(hyp_[0].evidence, hyp_[0].prior);
  double wsum = 0.0;
  std::array<double, kMaxHypotheses> w{};
  for (int i = 0; i < n_; ++i) {
    const Hypothesis& h = hyp_[static_cast<std::size_t>(i)];
    w[static_cast<std::size_t>(i)] = std::exp(std::max(-700.0, total(h.evidence, h.prior) - t0));
    wsum += w[static_cast<std::size_t>(i)];
  }
  // Hysteresis: keep showing the hypothesis shown before unless the best
  // leads it by decide_nats (weak scans must not make the output jump).
  int pick = 0;
  if (shown_valid_) {
    const int j = nearest_hypothesis(shown_, 2.0);
    if (j > 0 && t0 - total(hyp_[static_cast<std::size_t>(j)].evidence, hyp_[static_cast<std::size_t>(j)].prior) < p_.decide_nats) {
      pick = j;
    }
  }
  shown_ = hyp_[static_cast<std::size_t>(pick)].pose;
  shown_valid_ = true;
  s.best = shown_ * since;
  s.best_score = hyp_[0].score;
  s.incumbent_best = hyp_[0].incumbent;
  s.lead_nats = n_ > 1 ? t0 - total(hyp_[1].evidence, hyp_[1].prior) : std::numeric_limits<double>::infinity();
  Cov3 cov{};
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Pose2 q = hyp_[k].pose * since;
    const double wi = w[k] / wsum;
    s.candidates[k] = {q, wi};
    const std::array<double, 3> d{q.x - s.best.x, q.y - s.best.y, angle_diff(q.yaw, s.best.yaw)};
    for (std::size_t a = 0; a < 3; ++a) {
      for (std::size_t b = 0; b < 3; ++b) cov[a * 3 + b] += wi * d[a] * d[b];
    }
  }
  const double fm = p_.decision_std_m * p_.decision_std_m;
  const double fr = p_.decision_std_rad * p_.decision_std_rad;
  cov[0] += fm;
  cov[4] += fm;
  cov[8] += fr;
  s.cov = cov;
  s.state = n_ > 1 && w[1] / wsum >= p_.ambiguous_weight ? LocalizationState::kAmbiguous : LocalizationState::kGlobal;
}

const SearchStatus& HypothesisSearch::update(const OdometrySample& odom, const LaserScan& scan) noexcept {
  status_.decided = false;
  if (pending_ != Pending::kNone) {
    seed(odom, scan);
    report(Pose2{});
    return status_;
  }
  if (!status_.active) return status_;
  step_search();  // a running search advances on every scan, step_nodes at a time
  const Pose2 motion = odom_ref_.between(odom.odom_T_base);
  const double moved = std::hypot(motion.x, motion.y);
  const double turned = std::abs(motion.yaw);
  if (!(moved >= update_min_d_ || turned >= update_min_a_)) {
    report(motion);
    return status_;
  }
  matcher_->set_scan(scan, laser_.base_T_laser_pose());
  set_beams(scan);
  if (ndt_ != nullptr) ndt_->set_scan(scan, laser_.base_T_laser_pose());
  for (int i = 0; i < n_; ++i) {
    Hypothesis& h = hyp_[static_cast<std::size_t>(i)];
    if (h.incumbent) {
      h.pose = incumbent_pose_;  // tracked by the caller
      h.score = matcher_->score(h.pose);
    } else {
      h.pose = h.pose * motion;
      refine_and_score(h, moved, turned);
    }
    h.evidence = p_.evidence_decay * h.evidence + p_.effective_beams * mean_log_likelihood(h.pose);
  }
  if (mode_ == Pending::kGaussian) prior_mean_ = prior_mean_ * motion;
  shown_ = shown_ * motion;
  for (int k = 0; k < n_refuted_; ++k) refuted_[static_cast<std::size_t>(k)] = refuted_[static_cast<std::size_t>(k)] * motion;
  odom_ref_ = odom.odom_T_base;
  status_.travelled_m += moved;
  since_search_m_ += moved;
  ++status_.updates;
  prune_and_merge();
  if (search_ready_) integrate_search();
  report(Pose2{});
  const bool lead_ok = n_ > 0 && status_.updates >= p_.min_updates && status_.lead_nats >= p_.decide_nats;
  const bool periodic = p_.research_every_m > 0.0 && since_search_m_ >= p_.research_every_m;
  const bool confirm = lead_ok && !complete_ && since_search_m_ >= p_.confirm_every_m;
  if (!matcher_->searching() && !search_ready_ && !seeding_ && (periodic || confirm || n_ == 0)) {
    begin_search(odom);
    if (search_ready_) integrate_search();
  }
  report(Pose2{});
  status_.conclusive = complete_;
  if (n_ > 0 && complete_ && status_.updates >= p_.min_updates && status_.lead_nats >= p_.decide_nats &&
      hyp_[0].score >= p_.min_decide_score) {
    status_.decided = true;
    status_.decided_incumbent = hyp_[0].incumbent;
    status_.active = false;
    status_.decision.stamp_ns = scan.stamp_ns;
    status_.decision.map_T_base = hyp_[0].pose;
    const double sm = p_.decision_std_m * p_.decision_std_m;
    const double sr = p_.decision_std_rad * p_.decision_std_rad;
    status_.decision.cov = {sm, 0, 0, 0, sm, 0, 0, 0, sr};
    status_.decision.state = LocalizationState::kTracking;
  }
  return status_;
}

}  // namespace agriloc::localizer
