#include "agriloc/can/lynx_decoder.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "agriloc/can/candump_log.hpp"

namespace agriloc::can {
namespace {

CanFrame from_log(std::string_view line) {
  const LogLine l = parse_candump_line(line);
  EXPECT_EQ(l.kind, LogLineKind::kFrame) << line;
  return l.frame;
}

CanFrame feedback(std::uint32_t device, std::uint8_t index, float value) {
  CanFrame f;
  f.can_id = lynx::make_id(lynx::kApiFeedback, device) | kCanEffFlag;
  f.len = 5;
  f.data[0] = index;
  lynx::store_le_f32(value, &f.data[1]);
  return f;
}

class LynxDecoderTest : public ::testing::Test {
 protected:
  CanParams params_;
  LynxDeviceMap map_ = LynxDeviceMap::from(params_);
};

TEST_F(LynxDecoderTest, IdLayoutMatchesSpecTable) {
  EXPECT_EQ(lynx::make_id(lynx::kApiFeedback, 101), 0x00380065U);
  EXPECT_EQ(lynx::make_id(lynx::kApiFeedback, 104), 0x00380068U);
  EXPECT_EQ(lynx::make_id(lynx::kApiStatus, 101), 0x003800E5U);
  EXPECT_EQ(lynx::make_id(lynx::kApiVelocityDemand, 101), 0x003035E5U);
  EXPECT_EQ(lynx::make_id(lynx::kApiProtectionMotorState, 104), 0x006000E8U);
  EXPECT_EQ(lynx::api_of(0x00380165U), lynx::kApiDebug);
  EXPECT_EQ(lynx::device_of(0x00380165U), 101U);
}

TEST_F(LynxDecoderTest, SpecVectorVelocityForwardOnBothSides) {
  const LynxMessage left = decode_lynx_frame(from_log("(1699999999.133456) vcan0 00380065#0200005040"), map_);
  EXPECT_EQ(left.cls, FrameClass::kFeedback);
  EXPECT_TRUE(left.is_velocity());
  EXPECT_EQ(left.wheel, static_cast<int>(Wheel::kRearLeft));
  EXPECT_DOUBLE_EQ(left.velocity_radps, 3.25);
  EXPECT_EQ(left.stamp_ns, 1699999999'133456000LL);

  const LynxMessage right = decode_lynx_frame(from_log("(1699999999.133556) vcan0 00380067#02000050C0"), map_);
  EXPECT_EQ(right.wheel, static_cast<int>(Wheel::kFrontRight));
  EXPECT_FLOAT_EQ(right.raw_f32, -3.25F);
  EXPECT_DOUBLE_EQ(right.velocity_radps, 3.25);  // joint direction -1: forward
}

TEST_F(LynxDecoderTest, SpecVectorCurrentVoltageVersion) {
  LynxDecoder dec(params_);
  LynxMessage m = dec.feed(from_log("(1699999999.133656) vcan0 00380065#000000C03F"));
  EXPECT_EQ(m.cls, FrameClass::kFeedback);
  EXPECT_EQ(m.index, lynx::kFeedbackCurrent);
  EXPECT_FLOAT_EQ(m.raw_f32, 1.5F);
  m = dec.feed(from_log("(1699999999.133756) vcan0 00380065#013333D341"));
  EXPECT_EQ(m.index, lynx::kFeedbackVoltage);
  EXPECT_NEAR(m.raw_f32, 26.4F, 1e-5F);
  m = dec.feed(from_log("(1699999999.150000) vcan0 003800E5#0000030201"));
  EXPECT_EQ(m.cls, FrameClass::kStatus);
  EXPECT_EQ(m.index, lynx::kStatusVersion);
  const std::uint32_t v = dec.wheel(0).version;
  EXPECT_EQ(v >> 24, 1U);
  EXPECT_EQ((v >> 16) & 0xFFU, 2U);
  EXPECT_EQ((v >> 8) & 0xFFU, 3U);
  EXPECT_EQ(v & 0xFFU, 0U);  // release firmware
  EXPECT_DOUBLE_EQ(dec.wheel(0).current_a, 1.5);
  EXPECT_NEAR(dec.wheel(0).voltage_v, 26.4, 1e-5);
  EXPECT_EQ(dec.counters().count(FrameClass::kFeedback), 2U);
  EXPECT_EQ(dec.counters().count(FrameClass::kStatus), 1U);
}

TEST_F(LynxDecoderTest, SpecVectorPcFramesAreCommands) {
  EXPECT_EQ(decode_lynx_frame(from_log("(1699999999.140000) vcan0 003035E5#00005040"), map_).cls,
            FrameClass::kCommand);
  EXPECT_EQ(decode_lynx_frame(from_log("(1700000000.000000) vcan0 00600065#00"), map_).cls,
            FrameClass::kCommand);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00580065#00"), map_).cls, FrameClass::kCommand);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00780065#0011"), map_).cls, FrameClass::kCommand);
}

TEST_F(LynxDecoderTest, SkippedClasses) {
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380065#"), map_).cls, FrameClass::kRequest);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 003800E6#"), map_).cls, FrameClass::kRequest);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380069#0200005040"), map_).cls,
            FrameClass::kOtherDevice);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 02021542#00006009"), map_).cls,
            FrameClass::kOtherDevice);  // a Puma STATUS_SPD frame
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 065#0200005040"), map_).cls, FrameClass::kStandard);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380065#R5"), map_).cls, FrameClass::kRemote);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380065##10200005040"), map_).cls, FrameClass::kFd);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380165#0100000000"), map_).cls, FrameClass::kOtherApi);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00600165#00"), map_).cls, FrameClass::kOtherApi);
  const LynxMessage err = decode_lynx_frame(from_log("(1.000000) vcan0 20000040#0000000000000000"), map_);
  EXPECT_EQ(err.cls, FrameClass::kErrorFrame);
  EXPECT_EQ(err.error_class, 0x40U);
}

TEST_F(LynxDecoderTest, MalformedIndexedFrames) {
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380065#02000050"), map_).cls, FrameClass::kMalformed);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380065#020000504000"), map_).cls,
            FrameClass::kMalformed);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 00380065#0300005040"), map_).cls, FrameClass::kMalformed);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 003800E5#0700000000"), map_).cls, FrameClass::kMalformed);
  EXPECT_EQ(decode_lynx_frame(from_log("(1.000000) vcan0 006000E5#04"), map_).cls, FrameClass::kMalformed);
}

