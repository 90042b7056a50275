// `agriloc echo`'s engine: line formats for every topic, the reader QoS, and run_echo
// in-process against a Publisher (domain 20).

#include "agriloc/dds/echo.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "agriloc/dds/publisher.hpp"
#include "dds_test_util.hpp"

namespace agriloc::dds {
namespace {

constexpr std::int64_t kDomain = 20;

std::string fmt(Topic t, const void* sample) {
  char buf[1024];
  const std::size_t n = format_sample(t, sample, buf, sizeof buf);
  EXPECT_EQ(n, std::string(buf).size());
  return buf;
}

TEST(DdsEcho, TopicNamesAndReaderQos) {
  EXPECT_EQ(echo_topic_from_name("amcl_pose"), Topic::kAmclPose);
  EXPECT_EQ(echo_topic_from_name("tf"), Topic::kTf);
  EXPECT_EQ(echo_topic_from_name("particle_cloud"), Topic::kParticleCloud);
  EXPECT_EQ(echo_topic_from_name("diagnostics"), Topic::kDiagnostics);
  EXPECT_EQ(echo_topic_from_name("scan"), Topic::kScan);
  EXPECT_EQ(echo_topic_from_name("odom"), Topic::kOdom);
  EXPECT_FALSE(echo_topic_from_name("initialpose"));
  EXPECT_FALSE(echo_topic_from_name("amcl"));
  const QosProfile pose = echo_reader_profile(Topic::kAmclPose);
  EXPECT_TRUE(pose.reliable && pose.transient_local);
  EXPECT_FALSE(echo_reader_profile(Topic::kParticleCloud).reliable);
  EXPECT_FALSE(echo_reader_profile(Topic::kScan).reliable);
  EXPECT_FALSE(echo_reader_profile(Topic::kTf).transient_local);
}

TEST(DdsEcho, LineFormats) {
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose{};
  pose.header.stamp = {12, 5};
  pose.header.frame_id = const_cast<char*>("map");
  pose.pose.pose = to_ros_pose({1.0, -2.0, 0.5});
  pose.pose.covariance[0] = 0.01;
  pose.pose.covariance[7] = 0.04;
  pose.pose.covariance[35] = 0.0025;
  EXPECT_EQ(fmt(Topic::kAmclPose, &pose),
            "amcl_pose t=12.000000005 frame=map x=1.000 y=-2.000 yaw=0.5000 std_x=0.100 std_y=0.200 std_yaw=0.0500");

  geometry_msgs_msg_dds__TransformStamped_ ts[2]{};
  ts[0].header.stamp = {3, 0};
  ts[0].header.frame_id = const_cast<char*>("map");
  ts[0].child_frame_id = const_cast<char*>("odom");
  ts[0].transform.rotation = yaw_to_quaternion(-0.25);
  ts[0].transform.translation = {0.5, 0.25, 0.0};
  ts[1] = ts[0];
  ts[1].header.frame_id = const_cast<char*>("odom");
  ts[1].child_frame_id = const_cast<char*>("base_link");
  tf2_msgs_msg_dds__TFMessage_ tf{};
  tf.transforms._buffer = ts;
  tf.transforms._length = 2;
  EXPECT_EQ(fmt(Topic::kTf, &tf),
            "tf t=3.000000000 map->odom x=0.500 y=0.250 yaw=-0.2500 ; t=3.000000000 odom->base_link x=0.500 "
            "y=0.250 yaw=-0.2500");

  nav2_msgs_msg_dds__Particle_ ps[2] = {{to_ros_pose({1.0, 1.0, 0.0}), 0.25}, {to_ros_pose({3.0, 5.0, 0.0}), 0.75}};
  nav2_msgs_msg_dds__ParticleCloud_ cloud{};
  cloud.header.frame_id = const_cast<char*>("map");
  cloud.particles._buffer = ps;
  cloud.particles._length = 2;
  EXPECT_EQ(fmt(Topic::kParticleCloud, &cloud),
            "particle_cloud t=0.000000000 frame=map n=2 weight_sum=1.0000 mean_x=2.500 mean_y=4.000");

  float ranges[3] = {1.0F, std::numeric_limits<float>::infinity(), 2.0F};
  sensor_msgs_msg_dds__LaserScan_ scan{};
  scan.header.frame_id = const_cast<char*>("laser");
  scan.angle_min = -1.0F;
  scan.angle_max = 1.0F;
  scan.range_min = 0.1F;
  scan.range_max = 30.0F;
  scan.ranges._buffer = ranges;
  scan.ranges._length = 3;
  EXPECT_EQ(fmt(Topic::kScan, &scan),
            "scan t=0.000000000 frame=laser beams=3 angle=[-1.0000, 1.0000] range=[0.100, 30.000] finite=2 "
            "intensities=0");

  nav_msgs_msg_dds__Odometry_ odom{};
  odom.header.frame_id = const_cast<char*>("odom");
  odom.child_frame_id = const_cast<char*>("base_link");
  odom.pose.pose = to_ros_pose({2.0, 3.0, 1.0});
  odom.twist.twist.linear.x = 0.5;
  odom.twist.twist.angular.z = -0.125;
  EXPECT_EQ(fmt(Topic::kOdom, &odom), "odom t=0.000000000 odom->base_link x=2.000 y=3.000 yaw=1.0000 vx=0.500 wz=-0.1250");

  agriloc_msgs_msg_dds__LocalizationDiagnostics_ d{};
  d.header.frame_id = const_cast<char*>("map");
  d.state = 2;
  d.scan_rate_hz = 40.0F;
  d.odom_rate_hz = 50.0F;
  d.scans_processed = 100;
  d.deadline_misses = 1;
  d.ndt_score = 0.875F;
  d.std_along_m = 0.25F;
  d.std_across_m = 0.0625F;
  d.observability_along = 0.5F;
  d.observability_across = 1.0F;
  d.initial_pose_accepted = 2;
  d.initial_pose_rejected = 3;
  EXPECT_EQ(fmt(Topic::kDiagnostics, &d),
            "diagnostics t=0.000000000 state=tracking scan_hz=40.00 odom_hz=50.00 processed=100 dropped=0 "
            "deadline_misses=1 ndt_score=0.875 std_along=0.250 std_across=0.062 obs_along=0.50 obs_across=1.00 "
            "initialpose=2/3 search=off lead_nats=0.00 candidates=0");
}

TEST(DdsEcho, DiagnosticsListTheSearchCandidates) {
  agriloc_msgs_msg_dds__LocalizationDiagnostics_ d{};
  d.header.frame_id = const_cast<char*>("map");
  d.state = 3;
  d.candidate_count = 3;
  const float xs[3] = {12.5F, 40.0F, -8.0F}, ys[3] = {-3.25F, 7.75F, 0.5F}, yaws[3] = {1.5F, -2.0F, 3.0F},
              ws[3] = {0.625F, 0.25F, 0.125F};
  for (int i = 0; i < 3; ++i) {
    d.candidate_x_m[i] = xs[i];
    d.candidate_y_m[i] = ys[i];
    d.candidate_yaw_rad[i] = yaws[i];
    d.candidate_weight[i] = ws[i];
  }
  d.candidate_x_m[3] = 99.0F;  // beyond the count: not printed
  d.search_active = true;
  d.search_lead_nats = 3.5F;
  const std::string line = fmt(Topic::kDiagnostics, &d);
  EXPECT_NE(line.find("state=ambiguous"), std::string::npos) << line;
  const std::string tail =
      " search=active lead_nats=3.50 candidates=3 [x=12.500 y=-3.250 yaw=1.5000 w=0.625] [x=40.000 y=7.750 "
      "yaw=-2.0000 w=0.250] [x=-8.000 y=0.500 yaw=3.0000 w=0.125]";
  ASSERT_GE(line.size(), tail.size());
  EXPECT_EQ(line.substr(line.size() - tail.size()), tail);

  // A foreign writer claiming 200 candidates: the count is shown, only the 8 slots are printed.
  d.candidate_count = 200;
  const std::string many = fmt(Topic::kDiagnostics, &d);
  EXPECT_NE(many.find("candidates=200 "), std::string::npos) << many;
  std::size_t brackets = 0;
  for (char c : many) brackets += c == '[' ? 1U : 0U;
  EXPECT_EQ(brackets, 8U) << many;
  EXPECT_NE(many.find("[x=99.000 "), std::string::npos) << many;
  // The whole line (8 candidates, wide values) fits run_echo's 1024-byte buffer.
  for (int i = 0; i < 8; ++i) {
    d.candidate_x_m[i] = -12345.678F;
    d.candidate_y_m[i] = -12345.678F;
  }
  d.scan_rate_hz = -1e6F;
  EXPECT_LT(fmt(Topic::kDiagnostics, &d).size(), 1023U);
}

TEST(DdsEcho, TruncatesToTheBuffer) {
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose{};
  pose.header.frame_id = const_cast<char*>("map");
  char buf[16];
  EXPECT_EQ(format_sample(Topic::kAmclPose, &pose, buf, sizeof buf), 15U);
  EXPECT_EQ(std::string(buf), "amcl_pose t=0.0");
}

// run_echo on a thread for `o` while `publish_once()` is called every 20 ms
// (volatile topics: until the reader has o.count samples or 8 s passed); the
// echo's result and its stdout / stderr.
struct EchoRun {
  tl::expected<std::int64_t, std::string> result{0};
  std::string out;
  std::string err;
};

std::string read_all(std::FILE* f) {
  std::rewind(f);
  std::string text;
  char buf[1024];
  while (std::fgets(buf, sizeof buf, f) != nullptr) text += buf;
  std::fclose(f);
  return text;
}

template <class Publish>
EchoRun echo_while_publishing(const EchoOptions& o, Publish&& publish_once) {
  EchoRun r;
  std::FILE* out = std::tmpfile();
  std::FILE* err = std::tmpfile();
  EXPECT_TRUE(out != nullptr && err != nullptr);
  if (out == nullptr || err == nullptr) return r;
  std::atomic<bool> done{false};
  std::thread t([&] {
    r.result = run_echo(o, out, err);
    done = true;
  });
  for (int i = 1; !done && i < 400; ++i) {
    publish_once(i);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  t.join();
  r.out = read_all(out);
  r.err = read_all(err);
  return r;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> v;
  std::size_t a = 0;
  while (a < text.size()) {
    const std::size_t b = text.find('\n', a);
    const std::size_t e = b == std::string::npos ? text.size() : b + 1;
    v.push_back(text.substr(a, e - a));
    a = e;
  }
  return v;
}

TEST(DdsEcho, RunEchoPrintsWhatThePublisherSends) {
  const std::string ns = test::unique_ns("echo_inproc");
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  auto pub = Publisher::create(p, MapBounds{0, 0, 10, 10}, 10);
  ASSERT_TRUE(pub) << pub.error();
  EchoOptions o;
  o.topic = Topic::kTf;
  o.domain_id = kDomain;
  o.ros_namespace = "/" + ns;
  o.count = 3;
  o.timeout_s = 8.0;
  const EchoRun r = echo_while_publishing(o, [&](int i) {  // tf is volatile: keep publishing until 3 arrived
    PoseEstimate e;
    e.stamp_ns = i * kNsPerSecond;
    e.map_T_base = {2.0, 1.0, 0.0};
    e.state = LocalizationState::kTracking;
    (*pub)->publish_pose(e, Pose2{0.5, 0.5, 0.0});
  });
  ASSERT_TRUE(r.result) << r.result.error();
  EXPECT_EQ(*r.result, 3);
  const auto lines = lines_of(r.out);
  for (const std::string& line : lines)
    EXPECT_NE(line.find(" map->odom x=1.500 y=0.500 yaw=0.0000"), std::string::npos) << line;
  EXPECT_EQ(lines.size(), 3u);
  const auto err_lines = lines_of(r.err);
  ASSERT_FALSE(err_lines.empty());
  EXPECT_EQ(err_lines[0], "waiting for rt/" + ns + "/tf [tf2_msgs::msg::dds_::TFMessage_] on domain 20\n");
}

TEST(DdsEcho, RunEchoPrintsTheDiagnosticsCandidates) {
  const std::string ns = test::unique_ns("echo_diag");
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  auto pub = Publisher::create(p, MapBounds{0, 0, 10, 10}, 10);
  ASSERT_TRUE(pub) << pub.error();
  EchoOptions o;
  o.topic = Topic::kDiagnostics;
  o.domain_id = kDomain;
  o.ros_namespace = ns;
  o.count = 1;
  o.timeout_s = 8.0;
  const std::array<Pose2, 2> poses{{{3.0, 4.0, 0.25}, {7.0, 1.0, -1.25}}};
  const std::array<double, 2> weights{3.0, 1.0};  // renormalised to 0.75 / 0.25
  LocalizationDiagnostics d;
  d.state = LocalizationState::kGlobal;
  set_candidates(d, poses, weights, true, 1.25);
  // volatile: publish until the echo reader has one
  const EchoRun r = echo_while_publishing(o, [&](int) { (*pub)->publish_diagnostics(d); });
  ASSERT_TRUE(r.result) << r.result.error();
  EXPECT_EQ(*r.result, 1);
  const auto lines = lines_of(r.out);
  ASSERT_FALSE(lines.empty());
  const std::string& s = lines[0];
  EXPECT_NE(s.find("state=global"), std::string::npos) << s;
  EXPECT_NE(s.find(" search=active lead_nats=1.25 candidates=2 [x=3.000 y=4.000 yaw=0.2500 w=0.750] "
                   "[x=7.000 y=1.000 yaw=-1.2500 w=0.250]\n"),
            std::string::npos)
      << s;
}

TEST(DdsEcho, TimesOutWithNothingPublished) {
  EchoOptions o;
  o.topic = Topic::kDiagnostics;
  o.domain_id = kDomain;
  o.ros_namespace = test::unique_ns("echo_silent");
  o.timeout_s = 0.3;
  std::FILE* sink = std::tmpfile();
  auto r = run_echo(o, sink, sink);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, 0);
  std::fclose(sink);
  o.ros_namespace = "bad namespace";
  auto bad = run_echo(o, stdout, stderr);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("ros_namespace"), std::string::npos);
}

}  // namespace
}  // namespace agriloc::dds
