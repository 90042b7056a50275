#pragma once
// Multi-hypothesis search: global localisation, kidnap recovery and wide
// initial poses, with an explicit "ambiguous" answer.
//
// A particle filter started uniformly over a 126 x 100 m plantation needs
// millions of particles to have one near the truth, and when the layout is
// aliased resampling noise alone makes it collapse onto one of several equally
// good poses and report it as confident. Instead:
//
//   start    the branch-and-bound global search (global::GlobalMatcher) over
//            the whole map (global localisation, a lost belief) or the
//            window_sigmas window of a wide initial Gaussian returns up to
//            max_hypotheses distinct candidate poses (a lost belief also keeps
//            its current pose as one: a false alarm then simply wins);
//   track    each hypothesis is moved by odometry and, on every update_min_d /
//            update_min_a of motion, re-registered to the scan (NDT, or a small
//            window search in mode "amcl") and scored with the AMCL
//            likelihood field: its evidence is a decaying sum of the tempered
//            scan log-likelihood (effective_beams; decay evidence_decay per
//            update, so equally good aliases cannot drift apart without bound)
//            plus, for a Gaussian start, the log prior;
//   prune    hypotheses drop_nats behind the best are removed; duplicates that
//            converge onto one pose are merged; every research_every_m of travel
//            the search runs again and new candidates join (evidence_penalty
//            behind the best, so they must earn their place);
//   decide   once the best hypothesis leads every other by decide_nats after at
//            least min_updates updates, explains the scan (matcher score >=
//            min_decide_score), and the latest search was conclusive: the best
//            hypothesis scores at least conclusive_ratio of the search's best
//            candidate, and every candidate scoring that much is tracked or
//            was tracked and dropped (refuted). On an aliased grid an alias
//            that was never tracked could be the truth, so a lead over the
//            tracked ones alone proves nothing. A confirming search runs at
//            most every confirm_every_m once the lead is there. Then the
//            caller starts tracking at the best. Until then the state is
//            kAmbiguous when another hypothesis holds at least
//            ambiguous_weight of the softmax weight, else kGlobal, and the
//            candidates are reported.
//
// Contract: the constructor allocates; start_*() and update() are noexcept and
// allocation-free. A search is incremental: it advances step_nodes matcher
// nodes per scan (a whole-map search on the paper map is ~1.1 M nodes, 0.2 s
// in one piece), so no scan pays for more than one step; its candidates join
// at the next hypothesis update, moved by the odometry since its scan.
// Deterministic. Not thread-safe.

#include <array>
#include <cstdint>
#include <memory>

#include "agriloc/amcl/likelihood_field.hpp"
#include "agriloc/core/laser_params.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/global/global_matcher.hpp"
#include "agriloc/localizer/localizer_params.hpp"
#include "agriloc/ndt/ndt_matcher.hpp"

namespace agriloc::localizer {

/// Most hypotheses tracked (SearchParams::max_hypotheses is clamped to it).
inline constexpr int kMaxHypotheses = 16;

/// One reported candidate pose with its normalised weight (softmax of evidence).
struct PoseCandidate {
  Pose2 map_T_base{};
  double weight{0.0};
  [[nodiscard]] bool operator==(const PoseCandidate&) const noexcept = default;
};

struct SearchStatus {
  bool active{false};      ///< a search is running (no decision yet)
  bool decided{false};     ///< this update decided: decision is the pose to track
  PoseEstimate decision{}; ///< pose and covariance to start tracking from
  LocalizationState state{LocalizationState::kGlobal};
  int count{0};            ///< hypotheses alive
  std::array<PoseCandidate, kMaxHypotheses> candidates{};  ///< best first
  Pose2 best{};            ///< the hypothesis shown (odometry-propagated): the best, or the one
                           ///< shown before while the best leads it by less than decide_nats
  Cov3 cov{};              ///< mixture covariance of the weighted hypotheses
  double lead_nats{0.0};   ///< best evidence minus the runner-up's
  double best_score{0.0};  ///< matcher score of the best at its last update
  bool conclusive{false};  ///< the latest search agreed with the best hypothesis
  bool incumbent_best{false};     ///< lost search: the caller's belief is the best hypothesis
  bool decided_incumbent{false};  ///< lost search decided for the caller's belief (false alarm)
  double travelled_m{0.0}; ///< odometry distance since the search started
  std::int64_t searches{0};  ///< matcher searches run since start
  std::int64_t updates{0};   ///< hypothesis updates since start
};

class HypothesisSearch {
 public:
  /// `ndt` may be null (mode "amcl": refinement by a small window search).
  /// `field` is AMCL's likelihood field of the same map. Throws
  /// std::invalid_argument on a bad configuration.
  HypothesisSearch(const OccupancyGrid& map, const SearchParams& p, const amcl::LikelihoodField& field,
                   ndt::NdtMatcher* ndt, const LaserParams& laser, double update_min_d, double update_min_a);
  /// The same with a matcher built beforehand from `map` and p.matcher (the
  /// Localizer builds it first, so its start-up temporaries are freed before
  /// the large AMCL/NDT tables are allocated: lower peak memory).
  HypothesisSearch(std::unique_ptr<global::GlobalMatcher> matcher, const OccupancyGrid& map, const SearchParams& p,
                   const amcl::LikelihoodField& field, ndt::NdtMatcher* ndt, const LaserParams& laser,
                   double update_min_d, double update_min_a);
  ~HypothesisSearch();
  HypothesisSearch(const HypothesisSearch&) = delete;
  HypothesisSearch& operator=(const HypothesisSearch&) = delete;

