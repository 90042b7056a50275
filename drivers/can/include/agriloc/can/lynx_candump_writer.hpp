#pragma once
// Writing wheel speeds as a `candump -l` log of Lynx FEEDBACK frames, as the
// Husky A300's motor drivers would put them on the bus. Used by `agriloc sim`
// to write DIR/can.log. Owner: drivers/can (issue 6).

#include <ostream>
#include <span>

#include "agriloc/can/can_params.hpp"
#include "agriloc/core/time.hpp"

namespace agriloc::can {

/// One feedback cycle: the four wheel speeds [wheel rad/s, positive = robot
/// forward, i.e. before joint directions are applied] at `stamp_ns`, in the
/// order rear-left, front-left, front-right, rear-right.
struct WheelSpeedSample {
  StampNs stamp_ns{0};
  double wheel_radps[4]{0.0, 0.0, 0.0, 0.0};
};

/// Append one `candump -l` line per wheel per sample (FEEDBACK api 0x7000,
/// index 2 = velocity, plus current/voltage fields at a lower rate), using
/// `params` for device ids and joint directions and `iface` as interface name.
void write_lynx_candump(std::ostream& out, std::span<const WheelSpeedSample> samples,
                        const CanParams& params);

}  // namespace agriloc::can
