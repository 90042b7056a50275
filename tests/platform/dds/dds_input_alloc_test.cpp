// The DDS input hot path (ScanReader / OdomReader wait() + take(), what the daemon's scan and
// odometry threads run) after start-up: no operator new (agriloc_test_alloc) and, measured by
// interposing malloc / calloc / realloc for the calling thread, no C allocation by Cyclone
// either (the samples are taken serialized and decoded into the readers' fixed buffers).
// Samples are written between the measured windows, so only the reading side is counted.
// Domain 21.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "agriloc/dds/input_readers.hpp"
#include "alloc_counter.hpp"
#include "dds_test_util.hpp"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);

static __thread std::uint64_t t_mallocs = 0;  // NOLINT: POD TLS, safe inside malloc

void* malloc(std::size_t n) {
  ++t_mallocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) {
  ++t_mallocs;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) {
  ++t_mallocs;
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}

namespace agriloc::dds {
namespace {

constexpr std::int64_t kDomain = 21;
constexpr int kWarmup = 20;
constexpr int kIterations = 200;
constexpr std::int64_t kWaitNs = 5'000'000'000;  // hang bound per sample

struct Writers {
  Entity participant;
  dds_entity_t scan{0}, odom{0}, tf{0}, tf_static{0};
  explicit Writers(const std::string& ns) {
    auto p = create_ros_participant(kDomain);
    if (!p) return;
    participant = std::move(*p);
    scan = make(Topic::kScan, ns, "scan", {true, false, 5});
    odom = make(Topic::kOdom, ns, "odom", {true, false, 50});
    tf = make(Topic::kTf, ns, "tf", {true, false, 100});
    tf_static = make(Topic::kTf, ns, "tf_static", {true, true, 1});
  }
  dds_entity_t make(Topic t, const std::string& ns, const char* ros_name, const QosProfile& q) {
    const std::string name = dds_topic_name(ns, ros_name);
    const dds_entity_t topic = dds_create_topic(participant.get(), &ros_descriptor(t), name.c_str(), nullptr, nullptr);
    Qos qos;
    fill_ros_qos(qos.get(), q, DDS_SECS(1));
    return dds_create_writer(participant.get(), topic, qos.get(), nullptr);
  }
};

/// Counts operator new and C allocations of this thread over `f` (summed over calls).
struct Window {
  std::uint64_t news{0};
  std::uint64_t mallocs{0};
  template <class F>
  auto operator()(F&& f) {
    const agriloc::test::AllocCounter c;
    const std::uint64_t m0 = t_mallocs;
    auto r = f();
    mallocs += t_mallocs - m0;
    news += c.thread_allocations();
    return r;
  }
};

TEST(DdsInputAlloc, ScanAndOdometryTakesAllocateNothingAfterStartUp) {
  const std::string ns = test::unique_ns("input_alloc");
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  Writers w(ns);
  ASSERT_GT(w.scan, 0);
  auto part = create_input_participant(p);
  ASSERT_TRUE(part) << part.error();
  auto scan_r = ScanReader::create(part->get(), p);
  ASSERT_TRUE(scan_r) << scan_r.error();
  auto odom_r = OdomReader::create(part->get(), p, false);
  ASSERT_TRUE(odom_r) << odom_r.error();
  auto tf_r = OdomReader::create(part->get(), p, true, true);  // its writer is in this process
  ASSERT_TRUE(tf_r) << tf_r.error();
  {
    static char kBase[] = "base_link", kLaser[] = "laser";
    geometry_msgs_msg_dds__TransformStamped_ t{};
    t.header.frame_id = kBase;
    t.child_frame_id = kLaser;
    t.transform.rotation.x = 1.0;  // upside down: the mirrored path
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms = {1, 1, &t, false};
    ASSERT_TRUE(test::wait_until([&] { return test::writer_matches(w.tf_static) > 0; }));
    ASSERT_EQ(dds_write(w.tf_static, &m), DDS_RETCODE_OK);
  }
  auto mount = (*scan_r)->wait_for_mount(10.0);
  ASSERT_TRUE(mount) << mount.error();
  EXPECT_TRUE(mount->upside_down);
  ASSERT_TRUE(test::wait_until([&] {
    return test::writer_matches(w.scan) > 0 && test::writer_matches(w.odom) > 0 && test::writer_matches(w.tf) > 0;
  }));

  std::vector<float> ranges(kMaxBeams, 4.0F);
  static char kLaser[] = "laser", kOdom[] = "odom", kBase[] = "base_link", kWheel[] = "wheel";
  auto scan = std::make_unique<LaserScan>();
  Window scan_w, odom_w, tf_w;
  for (int i = 0; i < kWarmup + kIterations; ++i) {
    const bool measured = i >= kWarmup;
    const StampNs stamp = (i + 1) * 25'000'000LL;
    sensor_msgs_msg_dds__LaserScan_ s{};
    s.header.stamp = to_ros_time(stamp);
    s.header.frame_id = kLaser;
    s.angle_min = -2.0F;
    s.angle_increment = 0.004F;
    s.range_max = 30.0F;
    s.ranges = {kMaxBeams, kMaxBeams, ranges.data(), false};
    ASSERT_EQ(dds_write(w.scan, &s), DDS_RETCODE_OK);
    nav_msgs_msg_dds__Odometry_ o{};
    o.header.stamp = to_ros_time(stamp);
    o.header.frame_id = kOdom;
    o.child_frame_id = kBase;
    o.pose.pose.position.x = 0.01 * i;
    o.pose.pose.orientation.w = 1.0;
    ASSERT_EQ(dds_write(w.odom, &o), DDS_RETCODE_OK);
    geometry_msgs_msg_dds__TransformStamped_ t[2]{};
    t[0].header.frame_id = kBase;
    t[0].child_frame_id = kWheel;
    t[0].transform.rotation.w = 1.0;
    t[1].header.stamp = to_ros_time(stamp);
    t[1].header.frame_id = kOdom;
    t[1].child_frame_id = kBase;
    t[1].transform.translation.x = 0.01 * i;
    t[1].transform.rotation.w = 1.0;
    tf2_msgs_msg_dds__TFMessage_ m{};
    m.transforms = {2, 2, t, false};
    ASSERT_EQ(dds_write(w.tf, &m), DDS_RETCODE_OK);

    Window discard;
    Window& sw = measured ? scan_w : discard;
    Window& ow = measured ? odom_w : discard;
    Window& tw = measured ? tf_w : discard;
    ASSERT_TRUE(sw([&] { return (*scan_r)->wait(kWaitNs) && (*scan_r)->take(*scan); })) << "scan " << i;
    EXPECT_EQ(scan->stamp_ns, stamp);
    EXPECT_EQ(scan->count, kMaxBeams);
    OdometrySample out;
    ASSERT_TRUE(ow([&] { return (*odom_r)->wait(kWaitNs) && (*odom_r)->take(out); })) << "odom " << i;
    EXPECT_NEAR(out.odom_T_base.x, 0.01 * i, 1e-12);
    ASSERT_TRUE(tw([&] { return (*tf_r)->wait(kWaitNs) && (*tf_r)->take(out); })) << "tf " << i;
    EXPECT_EQ(out.stamp_ns, stamp);
    if (i > 0) {
      EXPECT_NEAR(out.vx_mps, 0.01 / 0.025, 1e-9);
    }
  }
  EXPECT_EQ(scan_w.news, 0u);
  EXPECT_EQ(odom_w.news, 0u);
  EXPECT_EQ(tf_w.news, 0u);
  std::printf("[ dds_input_alloc ] C allocations per sample on the reading thread: scan %.2f, odom %.2f, tf %.2f\n",
              static_cast<double>(scan_w.mallocs) / kIterations, static_cast<double>(odom_w.mallocs) / kIterations,
              static_cast<double>(tf_w.mallocs) / kIterations);
  EXPECT_EQ(scan_w.mallocs + odom_w.mallocs + tf_w.mallocs, 0u) << "Cyclone allocated on the reading thread";
  EXPECT_EQ((*scan_r)->stats().taken.load(), static_cast<std::uint64_t>(kWarmup + kIterations));
  EXPECT_EQ((*tf_r)->stats().ignored.load(), 0u);
}

}  // namespace
}  // namespace agriloc::dds
