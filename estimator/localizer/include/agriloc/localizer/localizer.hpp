#pragma once
// The AMCL+NDT localisation loop (the paper's Fig. 1, Algorithm 2).
//
// process(odom, scan), once per scan:
//   1. AMCL: Amcl::update(odom, scan) (the sensor update runs when the robot
//      moved update_min_d / update_min_a; otherwise the estimate is propagated
//      by odometry).
//   2. mode "amcl": publish AMCL's estimate. Done.
//   3. mode "amcl-ndt": the NDT guess is the previous published pose propagated
//      by the odometry delta (ndt_guess "tracking"), or AMCL's estimate if
//      tracking is not valid or has drifted from AMCL by more than the reseed
//      gate (AMCL keeps the global picture, NDT the local accuracy); with
//      ndt_guess "amcl" always AMCL's estimate (the paper). NDT runs on filter
//      updates and, with ndt_every_scan, on every scan.
//   4. Accepted (fitness below threshold, correction within max_correction_*):
//      the refined pose is published with the NDT covariance; on a filter
//      update it is fed back into the particles by the `fusion` strategy
//      (LocalizerParams). Particles outside the estimate's cluster are never
//      moved, so other hypotheses and AMCL's recovery survive.
//      Rejected: the filter is untouched. While tracking, the odometry-
//      propagated tracked pose is published for up to max_tracking_rejections
//      consecutive rejected scans; after that (or when not tracking) AMCL's
//      estimate is published and tracking restarts from AMCL.
//
// Contract: the constructor allocates everything (AMCL, NDT map, matcher) and
// throws std::invalid_argument on a bad configuration. process() and the init
// calls are noexcept and allocation-free; deterministic for a given AmclParams
// seed. Not thread-safe: one estimator thread owns a Localizer.

#include <cstdint>
#include <memory>
#include <type_traits>

#include "agriloc/amcl/amcl.hpp"
#include "agriloc/core/laser_params.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/localizer/covariance.hpp"
#include "agriloc/localizer/hypothesis_search.hpp"
#include "agriloc/localizer/localizer_params.hpp"
#include "agriloc/localizer/scan_prep.hpp"
#include "agriloc/localizer/surface_probe.hpp"
#include "agriloc/localizer/tracker.hpp"
#include "agriloc/ndt/ndt_matcher.hpp"
#include "agriloc/ndt/ndt_params.hpp"

