#pragma once
// Husky A300 Lynx CAN odometry parameters. Owner: drivers/can (issue 6). Keep visit() in sync.

#include <array>
#include <cstdint>
#include <string>

#include "agriloc/core/params.hpp"

namespace agriloc::can {

struct CanParams {
  std::string iface{"vcan0"};
  /// Lynx device ids for rear-left, front-left, front-right, rear-right.
  std::array<std::int64_t, 4> device_ids{101, 102, 103, 104};
  std::array<std::int64_t, 4> joint_directions{1, 1, -1, -1};
  double wheel_radius_m{0.1625};
  double wheel_separation_m{0.562};
  double wheel_separation_multiplier{1.75};
  double feedback_rate_hz{50.0};

  void visit(ParamVisitor& v) {
    v.text("iface", iface, "SocketCAN interface of the motor bus");
    v.integer_list("device_ids", device_ids, 0, 127,
                   "Lynx ids of [rear-left, front-left, front-right, rear-right]");
    v.integer_list("joint_directions", joint_directions, -1, 1, "sign of each wheel's joint");
    v.real("wheel_radius_m", wheel_radius_m, 0.01, 2.0, "wheel radius [m]");
    v.real("wheel_separation_m", wheel_separation_m, 0.05, 5.0, "track width [m]");
    v.real("wheel_separation_multiplier", wheel_separation_multiplier, 0.1, 10.0,
           "skid-steer effective-track multiplier");
    v.real("feedback_rate_hz", feedback_rate_hz, 1.0, 1000.0, "Lynx feedback rate [Hz]");
  }
};

}  // namespace agriloc::can
