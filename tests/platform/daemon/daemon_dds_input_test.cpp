// agrilocd with DDS sources end to end: a ROS-2-style peer plays the MIT CSAIL run (rosbag2
// copy) into the daemon as urg_node, a base driver, robot_state_publisher and map_server
// would: rt/map (transient local), rt/tf_static (latched mount), rt/odom or rt/tf, rt/scan
// (best effort). The daemon runs with daemon.scan_source dds, the map from the topic, and
// publishes rt/amcl_pose. Its trajectory must stay close to the offline replay
// (`agriloc replay --bag`: the Localizer over the same scans and odometry).
//
// The peer publishes one scan at a time and waits until the daemon has processed it (a hang
// bound only), so the run is independent of the machine's speed: no scan is dropped, and
// no wall-clock figure is asserted.
//   * Cyclone peer: rt/odom, level mount base_link -> laser.
//   * Fast DDS peer (second implementation, Fast CDR encoding): odometry from rt/tf, the
//     laser mounted upside down through a chain base_link -> laser_mount -> laser, scans
//     as that laser measures them (mirrored), which the daemon must mirror back.
// Loopback only (CTest pins CYCLONEDDS_URI; the Fast DDS peer whitelists 127.0.0.1),
// private domains 46 and 47, a namespace with the process id.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <thread>
#include <vector>

#include "agriloc/bag/replay_source.hpp"
#include "agriloc/config/config.hpp"
#include "agriloc/daemon/daemon.hpp"
#include "agriloc/dds/wire.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "alloc_counter.hpp"
#include "dds_test_util.hpp"
#ifdef AGRILOC_HAVE_FASTDDS
#include "fastdds_peer.hpp"
#endif

