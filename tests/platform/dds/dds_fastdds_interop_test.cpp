// agriloc's ROS 2 face against a second DDS implementation: eProsima Fast DDS 2.9 (the DDS of
// ROS 2's default RMW) in the role of a ROS 2 node. The peer (fastdds_peer.hpp) subscribes to
// every topic agriloc publishes, reads ros_discovery_info, calls every service the way
// rmw_cyclonedds clients do (request header {guid, seq}) and publishes /initialpose; the
// values are decoded with Fast CDR and checked against what agriloc was given. It also
// writes the daemon's input topics (tf_static, scan, odom) for agriloc's input readers.
// Loopback only (UDPv4 whitelisted to 127.0.0.1, no multicast), private domain 43.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "agriloc/dds/input_readers.hpp"
#include "agriloc/dds/publisher.hpp"
#include "agriloc/dds/wire.hpp"
#include "dds_test_util.hpp"
#include "fastdds_peer.hpp"

namespace agriloc::dds {
namespace {

namespace fp = agriloc::fastdds_peer;
using test::wait_until;

constexpr std::int64_t kDomain = 43;
constexpr double kTimeoutS = 20.0;  // hang bound for cross-implementation discovery
const MapBounds kBounds{-10.0, -5.0, 30.0, 25.0};

double yaw_of(double x, double y, double z, double w) { return quaternion_to_yaw(x, y, z, w); }

struct Fixture {
  std::string ns = test::unique_ns("fastdds");
  std::unique_ptr<Publisher> pub;
  fp::Peer peer{static_cast<std::uint32_t>(kDomain)};
  explicit Fixture(LifecycleMode lifecycle = LifecycleMode::kAutostart) {
    DdsParams p;
    p.domain_id = kDomain;
    p.ros_namespace = ns;
    p.publish_odom = true;
    p.lifecycle = lifecycle;
    p.initial_pose_min_interval_s = 0.0;
    auto r = Publisher::create(p, kBounds, 100);
    if (r) pub = std::move(*r);
  }
  std::string rt(const char* name) const { return dds_topic_name(ns, name); }
};

/// Wait for a sample on `r` while calling `tick` (publishing / serving), bounded.
template <class Tick>
bool await(fp::fdds::DataReader* r, fp::RawSample& s, Tick&& tick) {
  return wait_until(
      [&] {
        tick();
        return fp::take(r, s);
      },
      kTimeoutS);
}

TEST(FastDdsInterop, EveryPublishedTopicDecodesToTheValuesGiven) {
  Fixture f;
  ASSERT_TRUE(f.pub);
  ASSERT_TRUE(f.peer.ok());
  auto* pose_r = f.peer.reader(f.rt("amcl_pose"), "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_", {true, true, 1});
  auto* tf_r = f.peer.reader(f.rt("tf"), "tf2_msgs::msg::dds_::TFMessage_", {true, false, 100});
  auto* cloud_r = f.peer.reader(f.rt("particle_cloud"), "nav2_msgs::msg::dds_::ParticleCloud_", {false, false, 5});
  auto* scan_r = f.peer.reader(f.rt("scan"), "sensor_msgs::msg::dds_::LaserScan_", {false, false, 5});
  auto* odom_r = f.peer.reader(f.rt("odom"), "nav_msgs::msg::dds_::Odometry_", {true, false, 10});
  auto* adiag_r = f.peer.reader(f.rt("agriloc/diagnostics"), "agriloc_msgs::msg::dds_::LocalizationDiagnostics_",
                                {true, false, 10});
  auto* diag_r = f.peer.reader("rt/diagnostics", "diagnostic_msgs::msg::dds_::DiagnosticArray_", {true, false, 10});
  for (auto* r : {pose_r, tf_r, cloud_r, scan_r, odom_r, adiag_r, diag_r}) ASSERT_NE(r, nullptr);
  ASSERT_TRUE(wait_until(
      [&] {
        for (auto* r : {pose_r, tf_r, cloud_r, scan_r, odom_r, adiag_r, diag_r})
          if (fp::matches(r) == 0) return false;
        return true;
      },
      kTimeoutS))
      << "Fast DDS did not match every agriloc writer";
  // Discovery is asymmetric: agriloc's volatile writers must know the readers too.
  ASSERT_TRUE(wait_until(
      [&] {
        f.pub->check_matches();
        return f.pub->stats().matched_readers >= 6;
      },
      kTimeoutS))
      << "agriloc's writers did not match the Fast DDS readers";

  // amcl_pose (latched: published once, read after).
  PoseEstimate e;
  e.stamp_ns = 12 * kNsPerSecond + 250'000'000;
  e.map_T_base = {3.5, -1.25, 2.0};
  e.cov = {0.04, 0.01, 0.002, 0.01, 0.09, -0.003, 0.002, -0.003, 0.0025};
  e.state = LocalizationState::kTracking;
  const Pose2 odom_T_base{1.0, 0.5, 0.25};
  f.pub->publish_pose(e, odom_T_base);
  fp::RawSample s;
  ASSERT_TRUE(await(pose_r, s, [] {}));
  {
    fp::Decoder d(s);
    const auto h = d.header();
    EXPECT_EQ(h.sec, 12);
    EXPECT_EQ(h.nanosec, 250'000'000u);
    EXPECT_EQ(h.frame_id, "map");
    const double x = d.get<double>(), y = d.get<double>(), z = d.get<double>();
    const double qx = d.get<double>(), qy = d.get<double>(), qz = d.get<double>(), qw = d.get<double>();
    std::array<double, 36> c{};
    for (double& v : c) v = d.get<double>();
    EXPECT_DOUBLE_EQ(x, 3.5);
    EXPECT_DOUBLE_EQ(y, -1.25);
    EXPECT_DOUBLE_EQ(z, 0.0);
    EXPECT_NEAR(yaw_of(qx, qy, qz, qw), 2.0, 1e-12);
    EXPECT_DOUBLE_EQ(c[0], 0.04);
    EXPECT_DOUBLE_EQ(c[1], 0.01);
    EXPECT_DOUBLE_EQ(c[5], 0.002);
    EXPECT_DOUBLE_EQ(c[7], 0.09);
    EXPECT_DOUBLE_EQ(c[11], -0.003);
    EXPECT_DOUBLE_EQ(c[35], 0.0025);
  }
  // tf: map->odom = map_T_base * odom_T_base^-1, stamped + transform_tolerance (1 s).
  ASSERT_TRUE(await(tf_r, s, [] {}));
  {
    fp::Decoder d(s);
    ASSERT_EQ(d.get<std::uint32_t>(), 1u);
    const auto h = d.header();
    EXPECT_EQ(h.sec, 13);
    EXPECT_EQ(h.frame_id, "map");
    EXPECT_EQ(d.str(), "odom");
    const Pose2 expect = e.map_T_base * odom_T_base.inverse();
    const double x = d.get<double>(), y = d.get<double>();
    (void)d.get<double>();
    const double qx = d.get<double>(), qy = d.get<double>(), qz = d.get<double>(), qw = d.get<double>();
    EXPECT_NEAR(x, expect.x, 1e-12);
    EXPECT_NEAR(y, expect.y, 1e-12);
    EXPECT_NEAR(yaw_of(qx, qy, qz, qw), expect.yaw, 1e-12);
  }
  // particle_cloud and scan are best effort: publish until one arrives.
  const std::vector<WeightedPose> cloud{{{1.0, 2.0, 0.5}, 0.25}, {{1.5, 2.5, -0.5}, 0.75}};
  StampNs cloud_stamp = 20 * kNsPerSecond;
  ASSERT_TRUE(await(cloud_r, s, [&] {
    cloud_stamp += kNsPerSecond;
    f.pub->publish_particle_cloud(cloud_stamp, cloud);
  }));
  {
    fp::Decoder d(s);
    EXPECT_EQ(d.header().frame_id, "map");
    ASSERT_EQ(d.get<std::uint32_t>(), 2u);
    for (const auto& wp : cloud) {
      const double x = d.get<double>(), y = d.get<double>();
      (void)d.get<double>();
      const double qx = d.get<double>(), qy = d.get<double>(), qz = d.get<double>(), qw = d.get<double>();
      EXPECT_DOUBLE_EQ(x, wp.pose.x);
      EXPECT_DOUBLE_EQ(y, wp.pose.y);
      EXPECT_NEAR(yaw_of(qx, qy, qz, qw), wp.pose.yaw, 1e-12);
      EXPECT_DOUBLE_EQ(d.get<double>(), wp.weight);
    }
  }
  auto scan = std::make_unique<LaserScan>();
  scan->count = 5;
  scan->angle_min_rad = -0.5;
  scan->angle_increment_rad = 0.25;
  scan->range_min_m = 0.1;
  scan->range_max_m = 30.0;
  scan->scan_time_s = 0.025;
  for (int i = 0; i < 5; ++i) scan->ranges_m[static_cast<std::size_t>(i)] = 1.0F + static_cast<float>(i);
  scan->ranges_m[2] = std::numeric_limits<float>::infinity();
  ASSERT_TRUE(await(scan_r, s, [&] {
    scan->stamp_ns += kNsPerSecond;
    f.pub->publish_scan(*scan);
  }));
  {
    fp::Decoder d(s);
    EXPECT_EQ(d.header().frame_id, "laser");
    EXPECT_FLOAT_EQ(d.get<float>(), -0.5F);
    EXPECT_FLOAT_EQ(d.get<float>(), 0.5F);   // angle_max = min + 4 * increment
    EXPECT_FLOAT_EQ(d.get<float>(), 0.25F);
    (void)d.get<float>();                     // time_increment
    EXPECT_FLOAT_EQ(d.get<float>(), 0.025F);  // scan_time
    EXPECT_FLOAT_EQ(d.get<float>(), 0.1F);
    EXPECT_FLOAT_EQ(d.get<float>(), 30.0F);
    ASSERT_EQ(d.get<std::uint32_t>(), 5u);
    EXPECT_FLOAT_EQ(d.get<float>(), 1.0F);
    EXPECT_FLOAT_EQ(d.get<float>(), 2.0F);
    EXPECT_TRUE(std::isinf(d.get<float>()));
    EXPECT_FLOAT_EQ(d.get<float>(), 4.0F);
    EXPECT_FLOAT_EQ(d.get<float>(), 5.0F);
    EXPECT_EQ(d.get<std::uint32_t>(), 0u);  // no intensities
  }
  // odom and odom->base_link.
  OdometrySample o;
  o.stamp_ns = 30 * kNsPerSecond;
  o.odom_T_base = {4.0, 5.0, -1.0};
  o.vx_mps = 0.75;
  o.wz_radps = -0.125;
  f.pub->publish_odometry(o);
  ASSERT_TRUE(await(odom_r, s, [] {}));
  {
    fp::Decoder d(s);
    const auto h = d.header();
    EXPECT_EQ(h.sec, 30);
    EXPECT_EQ(h.frame_id, "odom");
    EXPECT_EQ(d.str(), "base_link");
    const double x = d.get<double>(), y = d.get<double>();
    (void)d.get<double>();
    const double qx = d.get<double>(), qy = d.get<double>(), qz = d.get<double>(), qw = d.get<double>();
    for (int i = 0; i < 36; ++i) (void)d.get<double>();
    const double vx = d.get<double>();
    for (int i = 0; i < 4; ++i) (void)d.get<double>();
    const double wz = d.get<double>();
    EXPECT_DOUBLE_EQ(x, 4.0);
    EXPECT_DOUBLE_EQ(y, 5.0);
    EXPECT_NEAR(yaw_of(qx, qy, qz, qw), -1.0, 1e-12);
    EXPECT_DOUBLE_EQ(vx, 0.75);
    EXPECT_DOUBLE_EQ(wz, -0.125);
  }
  ASSERT_TRUE(await(tf_r, s, [] {}));
  {
    fp::Decoder d(s);
    ASSERT_EQ(d.get<std::uint32_t>(), 1u);
    EXPECT_EQ(d.header().frame_id, "odom");
    EXPECT_EQ(d.str(), "base_link");
    EXPECT_DOUBLE_EQ(d.get<double>(), 4.0);
  }
  // Both diagnostics topics.
  LocalizationDiagnostics diag;
  diag.stamp_ns = 40 * kNsPerSecond;
  diag.state = LocalizationState::kAmbiguous;
  diag.scan_rate_hz = 40.0F;
  diag.scans_processed = 77;
  diag.std_x_m = 0.5F;
  InputHealth in;
  in.odom_stale = true;
  in.odom_age_s = 3.0;
  f.pub->publish_diagnostics(diag, in);
  ASSERT_TRUE(await(adiag_r, s, [] {}));
  f.pub->publish_diagnostics(diag, in);  // rt/diagnostics is checked below, matched or not yet
  {
    fp::Decoder d(s);
    EXPECT_EQ(d.header().sec, 40);
    EXPECT_EQ(d.get<std::uint8_t>(), 3u);  // ambiguous
    EXPECT_FLOAT_EQ(d.get<float>(), 40.0F);
    (void)d.get<float>();
    EXPECT_EQ(d.get<std::uint32_t>(), 77u);
  }
  ASSERT_TRUE(wait_until(
      [&] {
        if (!fp::take(diag_r, s)) {
          f.pub->publish_diagnostics(diag, in);  // until the rt/diagnostics writer has matched
          return false;
        }
        fp::Decoder d(s);
        (void)d.header();
        if (d.get<std::uint32_t>() != 3u) return false;
        const std::uint8_t level = d.get<std::uint8_t>();
        const std::string name = d.str();
        return name == f.ns + "/amcl: localization" && level == 1;  // ambiguous: WARN
      },
      kTimeoutS));
  {
    fp::Decoder d(s);
    (void)d.header();
    ASSERT_EQ(d.get<std::uint32_t>(), 3u);
    std::vector<std::pair<std::uint8_t, std::string>> levels;
    std::string std_x;
    for (int k = 0; k < 3; ++k) {
      const std::uint8_t level = d.get<std::uint8_t>();
      const std::string name = d.str();
      (void)d.str();  // message
      EXPECT_EQ(d.str(), "agriloc");
      const std::uint32_t n = d.get<std::uint32_t>();
      for (std::uint32_t i = 0; i < n; ++i) {
        const std::string key = d.str();
        const std::string value = d.str();
        if (k == 0 && key == "std_x_m") std_x = value;
      }
      levels.emplace_back(level, name);
    }
    EXPECT_EQ(std_x, "0.500");
    EXPECT_EQ(levels[1].first, 0) << levels[1].second;
    EXPECT_EQ(levels[2].first, 1) << levels[2].second << ": stale odometry is a warning";
  }
}

TEST(FastDdsInterop, DiscoveryInfoServicesAndInitialPoseFromFastDds) {
  Fixture f(LifecycleMode::kManaged);
  ASSERT_TRUE(f.pub);
  ASSERT_TRUE(f.peer.ok());
  // ros_discovery_info (Jazzy layout: 16-byte GIDs).
  auto* graph_r = f.peer.reader("ros_discovery_info", "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_",
                                {true, true, 1});
  ASSERT_NE(graph_r, nullptr);
  fp::RawSample s;
  std::string node_ns, node_name;
  std::uint32_t n_readers = 0, n_writers = 0;
  ASSERT_TRUE(wait_until(
      [&] {
        if (!fp::take(graph_r, s)) return false;
        fp::Decoder d(s);
        for (int i = 0; i < 16; ++i) (void)d.get<std::uint8_t>();
        if (d.get<std::uint32_t>() != 1u) return false;
        node_ns = d.str();
        node_name = d.str();
        n_readers = d.get<std::uint32_t>();
        for (std::uint32_t i = 0; i < 16 * n_readers; ++i) (void)d.get<std::uint8_t>();
        n_writers = d.get<std::uint32_t>();
        return node_ns == "/" + f.ns;
      },
      kTimeoutS));
  EXPECT_EQ(node_name, "amcl");
  EXPECT_EQ(n_readers, 6u);   // initialpose + 5 service requests
  EXPECT_EQ(n_writers, 13u);  // 7 topics (odom on, rt/diagnostics included) + bond + 5 service replies

  const std::string node = f.ns + "/amcl";
  struct Srv {
    fp::fdds::DataWriter* rq;
    fp::fdds::DataReader* rr;
  };
  auto make = [&](const std::string& name, const std::string& type) {
    return Srv{f.peer.writer("rq/" + name + "Request", type + "_Request_", {true, false, 10}),
               f.peer.reader("rr/" + name + "Reply", type + "_Response_", {true, false, 10})};
  };
  Srv change = make(node + "/change_state", "lifecycle_msgs::srv::dds_::ChangeState");
  Srv get = make(node + "/get_state", "lifecycle_msgs::srv::dds_::GetState");
  Srv global = make(f.ns + "/reinitialize_global_localization", "std_srvs::srv::dds_::Empty");
  Srv nomotion = make(f.ns + "/request_nomotion_update", "std_srvs::srv::dds_::Empty");
  Srv setpose = make(f.ns + "/set_initial_pose", "nav2_msgs::srv::dds_::SetInitialPose");
  auto* init_w = f.peer.writer(f.rt("initialpose"), "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_",
                               {true, false, 5});
  ASSERT_NE(init_w, nullptr);
  std::vector<Command> commands;
  auto serve = [&] {
    std::array<Command, kMaxCommandsPerPoll> out{};
    const std::size_t n = f.pub->poll_services(out);
    for (std::size_t i = 0; i < n; ++i) commands.push_back(out[i]);
  };
  ASSERT_TRUE(wait_until(
      [&] {
        serve();
        for (const Srv& v : {change, get, global, nomotion, setpose})
          if (v.rq == nullptr || v.rr == nullptr || fp::matches(v.rq) == 0 || fp::matches(v.rr) == 0) return false;
        return fp::matches(init_w) > 0;
      },
      kTimeoutS));

  const std::uint64_t guid = 0x5a5a0000deadbeefULL;
  std::int64_t seq = 0;
  // Call: header + body, then the reply with the same header; returns the reply decoder input.
  auto call = [&](const Srv& v, fp::Encoder& body_after_header, fp::RawSample& reply) {
    fp::RawSample rq = body_after_header.sample();
    v.rq->write(&rq);
    return wait_until(
        [&] {
          serve();
          if (!fp::take(v.rr, reply)) return false;
          fp::Decoder d(reply);
          return d.get<std::uint64_t>() == guid && d.get<std::int64_t>() == seq;
        },
        kTimeoutS);
  };
  auto header = [&](fp::Encoder& e) { e.put(guid).put(++seq); };
  auto get_state = [&] {
    fp::Encoder e;
    header(e);
    e.put(std::uint8_t{0});
    fp::RawSample r;
    EXPECT_TRUE(call(get, e, r));
    fp::Decoder d(r);
    (void)d.get<std::uint64_t>();
    (void)d.get<std::int64_t>();
    const auto id = d.get<std::uint8_t>();
    const std::string label = d.str();
    return std::to_string(id) + " " + label;
  };
  auto transition = [&](std::uint8_t id, const std::string& label) {
    fp::Encoder e;
    header(e);
    e.put(id).put(label);
    fp::RawSample r;
    EXPECT_TRUE(call(change, e, r));
    fp::Decoder d(r);
    (void)d.get<std::uint64_t>();
    (void)d.get<std::int64_t>();
    return d.get<bool>();
  };
  EXPECT_EQ(get_state(), "1 unconfigured");
  EXPECT_FALSE(transition(3, "activate"));
  EXPECT_TRUE(transition(1, "configure"));
  EXPECT_EQ(get_state(), "2 inactive");
  EXPECT_TRUE(transition(0, "activate"));
  EXPECT_EQ(get_state(), "3 active");

  for (const Srv* v : {&global, &nomotion}) {
    fp::Encoder e;
    header(e);
    e.put(std::uint8_t{0});
    fp::RawSample r;
    EXPECT_TRUE(call(*v, e, r));
  }
  {
    fp::Encoder e;
    header(e);
    e.put(std::int32_t{50}).put(std::uint32_t{0}).put(std::string("map"));
    const double q_z = std::sin(0.5 * -0.75), q_w = std::cos(0.5 * -0.75);
    e.put(7.0).put(8.0).put(0.0).put(0.0).put(0.0).put(q_z).put(q_w);
    for (int i = 0; i < 36; ++i) e.put(i == 0 || i == 7 ? 0.16 : (i == 35 ? 0.04 : 0.0));
    fp::RawSample r;
    EXPECT_TRUE(call(setpose, e, r));
  }
  ASSERT_EQ(commands.size(), 3u);
  EXPECT_EQ(commands[0].kind, CommandKind::kGlobalLocalization);
  EXPECT_EQ(commands[1].kind, CommandKind::kNoMotionUpdate);
  EXPECT_EQ(commands[2].kind, CommandKind::kSetPose);
  EXPECT_NEAR(commands[2].pose.map_T_base.x, 7.0, 1e-12);
  EXPECT_NEAR(commands[2].pose.map_T_base.y, 8.0, 1e-12);
  EXPECT_NEAR(commands[2].pose.map_T_base.yaw, -0.75, 1e-12);
  EXPECT_NEAR(commands[2].pose.cov[0], 0.16, 1e-12);
  EXPECT_NEAR(commands[2].pose.cov[8], 0.04, 1e-12);

  // /initialpose as rviz2 sends it (reliable, depth 5).
  {
    fp::Encoder e;
    e.put(std::int32_t{60}).put(std::uint32_t{5}).put(std::string("map"));
    e.put(-2.0).put(3.0).put(0.0).put(0.0).put(0.0).put(std::sin(0.5)).put(std::cos(0.5));
    for (int i = 0; i < 36; ++i) e.put(i == 0 || i == 7 ? 0.25 : (i == 35 ? 0.068 : 0.0));
    fp::RawSample m = e.sample();
    init_w->write(&m);
  }
  InitialPoseRequest req;
  ASSERT_TRUE(wait_until([&] { return f.pub->poll_initial_pose(req); }, kTimeoutS));
  EXPECT_NEAR(req.map_T_base.x, -2.0, 1e-12);
  EXPECT_NEAR(req.map_T_base.y, 3.0, 1e-12);
  EXPECT_NEAR(req.map_T_base.yaw, 1.0, 1e-12);
  EXPECT_NEAR(req.cov[4], 0.25, 1e-12);
  EXPECT_EQ(req.stamp_ns, 60 * kNsPerSecond + 5);
}

}  // namespace
}  // namespace agriloc::dds