namespace agriloc::localizer {

/// The pose to publish for one scan.
struct PoseResult {
  PoseEstimate estimate{};          ///< stamped with the scan's stamp
  std::array<double, 3> std_dev{};  ///< sqrt of estimate.cov's diagonal [m, m, rad]
  /// Published position std rotated into the weak-axis frame: along the
  /// weak axis (along the row in a plantation) and across it [m]. Computed on
  /// every scan from estimate.cov and the latest ScanDiagnostics::weak_axis_yaw_rad
  /// (0 = map x until NDT has run): sqrt(a^T S a) with a = (cos, sin) of the
  /// heading and S the xy block of the covariance; cross uses the perpendicular.
  double along_std_m{0.0};
  double cross_std_m{0.0};
  [[nodiscard]] bool operator==(const PoseResult&) const noexcept = default;
};

/// How the pose of one scan came about (AMCL, NDT, search). The NDT fields
/// are zero / false in mode "amcl" and cleared before each scan, except
/// eig_* and weak_axis_yaw_rad (the latest registration's).
struct ScanDiagnostics {
  Pose2 amcl_map_T_base{};          ///< AMCL's own estimate for this scan (after feedback)
  std::array<double, 3> amcl_std_dev{};
  double amcl_cluster_weight{0.0};
  std::int32_t particle_count{0};
  bool filter_updated{false};  ///< AMCL ran its sensor update on this scan
  bool ndt_ran{false};
  bool ndt_accepted{false};
  bool ndt_converged{false};
  bool ndt_reseeded{false};     ///< the guess came from AMCL, not from tracking
  bool ndt_skipped{false};      ///< NDT was due but skipped by the Budget
  bool feedback_applied{false}; ///< particles were moved / injected
  double ndt_score{0.0};
  double ndt_fitness_m2{0.0};
  double ndt_inlier_fraction{0.0};
  std::int32_t ndt_iterations{0};
  std::int32_t ndt_points{0};
  std::uint8_t ndt_weak_mask{0};
  double eig_along{0.0};          ///< translation information, weak axis
  double eig_cross{0.0};          ///< translation information, strong axis
  double weak_axis_yaw_rad{0.0};  ///< map heading of the weak axis
  Pose2 ndt_correction{};         ///< refined pose relative to the guess (guess^-1 * refined)
  // Multi-hypothesis search (global localisation, lost belief, wide start).
  bool search_active{false};      ///< this scan was handled by the search, not the tracker
  bool search_decided{false};     ///< the search decided on this scan (tracking starts)
  std::int32_t candidate_count{0};///< hypotheses alive (search_active only)
  std::array<PoseCandidate, kMaxHypotheses> candidates{};  ///< best first, weights sum to 1
  double search_lead_nats{0.0};   ///< evidence lead of the best hypothesis
  double search_travelled_m{0.0}; ///< odometry distance since the search started
  std::int32_t shifted_particles{0};
  [[nodiscard]] bool operator==(const ScanDiagnostics&) const noexcept = default;
};

/// Counters since construction.
struct LifetimeCounters {
  std::uint64_t scans{0};
  std::uint64_t filter_updates{0};
  std::uint64_t ndt_accepted_total{0};
  std::uint64_t ndt_rejected_total{0};
  std::uint64_t bridged_total{0};  ///< rejected scans published from odometry tracking
  std::uint64_t reseeds_total{0};  ///< tracking abandoned because it left AMCL's belief
  std::uint64_t searches_started{0};  ///< searches started (init, lost, wide start)
  std::uint64_t lost_total{0};        ///< lost beliefs detected while tracking
  /// publish_before_update: scans whose pose was published before the filter
  /// update and which the paper order would have published differently
  /// (reseed or kLost after the update); the next scan publishes the correction.
  std::uint64_t late_corrections_total{0};
  std::uint64_t early_poses_total{0};  ///< scans published before their filter update (finish() ran it)
  [[nodiscard]] bool operator==(const LifetimeCounters&) const noexcept = default;
};

/// One processed scan. Trivially copyable (the daemon queues it to the
/// publisher thread).
struct LocalizerOutput {
  PoseResult pose{};
  ScanDiagnostics diag{};
  LifetimeCounters totals{};
  [[nodiscard]] bool operator==(const LocalizerOutput&) const noexcept = default;
};
static_assert(std::is_trivially_copyable_v<LocalizerOutput>);

/// Run-time degradation requested by a caller short of time (the daemon,
/// when the previous scans ran over budget). Applies from the next process().
struct Budget {
  bool skip_ndt{false};            ///< no NDT: publish the odometry-tracked pose (or AMCL's)
  std::int32_t particle_limit{0};  ///< Amcl::set_particle_limit (0 = no cap)
};

class Localizer {
 public:
  /// Throws std::invalid_argument naming the parameter on a bad configuration.
  Localizer(const OccupancyGrid& map, const amcl::AmclParams& amcl_params,
            const ndt::NdtParams& ndt_params, const LocalizerParams& params,
            const LaserParams& laser);
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  /// Start from a Gaussian around `mean`. Tracking starts from AMCL; a wide
  /// prior (search.wide_init_std_m / _rad) is searched first (window of
  /// search.window_sigmas, the Gaussian as prior) and tracking starts once one
  /// hypothesis wins.
  void init_gaussian(const Pose2& mean, const Cov3& cov) noexcept;
  /// Global localisation: multi-hypothesis search over the whole map
  /// (search.global), or AMCL's uniform particles.
  void init_global() noexcept;

  /// Degrade (or restore with Budget{}) the next process() calls. With
  /// skip_ndt, a tracked pose is bridged by odometry for up to
  /// max_tracking_rejections scans (like rejected registrations), then AMCL's
  /// estimate is published (the loop degrades to mode "amcl") until NDT runs again.
  void set_budget(const Budget& b) noexcept;
  [[nodiscard]] const Budget& budget() const noexcept { return budget_; }

