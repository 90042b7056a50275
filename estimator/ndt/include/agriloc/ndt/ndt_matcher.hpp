#pragma once
// 2D NDT scan-to-map registration (Biber & Strasser 2003; score, gradient and
// Hessian of Magnusson 2009, ch. 6, reduced to SE(2)).
//
// The score of pose p = (x, y, yaw) is, per level,
//   s(p) = sum_points sum_grids  d1 * exp(-d2/2 * q^T Sigma^-1 q),  q = T(p) * point - mean
// (d1 < 0, so lower is better). align() minimises it coarse to fine with
// Newton's method on the analytic gradient and Hessian:
//   * the step is a saddle-free Newton step (Hessian eigenvalues replaced by
//     their magnitude, so a point beyond a Gaussian's inflection still pulls
//     the right way) in scaled coordinates (x, y, L * yaw), L = rms range of
//     the used points, so translation and rotation are comparable;
//   * degeneracy: observability comes from the geometric information matrix
//     (ScoreDerivatives::information; a point on a wall constrains only the
//     wall's normal). Its eigen-directions below degenerate_eigen_ratio *
//     largest are projected out of every step: the pose keeps the prior there
//     (e.g. along a row of a hedge or a corridor) and the result reports them;
//   * the step is clipped to step_size (norm over x [m], y [m], yaw [rad]) and
//     backtracked (halved, at most max_backtracks times) until the score obeys
//     the Armijo condition; each trial evaluates the derivatives too, so an
//     accepted trial is the next iteration's linearisation (no wasted pass);
//   * a level ends when the applied step is below transformation_epsilon, no
//     trial decreases the score, or after max_iterations. A coarse level whose
//     proposed step is already below transformation_epsilon takes it without a
//     trial evaluation (the next level re-evaluates anyway); the finest level
//     always verifies its last step, so the result's score and information are
//     those at the returned pose.
// Coarse to fine in the scan too: level k of n uses every 2^(n-1-k)-th point.
// The worst case is levels * max_iterations * (1 + max_backtracks) passes over
// at most max_points points * overlap_grids cells: bounded time.
// Evaluation (evaluate_strided): the cells of every point are looked up first,
// then scored two grids per SSE2 register; each point's weighted moments are
// summed over its cells before its Jacobian is applied (same sums as term by
// term). About 22 us per 567 points x 4 grids on the 2-core EPYC (README).
//
// Fitness score (like PCL's getFitnessScore): the mean over the used points of
// the squared distance to the nearest occupied map cell, each distance capped
// at fitness_max_distance_m. Accepted when below fitness_score_threshold.
//
// Covariance: covariance_scale * (S V diag(1/lambda') V^T S), the inverse of the
// final-level information matrix with eigenvalues floored at
// degenerate_eigen_ratio * largest (weak directions get a large, finite
// variance), S = diag(1, 1, 1/L).
//
// Memory and threads: fixed-size members (about 52 kB) plus a 130 kB scratch
// block (per-point cells and moments) allocated by the constructor: no heap allocation
// after construction, every other call is noexcept and deterministic (the
// arithmetic is element-wise IEEE double, the same with or without SIMD).
// One matcher per thread (evaluate() writes the scratch block); the NdtMap may
// be shared.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <type_traits>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/ndt/ndt_map.hpp"
#include "agriloc/ndt/ndt_params.hpp"

namespace agriloc::ndt {

/// Fewer usable points than this: align() does not run (result not accepted).
inline constexpr int kMinPoints = 10;
/// Points closer than this to an occupied cell count as inliers [m].
inline constexpr double kInlierDistanceM = 0.2;

struct NdtResult {
  Pose2 map_T_base{};            ///< refined pose (the guess if not run)
  double score{0.0};             ///< finest-level score at the result (lower = better)
  double score_per_point{0.0};   ///< score / points
  double fitness_m2{0.0};        ///< mean squared capped distance to the map [m^2]
  double inlier_fraction{0.0};   ///< points within kInlierDistanceM of an occupied cell
  std::int32_t iterations{0};    ///< Newton iterations over all levels
  std::int32_t points{0};        ///< scan points used
  bool ran{false};               ///< enough points to register
  bool converged{false};         ///< finest level ended on transformation_epsilon
  bool accepted{false};          ///< ran, finite and fitness below the threshold
  std::uint8_t weak_mask{0};     ///< bit i: eigen-direction i is degenerate (not moved)
  Cov3 cov{};                    ///< covariance of map_T_base (x, y, yaw), row-major
  /// Eigenvalues (ascending) and eigenvectors (column i of the row-major 3x3)
  /// of the final information matrix in scaled coordinates (x [m], y [m],
  /// L * yaw [m]).
  std::array<double, 3> eigenvalues{};
  std::array<double, 9> eigenvectors{};
  double scale_length_m{1.0};    ///< L
  /// Translation block of the information matrix: the smaller eigenvalue ("along", the
  /// weak axis between rows), the larger ("cross"), and the map-frame heading
  /// of the weak axis [rad, in (-pi/2, pi/2]].
  double eig_along{0.0};
  double eig_cross{0.0};
  double weak_axis_yaw_rad{0.0};
};
static_assert(std::is_trivially_copyable_v<NdtResult>);

/// Score, gradient and Hessian (row-major) of one level at one pose, plus the
/// geometric information sum_pts w J^T G J (G = NdtCell::geo_*, w = the
/// point's Gaussian weight exp(-d2/2 q^T C q)): unlike the Hessian, it has no
/// spurious curvature along a wall from the cell discretisation.
struct ScoreDerivatives {
  double score{0.0};
  std::array<double, 3> gradient{};
  std::array<double, 9> hessian{};
  std::array<double, 9> information{};
};

class NdtMatcher {
 public:
  /// `map` must outlive the matcher. Allocates the scratch block (throws std::bad_alloc).
  NdtMatcher(const NdtMap& map, const NdtParams& params);

