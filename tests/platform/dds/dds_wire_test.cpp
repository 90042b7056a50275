// Names, descriptors, QoS and conversions of platform/dds/wire.hpp (no network).

#include "agriloc/dds/wire.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include "agriloc/dds/diagnostics.hpp"
#include "dds/ddsi/ddsi_cdrstream.h"

namespace agriloc::dds {
namespace {

constexpr std::uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1 in dds/ddsi/q_protocol.h (Cyclone 0.10)

TEST(DdsWire, TopicNamesAndRmwTypeNames) {
  const struct {
    Topic t;
    const char* topic;
    const char* type;
  } kExpected[] = {
      {Topic::kAmclPose, "rt/amcl_pose", "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_"},
      {Topic::kTf, "rt/tf", "tf2_msgs::msg::dds_::TFMessage_"},
      {Topic::kParticleCloud, "rt/particle_cloud", "nav2_msgs::msg::dds_::ParticleCloud_"},
      {Topic::kScan, "rt/scan", "sensor_msgs::msg::dds_::LaserScan_"},
      {Topic::kOdom, "rt/odom", "nav_msgs::msg::dds_::Odometry_"},
      {Topic::kDiagnostics, "rt/agriloc/diagnostics", "agriloc_msgs::msg::dds_::LocalizationDiagnostics_"},
      {Topic::kInitialPose, "rt/initialpose", "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_"},
  };
  for (const auto& e : kExpected) {
    EXPECT_EQ(dds_topic_name("", topic_spec(e.t).ros_name), e.topic);
    // The idlc scoped name, the registered name and the spec table all agree.
    EXPECT_STREQ(topic_spec(e.t).type_name, e.type);
    EXPECT_STREQ(topic_spec(e.t).desc->m_typename, e.type);
    EXPECT_STREQ(ros_descriptor(e.t).m_typename, e.type);
  }
  EXPECT_EQ(dds_topic_name("robot1", "amcl_pose"), "rt/robot1/amcl_pose");
}

TEST(DdsWire, JazzyTypeHashUserData) {
  for (int i = 0; i < kTopicCount; ++i) {
    const Topic t = static_cast<Topic>(i);
    const char* h = topic_spec(t).type_hash;
    if (t == Topic::kDiagnostics) {
      EXPECT_EQ(h, nullptr);
      continue;
    }
    ASSERT_NE(h, nullptr);
    const std::string hash(h);
    ASSERT_EQ(hash.size(), 7U + 64U);
    EXPECT_EQ(hash.substr(0, 7), "RIHS01_");
    EXPECT_EQ(hash.find_first_not_of("0123456789abcdef", 7), std::string::npos);
    Qos q;
    set_ros_endpoint_userdata(q.get(), t);
    void* ud = nullptr;
    size_t n = 0;
    ASSERT_TRUE(dds_qget_userdata(q.get(), &ud, &n));
    EXPECT_EQ(std::string(static_cast<const char*>(ud), n), "typehash=" + hash + ";");
    dds_free(ud);
  }
  EXPECT_STREQ(topic_spec(Topic::kAmclPose).type_hash, topic_spec(Topic::kInitialPose).type_hash);
}

TEST(DdsWire, NamespaceNormalisation) {
  EXPECT_EQ(*normalize_ros_namespace(""), "");
  EXPECT_EQ(*normalize_ros_namespace("/"), "");
  EXPECT_EQ(*normalize_ros_namespace("robot1"), "robot1");
  EXPECT_EQ(*normalize_ros_namespace("/robot1/"), "robot1");
  EXPECT_EQ(*normalize_ros_namespace("/fleet/robot_1"), "fleet/robot_1");
  for (const char* bad : {"robot 1", "a//b", "1robot", "a/2b", "r-1", "r.1"}) {
    auto r = normalize_ros_namespace(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().find(bad), std::string::npos) << r.error();
  }
}

TEST(DdsWire, RosDescriptorsHaveNoTypeInformationButTheSameOps) {
  for (int i = 0; i < kTopicCount; ++i) {
    const Topic t = static_cast<Topic>(i);
    const auto& gen = *topic_spec(t).desc;
    const auto& ros = ros_descriptor(t);
    EXPECT_NE(gen.m_flagset & DDS_TOPIC_XTYPES_METADATA, 0U) << "idlc output carries type info";
    EXPECT_EQ(ros.m_flagset & DDS_TOPIC_XTYPES_METADATA, 0U);
    EXPECT_EQ(ros.type_information.data, nullptr);
    EXPECT_EQ(ros.type_information.sz, 0U);
    EXPECT_EQ(ros.type_mapping.data, nullptr);
    EXPECT_EQ(ros.m_ops, gen.m_ops);
    EXPECT_EQ(ros.m_size, gen.m_size);
    EXPECT_EQ(ros.m_nkeys, 0U) << "ROS topics are keyless";
    // @final everywhere: XCDR1 is allowed (XCDR2 would be forced by appendable/mutable/optional).
    EXPECT_EQ(dds_stream_minimum_xcdr_version(gen.m_ops), kXcdr1);
  }
  const auto renamed = without_type_information(*topic_spec(Topic::kTf).desc, "x::Y");
  EXPECT_STREQ(renamed.m_typename, "x::Y");
}

TEST(DdsWire, RmwQosMapping) {
  Qos q;
  fill_ros_qos(q.get(), {true, true, 1}, DDS_MSECS(2));
  dds_reliability_kind_t rel{};
  dds_duration_t blocking = 0;
  ASSERT_TRUE(dds_qget_reliability(q.get(), &rel, &blocking));
  EXPECT_EQ(rel, DDS_RELIABILITY_RELIABLE);
  EXPECT_EQ(blocking, DDS_MSECS(2));
  dds_durability_kind_t dur{};
  ASSERT_TRUE(dds_qget_durability(q.get(), &dur));
  EXPECT_EQ(dur, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_history_kind_t hk{};
  int32_t depth = 0;
  ASSERT_TRUE(dds_qget_history(q.get(), &hk, &depth));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 1);
  dds_duration_t cleanup = 0;
  int32_t ds_depth = 0, ms = 0, mi = 0, mspi = 0;
  ASSERT_TRUE(dds_qget_durability_service(q.get(), &cleanup, &hk, &ds_depth, &ms, &mi, &mspi));
  EXPECT_EQ(ds_depth, 1);
  EXPECT_EQ(ms, DDS_LENGTH_UNLIMITED);
  bool autodispose = true;
  ASSERT_TRUE(dds_qget_writer_data_lifecycle(q.get(), &autodispose));
  EXPECT_FALSE(autodispose);
  uint32_t n = 0;
  dds_data_representation_id_t* reps = nullptr;
  ASSERT_TRUE(dds_qget_data_representation(q.get(), &n, &reps));
  ASSERT_EQ(n, 1U);
  EXPECT_EQ(reps[0], DDS_DATA_REPRESENTATION_XCDR1);
  dds_free(reps);

  Qos be;
  fill_ros_qos(be.get(), {false, false, 5}, DDS_MSECS(2));
  ASSERT_TRUE(dds_qget_reliability(be.get(), &rel, &blocking));
  EXPECT_EQ(rel, DDS_RELIABILITY_BEST_EFFORT);
  ASSERT_TRUE(dds_qget_durability(be.get(), &dur));
  EXPECT_EQ(dur, DDS_DURABILITY_VOLATILE);
}

TEST(DdsWire, NavAmclQosTable) {
  const auto& pose = topic_spec(Topic::kAmclPose).qos;
  EXPECT_TRUE(pose.reliable && pose.transient_local);
  EXPECT_EQ(pose.depth, 1);
  const auto& tf = topic_spec(Topic::kTf).qos;
  EXPECT_TRUE(tf.reliable && !tf.transient_local);
  EXPECT_EQ(tf.depth, 100);
  const auto& cloud = topic_spec(Topic::kParticleCloud).qos;
  EXPECT_TRUE(!cloud.reliable && !cloud.transient_local);
  EXPECT_EQ(cloud.depth, 5);
  const auto& scan = topic_spec(Topic::kScan).qos;
  EXPECT_TRUE(!scan.reliable && !scan.transient_local);
  EXPECT_EQ(scan.depth, 5);
  EXPECT_TRUE(topic_spec(Topic::kInitialPose).qos.reliable);
}

TEST(DdsWire, TimeConversion) {
  const auto t = to_ros_time(1'700'000'000'123'456'789);
  EXPECT_EQ(t.sec, 1'700'000'000);
  EXPECT_EQ(t.nanosec, 123'456'789U);
  EXPECT_EQ(from_ros_time(t), 1'700'000'000'123'456'789);
  const auto neg = to_ros_time(-1);  // floor division: nanosec stays in [0, 1e9)
  EXPECT_EQ(neg.sec, -1);
  EXPECT_EQ(neg.nanosec, 999'999'999U);
  EXPECT_EQ(from_ros_time(neg), -1);
}

TEST(DdsWire, QuaternionRoundTrip) {
  for (double yaw = -3.1; yaw <= 3.1; yaw += 0.05) {
    const auto q = yaw_to_quaternion(yaw);
    EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-12);
    EXPECT_NEAR(quaternion_to_yaw(q.x, q.y, q.z, q.w), yaw, 1e-12);
  }
  const auto q = yaw_to_quaternion(std::numbers::pi);
  EXPECT_NEAR(std::abs(quaternion_to_yaw(q.x, q.y, q.z, q.w)), std::numbers::pi, 1e-12);
}

TEST(DdsWire, CovarianceLayout) {
  const Cov3 c = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  double ros[36];
  cov3_to_ros(c, ros);
  EXPECT_EQ(ros[0], 1);
  EXPECT_EQ(ros[1], 2);
  EXPECT_EQ(ros[5], 3);
  EXPECT_EQ(ros[6], 4);
  EXPECT_EQ(ros[7], 5);
  EXPECT_EQ(ros[11], 6);
  EXPECT_EQ(ros[30], 7);
  EXPECT_EQ(ros[31], 8);
  EXPECT_EQ(ros[35], 9);
  double sum = 0;
  for (double v : ros) sum += v;
  EXPECT_EQ(sum, 45);  // nothing else set
  EXPECT_EQ(ros_to_cov3(ros), c);
}

TEST(DdsWire, AlongAcrossStd) {
  const Cov3 c = {0.16, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0};  // 0.4 m along x, 0.1 m along y
  auto a = along_across_std(c, 0.0);
  EXPECT_NEAR(a.along_m, 0.4, 1e-12);
  EXPECT_NEAR(a.across_m, 0.1, 1e-12);
  a = along_across_std(c, std::numbers::pi / 2);  // heading along y: the roles swap
  EXPECT_NEAR(a.along_m, 0.1, 1e-12);
  EXPECT_NEAR(a.across_m, 0.4, 1e-12);
}

TEST(DdsWire, DiagnosticsPoseFields) {
  PoseEstimate e;
  e.stamp_ns = 77;
  e.state = LocalizationState::kTracking;
  e.map_T_base = {1.0, 2.0, std::numbers::pi / 2};  // heading along +y
  e.cov = {0.01, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0, 0.0004};
  LocalizationDiagnostics d;
  d.scan_rate_hz = 40.0F;
  set_pose_fields(d, e);
  EXPECT_EQ(d.stamp_ns, 77);
  EXPECT_EQ(d.state, LocalizationState::kTracking);
  EXPECT_FLOAT_EQ(d.std_x_m, 0.1F);
  EXPECT_FLOAT_EQ(d.std_y_m, 0.5F);
  EXPECT_FLOAT_EQ(d.std_yaw_rad, 0.02F);
  EXPECT_NEAR(d.std_along_m, 0.5F, 1e-6);   // the y std, since the robot faces +y
  EXPECT_NEAR(d.std_across_m, 0.1F, 1e-6);
  EXPECT_FLOAT_EQ(d.scan_rate_hz, 40.0F);  // untouched
}

TEST(DdsWire, StreamSerialisationOfAPoseIsXcdr1Aligned) {
  // The idlc ops serialise `frame_id = "base"` so that position.x starts 8-byte aligned
  // (offset 24 after 7 pad bytes), as measured on the wire in the spec.
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ m{};
  m.header.frame_id = const_cast<char*>("base");
  m.pose.pose.position.x = 1.0;
  dds_ostream_t os;
  dds_ostream_init(&os, 0, kXcdr1);
  dds_stream_write(&os, reinterpret_cast<const char*>(&m), geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc.m_ops);
  ASSERT_EQ(os.m_index, 368U);  // 372 on the wire minus the 4-byte encapsulation header
  double x = 0.0;
  std::memcpy(&x, os.m_buffer + 24, sizeof x);
  EXPECT_EQ(x, 1.0);
  for (int i = 17; i < 24; ++i) EXPECT_EQ(os.m_buffer[i], 0) << i;
  dds_ostream_fini(&os);
}

}  // namespace
}  // namespace agriloc::dds
