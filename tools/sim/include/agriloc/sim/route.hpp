#pragma once
// The Husky's route through the plantation and the controller that drives it.
//
// The route is a dense polyline (5 cm spacing) of straight lane passes and
// headland manoeuvres: U-turns (semicircles from one lane to the next) and, at
// some turns, a full 360 deg loop in the headland before turning. Lanes are
// visited boustrophedon from a seed-chosen start lane, bouncing at the outer
// lanes, for as long as needed.
//
// drive() follows the route with pure pursuit and speed/acceleration/yaw-rate
// limits and integrates the true pose at 200 Hz (exact arcs), so the motion is
// smooth: the true body twist is continuous up to the acceleration limits.

#include <cstdint>
#include <vector>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/time.hpp"
#include "agriloc/sim/world.hpp"

namespace agriloc::sim {

struct RoutePoint {
  double x{0.0};
  double y{0.0};
  double heading{0.0};    ///< path tangent [rad]
  double curvature{0.0};  ///< signed, 1/m (left positive)
  double s{0.0};          ///< arc length from the start [m]
  std::int32_t lane{-1};  ///< lane index on straight passes, -1 in the headlands
};

struct Route {
  std::vector<RoutePoint> points;
  /// [begin, end) point index of every straight lane pass, in order.
  std::vector<std::pair<std::size_t, std::size_t>> passes;
  std::int64_t loops{0};  ///< number of 360 deg loops
};

/// Plan a route of at least `min_length_m` through the lanes of `world`.
[[nodiscard]] Route plan_route(const World& world, std::uint64_t seed, double min_length_m);

/// The mapping drive: every lane once, from the west end of lane 0, with
/// U-turns and no loops.
[[nodiscard]] Route plan_coverage_route(const World& world);

/// The true state of the robot at one 200 Hz step.
struct TrueState {
  StampNs stamp_ns{0};
  Pose2 map_T_base{};
  double v_mps{0.0};     ///< forward speed
  double w_radps{0.0};   ///< yaw rate
};

struct DriveOptions {
  double cruise_mps{1.0};
  double max_lateral_accel_mps2{0.25};  ///< sets the speed in turns
  double accel_mps2{0.5};
  double decel_mps2{1.0};
  double max_yaw_rate_radps{1.0};
  double yaw_accel_radps2{2.0};
  double lookahead_m{1.5};
  double step_s{0.005};                 ///< 200 Hz
  /// Kidnapping: at this time [s] jump to a point well inside the pass two
  /// passes ahead (negative: never). The robot is put down at rest.
  double kidnap_time_s{-1.0};
  /// The kidnap moves the robot two lanes over (same x and heading) at the
  /// first step after kidnap_time_s inside a lane pass (3 m from its ends)
  /// with a later pass of the same direction two lanes over.
  bool kidnap_two_rows{false};
  /// Odometry fault manoeuvre: at the first step after reverse_start_s inside
  /// a lane pass (5 m from its ends) the robot stops and reverses straight at
  /// reverse_mps for reverse_duration_s, then follows the route again.
  double reverse_start_s{-1.0};
  double reverse_duration_s{5.0};
  double reverse_mps{0.5};
};

struct DriveResult {
  std::vector<TrueState> states;  ///< states[k].stamp_ns = t0 + k * step
  std::int64_t kidnap_step{-1};   ///< first step after the jump, -1 if none
  Pose2 kidnap_from{};
  Pose2 kidnap_to{};
  std::int64_t reverse_step{-1};  ///< first step of the reversing manoeuvre, -1 if none
  std::int64_t reverse_end_step{-1};
};

/// Drive `route` for `duration_s`, starting at rest at its first point at t0_ns.
[[nodiscard]] DriveResult drive(const Route& route, const DriveOptions& options, StampNs t0_ns,
                                double duration_s, std::uint64_t seed);

}  // namespace agriloc::sim
