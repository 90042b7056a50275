// DDS inputs: the laser mount from any 3D base -> laser rotation (level, yawed, upside down,
// tilted = rejected), scan mirroring for an upside-down laser checked on the geometry (a
// point keeps its direction in the base frame), odometry conversion, and end to end over
// Cyclone: a tf_static / scan / odom publisher as ROS 2 nodes write them, DdsInputs reads.
// Domain 44, a unique namespace per test.

#include "agriloc/dds/inputs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "agriloc/dds/wire.hpp"
#include "dds_test_util.hpp"

namespace agriloc::dds {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::int64_t kDomain = 44;

// Quaternion of roll, pitch, yaw (ZYX, as tf2's setRPY).
struct Q {
  double x, y, z, w;
};
Q rpy(double r, double p, double y) {
  const double cr = std::cos(r / 2), sr = std::sin(r / 2), cp = std::cos(p / 2), sp = std::sin(p / 2);
  const double cy = std::cos(y / 2), sy = std::sin(y / 2);
  return {sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
          cr * cp * cy + sr * sp * sy};
}

TEST(DdsInputs, MountFromAny3dRotation) {
  const Q level = rpy(0, 0, 0.5);
  auto a = laser_mount_from_transform(0.2, -0.1, 0.4, level.x, level.y, level.z, level.w, 0.1);
  ASSERT_TRUE(a) << a.error();
  EXPECT_FALSE(a->upside_down);
  EXPECT_NEAR(a->base_T_laser.x, 0.2, 1e-12);
  EXPECT_NEAR(a->base_T_laser.y, -0.1, 1e-12);
  EXPECT_NEAR(a->base_T_laser.yaw, 0.5, 1e-12);
  const Q flipped = rpy(kPi, 0, 0.5);  // upside down, facing yaw 0.5
  auto b = laser_mount_from_transform(0, 0, 0, flipped.x, flipped.y, flipped.z, flipped.w, 0.1);
  ASSERT_TRUE(b) << b.error();
  EXPECT_TRUE(b->upside_down);
  EXPECT_NEAR(b->base_T_laser.yaw, 0.5, 1e-12);
  EXPECT_NEAR(b->tilt_rad, 0.0, 1e-7);
  const Q pitched_flip = rpy(0, kPi, 0.0);  // upside down by pitch: now faces backwards
  auto c = laser_mount_from_transform(0, 0, 0, pitched_flip.x, pitched_flip.y, pitched_flip.z, pitched_flip.w, 0.1);
  ASSERT_TRUE(c) << c.error();
  EXPECT_TRUE(c->upside_down);
  EXPECT_NEAR(std::abs(c->base_T_laser.yaw), kPi, 1e-12);
  const Q tilted = rpy(0.3, 0, 0);
  auto d = laser_mount_from_transform(0, 0, 0, tilted.x, tilted.y, tilted.z, tilted.w, 0.1);
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().find("tilted"), std::string::npos) << d.error();
  auto e = laser_mount_from_transform(0, 0, 0, 0, 0, 0, 2.0, 0.1);
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().find("not unit"), std::string::npos) << e.error();
}

