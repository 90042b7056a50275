#include "agriloc/can/lynx_candump_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "agriloc/can/candump_log.hpp"
#include "agriloc/can/lynx_protocol.hpp"

namespace agriloc::can {
namespace {

struct Decoded {
  StampNs stamp_ns;
  std::uint32_t device;
  std::uint8_t index;
  float value;
  std::uint32_t api;
  std::uint32_t bits;
};

std::vector<Decoded> read_back(const std::string& text) {
  std::vector<Decoded> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const LogLine l = parse_candump_line(line);
    EXPECT_EQ(l.kind, LogLineKind::kFrame) << line;
    EXPECT_EQ(l.iface, "vcan0");
    EXPECT_TRUE(l.frame.extended());
    EXPECT_EQ(l.frame.len, 5);
    const std::uint32_t api = lynx::api_of(l.frame.id());
    EXPECT_TRUE(api == lynx::kApiFeedback || api == lynx::kApiStatus) << line;
    out.push_back({l.frame.stamp_ns, lynx::device_of(l.frame.id()), l.frame.data[0],
                   lynx::load_le_f32(&l.frame.data[1]), api, lynx::load_le_u32(&l.frame.data[1])});
  }
  return out;
}

TEST(LynxCandumpWriter, VelocityFramesCarryJointDirectionsAndOffsets) {
  const CanParams params;
  std::vector<WheelSpeedSample> samples;
  for (int k = 0; k < 10; ++k) {
    WheelSpeedSample s;
    s.stamp_ns = 1'700'000'000 * kNsPerSecond + k * 20'000'000;
    for (int w = 0; w < 4; ++w) s.wheel_radps[w] = 1.0 + 0.25 * w + 0.01 * k;
    samples.push_back(s);
  }
  std::ostringstream out;
  write_lynx_candump(out, samples, params);
  const auto frames = read_back(out.str());
  // Velocity, current and voltage for 4 wheels every cycle; 7 STATUS fields
  // for 4 wheels on cycle 0 (once per second).
  ASSERT_EQ(frames.size(), 10U * 12U + 28U);

  int velocity = 0;
  StampNs last = 0;
  for (const Decoded& d : frames) {
    EXPECT_GE(d.stamp_ns, last) << "log must be in time order";
    last = d.stamp_ns;
    if (d.api != lynx::kApiFeedback || d.index != lynx::kFeedbackVelocity) continue;
    const int k = velocity / 4;
    constexpr int kOrder[4] = {0, 2, 3, 1};  // rear-left, front-right, rear-right, front-left
    const int w = kOrder[velocity % 4];
    ++velocity;
    EXPECT_EQ(d.device, static_cast<std::uint32_t>(params.device_ids[static_cast<std::size_t>(w)]));
    const double expected = (1.0 + 0.25 * w + 0.01 * k) * static_cast<double>(params.joint_directions[static_cast<std::size_t>(w)]);
    EXPECT_NEAR(d.value, expected, 1e-6);
    const StampNs want = samples[static_cast<std::size_t>(k)].stamp_ns + lynx_wheel_offset_ns(w, params);
    EXPECT_EQ(d.stamp_ns, want / 1000 * 1000);  // candump -l keeps microseconds
  }
  EXPECT_EQ(velocity, 40);
  EXPECT_EQ(lynx_wheel_offset_ns(0, params), 0);
  EXPECT_EQ(lynx_wheel_offset_ns(2, params), 125'000);  // 20 ms / 160
  EXPECT_EQ(lynx_wheel_offset_ns(3, params), 250'000);
  EXPECT_EQ(lynx_wheel_offset_ns(1, params), 375'000);
  // Same mean offset on both sides: no left/right skew.
  EXPECT_EQ(lynx_wheel_offset_ns(0, params) + lynx_wheel_offset_ns(1, params),
            lynx_wheel_offset_ns(2, params) + lynx_wheel_offset_ns(3, params));
  EXPECT_EQ(lynx_mean_wheel_offset_ns(params), 187'500);
}

TEST(LynxCandumpWriter, CurrentAndVoltageArePlausible) {
  CanParams params;
  params.iface = "vcan0";
  WheelSpeedSample s;
  s.stamp_ns = 5 * kNsPerSecond;
  s.wheel_radps[0] = -2.0;
  std::ostringstream out;
  write_lynx_candump(out, std::span(&s, 1), params);
  int current = 0;
  int voltage = 0;
  int status = 0;
  for (const Decoded& d : read_back(out.str())) {
    if (d.api == lynx::kApiStatus) {
      ++status;
      if (d.index == lynx::kStatusVersion) {
        EXPECT_EQ(d.bits, 0x01020300U);
      } else if (d.index == lynx::kStatusMotorTemp) {
        EXPECT_NEAR(d.value, 30.0F, 20.0F);
      } else if (d.index == lynx::kStatusFlagsStatus) {
        EXPECT_EQ(d.bits & lynx::kStatusFlagEstopped, 0U);
      } else if (d.index == lynx::kStatusFlagsError) {
        EXPECT_EQ(d.bits, 0U);
      }
      continue;
    }
    if (d.index == lynx::kFeedbackCurrent) {
      ++current;
      EXPECT_GT(d.value, 0.0F);
      EXPECT_LT(d.value, 10.0F);
    } else if (d.index == lynx::kFeedbackVoltage) {
      ++voltage;
      EXPECT_GT(d.value, 24.0F);
      EXPECT_LT(d.value, 27.0F);
    }
  }
  EXPECT_EQ(current, 4);
  EXPECT_EQ(voltage, 4);
  EXPECT_EQ(status, 28);
}

TEST(LynxCandumpWriter, CustomDevicesAndNegativeStampsSkipped) {
  CanParams params;
  params.device_ids = {1, 2, 3, 4};
  params.joint_directions = {-1, -1, 1, 1};
  WheelSpeedSample s[2];
  s[0].stamp_ns = -1;
  s[1].stamp_ns = kNsPerSecond;
  s[1].wheel_radps[2] = 0.5;
  std::ostringstream out;
  write_lynx_candump(out, s, params);
  const auto frames = read_back(out.str());
  ASSERT_EQ(frames.size(), 12U + 28U);
  EXPECT_EQ(frames[1].device, 3U);  // front-right has the second slot
  EXPECT_FLOAT_EQ(frames[1].value, 0.5F);
  EXPECT_EQ(out.str().substr(0, out.str().find('\n')), "(0000000001.000000) vcan0 00380001#0200000000");
}

}  // namespace
}  // namespace agriloc::can
