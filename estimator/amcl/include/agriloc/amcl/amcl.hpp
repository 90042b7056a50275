#pragma once
// Adaptive Monte Carlo Localisation (KLD-sampling, augmented MCL) on a 2D
// occupancy grid with a laser scanner and wheel odometry.
//
// One filter update is a readable pipeline of steps:
//
//   propagate   sample_motion_model_odometry over the odometry delta since the
//               last filter update (differential or omnidirectional model);
//   reweight    likelihood-field (or beam) sensor model, as a log-likelihood
//               per particle (sum over the subsampled beams);
//   normalize   subtract the maximum log-likelihood, temper by the effective
//               beam count (likelihood_effective_beams, or the broader
//               unconverged_effective_beams while the heaviest cluster's std is
//               above tracking_max_std_m), exponentiate and normalise the
//               weights; update the w_slow / w_fast averages of augmented MCL;
//   estimate    cluster the particles on the KLD histogram grid, report the
//               heaviest cluster's mean and *its own* covariance;
//   resample    (policy: every resample_interval updates, optionally only when
//               the effective sample size is low) KLD-adaptive particle count,
//               O(N) systematic resampling into the second buffer, random
//               injection from free space when w_fast / w_slow drops.
//
// The update trigger is a policy too: the sensor update runs once the robot has
// moved update_min_d or turned update_min_a since the last one, or when forced.
//
// Contract
// - No I/O, no threads, no clocks. Inputs are timestamped structs, outputs poses.
// - The constructor allocates everything (likelihood field, two particle
//   buffers of max_particles, KLD hash, cluster tables, beam buffers) and throws
//   std::invalid_argument with the offending parameter name on a bad
//   configuration. Afterwards every member is noexcept and allocation-free.
// - Deterministic: all randomness comes from one xoshiro256** generator seeded
//   from AmclParams::seed; the same inputs in the same order give bit-identical
//   trajectories on the same build.
// - Not thread-safe: one thread owns an Amcl (the estimator thread).
// - Frames: map_T_base is the robot pose in the map; odometry gives odom_T_base;
//   the laser pose on the robot is LaserParams::base_T_laser.

#include <array>
#include <cstdint>
#include <memory>
#include <span>

#include "agriloc/amcl/amcl_params.hpp"
#include "agriloc/amcl/likelihood_field.hpp"
#include "agriloc/core/laser_params.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/parallel.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/time.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::amcl {

/// One weighted pose hypothesis. Weights of the set sum to 1 after every
/// filter step (recompute_estimate() renormalises after external edits).
struct Particle {
  Pose2 pose{};        ///< map_T_base of this hypothesis
  double weight{0.0};  ///< normalised importance weight
};

/// The filter's output. Always valid (state != kUninitialized) after an init.
struct AmclEstimate {
  StampNs stamp_ns{0};  ///< stamp of the odometry the pose refers to
  Pose2 map_T_base{};   ///< heaviest cluster's mean, propagated by odometry since the last update
  Cov3 cov{};           ///< covariance of the heaviest cluster (row-major x, y, yaw)
  double cluster_weight{0.0};  ///< total weight of the heaviest cluster, in [0, 1]
  int cluster_count{0};        ///< number of clusters found
  int particle_count{0};       ///< particles in the set now
  LocalizationState state{LocalizationState::kUninitialized};

  std::array<double, 3> std_dev{};  ///< per-axis std of the heaviest cluster [m, m, rad]
  double second_cluster_weight{0.0};  ///< weight of the second-heaviest cluster
  double mean_log_likelihood_per_beam{0.0};  ///< weighted mean over particles of L_i / beams
  double max_log_likelihood_per_beam{0.0};   ///< best particle's L / beams
  int beams_used{0};            ///< beams evaluated in the last sensor update
  int beams_skipped{0};         ///< beams removed by beam skipping in the last update
  double effective_sample_size{0.0};  ///< 1 / sum w^2 after the last reweight
  double w_slow{0.0};           ///< augmented MCL slow average (per-beam likelihood)
  double w_fast{0.0};           ///< augmented MCL fast average
  int injected{0};              ///< particles injected from free space at the last resample
  bool resampled{false};        ///< the last filter update resampled
  std::uint64_t filter_updates{0};  ///< sensor updates run since the last init
  StampNs last_filter_stamp_ns{0};  ///< stamp of the scan of the last sensor update