TEST_F(LynxDecoderTest, RejectsNonFiniteAndImpossibleValues) {
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                       -std::numeric_limits<float>::infinity(), 21.0F, -1000.0F};
  LynxDecoder dec(params_);
  for (const float v : bad) {
    EXPECT_EQ(dec.feed(feedback(101, lynx::kFeedbackVelocity, v)).cls, FrameClass::kRejectedValue) << v;
  }
  EXPECT_EQ(dec.feed(feedback(101, lynx::kFeedbackVelocity, 19.5F)).cls, FrameClass::kFeedback);
  EXPECT_EQ(dec.feed(feedback(101, lynx::kFeedbackVoltage, -1.0F)).cls, FrameClass::kRejectedValue);
  EXPECT_EQ(dec.feed(feedback(101, lynx::kFeedbackCurrent, 1e6F)).cls, FrameClass::kRejectedValue);
  EXPECT_EQ(dec.counters().count(FrameClass::kRejectedValue), 7U);
  EXPECT_EQ(dec.counters().rejected_speeds, 5U);  // the velocity ones, NaN and infinities included
  EXPECT_DOUBLE_EQ(dec.counters().max_rejected_speed_radps, -1000.0);
  EXPECT_DOUBLE_EQ(dec.wheel(0).velocity_radps, 19.5);  // rejected values never reach the state
}

TEST_F(LynxDecoderTest, StatusFlagsEstopAndProtection) {
  LynxDecoder dec(params_);
  CanFrame f;
  f.can_id = lynx::make_id(lynx::kApiStatus, 102) | kCanEffFlag;
  f.len = 5;
  f.data[0] = lynx::kStatusFlagsStatus;
  lynx::store_le_u32(lynx::kStatusFlagEstopped | 0x3U, &f.data[1]);
  EXPECT_EQ(dec.feed(f).cls, FrameClass::kStatus);
  EXPECT_TRUE(dec.wheel(1).estopped());
  EXPECT_TRUE(dec.any_estopped());
  EXPECT_FALSE(dec.any_faulted());

  f.data[0] = lynx::kStatusMotorTemp;
  lynx::store_le_f32(45.5F, &f.data[1]);
  EXPECT_EQ(dec.feed(f).cls, FrameClass::kStatus);
  EXPECT_DOUBLE_EQ(dec.wheel(1).motor_temp_c, 45.5);
  lynx::store_le_f32(std::numeric_limits<float>::quiet_NaN(), &f.data[1]);
  EXPECT_EQ(dec.feed(f).cls, FrameClass::kRejectedValue);

  f.data[0] = lynx::kStatusFlagsError;
  lynx::store_le_u32(0x2U, &f.data[1]);  // MOTOR_FAULT
  dec.feed(f);
  EXPECT_TRUE(dec.any_faulted());

  const LynxMessage p = dec.feed(from_log("(1.000000) vcan0 006000E8#02"));
  EXPECT_EQ(p.cls, FrameClass::kProtection);
  EXPECT_EQ(dec.wheel(3).protection, lynx::ProtectionState::kOverheated);
}

TEST_F(LynxDecoderTest, CustomDeviceMap) {
  CanParams p;
  p.device_ids = {11, 12, 13, 14};
  p.joint_directions = {-1, 1, 1, -1};
  const LynxDeviceMap map = LynxDeviceMap::from(p);
  const LynxMessage m = decode_lynx_frame(feedback(11, lynx::kFeedbackVelocity, 2.0F), map);
  EXPECT_EQ(m.wheel, 0);
  EXPECT_DOUBLE_EQ(m.velocity_radps, -2.0);
  EXPECT_EQ(decode_lynx_frame(feedback(101, lynx::kFeedbackVelocity, 2.0F), map).cls, FrameClass::kOtherDevice);
}

}  // namespace
}  // namespace agriloc::can
