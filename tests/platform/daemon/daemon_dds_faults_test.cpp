// agrilocd with DDS sources when things go wrong: start-up errors name the topic and what is
// missing (no map, no mount, a tilted mount, no CAN bus with the default odometry source,
// a feedback loop in the configuration), and an input that goes silent is reported on
// rt/diagnostics through the same supervision as SCIP and CAN, and recovers when it returns
// (with the laser frame learned from the first scan, as nav2_amcl does).
// A tiny hand-built map comes over rt/map. Loopback only, domain 48, a namespace with the
// process id. Waits are hang bounds only.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "agriloc/config/config.hpp"
#include "agriloc/daemon/daemon.hpp"
#include "agriloc/dds/wire.hpp"
#include "dds_test_util.hpp"
#include "ros2_node.h"

namespace agriloc {
namespace {

using dds::test::wait_until;
constexpr std::int64_t kDomain = 48;
constexpr double kHangS = 60.0;

/// A 10 m x 10 m room at 0.05 m: walls around, free inside; the robot at its centre.
OccupancyGrid room() {
  OccupancyGrid g(200, 200, 0.05, Pose2{-5.0, -5.0, 0.0});
  for (int r = 0; r < 200; ++r)
    for (int c = 0; c < 200; ++c)
      g.set(c, r, (r < 2 || c < 2 || r >= 198 || c >= 198) ? OccupancyGrid::kOccupied : OccupancyGrid::kFree);
  return g;
}

struct Peer {
  dds::Entity participant;
  std::string ns;
  dds_entity_t scan_w{0}, odom_w{0}, tf_static_w{0}, map_w{0}, diag_r{0};
  Peer(const std::string& ns_) : ns(ns_) {
    auto p = dds::create_ros_participant(kDomain);
    if (!p) return;
    participant = std::move(*p);
    scan_w = writer(dds::ros_descriptor(dds::Topic::kScan), dds::dds_topic_name(ns, "scan"), {false, false, 5});
    odom_w = writer(dds::ros_descriptor(dds::Topic::kOdom), dds::dds_topic_name(ns, "odom"), {true, false, 50});
    tf_static_w = writer(dds::ros_descriptor(dds::Topic::kTf), dds::dds_topic_name(ns, "tf_static"), {true, true, 1});
    static const dds_topic_descriptor_t kMap = dds::without_type_information(nav_msgs_msg_dds__OccupancyGrid__desc);
    map_w = writer(kMap, dds::dds_topic_name(ns, "map"), {true, true, 1});
    static const dds_topic_descriptor_t kDiag =
        dds::without_type_information(diagnostic_msgs_msg_dds__DiagnosticArray__desc);
    const dds_entity_t t = dds_create_topic(participant.get(), &kDiag, "rt/diagnostics", nullptr, nullptr);
    dds::Qos q;
    dds::fill_ros_qos(q.get(), {true, false, 50}, 0);
    diag_r = dds_create_reader(participant.get(), t, q.get(), nullptr);
  }
  dds_entity_t writer(const dds_topic_descriptor_t& d, const std::string& name, const dds::QosProfile& p) {
    const dds_entity_t t = dds_create_topic(participant.get(), &d, name.c_str(), nullptr, nullptr);
    dds::Qos q;
    dds::fill_ros_qos(q.get(), p, DDS_SECS(1));
    return dds_create_writer(participant.get(), t, q.get(), nullptr);
  }
  void map(const OccupancyGrid& g) {
    static char kFrame[] = "map";
    std::vector<std::int8_t> data(g.data());
    nav_msgs_msg_dds__OccupancyGrid_ m{};
    m.header.frame_id = kFrame;
    m.info.resolution = static_cast<float>(g.resolution());
    m.info.width = static_cast<std::uint32_t>(g.width());
    m.info.height = static_cast<std::uint32_t>(g.height());
    m.info.origin = dds::to_ros_pose(g.origin());
    m.data = {static_cast<std::uint32_t>(data.size()), static_cast<std::uint32_t>(data.size()), data.data(), false};
    ASSERT_EQ(dds_write(map_w, &m), DDS_RETCODE_OK);
  }
  void mount(double roll) {
    static char kBase[] = "base_link", kLaser[] = "laser";
    geometry_msgs_msg_dds__TransformStamped_ t{};
    t.header.frame_id = kBase;
    t.child_frame_id = kLaser;
    t.transform.rotation.x = std::sin(roll / 2);
    t.transform.rotation.w = std::cos(roll / 2);
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms = {1, 1, &t, false};
    ASSERT_EQ(dds_write(tf_static_w, &m), DDS_RETCODE_OK);
  }
  void odom(StampNs t) {
    static char kOdom[] = "odom", kBase[] = "base_link";
    nav_msgs_msg_dds__Odometry_ m{};
    m.header.stamp = dds::to_ros_time(t);
    m.header.frame_id = kOdom;
    m.child_frame_id = kBase;
    m.pose.pose.orientation.w = 1.0;
    dds_write(odom_w, &m);
  }
  void scan(StampNs t) {
    static char kLaser[] = "laser";
    // What the room's walls look like from its centre (within a cell).
    std::vector<float> r(361);
    for (std::size_t i = 0; i < r.size(); ++i) {
      const double a = -M_PI / 2 + static_cast<double>(i) * (M_PI / 360.0);
      r[i] = static_cast<float>(4.9 / std::max(std::abs(std::cos(a)), std::abs(std::sin(a))));
    }
    sensor_msgs_msg_dds__LaserScan_ m{};
    m.header.stamp = dds::to_ros_time(t);
    m.header.frame_id = kLaser;
    m.angle_min = static_cast<float>(-M_PI / 2);
    m.angle_increment = static_cast<float>(M_PI / 360.0);
    m.range_max = 30.0F;
    m.ranges = {361, 361, r.data(), false};
    dds_write(scan_w, &m);
  }
  /// Level of "<node>: <task>" in the next DiagnosticArray carrying it, -1 if none waiting.
  int diag_level(const std::string& status_name) {
    int level = -1;
    for (;;) {
      void* s[1] = {nullptr};
      dds_sample_info_t info{};
      if (dds_take(diag_r, s, &info, 1, 1) <= 0) return level;
      if (info.valid_data) {
        const auto& a = *static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(s[0]);
        for (std::uint32_t i = 0; i < a.status._length; ++i)
          if (a.status._buffer[i].name != nullptr && status_name == a.status._buffer[i].name)
            level = a.status._buffer[i].level;
      }
      dds_return_loan(diag_r, s, 1);
    }
  }
};

config::Config dds_config(const std::string& ns) {
  config::Config c;
  c.daemon.scan_source = runtime::ScanSource::kDds;
  c.daemon.odom_source = runtime::OdomSource::kDdsOdom;
  c.daemon.initial_pose = {0.0, 0.0, 0.0};
  c.daemon.initialize_at_saved_pose = false;
  c.daemon.save_pose_rate_hz = 0.0;
  c.daemon.state_file = "";
  c.dds.domain_id = kDomain;
  c.dds.ros_namespace = ns;
  c.dds.publish_scan = false;
  c.dds.particle_cloud_rate_hz = 0.0;
  c.dds.map_from_topic = true;
  c.dds.input_wait_s = 0.5;
  c.map.yaml = "/nonexistent/map.yaml";
  return c;
}

daemon::DaemonHooks quiet_hooks() {
  daemon::DaemonHooks h;
  h.handle_signals = false;
  h.quiet = true;
  return h;
}

std::string startup_error(const config::Config& c) {
  try {
    daemon::Daemon d(c, quiet_hooks());
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(DaemonDdsFaults, StartUpErrorsNameTheTopicAndTheFix) {
  const std::string ns = dds::test::unique_ns("dds_faults_startup");
  const std::string rt = "rt/" + ns + "/";
  config::Config c = dds_config(ns);
  std::string e = startup_error(c);
  EXPECT_NE(e.find("no map on " + rt + "map within 0.5 s"), std::string::npos) << e;
  EXPECT_NE(e.find("map_server"), std::string::npos) << e;

  Peer peer(ns);
  ASSERT_GT(peer.map_w, 0);
  peer.map(room());
  c.dds.input_wait_s = 20.0;  // the latched map arrives within discovery time
  e = startup_error([&] {
    config::Config k = c;
    k.dds.laser_frame_id = "no_such_laser";
    k.dds.input_wait_s = 5.0;  // waited out in full: the mount never comes
    return k;
  }());
  EXPECT_NE(e.find("no base_link -> no_such_laser transform on " + rt + "tf_static"), std::string::npos) << e;
  EXPECT_NE(e.find("nothing received"), std::string::npos) << e;

  peer.mount(0.3);  // tilted by 0.3 rad
  e = startup_error(c);
  EXPECT_NE(e.find("tilted by 0.3"), std::string::npos) << e;

  // The default odometry source on a machine without a CAN bus: the error suggests DDS.
  config::Config can = c;
  can.daemon.scan_source = runtime::ScanSource::kScip;
  can.daemon.odom_source = runtime::OdomSource::kCan;
  e = startup_error(can);
  EXPECT_NE(e.find("can: "), std::string::npos) << e;
  EXPECT_NE(e.find("daemon.odom_source: dds_odom"), std::string::npos) << e;

  // Reading rt/scan while republishing onto it is refused by the configuration check.
  try {
    (void)config::load_config_text("daemon:\n  scan_source: dds\n  odom_source: dds_tf\ndds:\n  publish_odom: true\n",
                                   "loop.yaml");
    ADD_FAILURE() << "a feedback loop was accepted";
  } catch (const config::ConfigError& err) {
    const std::string m = err.what();
    EXPECT_NE(m.find("set dds.publish_scan: false"), std::string::npos) << m;
    EXPECT_NE(m.find("set dds.publish_odom: false"), std::string::npos) << m;
  }
}

TEST(DaemonDdsFaults, SilentInputsAreReportedOnDiagnosticsAndRecover) {
  const std::string ns = dds::test::unique_ns("dds_faults_stale");
  Peer peer(ns);
  ASSERT_GT(peer.diag_r, 0);
  peer.map(room());
  peer.mount(0.0);
  config::Config c = dds_config(ns);
  c.dds.input_wait_s = 20.0;
  c.dds.laser_frame_id = "";  // as nav2_amcl: the frame of the first scan

  std::atomic<bool> stop{false}, send_odom{true}, send_scan{true};
  std::thread feed([&] {
    StampNs stamp = kNsPerSecond;
    while (!stop.load()) {
      stamp += 50'000'000;
      if (send_odom.load()) peer.odom(stamp);
      if (send_scan.load()) peer.scan(stamp);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  daemon::Daemon d(c, quiet_hooks());  // learns the laser frame from the scans already flowing
  daemon::DaemonReport report;
  std::thread t([&] { report = d.run(); });
  EXPECT_TRUE(wait_until([&] { return d.scans_processed() > 0; }, kHangS)) << "scans in frame 'laser' not taken";
  const std::string node = ns + "/amcl: ";
  auto wait_level = [&](const std::string& task, int level) {
    int last = -1;
    const bool ok = wait_until([&] {
      const int l = peer.diag_level(node + task);
      if (l >= 0) last = l;
      return last == level;
    }, kHangS);
    EXPECT_TRUE(ok) << task << ": level " << last << ", expected " << level;
    return ok;
  };
  EXPECT_TRUE(wait_level("odometry", 0));
  EXPECT_TRUE(wait_level("laser scans", 0));
  send_odom.store(false);
  EXPECT_TRUE(wait_level("odometry", 1)) << "odometry silent: WARN";
  send_odom.store(true);
  EXPECT_TRUE(wait_level("odometry", 0)) << "odometry back: OK";
  send_scan.store(false);
  EXPECT_TRUE(wait_level("laser scans", 2)) << "scans silent: ERROR";
  send_scan.store(true);
  EXPECT_TRUE(wait_level("laser scans", 0)) << "scans back: OK";
  stop.store(true);
  feed.join();
  d.request_stop();
  t.join();
  EXPECT_GE(report.odom_stale_events, 1u);
  EXPECT_GE(report.scan_lost_events, 1u);
  EXPECT_GE(report.scan_recovered_events, 1u);
}

}  // namespace
}  // namespace agriloc
