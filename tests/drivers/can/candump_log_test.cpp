#include "agriloc/can/candump_log.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>

namespace agriloc::can {
namespace {

LogLine frame_line(std::string_view text) {
  LogLine l = parse_candump_line(text);
  EXPECT_EQ(l.kind, LogLineKind::kFrame) << text << ": " << to_string(l.error);
  return l;
}

TEST(CandumpLog, SpecVectorExtendedFrame) {
  const LogLine l = frame_line("(1699999999.133456) vcan0 00380065#0200005040");
  EXPECT_EQ(l.frame.stamp_ns, 1699999999'133456000LL);
  EXPECT_EQ(l.iface, "vcan0");
  EXPECT_TRUE(l.frame.extended());
  EXPECT_FALSE(l.frame.remote());
  EXPECT_EQ(l.frame.id(), 0x00380065U);
  ASSERT_EQ(l.frame.len, 5);
  EXPECT_EQ(l.frame.data[0], 0x02);
  EXPECT_EQ(l.frame.data[4], 0x40);
  EXPECT_EQ(l.direction, '\0');
}

TEST(CandumpLog, StandardFrameAndEmptyData) {
  LogLine l = frame_line("(0000000001.000001) can0 123#DEADBEEF");
  EXPECT_FALSE(l.frame.extended());
  EXPECT_EQ(l.frame.id(), 0x123U);
  EXPECT_EQ(l.frame.len, 4);
  EXPECT_EQ(l.frame.data[3], 0xEF);
  l = frame_line("(0000000001.000001) can0 7FF#");
  EXPECT_EQ(l.frame.id(), 0x7FFU);
  EXPECT_EQ(l.frame.len, 0);
}

TEST(CandumpLog, LowerCaseHexAndDotSeparators) {
  const LogLine l = frame_line("(1.000000) can0 1ab#11.22.3f");
  EXPECT_EQ(l.frame.id(), 0x1ABU);
  ASSERT_EQ(l.frame.len, 3);
  EXPECT_EQ(l.frame.data[2], 0x3F);
}

TEST(CandumpLog, RemoteFrames) {
  LogLine l = frame_line("(1.000000) can0 12345678#R");
  EXPECT_TRUE(l.frame.remote());
  EXPECT_TRUE(l.frame.extended());
  EXPECT_EQ(l.frame.len, 0);
  l = frame_line("(1.000000) can0 123#R5");
  EXPECT_TRUE(l.frame.remote());
  EXPECT_EQ(l.frame.len, 5);
  l = frame_line("(1.000000) can0 123#r");
  EXPECT_TRUE(l.frame.remote());
  l = frame_line("(1.000000) can0 123#R8_C");
  EXPECT_EQ(l.frame.len, 8);
  EXPECT_EQ(parse_candump_line("(1.000000) can0 123#R9").kind, LogLineKind::kError);
  EXPECT_EQ(parse_candump_line("(1.000000) can0 123#R5_C").error, LogLineError::kBadDlc);
}

TEST(CandumpLog, CanFdFrames) {
  LogLine l = frame_line("(1.000000) can0 123##1112233");
  EXPECT_TRUE(l.frame.fd);
  EXPECT_EQ(l.frame.fd_flags, kCanFdBrs);
  ASSERT_EQ(l.frame.len, 3);
  EXPECT_EQ(l.frame.data[0], 0x11);
  EXPECT_EQ(l.frame.data[2], 0x33);
  std::string big = "(1.000000) can0 00380065##3";
  for (int i = 0; i < 64; ++i) big += "A5";
  l = frame_line(big);
  EXPECT_EQ(l.frame.len, 64);
  EXPECT_EQ(l.frame.fd_flags, kCanFdBrs | kCanFdEsi);
  EXPECT_EQ(parse_candump_line(big + "A5").error, LogLineError::kBadData);
}

TEST(CandumpLog, ErrorFrame) {
  const LogLine l = frame_line("(1.000000) can0 20000040#0000000000000000");
  EXPECT_TRUE(l.frame.error());
  EXPECT_FALSE(l.frame.extended());
  EXPECT_EQ(l.frame.id(), 0x40U);  // CAN_ERR_BUSOFF
  EXPECT_EQ(l.frame.len, 8);
}

TEST(CandumpLog, NanosecondFractionAndPaddedInterface) {
  LogLine l = frame_line("(1699999999.123456789)   can0 123#00");
  EXPECT_EQ(l.frame.stamp_ns, 1699999999'123456789LL);
  EXPECT_EQ(l.iface, "can0");
  l = frame_line("(0000000012.000000) vcan0 123#00\r\n");
  EXPECT_EQ(l.frame.stamp_ns, 12 * kNsPerSecond);
}

TEST(CandumpLog, DirectionSuffixAndLen8Dlc) {
  LogLine l = frame_line("(1.000000) can0 123#11223344 R");
  EXPECT_EQ(l.direction, 'R');
  l = frame_line("(1.000000) can0 123#11223344 T");
  EXPECT_EQ(l.direction, 'T');
  l = frame_line("(1.000000) can0 123#1122334455667788_F");
  EXPECT_EQ(l.frame.len, 8);
  EXPECT_EQ(parse_candump_line("(1.000000) can0 123#11_F").error, LogLineError::kBadDlc);
  EXPECT_EQ(parse_candump_line("(1.000000) can0 123#11 X").error, LogLineError::kTrailing);
  EXPECT_EQ(parse_candump_line("(1.000000) can0 123#11 R extra").error, LogLineError::kTrailing);
}

TEST(CandumpLog, CommentsAndEmptyLines) {
  EXPECT_EQ(parse_candump_line("").kind, LogLineKind::kComment);
  EXPECT_EQ(parse_candump_line("# recorded on the robot").kind, LogLineKind::kComment);
  EXPECT_EQ(parse_candump_line(" (1.000000) can0 123#00").kind, LogLineKind::kComment);
}

TEST(CandumpLog, MalformedLinesNameTheirError) {
  EXPECT_EQ(parse_candump_line("(1699999999.1334) vcan0 123#00").error, LogLineError::kBadStamp);
  EXPECT_EQ(parse_candump_line("(1699999999.1334567) vcan0 123#00").error, LogLineError::kBadStamp);
  EXPECT_EQ(parse_candump_line("(abc.000000) vcan0 123#00").error, LogLineError::kBadStamp);
  EXPECT_EQ(parse_candump_line("(1.000000 vcan0 123#00").error, LogLineError::kBadStamp);
  EXPECT_EQ(parse_candump_line("(99999999999.000000) vcan0 123#00").error, LogLineError::kBadStamp);
  EXPECT_EQ(parse_candump_line("(1.000000)").error, LogLineError::kNoInterface);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0").error, LogLineError::kNoInterface);
  EXPECT_EQ(parse_candump_line("(1.000000)vcan0 123#00").error, LogLineError::kNoInterface);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 1234#00").error, LogLineError::kBadId);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 800#00").error, LogLineError::kBadId);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 12G#00").error, LogLineError::kBadId);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 C0000000#00").error, LogLineError::kBadId);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 123#ABC").error, LogLineError::kBadData);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 123#001122334455667788").error, LogLineError::kBadData);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 123#0G").error, LogLineError::kBadData);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 123##").error, LogLineError::kBadData);
  EXPECT_EQ(parse_candump_line("(1.000000) vcan0 20000040##0").error, LogLineError::kBadData);
}

TEST(CandumpLog, FormatRoundTripsEveryFrameKind) {
  const char* lines[] = {
      "(1699999999.133456) vcan0 00380065#0200005040",
      "(0000000001.000001) can0 123#DEADBEEF",
      "(0000000001.000001) can0 7FF#",
      "(0000000001.000001) can0 12345678#R",
      "(0000000001.000001) can0 123#R5",
      "(0000000001.000001) can0 123##1112233",
      "(0000000001.000001) can0 20000040#0000000000000000",
  };
  std::array<char, kMaxCandumpLineChars> buf{};
  for (const char* text : lines) {
    const LogLine l = frame_line(text);
    const std::size_t n = format_candump_line(l.frame, l.iface, buf);
    EXPECT_EQ(std::string_view(buf.data(), n), text);
  }
  CanFrame neg;
  neg.stamp_ns = -5;
  EXPECT_EQ(format_candump_line(neg, "can0", buf), 0U);
}

}  // namespace
}  // namespace agriloc::can