// Every beam's endpoint in the base frame is the same whether computed with the full 3D
// rotation from the raw scan, or in 2D from the converted scan and the planar mount.
TEST(DdsInputs, ConvertedScanKeepsEveryPointInTheBaseFrame) {
  for (const Q q : {rpy(0, 0, 0.3), rpy(kPi, 0, 0.3), rpy(0, kPi, -1.0), rpy(kPi + 0.05, 0.02, 2.0)}) {
    auto mount = laser_mount_from_transform(0.3, 0.1, 0.5, q.x, q.y, q.z, q.w, 0.1);
    ASSERT_TRUE(mount) << mount.error();
    std::vector<float> ranges{1.0F, 2.0F, 3.0F, 4.0F, 5.0F, 6.0F};
    std::vector<float> intensities{10, 20, 30, 40, 50, 60};
    sensor_msgs_msg_dds__LaserScan_ in{};
    in.angle_min = -1.0F;
    in.angle_increment = 0.4F;
    in.ranges = {static_cast<std::uint32_t>(ranges.size()), static_cast<std::uint32_t>(ranges.size()), ranges.data(), false};
    in.intensities = {6, 6, intensities.data(), false};
    in.header.stamp = {5, 7};
    auto out = std::make_unique<LaserScan>();
    ASSERT_EQ(convert_scan(in, *mount, *out), InputFault::kNone);
    EXPECT_EQ(out->stamp_ns, 5 * kNsPerSecond + 7);
    ASSERT_EQ(out->count, 6);
    ASSERT_TRUE(out->has_intensities);
    // Full 3D: rotate the beam vector by q, project on the base plane.
    const double xx = 1 - 2 * (q.y * q.y + q.z * q.z), xy = 2 * (q.x * q.y + q.w * q.z);
    const double yx = 2 * (q.x * q.y - q.w * q.z), yy = 1 - 2 * (q.x * q.x + q.z * q.z);
    for (std::size_t i = 0; i < ranges.size(); ++i) {
      const double t = in.angle_min + static_cast<double>(i) * static_cast<double>(in.angle_increment);
      const double r = ranges[i];
      const double bx = 0.3 + r * (std::cos(t) * xx + std::sin(t) * yx);
      const double by = 0.1 + r * (std::cos(t) * xy + std::sin(t) * yy);
      // The converted beam carrying this range.
      std::size_t j = 0;
      while (j < 6 && out->ranges_m[j] != ranges[i]) ++j;
      ASSERT_LT(j, 6u);
      EXPECT_FLOAT_EQ(out->intensities[j], intensities[i]);
      const Pose2& m = mount->base_T_laser;
      const double a = m.yaw + out->angle(static_cast<int>(j));
      EXPECT_NEAR(m.x + r * std::cos(a), bx, 0.02 * r) << "beam " << i;  // 0.05 rad tilt in one case
      EXPECT_NEAR(m.y + r * std::sin(a), by, 0.02 * r) << "beam " << i;
    }
    for (int j = 1; j < 6; ++j) EXPECT_GT(out->angle(j), out->angle(j - 1));
  }
}

TEST(DdsInputs, BadScansAndOdometryAreFaultsNotCrashes) {
  LaserMount m;
  auto out = std::make_unique<LaserScan>();
  std::vector<float> many(kMaxBeams + 1, 1.0F);
  sensor_msgs_msg_dds__LaserScan_ in{};
  in.angle_increment = 0.01F;
  in.ranges = {static_cast<std::uint32_t>(many.size()), static_cast<std::uint32_t>(many.size()), many.data(), false};
  EXPECT_EQ(convert_scan(in, m, *out), InputFault::kTooManyBeams);
  in.ranges._length = 10;
  in.angle_increment = std::nanf("");
  EXPECT_EQ(convert_scan(in, m, *out), InputFault::kBadGeometry);
  in.angle_increment = -0.01F;
  EXPECT_EQ(convert_scan(in, m, *out), InputFault::kBadGeometry);

  DdsParams p;
  static char kOdom[] = "odom", kBase[] = "base_link", kOther[] = "base_footprint";
  nav_msgs_msg_dds__Odometry_ o{};
  o.header.frame_id = kOdom;
  o.child_frame_id = kOther;
  o.pose.pose.orientation.w = 1.0;
  OdometrySample s;
  EXPECT_EQ(convert_odometry(o, p, s), InputFault::kWrongFrame);
  o.child_frame_id = kBase;
  o.pose.pose.position.x = std::nan("");
  EXPECT_EQ(convert_odometry(o, p, s), InputFault::kNotFinite);
  o.pose.pose.position = {1.0, 2.0, 0.0};
  o.pose.pose.orientation = yaw_to_quaternion(-0.7);
  o.twist.twist.linear.x = 0.4;
  o.twist.twist.angular.z = 0.1;
  o.pose.covariance[35] = 0.02;
  o.header.stamp = {3, 0};
  ASSERT_EQ(convert_odometry(o, p, s), InputFault::kNone);
  EXPECT_EQ(s.stamp_ns, 3 * kNsPerSecond);
  EXPECT_NEAR(s.odom_T_base.yaw, -0.7, 1e-12);
  EXPECT_DOUBLE_EQ(s.vx_mps, 0.4);
  EXPECT_DOUBLE_EQ(s.pose_cov[8], 0.02);
}