  /// One scan with the odometry sample at (or interpolated to) its stamp:
  /// process_pose() then finish().
  const LocalizerOutput& process(const OdometrySample& odom, const LaserScan& scan) noexcept;
  /// process() in two steps, for a caller that publishes the pose before the
  /// filter's bookkeeping (the daemon). Afterwards output().estimate (with
  /// std_dev, along/cross std and the NDT fields) is this scan's pose. Returns
  /// true when finish() still has work: with publish_before_update, on a scan
  /// with a filter update due and a tracked guess that NDT accepted, the AMCL
  /// sensor update, resampling and feedback are left to finish(); `odom` and
  /// `scan` must stay valid until then. False: the scan is complete.
  bool process_pose(const OdometrySample& odom, const LaserScan& scan) noexcept;
  /// Complete the scan process_pose() started (no-op when it returned false).
  /// Leaves the published fields of output() as process_pose() set them and
  /// updates the rest (filter_updated, AMCL fields, counters). Results are
  /// identical to process().
  void finish() noexcept;

  [[nodiscard]] const LocalizerOutput& output() const noexcept { return out_; }
  [[nodiscard]] const amcl::Amcl& amcl() const noexcept { return amcl_; }
  [[nodiscard]] amcl::Amcl& amcl() noexcept { return amcl_; }
  [[nodiscard]] Fusion fusion() const noexcept { return fusion_; }
  [[nodiscard]] bool ndt_enabled() const noexcept { return ndt_enabled_; }
  /// publish_before_update is in effect (mode amcl-ndt, ndt_guess tracking):
  /// process_pose() may leave a filter update to finish().
  [[nodiscard]] bool publishes_before_update() const noexcept {
    return params_.publish_before_update && ndt_enabled_ && guess_tracking_;
  }
  [[nodiscard]] const HypothesisSearch& search() const noexcept { return *search_; }
  /// The published covariance's calibration (covariance.hpp); replaces the
  /// defaults, takes effect from the next reset or scan.
  void set_covariance_params(const CovarianceParams& p) noexcept;
  [[nodiscard]] const CovarianceModel& covariance_model() const noexcept { return cov_model_; }
  /// map_points "auto" found the scans ending inside the occupied cells and
  /// registers against the "surface" reading (false: "edges", or not decided yet).
  [[nodiscard]] bool surface_convention() const noexcept { return surface_convention_; }
  /// map_points "auto": mean residual of the probe so far [m] (0 once decided or unused).
  [[nodiscard]] double surface_offset_m() const noexcept { return probe_ ? probe_->mean_offset_m() : 0.0; }
  /// What scan preparation (de-skew, extended-surface filter) did to the last scan.
  [[nodiscard]] const ScanPrepStats& scan_prep_stats() const noexcept { return prep_->stats(); }
  /// The last scan as AMCL and NDT saw it (de-skewed, filtered).
  [[nodiscard]] const LaserScan& prepared_scan() const noexcept { return prep_->prepared(); }
  /// Beams removed by the extended-surface filter over the lifetime, and beams seen.
  [[nodiscard]] std::uint64_t removed_beams_total() const noexcept { return removed_beams_total_; }
  [[nodiscard]] std::uint64_t beams_total() const noexcept { return beams_total_; }

 private:
  void feed_back(const Pose2& refined, const ndt::NdtResult& r) noexcept;
  bool process_prepared(const OdometrySample& odom, const LaserScan& scan) noexcept;
  /// The odometry twist for this scan (from consecutive samples, else the sample's own).
  void odometry_twist(const OdometrySample& odom, double& vx, double& wz) noexcept;
  /// The pose the scan filter tests the map at, and its position std; false without a confident one.
  bool filter_prior(const OdometrySample& odom, Pose2& prior, double& std_m, double& yaw_tol) const noexcept;