namespace agriloc::dds {
namespace {

// The daemon's DDS inputs against Fast DDS: the laser mount (upside down, pitched by pi),
// scans and odometry written by a Fast DDS peer with Fast CDR are read by agriloc's
// ScanReader / OdomReader, and the input readers are listed under the node in
// ros_discovery_info (ros2 node info shows them as subscriptions).
TEST(FastDdsInterop, InputTopicsFromFastDdsAndInputReadersInTheDiscoveryInfo) {
  const std::string ns = test::unique_ns("fastdds_inputs");
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  auto part = create_input_participant(p);
  ASSERT_TRUE(part) << part.error();
  auto scan_r = ScanReader::create(part->get(), p);
  ASSERT_TRUE(scan_r) << scan_r.error();
  auto odom_r = OdomReader::create(part->get(), p, false);
  ASSERT_TRUE(odom_r) << odom_r.error();
  std::vector<dds_entity_t> readers;
  (*scan_r)->append_readers(readers);
  (*odom_r)->append_readers(readers);
  ASSERT_EQ(readers.size(), 3u);
  auto pub = Publisher::create(p, kBounds, 100, nullptr, readers);
  ASSERT_TRUE(pub) << pub.error();

  fp::Peer peer{static_cast<std::uint32_t>(kDomain)};
  ASSERT_TRUE(peer.ok());
  auto* graph_r = peer.reader("ros_discovery_info", "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_",
                              {true, true, 1});
  ASSERT_NE(graph_r, nullptr);
  std::vector<std::array<std::uint8_t, 16>> reader_gids;
  ASSERT_TRUE(wait_until(
      [&] {
        fp::RawSample s;
        if (!fp::take(graph_r, s)) return false;
        fp::Decoder d(s);
        for (int i = 0; i < 16; ++i) (void)d.get<std::uint8_t>();
        if (d.get<std::uint32_t>() != 1u || d.str() != "/" + ns) return false;
        (void)d.str();
        reader_gids.assign(d.get<std::uint32_t>(), {});
        for (auto& g : reader_gids)
          for (auto& b : g) b = d.get<std::uint8_t>();
        return true;
      },
      kTimeoutS));
  EXPECT_EQ(reader_gids.size(), 6u + 3u);  // initialpose + 5 service requests + the inputs
  for (dds_entity_t r : readers) {
    dds_guid_t g{};
    ASSERT_EQ(dds_get_guid(r, &g), DDS_RETCODE_OK);
    bool listed = false;
    for (const auto& l : reader_gids) listed = listed || std::memcmp(l.data(), g.v, 16) == 0;
    EXPECT_TRUE(listed) << "input reader " << r << " missing from ros_discovery_info";
  }

  const std::string rt = "rt/" + ns + "/";
  auto* static_w = peer.writer(rt + "tf_static", "tf2_msgs::msg::dds_::TFMessage_", {true, true, 1});
  auto* scan_w = peer.writer(rt + "scan", "sensor_msgs::msg::dds_::LaserScan_", {false, false, 5});
  auto* odom_w = peer.writer(rt + "odom", "nav_msgs::msg::dds_::Odometry_", {true, false, 10});
  for (auto* w : {static_w, scan_w, odom_w}) ASSERT_NE(w, nullptr);
  {
    // base_link -> laser: 0.2 m forward, pitched by pi (upside down, facing backwards).
    fp::Encoder e;
    e.put(std::uint32_t{1}).put(std::int32_t{1}).put(std::uint32_t{0}).put(std::string("base_link"));
    e.put(std::string("laser")).put(0.2).put(0.0).put(0.3).put(0.0).put(1.0).put(0.0).put(0.0);
    fp::RawSample s = e.sample();
    ASSERT_TRUE(static_w->write(&s));
  }
  auto mount = (*scan_r)->wait_for_mount(kTimeoutS);
  ASSERT_TRUE(mount) << mount.error();
  EXPECT_TRUE(mount->upside_down);
  EXPECT_NEAR(mount->base_T_laser.x, 0.2, 1e-12);
  EXPECT_NEAR(std::abs(mount->base_T_laser.yaw), std::numbers::pi, 1e-9);

  auto scan = std::make_unique<LaserScan>();
  ASSERT_TRUE(wait_until(
      [&] {
        fp::Encoder e;
        e.put(std::int32_t{7}).put(std::uint32_t{500}).put(std::string("laser"));
        e.put(-0.5F).put(0.5F).put(0.25F).put(0.0F).put(0.025F).put(0.1F).put(30.0F);
        e.put(std::uint32_t{5});
        for (float r : {1.0F, 2.0F, 3.0F, 4.0F, 5.0F}) e.put(r);
        e.put(std::uint32_t{0});
        fp::RawSample s = e.sample();
        scan_w->write(&s);
        return (*scan_r)->wait(50'000'000) && (*scan_r)->take(*scan);
      },
      kTimeoutS));
  EXPECT_EQ(scan->stamp_ns, 7 * kNsPerSecond + 500);
  ASSERT_EQ(scan->count, 5);
  EXPECT_NEAR(scan->angle_min_rad, -0.5, 1e-7);  // mirrored: -(angle_max)
  EXPECT_FLOAT_EQ(scan->ranges_m[0], 5.0F);      // beam order reversed
  EXPECT_FLOAT_EQ(scan->ranges_m[4], 1.0F);

  OdometrySample o;
  ASSERT_TRUE(wait_until(
      [&] {
        fp::Encoder e;
        e.put(std::int32_t{8}).put(std::uint32_t{0}).put(std::string("odom")).put(std::string("base_link"));
        e.put(1.5).put(-2.0).put(0.0).put(0.0).put(0.0).put(std::sin(0.25)).put(std::cos(0.25));
        for (int i = 0; i < 36; ++i) e.put(i == 0 ? 0.01 : 0.0);
        e.put(0.7).put(0.0).put(0.0).put(0.0).put(0.0).put(-0.2);
        for (int i = 0; i < 36; ++i) e.put(0.0);
        fp::RawSample s = e.sample();
        odom_w->write(&s);
        return (*odom_r)->wait(50'000'000) && (*odom_r)->take(o);
      },
      kTimeoutS));
  EXPECT_EQ(o.stamp_ns, 8 * kNsPerSecond);
  EXPECT_DOUBLE_EQ(o.odom_T_base.x, 1.5);
  EXPECT_DOUBLE_EQ(o.odom_T_base.y, -2.0);
  EXPECT_NEAR(o.odom_T_base.yaw, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(o.vx_mps, 0.7);
  EXPECT_DOUBLE_EQ(o.wz_radps, -0.2);
  EXPECT_DOUBLE_EQ(o.pose_cov[0], 0.01);
}

}  // namespace
}  // namespace agriloc::dds