  /// The generic estimator output.
  [[nodiscard]] PoseEstimate to_pose_estimate() const noexcept {
    return {stamp_ns, map_T_base, cov, state};
  }
};

/// Relative odometry motion split as in Probabilistic Robotics, table 5.6:
/// rotate rot1, translate trans, rotate rot2 (differential model). For the
/// omnidirectional model the same delta is used as (trans along the direction of
/// motion, rot1 = direction of motion in the base frame, rot2 = final rotation).
struct OdometryDelta {
  double rot1_rad{0.0};
  double trans_m{0.0};
  double rot2_rad{0.0};
  double dx_m{0.0};  ///< translation in the start base frame (omni model)
  double dy_m{0.0};
  double dyaw_rad{0.0};
};

/// Decompose odometry motion from `from` to `to` (both odom_T_base). Backward
/// motion is handled as in nav2 (rot1 picks the smaller of the forward and the
/// reversed heading) so driving backwards does not turn the noise into 180 deg
/// rotations. Pure function.
[[nodiscard]] OdometryDelta odometry_delta(const Pose2& from, const Pose2& to) noexcept;

/// Noise standard deviations of the differential model for a delta:
///   s_rot1  = sqrt(a1 rot1^2 + a2 trans^2)
///   s_trans = sqrt(a3 trans^2 + a4 (rot1^2 + rot2^2))
///   s_rot2  = sqrt(a1 rot2^2 + a2 trans^2)
/// (alphas are variance coefficients, as in nav2 and the textbook).
struct MotionNoise {
  double rot1{0.0};
  double trans{0.0};
  double rot2{0.0};
};
[[nodiscard]] MotionNoise differential_noise(const OdometryDelta& d, const AmclParams& p) noexcept;

/// Counters over the filter's life (for health reporting).
struct AmclStats {
  std::uint64_t odometry_samples{0};
  std::uint64_t filter_updates{0};
  std::uint64_t resamples{0};
  std::uint64_t injected_particles{0};
  std::uint64_t invalid_scans{0};      ///< scans with fewer than 2 usable beams (skipped)
  std::uint64_t global_inits{0};
  std::uint64_t gaussian_inits{0};
};

class AmclImpl;

class Amcl {
 public:
  /// Builds the likelihood field of `map` (exact Euclidean distance transform,
  /// saturated at laser_likelihood_max_dist) and allocates every buffer from
  /// `p` (max_particles) and `laser` (beams). The grid itself is not kept (the
  /// likelihood field's 2 B/cell key table and the free-space runs are what the
  /// filter needs), and the caller's grid need not outlive the filter. Throws std::invalid_argument naming the
  /// parameter on an unusable configuration (e.g. min_particles > max_particles,
  /// empty map, no free cell).
  Amcl(const OccupancyGrid& map, const AmclParams& p, const LaserParams& laser);
  ~Amcl();
  Amcl(const Amcl&) = delete;
  Amcl& operator=(const Amcl&) = delete;
  Amcl(Amcl&&) noexcept;
  Amcl& operator=(Amcl&&) noexcept;

  // ---- initialisation (callable at any time: a re-initialisation) --------

  /// max_particles particles drawn from N(mean, cov) (yaw wrapped), equal
  /// weights. A non-positive-definite cov is regularised (eigenvalues clamped
  /// to >= 1e-9). The next update() runs the sensor update regardless of motion.
  void init_gaussian(const Pose2& mean, const Cov3& cov) noexcept;
  /// Global localisation: max(max_particles, global_particles) particles
  /// uniform over the free cells (uniform within each cell) with uniform yaw,
  /// all kept while kGlobal. State is kGlobal for at least global_min_updates
  /// sensor updates and until a cluster holds most of the weight; then KLD
  /// shrinks the set to at most max_particles. The next update() is forced.
  void init_global() noexcept;
  /// True once one of the init functions ran.
  [[nodiscard]] bool initialized() const noexcept;

  // ---- inputs -----------------------------------------------------------