TEST(DdsInputs, ReadsScanOdometryAndTheStaticMountOverDds) {
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = test::unique_ns("inputs");
  auto made = DdsInputs::create(p);
  ASSERT_TRUE(made) << made.error();
  DdsInputs& in = **made;

  // The robot side: urg_node (best effort scan), the base driver (reliable odom),
  // robot_state_publisher (transient-local tf_static, written before the reader matched).
  Entity pp = std::move(*create_ros_participant(kDomain));
  auto writer = [&](Topic t, const char* name, QosProfile q) {
    const dds_entity_t topic = dds_create_topic(pp.get(), &ros_descriptor(t),
                                                dds_topic_name(p.ros_namespace, name).c_str(), nullptr, nullptr);
    Qos qos;
    fill_ros_qos(qos.get(), q, DDS_INFINITY);
    return dds_create_writer(pp.get(), topic, qos.get(), nullptr);
  };
  const dds_entity_t w_tf = writer(Topic::kTf, "tf_static", {true, true, 1});
  const dds_entity_t w_scan = writer(Topic::kScan, "scan", {false, false, 5});
  const dds_entity_t w_odom = writer(Topic::kOdom, "odom", {true, false, 10});

  static char kBase[] = "base_link", kLaser[] = "laser", kOdom[] = "odom";
  geometry_msgs_msg_dds__TransformStamped_ t{};
  t.header.frame_id = kBase;
  t.child_frame_id = kLaser;
  t.transform.translation = {0.25, 0.0, 0.3};
  const Q q = rpy(kPi, 0, 0);  // upside down, facing forward
  t.transform.rotation = {q.x, q.y, q.z, q.w};
  tf2_msgs_msg_dds__TFMessage_ tfm{};
  tfm.transforms = {1, 1, &t, false};
  ASSERT_EQ(dds_write(w_tf, &tfm), DDS_RETCODE_OK);

  std::vector<float> ranges{1.0F, 2.0F, 3.0F};
  sensor_msgs_msg_dds__LaserScan_ scan{};
  scan.header.frame_id = kLaser;
  scan.angle_min = -0.5F;
  scan.angle_increment = 0.5F;
  scan.range_max = 30.0F;
  scan.ranges = {3, 3, ranges.data(), false};
  nav_msgs_msg_dds__Odometry_ odom{};
  odom.header.frame_id = kOdom;
  odom.child_frame_id = kBase;
  odom.pose.pose.position = {4.0, 5.0, 0.0};
  odom.pose.pose.orientation = yaw_to_quaternion(0.25);

  auto got = std::make_unique<LaserScan>();
  ASSERT_TRUE(test::wait_until([&] {
    scan.header.stamp.sec += 1;  // best effort: keep writing until one is through
    dds_write(w_scan, &scan);
    return in.poll_scan(*got);
  }, 20.0));
  ASSERT_TRUE(in.mount().has_value());
  EXPECT_TRUE(in.mount()->upside_down);
  EXPECT_NEAR(in.mount()->base_T_laser.x, 0.25, 1e-12);
  ASSERT_EQ(got->count, 3);
  EXPECT_FLOAT_EQ(got->ranges_m[0], 3.0F);  // mirrored
  EXPECT_FLOAT_EQ(got->ranges_m[2], 1.0F);
  EXPECT_NEAR(got->angle_min_rad, -0.5, 1e-7);

  OdometrySample s;
  ASSERT_TRUE(test::wait_until([&] {
    odom.header.stamp.sec += 1;
    dds_write(w_odom, &odom);
    return in.poll_odometry(s);
  }, 20.0));
  EXPECT_DOUBLE_EQ(s.odom_T_base.x, 4.0);
  EXPECT_NEAR(s.odom_T_base.yaw, 0.25, 1e-12);
  EXPECT_GE(in.stats().scans, 1u);
  EXPECT_GE(in.stats().odometry, 1u);
}

}  // namespace
}  // namespace agriloc::dds
