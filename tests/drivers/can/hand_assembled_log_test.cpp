// The CAN path against a recording our writer did not make:
// data/lynx_hand_assembled.log was assembled line by line from the Lynx frame
// layout (../shared/specs/husky-can.md section 2: id = (0x7000 << 7) | device,
// DLC 5, [0] = field index, [1..4] little-endian float32; right wheels carry
// joint_direction -1), not by lynx_candump_writer.
//
// The log: 101 feedback cycles at 50 Hz from t0 = 1700000000.000000, devices
// 101..104 stamped 100 us apart within a cycle. Cycles 0..50 (1.00 s): every
// wheel 2.0 rad/s forward (raw 00000040, right wheels raw 000000C0 = -2.0).
// Cycles 51..100: left 1.0 rad/s (0000803F), right 3.0 rad/s (raw 000040C0).
// Plus a status frame, a DLC-0 request, a PC velocity demand and current and
// voltage frames every 25 cycles, none of which may move the odometry.
//
// Figures by hand (r = 0.1625 m, track = 1.75 * 0.562 = 0.9835 m), each wheel
// integrated with the trapezoid between its own frames:
//   left  wheel angle: 2.0 * 1.00 + 1.5 * 0.02 + 1.0 * 0.98 = 3.01 rad
//   right wheel angle: 2.0 * 1.00 + 2.5 * 0.02 + 3.0 * 0.98 = 4.99 rad
//   distance = r * (3.01 + 4.99) / 2                 = 0.650 m
//   yaw      = r * (4.99 - 3.01) / 0.9835            = 0.3271479 rad
// Every cycle moves 0.0065 m; composing the 100 steps as exact arcs
// (diff_drive_controller's integration) ends at x = 0.64429, y = 0.05217.

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "agriloc/can/can_odometry.hpp"
#include "agriloc/can/replay_source.hpp"

namespace agriloc::can {
namespace {

const std::string kLog = std::string(AGRILOC_SOURCE_DIR) + "/tests/drivers/can/data/lynx_hand_assembled.log";

TEST(HandAssembledLog, OdometryMatchesFiguresComputedByHand) {
  const CanParams p;  // A300 defaults: r 0.1625, separation 0.562 x 1.75, devices 101..104
  auto src = ReplaySource::open({kLog, "", false, 1.0});
  ASSERT_TRUE(src) << (src ? "" : src.error());
  CanOdometry odo(std::move(*src), p);

  int samples = 0;
  double travelled_m = 0.0;
  OdometrySample s;
  OdometrySample prev;  // the odometry starts at the identity
  while (!odo.finished()) {
    if (!odo.poll(s, 0)) continue;
    ++samples;
    EXPECT_FALSE(s.degraded) << "sample " << samples;
    travelled_m += std::hypot(s.odom_T_base.x - prev.odom_T_base.x, s.odom_T_base.y - prev.odom_T_base.y);
    prev = s;
  }
  // One sample per completed cycle after the first (the first only starts the trapezoids).
  EXPECT_EQ(samples, 100);
  // Tolerances: the four wheels of a cycle are 0.3 ms apart, and the odometry
  // aligns them to one cycle stamp, so the hand figures (each wheel over its
  // own span) hold to w * 0.3 ms = 1e-4 rad and v * 0.3 ms = 1e-4 m.
  EXPECT_NEAR(prev.odom_T_base.yaw, 0.3271479, 1e-4);
  EXPECT_NEAR(prev.odom_T_base.x, 0.64429, 2e-4);
  EXPECT_NEAR(prev.odom_T_base.y, 0.05217, 2e-4);
  // Chords of 0.0065 m arcs: within 1e-6 of the arc length 0.650 m.
  EXPECT_NEAR(travelled_m, 0.650, 2e-4);
  // The last cycle runs at the phase-two twist: v = r (1 + 3) / 2, w = r (3 - 1) / 0.9835.
  EXPECT_NEAR(prev.vx_mps, 0.325, 1e-4);
  EXPECT_NEAR(prev.wz_radps, 0.3304525, 1e-4);

  const CanHealth h = odo.health();
  EXPECT_EQ(h.decoder.total, 417U);
  EXPECT_EQ(h.decoder.count(FrameClass::kFeedback), 414U);  // 404 velocity + 5 x (current + voltage)
  EXPECT_EQ(h.decoder.count(FrameClass::kStatus), 1U);
  EXPECT_EQ(h.decoder.count(FrameClass::kRequest), 1U);
  EXPECT_EQ(h.decoder.count(FrameClass::kCommand), 1U);
  EXPECT_EQ(h.transport.malformed_lines, 0U);
}

}  // namespace
}  // namespace agriloc::can