  /// Feed one odometry sample and the scan to match. The odometry sample must
  /// be at (or interpolated to) the scan's stamp; odom_T_base is the only field
  /// used. The sensor update (propagate, reweight, normalize, estimate,
  /// resample) runs when the motion since the last one reaches update_min_d /
  /// update_min_a, on the first call after an init, when `force` is true or
  /// after request_update(). Otherwise only the estimate is propagated by
  /// odometry. Returns true if the sensor update ran. Before any init it does
  /// nothing and returns false. A scan with fewer than 2 usable beams is counted
  /// in AmclStats::invalid_scans and only the motion is applied.
  bool update(const OdometrySample& odom, const LaserScan& scan, bool force = false) noexcept;
  /// Whether update(odom, scan) (without `force`) would run the sensor update:
  /// initialised and moved enough, first call, or an update pending. No side
  /// effects. update() may still skip it for a scan with < 2 usable beams.
  [[nodiscard]] bool update_due(const OdometrySample& odom) const noexcept;
  /// Odometry without a scan: propagates the estimate only (no filter step).
  void update_odometry(const OdometrySample& odom) noexcept;
  /// Force the sensor update on the next update() call.
  void request_update() noexcept;
  /// Run-time cap on the particle count, for a caller short of time budget
  /// (the daemon's degradation): KLD sampling keeps at most
  /// clamp(limit, 1, max_particles) particles from the next resample on (so
  /// the set shrinks one filter update later), below min_particles if need be
  /// (the budget wins). 0 removes the cap. Ignored while in global
  /// localisation (kGlobal keeps its set).
  void set_particle_limit(std::size_t limit) noexcept;
  [[nodiscard]] std::size_t particle_limit() const noexcept;
  /// Share the likelihood-field sensor update (the per-particle scoring, about
  /// half of a filter update) with `runner`'s threads, in chunks of 256
  /// particles, for sets of at least 512. The weights, and so the whole
  /// filter, are bit-identical to a single-threaded run. nullptr (the default)
  /// runs it on the caller's thread. The runner must outlive its use.
  void set_parallel(ParallelRunner* runner) noexcept;
  static constexpr std::size_t kParallelChunk = 256;        ///< particles per chunk
  static constexpr std::size_t kParallelMinParticles = 512;  ///< smaller sets stay on the caller

  // ---- outputs ------------------------------------------------------------

  /// The latest estimate. Between sensor updates its pose is the last filter
  /// pose composed with the odometry delta since then.
  [[nodiscard]] const AmclEstimate& estimate() const noexcept;
  [[nodiscard]] const AmclStats& stats() const noexcept;

  // ---- particle access for fusion (estimator thread only) -----------------

  /// The current particle set (size = estimate().particle_count). Poses refer
  /// to the odometry pose particles_odom_T_base(), i.e. the last filter update:
  /// to compare with a later measurement, compose with the odometry delta since.
  /// Mutable so a fusion step can shift, reweight or replace particles; call
  /// recompute_estimate() afterwards. Do not keep the span across update(): the
  /// filter ping-pongs between two buffers.
  [[nodiscard]] std::span<Particle> particles() noexcept;
  [[nodiscard]] std::span<const Particle> particles() const noexcept;
  /// odom_T_base at the last filter update (the frame the particles refer to).
  [[nodiscard]] Pose2 particles_odom_T_base() const noexcept;
  /// Renormalise weights (non-finite or negative weights count as 0; if all
  /// are 0 the weights become uniform), re-cluster and refresh estimate().
  void recompute_estimate() noexcept;
  /// Replace round(fraction * N) of the lowest-weight particles by draws from
  /// N(mean, cov) using the filter's own RNG. The survivors keep their relative
  /// weights and together weigh (1 - fraction); each injected particle weighs
  /// fraction / injected. fraction is clamped to [0, 1]. Estimate is refreshed.
  void inject_gaussian(const Pose2& mean, const Cov3& cov, double fraction) noexcept;

  // ---- read-only model access ---------------------------------------------

  /// The precomputed likelihood field (distance to the nearest occupied cell,
  /// saturated at laser_likelihood_max_dist, and log-likelihood, per cell).
  [[nodiscard]] const LikelihoodField& likelihood_field() const noexcept;
  [[nodiscard]] const AmclParams& params() const noexcept;
  [[nodiscard]] const LaserParams& laser_params() const noexcept;

 private:
  std::unique_ptr<AmclImpl> impl_;
};

}  // namespace agriloc::amcl