  /// Registers against `map` from now on (built with the same NdtParams
  /// apart from map_points). `map` must outlive the matcher.
  void set_map(const NdtMap& map) noexcept { map_ = &map; }

  /// Turns a scan into base-frame points: keeps finite ranges within
  /// [max(scan.range_min, min_range_m), min(scan.range_max, max_range_m)),
  /// drops points closer than min_point_spacing_m to the previous kept one and
  /// subsamples evenly to max_points. Beam cos/sin are cached per scan geometry.
  /// Returns the number of points kept.
  int set_scan(const LaserScan& scan, const Pose2& base_T_laser) noexcept;
  /// Uses the given base-frame points (at most kMaxBeams, evenly subsampled to
  /// max_points; no spacing filter).
  int set_points(std::span<const Point2> base_points) noexcept;
  [[nodiscard]] std::span<const Point2> points() const noexcept {
    return {points_.data(), static_cast<std::size_t>(count_)};
  }

  /// Registers the current points starting from `map_T_base_guess`, from
  /// level `first_level` (0 = coarsest; clamped) to the finest. A guess known
  /// to within a fraction of the finest cell (tracking) can skip the coarse
  /// levels, whose only job is capture range.
  [[nodiscard]] NdtResult align(const Pose2& map_T_base_guess, int first_level = 0) noexcept;

  /// Score and analytic derivatives of `level` at `map_T_base` (tests, tools).
  [[nodiscard]] ScoreDerivatives evaluate(const Pose2& map_T_base, int level) const noexcept;
  /// Fitness score at `map_T_base` [m^2]; optionally the inlier fraction.
  [[nodiscard]] double fitness(const Pose2& map_T_base, double* inlier_fraction = nullptr) const noexcept;

 private:
  void finish_points() noexcept;
  [[nodiscard]] ScoreDerivatives evaluate_strided(const Pose2& map_T_base, int level,
                                                  int stride) const noexcept;
  /// Pass 1a: every stride-th point's cells of `level` into moments_; returns the points with a cell.
  [[nodiscard]] std::size_t look_up_cells(const Pose2& map_T_base, int level, int stride) const noexcept;
  /// Pass 1b: the first `used` points' weighted moments over their cells.
  void score_cells(const Pose2& map_T_base, int level, std::size_t used) const noexcept;
  /// Pass 2: score, gradient, Hessian and information from the moments.
  [[nodiscard]] ScoreDerivatives sum_derivatives(int level, std::size_t used) const noexcept;

  const NdtMap* map_;
  NdtParams params_;
  std::array<Point2, kMaxBeams> points_{};
  int count_{0};
  double scale_length_m_{1.0};
  // beam direction cache
  std::array<double, kMaxBeams> cos_{};
  std::array<double, kMaxBeams> sin_{};
  double cached_angle_min_{0.0};
  double cached_increment_{0.0};
  std::int32_t cached_count_{-1};
  // Per-point cells and weighted moments of one evaluation (scratch, see evaluate_strided).
  struct Moments {
    std::array<double, kMaxBeams + 1> rx, ry, e, bx, by, m00, m01, m11, gxx, gxy, gyy;  // + 1: padding
    std::array<std::array<const NdtCell*, kMaxOverlapGrids>, kMaxBeams> cells;
  };
  std::unique_ptr<Moments> moments_;
};

}  // namespace agriloc::ndt