  /// Search the whole map on the next update().
  void start_global() noexcept;
  /// Search the window_sigmas window of N(mean, cov) on the next update(),
  /// with the Gaussian as the prior of every hypothesis.
  void start_gaussian(const Pose2& mean, const Cov3& cov) noexcept;
  /// Search the whole map, keeping the caller's own belief (first `current`,
  /// then whatever set_incumbent() gives before each update()) as one
  /// hypothesis, the incumbent, with the lost_prior_nats bonus: a lost-belief
  /// check in which the tracker keeps running (challenger search).
  void start_lost(const Pose2& current) noexcept;
  /// The incumbent's pose for the next update() (lost searches only), at the
  /// odometry of that update.
  void set_incumbent(const Pose2& map_T_base) noexcept { incumbent_pose_ = map_T_base; }
  [[nodiscard]] bool lost_mode() const noexcept {
    return pending_ == Pending::kLost || (pending_ == Pending::kNone && mode_ == Pending::kLost);
  }
  void cancel() noexcept { status_.active = false; pending_ = Pending::kNone; }

  /// One scan while active. Returns the status (decided: start tracking at
  /// status().decision and stop calling).
  const SearchStatus& update(const OdometrySample& odom, const LaserScan& scan) noexcept;
  [[nodiscard]] const SearchStatus& status() const noexcept { return status_; }
  [[nodiscard]] bool active() const noexcept { return status_.active; }
  [[nodiscard]] const global::GlobalMatcher& matcher() const noexcept { return *matcher_; }
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

 private:
  enum class Pending : std::uint8_t { kNone, kGlobal, kGaussian, kLost };
  struct Hypothesis {
    Pose2 pose{};          ///< map_T_base at odom_ref_
    double evidence{0.0};  ///< decaying tempered log-likelihood sum [nats]
    double score{0.0};     ///< matcher score at the last update
    double prior{0.0};     ///< log prior (Gaussian start) [nats]
    bool incumbent{false}; ///< the caller's own belief (lost searches)
  };
  void seed(const OdometrySample& odom, const LaserScan& scan) noexcept;
  void begin_search(const OdometrySample& odom) noexcept;
  void step_search() noexcept;
  void integrate_search() noexcept;
  void set_beams(const LaserScan& scan) noexcept;
  void add_candidates(const global::SearchResult& r, double evidence) noexcept;
  void refine_and_score(Hypothesis& h, double moved_m, double turned_rad) noexcept;
  [[nodiscard]] double mean_log_likelihood(const Pose2& map_T_base) const noexcept;
  [[nodiscard]] double log_prior(const Pose2& p) const noexcept;
  void prune_and_merge() noexcept;
  [[nodiscard]] int nearest_hypothesis(const Pose2& q, double scale) const noexcept;
  [[nodiscard]] bool conclusive(const global::SearchResult& r) const noexcept;
  void remember_refuted(const Pose2& q) noexcept;
  [[nodiscard]] bool refuted(const Pose2& q) const noexcept;
  void report(const Pose2& motion) noexcept;

  SearchParams p_;
  const amcl::LikelihoodField& field_;
  ndt::NdtMatcher* ndt_;
  LaserParams laser_;
  double update_min_d_;
  double update_min_a_;
  Pose2 map_origin_{};
  double map_res_{0.05};
  std::unique_ptr<global::GlobalMatcher> matcher_;
  Pending pending_{Pending::kNone};
  Pending mode_{Pending::kNone};  ///< how the running search started
  Pose2 prior_mean_{};
  double prior_half_xy_m_{0.0};
  double prior_half_yaw_rad_{0.0};
  std::array<double, 9> prior_info_{};  ///< inverse of the prior covariance
  Pose2 incumbent_pose_{};
  std::array<Hypothesis, kMaxHypotheses> hyp_{};
  int n_{0};
  int max_n_{8};
  Pose2 odom_ref_{};           ///< odom_T_base the hypotheses refer to
  double since_search_m_{0.0};
  static constexpr int kMaxRefuted = 32;
  std::array<Pose2, kMaxRefuted> refuted_{};  ///< poses of dropped hypotheses (at odom_ref_), a ring
  int n_refuted_{0};
  int refuted_head_{0};
  Pose2 shown_{};          ///< hypothesis published last (at odom_ref_), for hysteresis
  bool shown_valid_{false};
  bool complete_{false};  ///< the latest search was conclusive (see conclusive())
  bool seeding_{false};       ///< the first search has not been integrated yet
  bool search_ready_{false};  ///< a finished search waits for the next update to be integrated
  Pose2 search_odom_{};       ///< odom_T_base of the scan the running search uses
  // Beams of the current scan for the likelihood (base-frame endpoints).
  std::array<float, kMaxBeams> bx_{};
  std::array<float, kMaxBeams> by_{};
  int beams_{0};
  SearchStatus status_{};
};

}  // namespace agriloc::localizer
