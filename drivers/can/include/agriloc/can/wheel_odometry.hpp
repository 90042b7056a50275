#pragma once
// Skid-steer wheel odometry from per-wheel Lynx velocity frames.
//
// Model (spec section 5, the diff_drive_controller convention):
//   - each wheel's velocity [wheel rad/s] is integrated with that wheel's own
//     receive stamps: trapezoid between successive velocity frames, the
//     interval clamped to max_integration_dt_s;
//   - per side, the wheel rotation is the mean of the contributing wheels
//     (front and rear); a stale wheel is left out;
//   - dl = r * rot_left, dr = r * rot_right, ds = (dl + dr) / 2,
//     dyaw = (dr - dl) / (multiplier * separation);
//   - the pose is advanced by the exact arc agriloc::se2_exp(ds, 0, dyaw).
//
// Cycles: one OdometrySample is produced per feedback cycle, i.e. when every
// non-stale wheel has delivered a velocity since the previous sample. Its
// stamp is the stamp of the frame that completed the cycle. The other wheels'
// integrals (which end at their own, slightly earlier, last frames) are
// extrapolated to that stamp with their last velocity, and the same amount is
// taken off the next cycle, so every wheel covers exactly the same interval
// and nothing is counted twice (errors O(accel * offset^2), sub-micrometre).
//
// Staleness: a wheel with no velocity for CanParams::stale_timeout_ns() (about
// 3 missed periods) is stale. Its gap is never integrated; it stops
// contributing, and samples are `degraded` while any wheel is stale or has
// not yet covered a full cycle after recovering. If a whole side is stale, the
// pose is held (no integration) and the twist is zero. The first velocity
// after staleness only restarts that wheel's integration; it contributes from
// the next complete cycle on. Time goes forward only through frame stamps and
// update_time(): the class never reads a clock, so replay and live behave alike.
//
// Covariance: first-order propagation P' = F P F^T + R Q R^T with the local
// random-walk noise Q = diag(var_forward_per_m |ds|, var_lateral_per_m |ds|,
// var_yaw_per_rad |dyaw| + var_yaw_per_m |ds|), so it grows with distance and
// turning, independent of the feedback rate.
//
// Not thread-safe (one owner). noexcept, no allocation.

#include <array>
#include <cstdint>

#include "agriloc/can/can_params.hpp"
#include "agriloc/can/lynx_decoder.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::can {

/// Odometry-side counters.
struct OdometryCounters {
  std::uint64_t velocity_frames{0};
  std::uint64_t samples{0};           ///< OdometrySamples produced
  std::uint64_t degraded_samples{0};
  std::uint64_t stale_events{0};      ///< wheel fresh -> stale transitions
  std::uint64_t recoveries{0};        ///< wheel stale -> fresh transitions
  std::uint64_t clamped_intervals{0}; ///< intervals longer than max_integration_dt_s
  std::uint64_t zero_intervals{0};    ///< same stamp twice (batched delivery): not integrated
  std::uint64_t backward_stamps{0};   ///< stamp before the wheel's previous one: wheel restarted
};

class WheelOdometry {
 public:
  explicit WheelOdometry(const CanParams& params) noexcept;

  /// Feed one velocity [wheel rad/s, + = forward] of `wheel` (0..3) received
  /// at `stamp_ns`. Returns true and fills `out` when this completes a cycle.
  bool add_velocity(int wheel, StampNs stamp_ns, double velocity_radps, OdometrySample& out) noexcept;

  /// Advance the staleness clock without a frame (e.g. on a read timeout),
  /// `now_ns` in the frames' time base. Returns true if a wheel became stale.
  bool update_time(StampNs now_ns) noexcept;

  /// Bit w set if wheel w is stale.
  [[nodiscard]] std::uint8_t stale_mask() const noexcept;
  [[nodiscard]] bool degraded() const noexcept;
  [[nodiscard]] const OdometrySample& last() const noexcept { return last_; }
  [[nodiscard]] const OdometryCounters& counters() const noexcept { return counters_; }
  /// Total distance integrated (|ds| summed) [m].
  [[nodiscard]] double distance_m() const noexcept { return distance_m_; }

 private:
  struct WheelState {
    StampNs last_stamp_ns{0};
    double last_velocity_radps{0.0};
    double rotation_rad{0.0};   ///< integrated since the previous sample
    bool has_reference{false};  ///< last_stamp/last_velocity valid for integration
    bool covered{false};        ///< integrating since before the previous sample
    bool stale{true};
    bool pending{false};        ///< delivered a velocity since the previous sample
  };

  void mark_stale(StampNs now_ns) noexcept;
  void emit(StampNs stamp_ns, OdometrySample& out) noexcept;

  double radius_m_;
  double track_m_;
  StampNs stale_timeout_ns_;
  StampNs max_dt_ns_;
  double var_forward_per_m_;
  double var_lateral_per_m_;
  double var_yaw_per_rad_;
  double var_yaw_per_m_;
  bool started_{false};
  std::array<WheelState, kWheelCount> wheels_{};
  OdometrySample last_{};
  double distance_m_{0.0};
  OdometryCounters counters_{};
};

/// Pose at `stamp_ns` between two samples `a` and `b` (a.stamp_ns <= stamp_ns
/// <= b.stamp_ns): constant-twist (exact arc) interpolation of the relative
/// motion, linear in twist and covariance, degraded if either is. Returns
/// false (and leaves `out` alone) if the stamp lies outside [a, b] or b is
/// not after a. Pure, noexcept.
[[nodiscard]] bool interpolate_odometry(const OdometrySample& a, const OdometrySample& b, StampNs stamp_ns,
                                        OdometrySample& out) noexcept;

/// Logarithm of SE(2): the twist (vx, vy, wz) whose se2_exp is `p`.
struct Twist2 {
  double vx{0.0};
  double vy{0.0};
  double wz{0.0};
};
[[nodiscard]] Twist2 se2_log(const Pose2& p) noexcept;

}  // namespace agriloc::can