namespace agriloc {
namespace {

namespace fs = std::filesystem;
using dds::test::wait_until;

const std::string kData = std::string(AGRILOC_SHARED_DIR) + "/data/mit-csail";
const std::string kBag = kData + "/rosbag2/sqlite3/mit-csail/mit-csail.db3";
const std::string kMap = kData + "/mit-csail_map.yaml";
constexpr int kScans = 300;
constexpr StampNs kSkipUntilNs = 1134864642'914000000;  // the first reference pose (data README)
const Pose2 kStart{0.154, 0.068, 0.563};
constexpr double kHangS = 60.0;  // per scan: catches a hang, never a slow machine

bool have_data() { return fs::exists(kBag) && fs::exists(kMap); }

struct Input {
  OdometrySample odom;
  std::unique_ptr<LaserScan> scan;
};

/// The first kScans scans from the reference start on, with the odometry at their stamps.
std::vector<Input> load_inputs() {
  bag::BagReplaySource src(kBag, {});
  std::vector<Input> v;
  Input in{{}, std::make_unique<LaserScan>()};
  while (static_cast<int>(v.size()) < kScans && src.next(in.odom, *in.scan)) {
    if (in.scan->stamp_ns < kSkipUntilNs) continue;
    v.push_back(std::move(in));
    in = Input{{}, std::make_unique<LaserScan>()};
  }
  return v;
}

/// What `agriloc replay --bag` computes: the Localizer over the same inputs.
std::vector<Pose2> offline_replay(const config::Config& c, const OccupancyGrid& map, const std::vector<Input>& in) {
  localizer::Localizer loc(map, c.amcl, c.ndt, c.localizer, c.laser);
  const auto& sd = c.daemon.initial_pose_std;
  loc.init_gaussian(kStart, Cov3{sd[0] * sd[0], 0, 0, 0, sd[1] * sd[1], 0, 0, 0, sd[2] * sd[2]});
  std::vector<Pose2> out;
  for (const Input& i : in) out.push_back(loc.process(i.odom, *i.scan).pose.estimate.map_T_base);
  return out;
}

config::Config daemon_config(std::int64_t domain, const std::string& ns, const std::string& tum) {
  config::Config c;
  c.daemon.scan_source = runtime::ScanSource::kDds;
  c.daemon.odom_source = runtime::OdomSource::kDdsOdom;
  c.daemon.initial_pose = {kStart.x, kStart.y, kStart.yaw};
  c.daemon.initialize_at_saved_pose = false;
  c.daemon.save_pose_rate_hz = 0.0;
  c.daemon.state_file = "";
  c.daemon.trajectory_tum = tum;
  c.daemon.adaptive_degradation = false;  // the same filter on every scan, however loaded the machine
  c.daemon.deadline_ms = 1000.0;
  c.daemon.max_odom_gap_s = 1.0;          // this log's odometry comes at the scan rate (5 Hz)
  c.daemon.scan_timeout_s = 30.0;         // the peer waits for the daemon between scans
  c.daemon.odom_timeout_s = 30.0;
  c.dds.domain_id = domain;
  c.dds.ros_namespace = ns;
  c.dds.publish_scan = false;
  c.dds.particle_cloud_rate_hz = 0.0;
  c.dds.map_from_topic = true;
  c.dds.input_wait_s = 30.0;
  c.map.yaml = "/nonexistent/map.yaml";  // the map can only come from the topic
  c.laser.base_T_laser = {0.5, -0.5, 1.0}; // wrong on purpose: tf_static must replace it
  return c;
}

struct Difference {
  double mean_m{0.0};
  double max_m{0.0};
  double max_yaw_rad{0.0};
  std::size_t matched{0};
  int first_diff{-1};
};

Difference compare(const std::vector<io::TumPose>& daemon, const std::vector<Input>& in,
                   const std::vector<Pose2>& offline) {
  Difference d;
  std::size_t j = 0;
  for (const io::TumPose& p : daemon) {
    while (j < in.size() && in[j].scan->stamp_ns < p.stamp_ns) ++j;
    if (j == in.size() || in[j].scan->stamp_ns != p.stamp_ns) continue;
    const Pose2 a = p.pose(), b = offline[j];
    const double e = std::hypot(a.x - b.x, a.y - b.y);
    if (e > 1e-4 && d.first_diff < 0) d.first_diff = static_cast<int>(j);  // TUM files keep 6 decimals
    d.mean_m += e;
    d.max_m = std::max(d.max_m, e);
    d.max_yaw_rad = std::max(d.max_yaw_rad, std::abs(angle_diff(a.yaw, b.yaw)));
    ++d.matched;
  }
  if (d.matched > 0) d.mean_m /= static_cast<double>(d.matched);
  return d;
}

/// The daemon on its own thread.
struct RunningDaemon {
  std::unique_ptr<daemon::Daemon> d;
  std::thread t;
  daemon::DaemonReport report;
  explicit RunningDaemon(const config::Config& c) {
    runtime::set_allocation_probe(&test::thread_allocation_count);  // heap use after start-up, per thread
    daemon::DaemonHooks hooks;
    hooks.handle_signals = false;
    hooks.quiet = true;
    d = std::make_unique<daemon::Daemon>(c, hooks);
    t = std::thread([this] { report = d->run(); });
  }
  ~RunningDaemon() {
    stop();
    runtime::set_allocation_probe(nullptr);
  }
  void stop() {
    if (!t.joinable()) return;
    d->request_stop();
    t.join();
  }
};

/// Plays every input: odometry k and k+1 (so odometry brackets scan k), scan k, then waits
/// until the daemon has processed scan k. `odom(i)` and `scan(i)` publish input i.
template <class Odom, class Scan>
bool play(const std::vector<Input>& in, daemon::Daemon& d, Odom&& odom, Scan&& scan) {
  odom(0);
  for (std::size_t k = 0; k < in.size(); ++k) {
    if (k + 1 < in.size()) odom(k + 1);
    scan(k);
    if (!wait_until([&] { return d.scans_processed() >= k + 1; }, kHangS)) {
      ADD_FAILURE() << "the daemon did not process scan " << k << " (" << d.scans_processed() << " processed)";
      return false;
    }
  }
  return true;
}

void expect_close_to_replay(const std::string& tum, const std::vector<Input>& in, const std::vector<Pose2>& offline,
                            const daemon::DaemonReport& r) {
  const std::vector<io::TumPose> poses = io::read_tum(tum);
  const Difference diff = compare(poses, in, offline);
  std::printf("daemon over DDS vs offline replay: %zu poses matched, mean %.4f m, max %.4f m, max yaw %.4f rad "
              "(first difference at scan %d)\n",
              diff.matched, diff.mean_m, diff.max_m, diff.max_yaw_rad, diff.first_diff);
  std::printf("merger: %llu interpolated, %llu extrapolated, %llu stale; %llu degraded poses\n",
              static_cast<unsigned long long>(r.odom_interpolated), static_cast<unsigned long long>(r.odom_extrapolated),
              static_cast<unsigned long long>(r.odom_stale), static_cast<unsigned long long>(r.integrity_degraded_scans));
  EXPECT_EQ(r.scans_received, in.size());
  EXPECT_EQ(r.odom_interpolated, in.size()) << "the peer's odometry brackets every scan";
  EXPECT_EQ(r.scan_queue_dropped, 0u);
  EXPECT_GE(diff.matched, in.size() - 1);
  // The daemon's path (merger interpolating the odometry at each scan stamp, estimator stage)
  // is not bit-identical to the bare Localizer loop: the poses first differ by more than
  // 0.1 mm at scan 7, and single poses by centimetres later; measured here: mean 2.3 mm, max
  // 10 cm, max yaw 0.16 rad, through Cyclone and through Fast DDS alike. A wrong mount or
  // mirroring is metres off.
  EXPECT_LT(diff.mean_m, 0.02);
  EXPECT_LT(diff.max_m, 0.3);
  EXPECT_LT(diff.max_yaw_rad, 0.3);
  for (std::size_t i = 0; i < r.allocations_after_start.size(); ++i)
    EXPECT_EQ(r.allocations_after_start[i], 0u) << "thread " << i << " allocated after start-up";
}

// ---- Cyclone peer ----------------------------------------------------------------
struct CyclonePeer {
  dds::Entity participant;
  dds_entity_t scan_w{0}, odom_w{0}, tf_static_w{0}, map_w{0};
  std::string ns;

