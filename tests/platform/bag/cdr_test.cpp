// CDR decoders: both byte orders, alignment after strings of every length,
// truncation at every byte, header kinds, capacity limits, a real payload.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "agriloc/bag/cdr.hpp"
#include "bag_test_util.hpp"

namespace agriloc::bag::cdr {
namespace {

using test::Buf;

class CdrOrder : public ::testing::TestWithParam<bool> {};

TEST_P(CdrOrder, LaserScanEveryFrameLength) {
  const bool little = GetParam();
  const std::vector<float> ranges{1.5F, std::numeric_limits<float>::infinity(), 0.25F, 30.0F};
  // Frame ids of 0..9 characters move every later field across the padding.
  for (int len = 0; len < 10; ++len) {
    const std::string frame(static_cast<std::size_t>(len), 'f');
    const Buf b = test::laser_scan_cdr(little, 1700000000, 123456789, frame, -2.35619449F, 0.00436332F, 30.0F,
                                       ranges, {7.0F, 8.0F, 9.0F, 10.0F});
    auto m = std::make_unique<LaserScanMsg>();
    ASSERT_EQ(decode(b, *m), DecodeError::kOk) << len;
    EXPECT_EQ(m->header.stamp_ns(), 1700000000LL * 1000000000LL + 123456789);
    EXPECT_EQ(m->header.frame_id.view(), frame);
    EXPECT_EQ(m->angle_min, -2.35619449F);
    EXPECT_EQ(m->angle_increment, 0.00436332F);
    EXPECT_EQ(m->range_max, 30.0F);
    EXPECT_EQ(m->scan_time, 0.025F);
    ASSERT_EQ(m->ranges_size, 4u);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(m->ranges[i], ranges[i]);
    ASSERT_EQ(m->intensities_size, 4u);
    EXPECT_EQ(m->intensities[3], 10.0F);

    LaserScan s;
    to_laser_scan(*m, 7, s);
    EXPECT_EQ(s.count, 4);
    EXPECT_TRUE(s.has_intensities);
    EXPECT_EQ(s.sequence, 7u);
    EXPECT_EQ(s.angle_min_rad, static_cast<double>(-2.35619449F));
    EXPECT_TRUE(std::isinf(s.ranges_m[1]));
  }
}

TEST_P(CdrOrder, OdometryWithDoublesAfterOddStrings) {
  const bool little = GetParam();
  for (int len = 0; len < 9; ++len) {
    const std::string child(static_cast<std::size_t>(len), 'c');
    const Buf b = test::odometry_cdr(little, 12, 500, "odom", child, 1.25, -3.5, 0.75, 0.4, -0.2);
    auto m = std::make_unique<OdometryMsg>();
    ASSERT_EQ(decode(b, *m), DecodeError::kOk) << len;
    EXPECT_EQ(m->header.frame_id.view(), "odom");
    EXPECT_EQ(m->child_frame_id.view(), child);
    EXPECT_EQ(m->position.x, 1.25);
    EXPECT_EQ(m->position.y, -3.5);
    EXPECT_NEAR(yaw_of(m->orientation), 0.75, 1e-15);
    EXPECT_EQ(m->pose_covariance[0], 0.01);
    EXPECT_EQ(m->linear.x, 0.4);
    EXPECT_EQ(m->angular.z, -0.2);
  }
}

TEST_P(CdrOrder, TfMessage) {
  std::vector<test::Tf> tfs{{5, 6, "odom", "base_link", 1.0, 2.0, 0.0, test::yaw_quat(0.3)},
                            {5, 6, "base_link", "laser_mount_with_a_long_name", 0.2, 0.0, 0.4, {1.0, 0.0, 0.0, 0.0}}};
  const Buf b = test::tf_cdr(GetParam(), tfs);
  auto m = std::make_unique<TfMessage>();
  ASSERT_EQ(decode(b, *m), DecodeError::kOk);
  ASSERT_EQ(m->size, 2u);
  EXPECT_EQ(m->transforms[0].child_frame_id.view(), "base_link");
  EXPECT_EQ(m->transforms[1].header.frame_id.view(), "base_link");
  EXPECT_EQ(m->transforms[1].translation.z, 0.4);
  EXPECT_EQ(m->transforms[1].rotation.x, 1.0);
  EXPECT_NEAR(yaw_of(m->transforms[0].rotation), 0.3, 1e-15);
}

TEST_P(CdrOrder, Imu) {
  test::CdrWriter w(GetParam());
  w.header(1, 2, "imu");
  w.quat(test::yaw_quat(-1.0));
  for (int i = 0; i < 9; ++i) w.put(0.1 * i);
  w.vec3(0.0, 0.0, 0.5);
  for (int i = 0; i < 9; ++i) w.put(0.0);
  w.vec3(0.0, 0.0, 9.81);
  for (int i = 0; i < 9; ++i) w.put(-1.0);
  ImuMsg m;
  ASSERT_EQ(decode(w.bytes(), m), DecodeError::kOk);
  EXPECT_NEAR(yaw_of(m.orientation), -1.0, 1e-15);
  EXPECT_EQ(m.orientation_covariance[8], 0.1 * 8);
  EXPECT_EQ(m.angular_velocity.z, 0.5);
  EXPECT_EQ(m.linear_acceleration.z, 9.81);
  EXPECT_EQ(m.linear_acceleration_covariance[8], -1.0);
}

INSTANTIATE_TEST_SUITE_P(ByteOrder, CdrOrder, ::testing::Values(true, false));

TEST(Cdr, EveryTruncationFails) {
  const Buf scan = test::laser_scan_cdr(true, 1, 2, "laser", -1.0F, 0.5F, 10.0F, {1.0F, 2.0F, 3.0F});
  const Buf odom = test::odometry_cdr(true, 1, 2, "odom", "base_link", 1.0, 2.0, 3.0);
  const Buf tf = test::tf_cdr(true, {{1, 2, "odom", "base_link", 0, 0, 0, {}}});
  auto s = std::make_unique<LaserScanMsg>();
  auto o = std::make_unique<OdometryMsg>();
  auto t = std::make_unique<TfMessage>();
  for (std::size_t n = 0; n < scan.size(); ++n) {
    EXPECT_NE(decode(std::span(scan.data(), n), *s), DecodeError::kOk) << n;
  }
  for (std::size_t n = 0; n < odom.size(); ++n) {
    EXPECT_NE(decode(std::span(odom.data(), n), *o), DecodeError::kOk) << n;
  }
  for (std::size_t n = 0; n < tf.size(); ++n) {
    EXPECT_NE(decode(std::span(tf.data(), n), *t), DecodeError::kOk) << n;
  }
}

TEST(Cdr, EncapsulationKinds) {
  Buf b = test::odometry_cdr(true, 1, 2, "odom", "base_link", 1.0, 2.0, 3.0);
  auto o = std::make_unique<OdometryMsg>();
  b[1] = 0x07;  // PLAIN_CDR2_LE
  EXPECT_EQ(decode(b, *o), DecodeError::kEncapsulation);
  b[1] = 0x03;  // PL_CDR_LE
  EXPECT_EQ(decode(b, *o), DecodeError::kEncapsulation);
  b[1] = 0x01;
  b[2] = 0x55;  // options bytes are ignored, as rmw does
  EXPECT_EQ(decode(b, *o), DecodeError::kOk);
  EXPECT_EQ(decode(std::span(b.data(), 3), *o), DecodeError::kNoHeader);
}

TEST(Cdr, Limits) {
  auto s = std::make_unique<LaserScanMsg>();
  const Buf many = test::laser_scan_cdr(true, 1, 2, "laser", -1.0F, 0.001F, 10.0F,
                                        std::vector<float>(static_cast<std::size_t>(kMaxBeams) + 1, 1.0F));
  EXPECT_EQ(decode(many, *s), DecodeError::kTooManyBeams);
  const Buf exact = test::laser_scan_cdr(true, 1, 2, "laser", -1.0F, 0.001F, 10.0F,
                                         std::vector<float>(static_cast<std::size_t>(kMaxBeams), 1.0F));
  EXPECT_EQ(decode(exact, *s), DecodeError::kOk);
  const Buf long_frame = test::laser_scan_cdr(true, 1, 2, std::string(FrameId::kCapacity + 1, 'x'), -1.0F, 0.5F,
                                              10.0F, {1.0F});
  EXPECT_EQ(decode(long_frame, *s), DecodeError::kStringTooLong);
  Buf no_nul = test::laser_scan_cdr(true, 1, 2, "laser", -1.0F, 0.5F, 10.0F, {1.0F});
  no_nul[4 + 8 + 4 + 5] = 'X';  // the frame id's NUL
  EXPECT_EQ(decode(no_nul, *s), DecodeError::kBadString);
  std::vector<test::Tf> tfs(TfMessage::kCapacity + 1);
  auto t = std::make_unique<TfMessage>();
  EXPECT_EQ(decode(test::tf_cdr(true, tfs), *t), DecodeError::kTooManyTransforms);
  // A count far beyond the bytes is caught before any element is read.
  Buf huge = test::tf_cdr(true, {});
  huge[4] = huge[5] = huge[6] = 0xFF;
  EXPECT_EQ(decode(huge, *t), DecodeError::kTruncated);
}

TEST(Cdr, PayloadOfTheMitBag) {
  // The first /odom message of ../shared/data/mit-csail/rosbag2 (written by
  // rosbags, an independent implementation), first 64 bytes.
  const Buf head{0x00, 0x01, 0x00, 0x00, 0xF5, 0xA8, 0xA4, 0x43, 0xB0, 0x64, 0x5B, 0x35, 0x05, 0x00, 0x00, 0x00,
                 0x6F, 0x64, 0x6F, 0x6D, 0x00, 0x00, 0x00, 0x00, 0x0A, 0x00, 0x00, 0x00, 0x62, 0x61, 0x73, 0x65,
                 0x5F, 0x6C, 0x69, 0x6E, 0x6B, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x6A, 0x14, 0x92, 0xCC,
                 0x4A, 0x04, 0x82, 0x40};
  Reader r(head);
  std::int32_t sec = 0;
  std::uint32_t nsec = 0;
  char frame[16];
  std::size_t len = 0;
  ASSERT_TRUE(r.i32(sec) && r.u32(nsec) && r.string(frame, 15, len));
  EXPECT_EQ(sec, 1134864629);
  EXPECT_EQ(nsec, 895182000u);
  EXPECT_EQ(std::string_view(frame, len), "odom");
  ASSERT_TRUE(r.string(frame, 15, len));
  EXPECT_EQ(std::string_view(frame, len), "base_link");
  double x = 0.0;
  ASSERT_TRUE(r.f64(x));  // 4 bytes of padding skipped
  EXPECT_NEAR(x, 576.5, 0.1);
}

}  // namespace
}  // namespace agriloc::bag::cdr
