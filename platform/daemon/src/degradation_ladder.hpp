#pragma once
// DegradationLadder: the estimator's adaptive degradation as a pure decision.
// No clocks, no threads: the estimator thread passes each processed scan's
// measured cost, the budget and the scan period, and applies the step of the
// level it returns (see kLadder).
//
// Contract (per processed scan, never skipping one: every scan is still
// processed and published, only at lower quality):
//   * cost: one EWMA (weight 0.1) of the pose's compute for scans without an
//     AMCL filter update, one for scans with one, and one of the whole
//     filter-update scan (pose and finish() together); a filter update costs
//     ~10x a prediction, so each kind has its own average;
//   * load = max(max(predict, update) / budget, max(predict, update busy) / period):
//     the pose must meet the deadline, and a whole scan must fit in the period;
//   * shed (level + 1, up to kMaxLevel) while load > kUpFraction;
//   * restore (level - 1, down to 0) once load x 2 (the lower level's cost) < kDownFraction;
//   * after a change the averages restart and the level holds kHoldScans scans.
// With adapt false the costs are still averaged but the level never moves.
//
// Thread rules: owned by the estimator thread. Units: ns.

#include <array>
#include <cstddef>
#include <cstdint>

namespace agriloc::daemon {

/// What one level of the ladder sheds.
struct DegradeStep {
  int beam_stride;       ///< feed every beam_stride-th beam
  int particle_divisor;  ///< particle cap = max_particles / divisor (1 = no cap)
  bool skip_ndt;
};

inline constexpr std::array<DegradeStep, 5> kLadder{{
    {1, 1, false},  // 0: full quality
    {2, 1, false},  // 1: half the beams (NDT points, and AMCL's beam pool)
    {2, 2, false},  // 2: + half the particles
    {4, 4, false},  // 3: a quarter of the beams and of the particles
    {4, 4, true},   // 4: + NDT skipped (odometry-tracked pose, then AMCL alone)
}};

/// One processed scan's measured cost.
struct ScanCost {
  double compute_ns{0.0};  ///< the pose's own compute (Localizer::process_pose)
  double busy_ns{0.0};     ///< pose and finish() together (used for filter-update scans)
  bool filter_updated{false};
};

class DegradationLadder {
 public:
  static constexpr int kMaxLevel = static_cast<int>(kLadder.size()) - 1;
  static constexpr double kUpFraction = 0.6;    ///< load above this: shed
  static constexpr double kDownFraction = 0.25; ///< load x 2 below this: restore
  static constexpr int kHoldScans = 40;         ///< scans at a level before the next change

  /// Account one scan (budget_ns > 0, period_ns > 0: the measured or nominal
  /// scan period). True when the level changed: apply step().
  bool on_scan(const ScanCost& cost, double budget_ns, double period_ns, bool adapt) noexcept;

  [[nodiscard]] int level() const noexcept { return level_; }
  [[nodiscard]] const DegradeStep& step() const noexcept { return kLadder[static_cast<std::size_t>(level_)]; }
  [[nodiscard]] double load() const noexcept { return load_; }  ///< of the last on_scan() with adapt
  [[nodiscard]] std::uint64_t steps_up() const noexcept { return up_; }
  [[nodiscard]] std::uint64_t steps_down() const noexcept { return down_; }
  [[nodiscard]] int max_level() const noexcept { return max_level_; }

 private:
  double predict_ewma_ns_{0.0};      // scans without an AMCL filter update
  double update_ewma_ns_{0.0};       // scans with one
  double update_busy_ewma_ns_{0.0};  // scans with one, pose and finish() together
  double load_{0.0};
  int level_{0};
  int hold_{0};
  std::uint64_t up_{0};
  std::uint64_t down_{0};
  int max_level_{0};
};

}  // namespace agriloc::daemon