  LocalizerParams params_;
  ndt::NdtParams ndt_params_;
  LaserParams laser_;
  Fusion fusion_{Fusion::kInject};
  bool ndt_enabled_{true};
  bool guess_tracking_{true};
  /// Built before amcl_ (declaration order) so its start-up temporaries are
  /// reused by the AMCL/NDT tables; moved into search_ in the constructor.
  std::unique_ptr<global::GlobalMatcher> early_matcher_;
  amcl::Amcl amcl_;
  std::unique_ptr<ndt::NdtMap> ndt_map_;
  std::unique_ptr<ndt::NdtMatcher> matcher_;
  /// map_points "auto": the "surface" reading of the map and the probe that
  /// decides between it and ndt_map_ ("edges") after kProbeScans.
  std::unique_ptr<ndt::NdtMap> surface_map_;
  std::unique_ptr<SurfaceProbe> probe_;
  std::int64_t probe_scans_{0};
  bool surface_convention_{false};
  static constexpr std::int64_t kProbeScans = 30;  ///< accepted filter-update registrations probed
  std::unique_ptr<HypothesisSearch> search_;
  const LocalizerOutput& process_search(const OdometrySample& odom, const LaserScan& scan) noexcept;
  void check_lost_belief(const OdometrySample& odom, const LaserScan& scan, bool updated) noexcept;
  void start_tracking_at(const PoseEstimate& decision, StampNs stamp_ns) noexcept;
  void publish_search_pose(const PoseEstimate& pub) noexcept;
  /// NDT of the tracked guess, registered by process_pose() before the filter update.
  struct EarlyRegistration {
    Pose2 guess{};
    ndt::NdtResult result{};
  };
  /// The whole scan in the paper order (update, then register); reuses
  /// `early` when the guess turns out to be the same.
  const LocalizerOutput& run_scan(const OdometrySample& odom, const LaserScan& scan,
                                  const EarlyRegistration* early) noexcept;
  /// The NDT guess of a scan and whether it is AMCL's (a re-seed) rather than the tracked pose.
  struct Guess {
    Pose2 pose{};
    bool reseed{true};
  };
  /// Tracked pose unless tracking is off or has left AMCL's belief (counted as a re-seed).
  [[nodiscard]] Guess choose_guess(const amcl::AmclEstimate& e, const OdometrySample& odom) noexcept;
  /// NDT from the guess (reusing the early registration of the same guess).
  [[nodiscard]] ndt::NdtResult register_guess(const Guess& g, const LaserScan& scan,
                                              const EarlyRegistration* early) noexcept;
  /// NDT stage of one scan: guess, registration, acceptance, the tracker's
  /// transition, feedback; sets the published pose in `pub`.
  void track(const OdometrySample& odom, const LaserScan& scan, const EarlyRegistration* early, bool updated,
             PoseEstimate& pub) noexcept;
  /// A rejected or skipped registration: bridge with odometry, or fall back to AMCL.
  void bridge_or_drop(const Guess& g, const Pose2& amcl_map_T_base, const OdometrySample& odom,
                      PoseEstimate& pub) noexcept;
  /// map_points "auto": the scan at an accepted registration into the probe;
  /// after kProbeScans, NDT keeps "edges" or switches to "surface".
  void probe_map_surface(const Pose2& map_T_base, const LaserScan& scan) noexcept;
  /// Odometry distance travelled and the last odometry pose.
  void advance_odometry(const OdometrySample& odom) noexcept;
  /// Lost-belief detection (NDT misses, AMCL's kLost) and the search beside the tracker.
  void watch_belief(const OdometrySample& odom, const LaserScan& scan, bool updated) noexcept;
  [[nodiscard]] bool can_publish_early(const OdometrySample& odom) const noexcept;
  /// The previous published pose moved by the odometry since it (the tracked guess).
  [[nodiscard]] Pose2 tracked_at(const OdometrySample& odom) const noexcept;
  /// Distance and yaw beyond which tracking has left AMCL's belief (reseed_*).
  void reseed_gate(const std::array<double, 3>& amcl_std, double& gate_m, double& gate_rad) const noexcept;
  [[nodiscard]] bool accept_registration(const ndt::NdtResult& r, const Pose2& guess, bool reseed,
                                         const OdometrySample& odom) const noexcept;
  void copy_registration(const ndt::NdtResult& r, const Pose2& guess, bool accepted) noexcept;
  void set_published(PoseEstimate pub, const OdometrySample& odom) noexcept;
  CovarianceModel cov_model_;
  EarlyRegistration early_{};
  OdometrySample pending_odom_{};
  const LaserScan* pending_scan_{nullptr};
  bool pending_{false};
  bool early_blocked_{false};  ///< the last early pose was corrected: the next scan in the paper order
  LocalizerOutput out_{};
  Budget budget_{};
  Tracker tracker_{};
  std::int64_t ndt_misses_in_row_{0};  ///< rejected low-inlier registrations in a row (lost detector)
  Pose2 last_odom_{};
  bool have_last_odom_{false};
  double travelled_m_{0.0};          ///< odometry distance since construction
  double false_alarm_at_m_{-1e300};  ///< travelled_m_ when a lost search last found the belief right
  std::unique_ptr<ScanPrep> prep_;
  OdometrySample raw_prev_odom_{};   ///< the previous scan's odometry as given (twist estimate)
  bool have_raw_prev_{false};
  std::uint64_t removed_beams_total_{0};
  std::uint64_t beams_total_{0};
};

}  // namespace agriloc::localizer
