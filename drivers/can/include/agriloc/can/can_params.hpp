#pragma once
// Husky A300 Lynx CAN odometry parameters. Owner: drivers/can. Keep visit() in sync.
// Defaults are the A300 values of clearpath_control/config/a300/control.yaml
// (spec /work/shared/specs/husky-can.md sections 2 and 5).

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::can {

/// can.source: live SocketCAN or a candump log.
enum class SourceKind : std::uint8_t { kSocket = 0, kReplay = 1 };
constexpr std::array<std::string_view, 2> enum_names(SourceKind) { return {"socket", "replay"}; }

struct CanParams {
  /// Where frames come from: "socket" (SocketCAN, listen only) or "replay"
  /// (a `candump -l` log). Same decoder and odometry either way.
  SourceKind source{SourceKind::kSocket};
  std::string iface{"vcan0"};
  /// candump -l log for source "replay".
  std::string replay_file{""};
  /// Replay paced by the log's stamps (true) or as fast as possible (false).
  bool replay_realtime{true};
  /// Lynx device ids for rear-left, front-left, front-right, rear-right.
  std::array<std::int64_t, 4> device_ids{101, 102, 103, 104};
  std::array<std::int64_t, 4> joint_directions{1, 1, -1, -1};
  double wheel_radius_m{0.1625};
  double wheel_separation_m{0.562};
  double wheel_separation_multiplier{1.75};
  double feedback_rate_hz{50.0};
  /// A wheel is stale when no velocity arrived for this many feedback periods
  /// (3 missed frames plus half a period of jitter).
  double stale_periods{3.5};
  /// Longest interval integrated between two velocity frames of one wheel [s].
  double max_integration_dt_s{0.1};
  /// Wheel speeds beyond this are physically impossible and rejected and
  /// counted [rad/s] (A300 limit 2 m/s = 12.3 rad/s; 20 leaves 60 % margin
  /// for wheel slip spikes).
  double max_wheel_speed_radps{20.0};
  /// Odometry covariance growth (random walk): variance added per metre
  /// travelled along / across the base x axis, and per radian turned.
  double var_forward_per_m{0.0025};
  double var_lateral_per_m{0.0005};
  double var_yaw_per_rad{0.01};
  double var_yaw_per_m{0.0005};

  void visit(ParamVisitor& v) {
    v.choice("source", source, "frame source: live SocketCAN or a candump log");
    v.text("iface", iface, "SocketCAN interface of the motor bus");
    v.text("replay_file", replay_file, "candump -l log for source replay");
    v.boolean("replay_realtime", replay_realtime, "pace replay by the log's stamps");
    v.integer_list("device_ids", device_ids, 0, 127,
                   "Lynx ids of [rear-left, front-left, front-right, rear-right]");
    v.integer_list("joint_directions", joint_directions, -1, 1, "sign of each wheel's joint");
    v.real("wheel_radius_m", wheel_radius_m, 0.01, 2.0, "wheel radius [m]");
    v.real("wheel_separation_m", wheel_separation_m, 0.05, 5.0, "track width [m]");
    v.real("wheel_separation_multiplier", wheel_separation_multiplier, 0.1, 10.0,
           "skid-steer effective-track multiplier");
    v.real("feedback_rate_hz", feedback_rate_hz, 1.0, 1000.0, "Lynx feedback rate [Hz]");
    v.real("stale_periods", stale_periods, 1.5, 50.0, "feedback periods without a frame before a wheel is stale");
    v.real("max_integration_dt_s", max_integration_dt_s, 0.001, 0.5, "longest integrated frame interval [s]");
    v.real("max_wheel_speed_radps", max_wheel_speed_radps, 1.0, 500.0, "reject faster wheel speeds [rad/s]");
    v.real("var_forward_per_m", var_forward_per_m, 0.0, 1.0, "forward variance growth [m^2/m]");
    v.real("var_lateral_per_m", var_lateral_per_m, 0.0, 1.0, "lateral variance growth [m^2/m]");
    v.real("var_yaw_per_rad", var_yaw_per_rad, 0.0, 1.0, "yaw variance growth per turn [rad^2/rad]");
    v.real("var_yaw_per_m", var_yaw_per_m, 0.0, 1.0, "yaw variance growth per distance [rad^2/m]");
  }

  /// Stale timeout [ns] derived from feedback_rate_hz and stale_periods.
  [[nodiscard]] std::int64_t stale_timeout_ns() const noexcept {
    return static_cast<std::int64_t>(stale_periods / feedback_rate_hz * 1e9);
  }
};

}  // namespace agriloc::can