  CyclonePeer(std::int64_t domain, const std::string& ns_) : ns(ns_) {
    auto p = dds::create_ros_participant(domain);
    if (!p) return;
    participant = std::move(*p);
    scan_w = writer(dds::ros_descriptor(dds::Topic::kScan), "scan", {true, false, 5});
    odom_w = writer(dds::ros_descriptor(dds::Topic::kOdom), "odom", {true, false, 50});
    tf_static_w = writer(dds::ros_descriptor(dds::Topic::kTf), "tf_static", {true, true, 1});
    static const dds_topic_descriptor_t kMapDesc = dds::without_type_information(nav_msgs_msg_dds__OccupancyGrid__desc);
    map_w = writer(kMapDesc, "map", {true, true, 1});
  }
  dds_entity_t writer(const dds_topic_descriptor_t& desc, const char* ros_name, const dds::QosProfile& q) {
    const std::string name = dds::dds_topic_name(ns, ros_name);
    const dds_entity_t t = dds_create_topic(participant.get(), &desc, name.c_str(), nullptr, nullptr);
    dds::Qos qos;
    dds::fill_ros_qos(qos.get(), q, DDS_SECS(1));
    return dds_create_writer(participant.get(), t, qos.get(), nullptr);
  }
  void publish_map(const OccupancyGrid& g) {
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
  void publish_mount() {
    static char kBase[] = "base_link", kLaser[] = "laser";
    geometry_msgs_msg_dds__TransformStamped_ t{};
    t.header.frame_id = kBase;
    t.child_frame_id = kLaser;
    t.transform.rotation.w = 1.0;
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms = {1, 1, &t, false};
    ASSERT_EQ(dds_write(tf_static_w, &m), DDS_RETCODE_OK);
  }
  void publish_odom(const OdometrySample& o) {
    static char kOdom[] = "odom", kBase[] = "base_link";
    nav_msgs_msg_dds__Odometry_ m{};
    m.header.stamp = dds::to_ros_time(o.stamp_ns);
    m.header.frame_id = kOdom;
    m.child_frame_id = kBase;
    m.pose.pose = dds::to_ros_pose(o.odom_T_base);
    m.twist.twist.linear.x = o.vx_mps;
    m.twist.twist.angular.z = o.wz_radps;
    dds_write(odom_w, &m);
  }
  void publish_scan(const LaserScan& s) {
    static char kLaser[] = "laser";
    std::vector<float> ranges(s.ranges_m.begin(), s.ranges_m.begin() + s.count);
    sensor_msgs_msg_dds__LaserScan_ m{};
    m.header.stamp = dds::to_ros_time(s.stamp_ns);
    m.header.frame_id = kLaser;
    m.angle_min = static_cast<float>(s.angle_min_rad);
    m.angle_increment = static_cast<float>(s.angle_increment_rad);
    m.angle_max = static_cast<float>(s.angle_min_rad + (s.count - 1) * s.angle_increment_rad);
    m.range_min = static_cast<float>(s.range_min_m);
    m.range_max = static_cast<float>(s.range_max_m);
    m.ranges = {static_cast<std::uint32_t>(ranges.size()), static_cast<std::uint32_t>(ranges.size()), ranges.data(), false};
    dds_write(scan_w, &m);
  }
};

TEST(DaemonDdsInput, CyclonePeerPlaysTheMitRunCloseToTheOfflineReplay) {
  if (!have_data()) GTEST_SKIP() << "MIT CSAIL data not found under " << kData;
  constexpr std::int64_t kDomain = 46;
  const std::string ns = dds::test::unique_ns("dds_input_cyclone");
  const std::string tum = (fs::temp_directory_path() / (ns + ".tum")).string();
  const std::vector<Input> in = load_inputs();
  ASSERT_EQ(in.size(), static_cast<std::size_t>(kScans));
  const OccupancyGrid map = io::load_map(kMap, 100000000);
  config::Config c = daemon_config(kDomain, ns, tum);
  config::Config replay_cfg = c;
  replay_cfg.laser.base_T_laser = {0.0, 0.0, 0.0};  // the bag's tf_static: identity
  const std::vector<Pose2> offline = offline_replay(replay_cfg, map, in);

  CyclonePeer peer(kDomain, ns);
  ASSERT_GT(peer.map_w, 0);
  ASSERT_GT(peer.scan_w, 0);
  peer.publish_map(map);
  peer.publish_mount();
  // rt/amcl_pose as nav2 components subscribe to it.
  auto pose_r = dds::test::make_reader(kDomain, ns, dds::Topic::kAmclPose, {true, true, 1});
  ASSERT_GT(pose_r.reader, 0);

  RunningDaemon rd(c);  // waits for the map and the mount
  ASSERT_TRUE(wait_until([&] { return rd.d->ready(); }, kHangS));
  ASSERT_TRUE(wait_until([&] {
    return dds::test::writer_matches(peer.scan_w) > 0 && dds::test::writer_matches(peer.odom_w) > 0;
  }, kHangS)) << "the daemon's scan and odometry readers did not match";
  const bool played = play(in, *rd.d, [&](std::size_t i) { peer.publish_odom(in[i].odom); },
                           [&](std::size_t i) { peer.publish_scan(*in[i].scan); });
  ASSERT_TRUE(played);
  // The last pose on rt/amcl_pose is the last of the trajectory.
  Pose2 last_published{};
  StampNs last_stamp = 0;
  ASSERT_TRUE(wait_until([&] {
    dds::test::take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(
        pose_r.reader,
        [&](const geometry_msgs_msg_dds__PoseWithCovarianceStamped_& m) {
          const auto& p = m.pose.pose;
          last_published = {p.position.x, p.position.y,
                            dds::quaternion_to_yaw(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)};
          last_stamp = dds::from_ros_time(m.header.stamp);
        },
        0.1);
    return last_stamp == in.back().scan->stamp_ns;
  }, kHangS)) << "rt/amcl_pose did not carry the last scan's pose";
  rd.stop();
  expect_close_to_replay(tum, in, offline, rd.report);
  const std::vector<io::TumPose> poses = io::read_tum(tum);
  ASSERT_FALSE(poses.empty());
  EXPECT_NEAR(poses.back().pose().x, last_published.x, 1e-6);
  EXPECT_NEAR(poses.back().pose().y, last_published.y, 1e-6);
  std::filesystem::remove(tum);
}

#ifdef AGRILOC_HAVE_FASTDDS
// ---- Fast DDS peer -----------------------------------------------------------------
namespace fp = agriloc::fastdds_peer;

void put_header(fp::Encoder& e, StampNs t, const std::string& frame) {
  const auto rt = dds::to_ros_time(t);
  e.put(rt.sec).put(rt.nanosec).put(frame);
}

fp::RawSample encode_scan_upside_down(const LaserScan& s) {
  // The scan an upside-down laser measures: beam i at base angle a_i is seen at laser angle
  // -a_i, so the beams come in reverse order from -angle_max up.
  fp::Encoder e;
  put_header(e, s.stamp_ns, "laser");
  const float amin = static_cast<float>(s.angle_min_rad);
  const float inc = static_cast<float>(s.angle_increment_rad);
  const float amax = amin + static_cast<float>(s.count - 1) * inc;
  e.put(-amax).put(-amin).put(inc).put(0.0F).put(0.0F);
  e.put(static_cast<float>(s.range_min_m)).put(static_cast<float>(s.range_max_m));
  e.put(static_cast<std::uint32_t>(s.count));
  for (int i = s.count - 1; i >= 0; --i) e.put(s.ranges_m[static_cast<std::size_t>(i)]);
  e.put(std::uint32_t{0});
  return e.sample();
}

void put_transform(fp::Encoder& e, StampNs t, const std::string& parent, const std::string& child, double x,
                   double y, double z, double qx, double qy, double qz, double qw) {
  put_header(e, t, parent);
  e.put(child).put(x).put(y).put(z).put(qx).put(qy).put(qz).put(qw);
}

TEST(DaemonDdsInput, FastDdsPeerWithTfOdometryAndAnUpsideDownLaser) {
  if (!have_data()) GTEST_SKIP() << "MIT CSAIL data not found under " << kData;
  constexpr std::int64_t kDomain = 47;
  const std::string ns = dds::test::unique_ns("dds_input_fastdds");
  const std::string tum = (fs::temp_directory_path() / (ns + ".tum")).string();
  const std::vector<Input> in = load_inputs();
  ASSERT_EQ(in.size(), static_cast<std::size_t>(kScans));
  const OccupancyGrid map = io::load_map(kMap, 100000000);
  config::Config c = daemon_config(kDomain, ns, tum);
  c.daemon.odom_source = runtime::OdomSource::kDdsTf;
  config::Config replay_cfg = c;
  replay_cfg.laser.base_T_laser = {0.0, 0.0, 0.0};
  const std::vector<Pose2> offline = offline_replay(replay_cfg, map, in);

  fp::Peer peer(static_cast<std::uint32_t>(kDomain));
  ASSERT_TRUE(peer.ok());
  const std::string rt = "rt/" + ns + "/";
  auto* scan_w = peer.writer(rt + "scan", "sensor_msgs::msg::dds_::LaserScan_", {false, false, 5});
  auto* tf_w = peer.writer(rt + "tf", "tf2_msgs::msg::dds_::TFMessage_", {true, false, 100});
  auto* static_w = peer.writer(rt + "tf_static", "tf2_msgs::msg::dds_::TFMessage_", {true, true, 1});
  auto* map_w = peer.writer(rt + "map", "nav_msgs::msg::dds_::OccupancyGrid_", {true, true, 1});
  for (auto* w : {scan_w, tf_w, static_w, map_w}) ASSERT_NE(w, nullptr);
  {
    // map_server's map, encoded with Fast CDR.
    fp::Encoder e(map.data().size() + 4096);
    put_header(e, 0, "map");
    e.put(std::int32_t{0}).put(std::uint32_t{0});
    e.put(static_cast<float>(map.resolution())).put(static_cast<std::uint32_t>(map.width()));
    e.put(static_cast<std::uint32_t>(map.height()));
    const Pose2& o = map.origin();
    e.put(o.x).put(o.y).put(0.0).put(0.0).put(0.0).put(std::sin(o.yaw / 2)).put(std::cos(o.yaw / 2));
    e.put(static_cast<std::uint32_t>(map.data().size()));
    for (const std::int8_t v : map.data()) e.put(static_cast<char>(v));
    fp::RawSample s = e.sample();
    ASSERT_TRUE(map_w->write(&s));
  }
  {
    // robot_state_publisher: base_link -> laser_mount (0.3 m up) -> laser (rolled by pi).
    fp::Encoder e;
    e.put(std::uint32_t{2});
    put_transform(e, 0, "base_link", "laser_mount", 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0);
    put_transform(e, 0, "laser_mount", "laser", 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    fp::RawSample s = e.sample();
    ASSERT_TRUE(static_w->write(&s));
  }
  RunningDaemon rd(c);
  ASSERT_TRUE(wait_until([&] { return rd.d->ready(); }, kHangS));
  ASSERT_TRUE(wait_until([&] { return fp::matches(scan_w) > 0 && fp::matches(tf_w) > 0; }, kHangS));
  const bool played = play(
      in, *rd.d,
      [&](std::size_t i) {
        // A TFMessage as a base driver broadcasts it, with an unrelated transform first.
        const OdometrySample& o = in[i].odom;
        fp::Encoder e;
        e.put(std::uint32_t{2});
        put_transform(e, o.stamp_ns, "base_link", "wheel", 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        put_transform(e, o.stamp_ns, "odom", "base_link", o.odom_T_base.x, o.odom_T_base.y, 0.0, 0.0, 0.0,
                      std::sin(o.odom_T_base.yaw / 2), std::cos(o.odom_T_base.yaw / 2));
        fp::RawSample s = e.sample();
        tf_w->write(&s);
      },
      [&](std::size_t i) {
        fp::RawSample s = encode_scan_upside_down(*in[i].scan);
        scan_w->write(&s);
      });
  ASSERT_TRUE(played);
  rd.stop();
  expect_close_to_replay(tum, in, offline, rd.report);
  std::filesystem::remove(tum);
}
#endif

}  // namespace
}  // namespace agriloc
