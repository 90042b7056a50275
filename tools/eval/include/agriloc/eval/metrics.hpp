#pragma once
// APE / RPE exactly as evo 1.x computes them (evo_ape / evo_rpe with
// `--pose_relation trans_part`, nearest-time association).
//
// Association (evo.core.sync.associate_trajectories, matching_time_indices):
//   the shorter trajectory is iterated (if both have the same length, the
//   *estimate* is iterated: evo iterates the second one unless it is longer);
//   for each of its stamps the nearest stamp of the other one is taken
//   (numpy argmin: the first of equal distances) and kept if
//   |t_other - t| <= max_diff (0.01 s). A pose of the longer trajectory can be
//   matched more than once; the order of the iterated trajectory is kept.
// Alignment (--align, evo.core.geometry.umeyama_alignment with_scale=False):
//   R, t minimising sum ||ref_i - (R est_i + t)||^2 over the 3D positions
//   (SVD of the 3x3 cross-covariance, det correction), applied to the
//   estimate's poses. Planar data stay planar: for z = 0 the optimum may be a
//   rotation about an in-plane axis (a mirror in 2D) if that fits better,
//   exactly as evo. Fewer than two non-zero singular values: error.
// APE translation part: e_i = ||t_est,i - t_ref,i||.
// RPE translation part: pairs (i, j) chosen on the *estimate* (evo's default,
//   pairs_from_reference = False), consecutive, not all pairs:
//     frames: ids 0, d, 2d, ...; pairs (ids[k], ids[k+1]);
//     metres: walk the estimate accumulating ||p_k - p_{k-1}||; whenever the
//       sum reaches >= delta, index k is recorded and the sum restarts at 0
//       (index 0 itself is not recorded); pairs (ids[k], ids[k+1]).
//   E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) in SE(3), e = ||trans(E)||.
//   No pairs: error (as evo).
// Statistics (evo PE.get_all_statistics): max, mean, median (numpy: mean of
//   the two middle values for even n), min, rmse = sqrt(mean(e^2)),
//   sse = sum(e^2), std = population standard deviation (numpy ddof = 0).
//
// All functions are pure; errors throw std::invalid_argument with a message
// like evo's. Start-up/offline code: allocates freely.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "agriloc/io/tum.hpp"

namespace agriloc::eval {

/// Matched index pairs, in the order of the iterated (shorter) trajectory.
struct Association {
  std::vector<std::size_t> ref;  ///< index into the reference
  std::vector<std::size_t> est;  ///< index into the estimate
  std::size_t max_pairs{0};      ///< length of the shorter trajectory
};

/// evo's associate_trajectories(ref, est, max_diff). Throws if nothing matches.
[[nodiscard]] Association associate(std::span<const io::TumPose> ref, std::span<const io::TumPose> est,
                                    double max_diff_s = 0.01);

struct Statistics {
  double max{0.0};
  double mean{0.0};
  double median{0.0};
  double min{0.0};
  double rmse{0.0};
  double sse{0.0};
  double std{0.0};
  std::size_t n{0};
};

/// Statistics of an error array (throws if empty).
[[nodiscard]] Statistics statistics(std::span<const double> errors);

/// est -> ref rigid transform (no scale).
struct Alignment {
  Eigen::Matrix3d r{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d t{Eigen::Vector3d::Zero()};
};

/// Umeyama (no scale) between point sets x (estimate) and y (reference).
[[nodiscard]] Alignment umeyama_alignment(std::span<const Eigen::Vector3d> x,
                                          std::span<const Eigen::Vector3d> y);

enum class DeltaUnit { kFrames, kMeters };

/// RPE pairs on `positions` (consecutive pairs, as evo).
[[nodiscard]] std::vector<std::pair<std::size_t, std::size_t>> rpe_pairs(
    std::span<const Eigen::Vector3d> positions, double delta, DeltaUnit unit);

struct EvalOptions {
  bool align{false};
  double delta{1.0};                     ///< RPE delta (evo default: 1 frame)
  DeltaUnit delta_unit{DeltaUnit::kFrames};
  double max_diff_s{0.01};               ///< association tolerance [s]
};

/// One metric over the associated poses.
struct Metric {
  std::vector<double> errors;
  /// APE: the matched-pair index of each error. RPE: (i, j) matched-pair
  /// indices of each pair (evo plots RPE at j).
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  Statistics stats{};
};

struct EvalResult {
  Association association{};
  std::optional<Alignment> alignment;
  std::vector<Eigen::Isometry3d> ref;  ///< matched reference poses
  std::vector<Eigen::Isometry3d> est;  ///< matched estimate poses (aligned if requested)
  std::vector<double> stamps_s;        ///< reference stamp of each matched pair
  Metric ape{};
  Metric rpe{};
  EvalOptions options{};
};

/// Associate, optionally align, compute APE and RPE (translation parts).
[[nodiscard]] EvalResult evaluate(std::span<const io::TumPose> ref, std::span<const io::TumPose> est,
                                  const EvalOptions& options);

/// A TUM pose as an SE(3) isometry (quaternion normalised).
[[nodiscard]] Eigen::Isometry3d to_isometry(const io::TumPose& p);

}  // namespace agriloc::eval
