#pragma once
// Calibration of a published covariance against the truth: NEES and the
// share of scans whose true position lies inside the published 95 % and 99 %
// ellipses, shared by `agriloc bench-coverage` and the calibration tests.
//
// Definitions (position only, the xy block of the published covariance):
//   NEES          e^T S^-1 e, e = estimate - truth (chi-square, 2 dof when calibrated: mean 2)
//   in 95 / 99 %  NEES <= 5.991 / 9.210 (the 2-dof chi-square quantiles)
//   median std    median over scans of sqrt(trace(S) / 2)
//   RMSE          sqrt(mean |e|^2)
//   yaw in 95 %   |e_yaw| <= 1.96 sigma_yaw
// Calibrated (docs/integrity.md): in 95 % within [0.90, 0.98], in 99 % >= 0.97,
// median std <= 3 x RMSE.
//
// The covariance sidecar (`agriloc replay --cov-out`), one line per scan:
//   stamp_s x y yaw var_x cov_xy cov_xyaw var_y cov_yyaw var_yaw state
// (the upper triangle of the 3x3 x, y, yaw covariance; state = LocalizationState
// as an integer); lines starting with '#' are comments.
// Not for real-time use (allocates).

#include <cstdint>
#include <string>
#include <vector>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::bench {

inline constexpr double kChi2Dof2P95 = 5.991;
inline constexpr double kChi2Dof2P99 = 9.210;

struct CoverageResult {
  std::int64_t scans{0};
  double nees_mean{0.0};
  double in95{0.0};
  double in99{0.0};
  double yaw_in95{0.0};
  double median_std_m{0.0};
  double rmse_m{0.0};
  double max_err_m{0.0};
  [[nodiscard]] bool calibrated() const noexcept {
    return scans > 0 && in95 >= 0.90 && in95 <= 0.98 && in99 >= 0.97 && median_std_m <= 3.0 * rmse_m;
  }
};

class Coverage {
 public:
  /// One scan: the published pose and covariance against the truth.
  void add(const Pose2& truth, const Pose2& estimate, const Cov3& cov);
  [[nodiscard]] CoverageResult result() const;
  [[nodiscard]] std::int64_t size() const noexcept { return static_cast<std::int64_t>(nees_.size()); }

 private:
  std::vector<double> nees_;
  std::vector<double> std_;
  std::int64_t yaw_in_{0};
  double sse_{0.0};
  double max_err_{0.0};
};

/// One line of the covariance sidecar.
struct CovRecord {
  StampNs stamp_ns{0};
  Pose2 map_T_base{};
  Cov3 cov{};
  LocalizationState state{LocalizationState::kUninitialized};
};

/// The sidecar line for one published pose (no newline).
[[nodiscard]] std::string format_cov_record(const CovRecord& r);
/// Reads a sidecar; throws std::runtime_error naming the file and line on a bad line.
[[nodiscard]] std::vector<CovRecord> read_cov_records(const std::string& path);

}  // namespace agriloc::bench
