// End-to-end tests of agriloc's DDS endpoints against readers and writers built the way
// rmw_cyclonedds builds them: NO XTypes type information (so only the type-name string
// decides matching), rmw's QoS mapping. Domain 17, a unique namespace per test.

#include "agriloc/dds/publisher.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <mutex>
#include <numbers>
#include <string>
#include <vector>

#include "agriloc/dds/wire.hpp"
#include "dds/ddsi/ddsi_serdata.h"
#include "dds_test_util.hpp"

namespace agriloc::dds {
namespace {

using test::make_reader;
using test::reader_matches;
using test::take_one;
using test::unique_ns;
using test::wait_until;

constexpr std::int64_t kDomain = 17;
constexpr double kEps = 1e-9;
const MapBounds kBounds{-10.0, -5.0, 30.0, 25.0};

class CollectingSink : public LogSink {
 public:
  void log(LogLevel level, const char* message) noexcept override {
    std::lock_guard<std::mutex> lock(mutex_);
    lines_.emplace_back(std::string(level == LogLevel::kWarn ? "W " : "I ") + message);
  }
  std::vector<std::string> lines() {
    std::lock_guard<std::mutex> lock(mutex_);
    return lines_;
  }

 private:
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

DdsParams params_for(const std::string& ns) {
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  return p;
}

std::unique_ptr<Publisher> make_publisher(const DdsParams& p, LogSink* sink = nullptr, std::size_t cap = 100) {
  auto pub = Publisher::create(p, kBounds, cap, sink);
  EXPECT_TRUE(pub.has_value()) << (pub ? "" : pub.error());
  return pub ? std::move(*pub) : nullptr;
}

PoseEstimate estimate(StampNs stamp, Pose2 pose) {
  PoseEstimate e;
  e.stamp_ns = stamp;
  e.map_T_base = pose;
  e.cov = {0.04, 0.01, 0.002, 0.01, 0.09, -0.003, 0.002, -0.003, 0.0025};
  e.state = LocalizationState::kTracking;
  return e;
}

/// The endpoint data the reader discovered for its (single) matched writer.
struct Discovered {
  std::string topic_name, type_name;
  dds_reliability_kind_t reliability{};
  dds_durability_kind_t durability{};
  std::vector<dds_data_representation_id_t> representations;
  std::string user_data;
};
Discovered discovered_writer(dds_entity_t reader) {
  Discovered d;
  dds_instance_handle_t h[4];
  const dds_return_t n = dds_get_matched_publications(reader, h, 4);
  EXPECT_EQ(n, 1);
  if (n < 1) return d;
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, h[0]);
  if (ep == nullptr) return d;
  d.topic_name = ep->topic_name;
  d.type_name = ep->type_name;
  dds_duration_t blocking = 0;
  EXPECT_TRUE(dds_qget_reliability(ep->qos, &d.reliability, &blocking));
  EXPECT_TRUE(dds_qget_durability(ep->qos, &d.durability));
  uint32_t nrep = 0;
  dds_data_representation_id_t* reps = nullptr;
  if (dds_qget_data_representation(ep->qos, &nrep, &reps)) {
    d.representations.assign(reps, reps + nrep);
    dds_free(reps);
  }
  void* ud = nullptr;
  size_t ud_size = 0;
  if (dds_qget_userdata(ep->qos, &ud, &ud_size) && ud != nullptr) {
    d.user_data.assign(static_cast<const char*>(ud), ud_size);
    dds_free(ud);
  }
  dds_builtintopic_free_endpoint(ep);
  return d;
}

TEST(DdsPublisher, ReaderCarriesNoTypeInformation) {
  const std::string ns = unique_ns("notypeinfo");
  auto r = make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  ASSERT_GT(r.reader, 0);
  dds_typeinfo_t* ti = nullptr;
  EXPECT_NE(dds_get_typeinfo(r.topic, &ti), DDS_RETCODE_OK) << "the test reader must look like rmw";
  char name[128];
  ASSERT_GT(dds_get_type_name(r.topic, name, sizeof name), 0);
  EXPECT_STREQ(name, "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_");
}

TEST(DdsPublisher, AmclPoseNameTypeQosAndValues) {
  const std::string ns = unique_ns("amclpose");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));

  const Discovered d = discovered_writer(r.reader);
  EXPECT_EQ(d.topic_name, "rt/" + ns + "/amcl_pose");
  EXPECT_EQ(d.type_name, "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_");
  EXPECT_EQ(d.reliability, DDS_RELIABILITY_RELIABLE);
  EXPECT_EQ(d.durability, DDS_DURABILITY_TRANSIENT_LOCAL);
  EXPECT_EQ(d.representations, std::vector<dds_data_representation_id_t>{DDS_DATA_REPRESENTATION_XCDR1});
  EXPECT_EQ(d.user_data, "typehash=RIHS01_26432f9803e43727d3c8f668d1fdb3c630f548af631e2f4e31382371bfea3b6e;");

  const StampNs stamp = 1'700'000'123'456'789'012;
  const PoseEstimate e = estimate(stamp, {3.5, -1.25, 2.0});
  pub->publish_pose(e, Pose2{});
  bool ok = take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(r.reader, [&](const auto& m) {
    EXPECT_STREQ(m.header.frame_id, "map");
    EXPECT_EQ(m.header.stamp.sec, 1'700'000'123);
    EXPECT_EQ(m.header.stamp.nanosec, 456'789'012U);
    EXPECT_NEAR(m.pose.pose.position.x, 3.5, kEps);
    EXPECT_NEAR(m.pose.pose.position.y, -1.25, kEps);
    EXPECT_NEAR(m.pose.pose.position.z, 0.0, kEps);
    EXPECT_NEAR(m.pose.pose.orientation.z, std::sin(1.0), kEps);
    EXPECT_NEAR(m.pose.pose.orientation.w, std::cos(1.0), kEps);
    EXPECT_NEAR(m.pose.covariance[0], 0.04, kEps);
    EXPECT_NEAR(m.pose.covariance[1], 0.01, kEps);
    EXPECT_NEAR(m.pose.covariance[5], 0.002, kEps);
    EXPECT_NEAR(m.pose.covariance[7], 0.09, kEps);
    EXPECT_NEAR(m.pose.covariance[11], -0.003, kEps);
    EXPECT_NEAR(m.pose.covariance[30], 0.002, kEps);
    EXPECT_NEAR(m.pose.covariance[35], 0.0025, kEps);
    EXPECT_EQ(m.pose.covariance[14], 0.0);  // z variance: not estimated
  });
  EXPECT_TRUE(ok);
  EXPECT_EQ(pub->stats().amcl_pose_written, 1U);
}

TEST(DdsPublisher, TfIsMapToOdomPostDatedByTransformTolerance) {
  const std::string ns = unique_ns("tf");
  DdsParams p = params_for(ns);
  p.transform_tolerance_s = 0.25;
  auto pub = make_publisher(p);
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kTf, {true, false, 100});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  const Discovered d = discovered_writer(r.reader);
  EXPECT_EQ(d.topic_name, "rt/" + ns + "/tf");
  EXPECT_EQ(d.type_name, "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_EQ(d.reliability, DDS_RELIABILITY_RELIABLE);
  EXPECT_EQ(d.durability, DDS_DURABILITY_VOLATILE);
  EXPECT_EQ(d.user_data, "typehash=RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087;");

  const Pose2 map_T_base{10.0, 5.0, 0.5};
  const Pose2 odom_T_base{2.0, -1.0, -0.3};
  pub->publish_pose(estimate(5'000'000'000, map_T_base), odom_T_base);
  const Pose2 expected = map_T_base * odom_T_base.inverse();
  bool ok = take_one<tf2_msgs_msg_dds__TFMessage_>(r.reader, [&](const auto& m) {
    ASSERT_EQ(m.transforms._length, 1U);
    const auto& t = m.transforms._buffer[0];
    EXPECT_STREQ(t.header.frame_id, "map");
    EXPECT_STREQ(t.child_frame_id, "odom");
    EXPECT_EQ(t.header.stamp.sec, 5);
    EXPECT_EQ(t.header.stamp.nanosec, 250'000'000U);
    EXPECT_NEAR(t.transform.translation.x, expected.x, kEps);
    EXPECT_NEAR(t.transform.translation.y, expected.y, kEps);
    EXPECT_NEAR(quaternion_to_yaw(t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                                  t.transform.rotation.w),
                expected.yaw, kEps);
    // Composing back: map_T_odom * odom_T_base == map_T_base.
    const Pose2 back = Pose2{t.transform.translation.x, t.transform.translation.y, expected.yaw} * odom_T_base;
    EXPECT_NEAR(back.x, map_T_base.x, 1e-9);
    EXPECT_NEAR(back.y, map_T_base.y, 1e-9);
  });
  EXPECT_TRUE(ok);
}

TEST(DdsPublisher, LateJoinerReceivesOnlyTheLatchedLastPose) {
  const std::string ns = unique_ns("latched");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  for (int i = 1; i <= 3; ++i) pub->publish_pose(estimate(i * kNsPerSecond, {1.0 * i, 0.0, 0.0}), Pose2{});
  auto r = make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  double x = 0.0;
  ASSERT_TRUE(take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(
      r.reader, [&](const auto& m) { x = m.pose.pose.position.x; }));
  EXPECT_NEAR(x, 3.0, kEps);
  // Nothing else was latched (depth 1).
  EXPECT_FALSE(take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(r.reader, [](const auto&) {}, 0.3));
  // A volatile late joiner gets nothing from the past.
  auto v = make_reader(kDomain, ns, Topic::kAmclPose, {true, false, 1});
  ASSERT_TRUE(wait_until([&] { return reader_matches(v.reader) == 1; }));
  EXPECT_FALSE(take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(v.reader, [](const auto&) {}, 0.3));
}

std::uint32_t incompatible(dds_entity_t reader, std::uint32_t& last) {
  dds_requested_incompatible_qos_status_t s{};
  dds_get_requested_incompatible_qos_status(reader, &s);
  last = s.last_policy_id;
  return s.total_count;
}

TEST(DdsPublisher, IncompatibleQosIsReportedAndNotMatched) {
  const std::string ns = unique_ns("qos");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  // A reliable-only consumer of the best-effort particle cloud must not match.
  auto rel = make_reader(kDomain, ns, Topic::kParticleCloud, {true, false, 5});
  // A transient-local consumer of the volatile tf must not match.
  auto tl = make_reader(kDomain, ns, Topic::kTf, {true, true, 100});
  // Controls: best effort on amcl_pose and on particle_cloud match (weaker request is fine).
  auto be_pose = make_reader(kDomain, ns, Topic::kAmclPose, {false, false, 1});
  auto be_cloud = make_reader(kDomain, ns, Topic::kParticleCloud, {false, false, 5});
  ASSERT_TRUE(wait_until([&] { return reader_matches(be_pose.reader) == 1 && reader_matches(be_cloud.reader) == 1; }));
  std::uint32_t last = 0;
  ASSERT_TRUE(wait_until([&] { return incompatible(rel.reader, last) >= 1; }));
  EXPECT_EQ(last, static_cast<std::uint32_t>(DDS_RELIABILITY_QOS_POLICY_ID));
  EXPECT_EQ(reader_matches(rel.reader), 0U);
  ASSERT_TRUE(wait_until([&] { return incompatible(tl.reader, last) >= 1; }));
  EXPECT_EQ(last, static_cast<std::uint32_t>(DDS_DURABILITY_QOS_POLICY_ID));
  EXPECT_EQ(reader_matches(tl.reader), 0U);
  EXPECT_EQ(incompatible(be_pose.reader, last), 0U);
}

TEST(DdsPublisher, CheckMatchesLogsReadersRefusedForIncompatibleQos) {
  const std::string ns = unique_ns("checkmatches");
  CollectingSink sink;
  auto pub = make_publisher(params_for(ns), &sink);
  ASSERT_TRUE(pub);
  auto rel_scan = make_reader(kDomain, ns, Topic::kScan, {true, false, 5});  // rviz2 display set to Reliable
  auto ok_pose = make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  ASSERT_TRUE(wait_until([&] {
    pub->check_matches();
    return pub->stats().incompatible_readers == 1 && pub->stats().matched_readers == 1;
  }));
  bool logged = false;
  for (const auto& l : sink.lines()) {
    logged |= l.find("W dds: 1 reader(s) of scan refused, incompatible QoS: reliability") == 0;
  }
  EXPECT_TRUE(logged);
  const std::size_t lines = sink.lines().size();
  pub->check_matches();  // nothing new: no new line
  EXPECT_EQ(sink.lines().size(), lines);
}

// Keeps the type information, only renames: what a test reader WITH type info would see.
dds_topic_descriptor_t renamed_with_type_info(const dds_topic_descriptor_t& g, const char* name) {
  return dds_topic_descriptor_t{g.m_size,  g.m_align, g.m_flagset, g.m_nkeys,
                                name,      g.m_keys,  g.m_nops,    g.m_ops,
                                g.m_meta,  g.type_information, g.type_mapping, g.restrict_data_representation};
}

dds_entity_t make_writer(dds_entity_t pp, const dds_topic_descriptor_t* desc, const std::string& topic,
                         const QosProfile& qos) {
  const dds_entity_t t = dds_create_topic(pp, desc, topic.c_str(), nullptr, nullptr);
  Qos q;
  fill_ros_qos(q.get(), qos, DDS_MSECS(10));
  return dds_create_writer(pp, t, q.get(), nullptr);
}

TEST(DdsPublisher, OnlyTheExactRmwTypeNameMatchesAReaderWithoutTypeInformation) {
  const std::string ns = unique_ns("typename");
  const std::string topic = "rt/" + ns + "/amcl_pose";
  const auto& gen = geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc;
  static const dds_topic_descriptor_t kNoDds = without_type_information(gen, "geometry_msgs::msg::PoseWithCovarianceStamped");
  static const dds_topic_descriptor_t kOther = without_type_information(gen, "foo::Pwcs");
  auto r = make_reader(kDomain, ns, Topic::kAmclPose, {true, false, 1});
  ASSERT_GT(r.reader, 0);
  auto wrong_pp = create_ros_participant(kDomain);
  ASSERT_TRUE(wrong_pp);
  const dds_entity_t w1 = make_writer(wrong_pp->get(), &kNoDds, topic, {true, true, 1});
  const dds_entity_t w2 = make_writer(wrong_pp->get(), &kOther, topic, {true, true, 1});
  ASSERT_GT(w1, 0);
  ASSERT_GT(w2, 0);
  // Positive control: agriloc's own publisher (same layout, right name) matches.
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) >= 1; }));
  // Discovery is over by now; give the wrong writers another moment and require no match.
  EXPECT_FALSE(wait_until([&] { return reader_matches(r.reader) > 1; }, 0.5));
  EXPECT_EQ(reader_matches(r.reader), 1U);
  EXPECT_EQ(test::writer_matches(w1), 0U);
  EXPECT_EQ(test::writer_matches(w2), 0U);
}

TEST(DdsPublisher, PitfallWithTypeInformationOnBothSidesAWrongNameMatches) {
  // Why the other tests use readers without type information: with XTypes type info on both
  // sides, Cyclone matches by assignability and ignores the type name.
  const std::string ns = unique_ns("pitfall");
  const std::string topic = "rt/" + ns + "/amcl_pose";
  const auto& gen = geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc;
  static const dds_topic_descriptor_t kWrong = renamed_with_type_info(gen, "foo::Pwcs");
  auto pp = create_ros_participant(kDomain);
  ASSERT_TRUE(pp);
  const dds_entity_t w = make_writer(pp->get(), &kWrong, topic, {true, false, 1});
  auto with_info = make_reader(kDomain, ns, Topic::kAmclPose, {true, false, 1}, &gen);
  auto without_info = make_reader(kDomain, ns, Topic::kAmclPose, {true, false, 1});
  ASSERT_GT(w, 0);
  EXPECT_TRUE(wait_until([&] { return reader_matches(with_info.reader) == 1; }));
  EXPECT_EQ(reader_matches(without_info.reader), 0U);
}

TEST(DdsPublisher, NamespacePrefixesEveryTopic) {
  auto ns = unique_ns("nsprefix");
  auto pub = make_publisher(params_for("/fleet/" + ns + "/"));
  ASSERT_TRUE(pub);
  EXPECT_EQ(pub->ros_namespace(), "fleet/" + ns);
  auto in_ns = make_reader(kDomain, "fleet/" + ns, Topic::kAmclPose, {true, true, 1});
  auto root = make_reader(kDomain, "", Topic::kAmclPose, {true, true, 1});
  auto tf = make_reader(kDomain, "fleet/" + ns, Topic::kTf, {true, false, 100});
  ASSERT_TRUE(wait_until([&] { return reader_matches(in_ns.reader) == 1 && reader_matches(tf.reader) == 1; }));
  EXPECT_EQ(discovered_writer(in_ns.reader).topic_name, "rt/fleet/" + ns + "/amcl_pose");
  EXPECT_EQ(discovered_writer(tf.reader).topic_name, "rt/fleet/" + ns + "/tf");
  // The un-namespaced topic has no writer (no test on this domain publishes without a namespace).
  EXPECT_FALSE(wait_until([&] { return reader_matches(root.reader) > 0; }, 0.3));
  pub->publish_pose(estimate(kNsPerSecond, {1.0, 2.0, 0.0}), Pose2{});
  EXPECT_TRUE(take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(in_ns.reader, [](const auto&) {}));
  auto bad = Publisher::create(params_for("robot 1"), kBounds, 10);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("ros_namespace"), std::string::npos);
}

// -------- initialpose ----------------------------------------------------------------

geometry_msgs_msg_dds__PoseWithCovarianceStamped_ rviz_pose(double x, double y, double yaw, const char* frame) {
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ m{};
  m.header.stamp = to_ros_time(42 * kNsPerSecond);
  m.header.frame_id = const_cast<char*>(frame);
  m.pose.pose = to_ros_pose({x, y, yaw});
  m.pose.covariance[0] = 0.25;  // what rviz2's 2D Pose Estimate sends
  m.pose.covariance[7] = 0.25;
  m.pose.covariance[35] = 0.06853891945200942;
  return m;
}

TEST(DdsPublisher, InitialPoseAcceptsRvizPosesAndRejectsEachBadClass) {
  const std::string ns = unique_ns("initialpose");
  CollectingSink sink;
  DdsParams p = params_for(ns);
  p.initial_pose_min_interval_s = 5.0;  // long enough that the test's second good pose is a flood
  auto pub = make_publisher(p, &sink);
  ASSERT_TRUE(pub);
  // A writer like rviz2's InitialPoseTool: reliable, volatile, depth 5, no type information.
  auto pp = create_ros_participant(kDomain);
  ASSERT_TRUE(pp);
  const dds_entity_t w = make_writer(pp->get(), &ros_descriptor(Topic::kInitialPose), "rt/" + ns + "/initialpose",
                                     {true, false, 5});
  ASSERT_TRUE(wait_until([&] { return test::writer_matches(w) == 1; }));

  InitialPoseRequest req;
  EXPECT_FALSE(pub->poll_initial_pose(req));  // nothing yet

  auto good = rviz_pose(12.0, 7.0, 1.0, "map");
  ASSERT_EQ(dds_write(w, &good), DDS_RETCODE_OK);
  ASSERT_TRUE(wait_until([&] { return pub->poll_initial_pose(req); }));
  EXPECT_NEAR(req.map_T_base.x, 12.0, kEps);
  EXPECT_NEAR(req.map_T_base.y, 7.0, kEps);
  EXPECT_NEAR(req.map_T_base.yaw, 1.0, kEps);
  EXPECT_NEAR(req.cov[0], 0.25, kEps);
  EXPECT_NEAR(req.cov[4], 0.25, kEps);
  EXPECT_NEAR(req.cov[8], 0.06853891945200942, kEps);
  EXPECT_EQ(req.stamp_ns, 42 * kNsPerSecond);

  std::vector<geometry_msgs_msg_dds__PoseWithCovarianceStamped_> bad;
  bad.push_back(rviz_pose(std::nan(""), 7.0, 1.0, "map"));                       // not finite
  bad.push_back(rviz_pose(12.0, 7.0, 1.0, "odom"));                              // wrong frame
  bad.push_back(rviz_pose(12.0, 7.0, 1.0, "map"));
  bad.back().pose.pose.orientation = {0.0, 0.0, 0.0, 0.0};                       // bad orientation
  bad.push_back(rviz_pose(300.0, 7.0, 1.0, "map"));                              // off map
  bad.push_back(rviz_pose(12.0, 7.0, 1.0, "map"));
  bad.back().pose.covariance[7] = -1.0;                                          // bad covariance
  bad.push_back(rviz_pose(12.0, 7.0, 1.0, "map"));
  bad.back().pose.covariance[0] = std::numeric_limits<double>::infinity();       // not finite
  bad.push_back(rviz_pose(12.5, 7.0, 1.0, "map"));                               // flood (5 s interval)
  for (std::size_t i = 0; i < bad.size(); ++i) {
    ASSERT_EQ(dds_write(w, &bad[i]), DDS_RETCODE_OK);
    ASSERT_TRUE(wait_until([&] {
      EXPECT_FALSE(pub->poll_initial_pose(req));
      return pub->stats().initial_pose.rejected() == i + 1;
    })) << "message " << i;
  }
  const InitialPoseStats s = pub->stats().initial_pose;
  EXPECT_EQ(s.accepted(), 1U);
  EXPECT_EQ(s.count(InitialPoseVerdict::kNotFinite), 2U);
  EXPECT_EQ(s.count(InitialPoseVerdict::kWrongFrame), 1U);
  EXPECT_EQ(s.count(InitialPoseVerdict::kBadOrientation), 1U);
  EXPECT_EQ(s.count(InitialPoseVerdict::kOffMap), 1U);
  EXPECT_EQ(s.count(InitialPoseVerdict::kBadCovariance), 1U);
  EXPECT_EQ(s.count(InitialPoseVerdict::kFlood), 1U);
  EXPECT_NEAR(req.map_T_base.x, 12.0, kEps);  // untouched by rejected messages
  // One log line per verdict, naming the reason.
  const auto lines = sink.lines();
  int warnings = 0;
  for (const auto& l : lines) warnings += l.rfind("W initialpose rejected (", 0) == 0 ? 1 : 0;
  EXPECT_EQ(warnings, static_cast<int>(bad.size()));
  bool saw_frame = false;
  for (const auto& l : lines) saw_frame |= l.find("(wrong_frame): frame='odom' (expected 'map')") != std::string::npos;
  EXPECT_TRUE(saw_frame);
}

TEST(DdsPublisher, InitialPoseBurstIsRateLimited) {
  const std::string ns = unique_ns("burst");
  DdsParams p = params_for(ns);
  p.initial_pose_min_interval_s = 5.0;
  auto pub = make_publisher(p);
  ASSERT_TRUE(pub);
  auto pp = create_ros_participant(kDomain);
  ASSERT_TRUE(pp);
  const dds_entity_t w = make_writer(pp->get(), &ros_descriptor(Topic::kInitialPose), "rt/" + ns + "/initialpose",
                                     {true, false, 5});
  ASSERT_TRUE(wait_until([&] { return test::writer_matches(w) == 1; }));
  for (int i = 0; i < 6; ++i) {
    auto m = rviz_pose(10.0 + i, 7.0, 0.0, "map");
    ASSERT_EQ(dds_write(w, &m), DDS_RETCODE_OK);
  }
  int accepted = 0;
  InitialPoseRequest req;
  ASSERT_TRUE(wait_until([&] {
    accepted += pub->poll_initial_pose(req) ? 1 : 0;
    const auto s = pub->stats().initial_pose;
    return s.accepted() + s.rejected() == 6;
  }));
  EXPECT_EQ(accepted, 1);
  EXPECT_NEAR(req.map_T_base.x, 10.0, kEps);  // the first of the burst
  EXPECT_EQ(pub->stats().initial_pose.count(InitialPoseVerdict::kFlood), 5U);
}

// -------- wire bytes -------------------------------------------------------------------

/// Hand-written XCDR1 little-endian encoder: alignment relative to the byte after the
/// 4-byte encapsulation header, 8-byte primitives aligned to 8.
struct Cdr {
  std::vector<unsigned char> bytes{0x00, 0x01, 0x00, 0x00};  // CDR_LE, options 0
  void align(std::size_t n) {
    while ((bytes.size() - 4) % n != 0) bytes.push_back(0);
  }
  template <class T>
  void put(T v) {
    align(sizeof(T));
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // this machine is little-endian (x86-64)
    bytes.insert(bytes.end(), b, b + sizeof(T));
  }
  void str(const char* s) {
    put<std::uint32_t>(static_cast<std::uint32_t>(std::strlen(s) + 1));
    bytes.insert(bytes.end(), s, s + std::strlen(s) + 1);
  }
};

TEST(DdsPublisher, AmclPoseBytesAreHandComputedXcdr1) {
  const std::string ns = unique_ns("cdr");
  DdsParams p = params_for(ns);
  p.global_frame_id = "world";  // 6 bytes with NUL: the string ends unaligned, 6 pad bytes follow
  auto pub = make_publisher(p);
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  const PoseEstimate e = estimate(7 * kNsPerSecond + 5, {1.5, -2.0, 0.0});
  pub->publish_pose(e, Pose2{});

  Cdr c;
  c.put<std::int32_t>(7);
  c.put<std::uint32_t>(5);
  c.str("world");
  for (double v : {1.5, -2.0, 0.0}) c.put(v);       // position
  for (double v : {0.0, 0.0, 0.0, 1.0}) c.put(v);   // orientation (yaw 0)
  double cov[36];
  cov3_to_ros(e.cov, cov);
  for (double v : cov) c.put(v);
  ASSERT_EQ(c.bytes.size(), 4U + 24U + 56U + 288U);  // = 372, as the spec's tshark capture

  std::vector<unsigned char> got;
  ASSERT_TRUE(wait_until([&] {
    struct ddsi_serdata* sd = nullptr;
    dds_sample_info_t info{};
    if (dds_takecdr(r.reader, &sd, 1, &info, DDS_ANY_STATE) != 1) return false;
    got.resize(ddsi_serdata_size(sd));
    ddsi_serdata_to_ser(sd, 0, got.size(), got.data());
    ddsi_serdata_unref(sd);
    return true;
  }));
  EXPECT_EQ(got, c.bytes);
}

std::vector<unsigned char> take_bytes(dds_entity_t reader) {
  std::vector<unsigned char> got;
  wait_until([&] {
    struct ddsi_serdata* sd = nullptr;
    dds_sample_info_t info{};
    if (dds_takecdr(reader, &sd, 1, &info, DDS_ANY_STATE) != 1) return false;
    got.resize(ddsi_serdata_size(sd));
    ddsi_serdata_to_ser(sd, 0, got.size(), got.data());
    ddsi_serdata_unref(sd);
    return true;
  });
  return got;
}

TEST(DdsPublisher, TfAndScanBytesAreHandComputedXcdr1) {
  const std::string ns = unique_ns("cdrseq");
  DdsParams p = params_for(ns);
  p.transform_tolerance_s = 0.0;
  auto pub = make_publisher(p);
  ASSERT_TRUE(pub);
  auto tf = make_reader(kDomain, ns, Topic::kTf, {true, false, 100});
  auto scan_r = make_reader(kDomain, ns, Topic::kScan, {false, false, 5});
  ASSERT_TRUE(wait_until([&] { return reader_matches(tf.reader) == 1 && reader_matches(scan_r.reader) == 1; }));

  pub->publish_pose(estimate(3 * kNsPerSecond, {2.0, 1.0, 0.0}), Pose2{});
  Cdr t;
  t.put<std::uint32_t>(1);  // sequence<TransformStamped> length
  t.put<std::int32_t>(3);   // header.stamp
  t.put<std::uint32_t>(0);
  t.str("map");
  t.str("odom");            // ends at 25 -> 7 pad bytes before the doubles
  for (double v : {2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0}) t.put(v);
  EXPECT_EQ(take_bytes(tf.reader), t.bytes);

  LaserScan s;
  s.stamp_ns = kNsPerSecond + 1;
  s.count = 3;
  s.angle_min_rad = -1.0;
  s.angle_increment_rad = 1.0;
  s.time_increment_s = 0.0;
  s.scan_time_s = 0.025;
  s.range_min_m = 0.1;
  s.range_max_m = 30.0;
  s.ranges_m[0] = 1.0F;
  s.ranges_m[1] = std::numeric_limits<float>::infinity();
  s.ranges_m[2] = 2.5F;
  s.has_intensities = true;
  s.intensities[0] = 100.0F;
  s.intensities[1] = 0.0F;
  s.intensities[2] = 7.0F;
  pub->publish_scan(s);
  Cdr c;
  c.put<std::int32_t>(1);
  c.put<std::uint32_t>(1);
  c.str("laser");  // 6 bytes, ends at 18 -> 2 pad bytes before the floats
  for (float v : {-1.0F, 1.0F, 1.0F, 0.0F, 0.025F, 0.1F, 30.0F}) c.put(v);
  c.put<std::uint32_t>(3);
  for (float v : {1.0F, std::numeric_limits<float>::infinity(), 2.5F}) c.put(v);
  c.put<std::uint32_t>(3);
  for (float v : {100.0F, 0.0F, 7.0F}) c.put(v);
  EXPECT_EQ(take_bytes(scan_r.reader), c.bytes);
}

// -------- other topics -----------------------------------------------------------------

TEST(DdsPublisher, ParticleCloudIsRateLimitedBestEffortAndBounded) {
  const std::string ns = unique_ns("cloud");
  DdsParams p = params_for(ns);
  p.particle_cloud_rate_hz = 2.0;
  auto pub = make_publisher(p, nullptr, 4);
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kParticleCloud, {false, false, 20});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  EXPECT_EQ(discovered_writer(r.reader).type_name, "nav2_msgs::msg::dds_::ParticleCloud_");
  EXPECT_EQ(discovered_writer(r.reader).reliability, DDS_RELIABILITY_BEST_EFFORT);
  const std::vector<WeightedPose> cloud = {{{1.0, 2.0, 0.5}, 0.5}, {{3.0, 4.0, -0.5}, 0.5}};
  int written = 0;
  for (int k = 0; k <= 10; ++k) written += pub->publish_particle_cloud(k * 100'000'000LL, cloud) ? 1 : 0;
  EXPECT_EQ(written, 3);  // t = 0, 0.5, 1.0 s at 2 Hz
  ASSERT_TRUE(take_one<nav2_msgs_msg_dds__ParticleCloud_>(r.reader, [&](const auto& m) {
    EXPECT_STREQ(m.header.frame_id, "map");
    ASSERT_EQ(m.particles._length, 2U);
    EXPECT_NEAR(m.particles._buffer[1].pose.position.x, 3.0, kEps);
    EXPECT_NEAR(m.particles._buffer[1].weight, 0.5, kEps);
  }));
  const std::vector<WeightedPose> big(10, WeightedPose{{0.0, 0.0, 0.0}, 0.1});
  EXPECT_TRUE(pub->publish_particle_cloud(5 * kNsPerSecond, big));
  EXPECT_EQ(pub->stats().particles_truncated, 1U);
}

TEST(DdsPublisher, ScanAndOptionalOdometry) {
  const std::string ns = unique_ns("scanodom");
  DdsParams p = params_for(ns);
  p.publish_odom = true;
  auto pub = make_publisher(p);
  ASSERT_TRUE(pub);
  auto scan_r = make_reader(kDomain, ns, Topic::kScan, {false, false, 5});
  auto odom_r = make_reader(kDomain, ns, Topic::kOdom, {true, false, 10});
  auto tf_r = make_reader(kDomain, ns, Topic::kTf, {true, false, 100});
  ASSERT_TRUE(wait_until([&] {
    return reader_matches(scan_r.reader) == 1 && reader_matches(odom_r.reader) == 1 && reader_matches(tf_r.reader) == 1;
  }));
  EXPECT_EQ(discovered_writer(scan_r.reader).type_name, "sensor_msgs::msg::dds_::LaserScan_");
  EXPECT_EQ(discovered_writer(scan_r.reader).reliability, DDS_RELIABILITY_BEST_EFFORT);
  EXPECT_EQ(discovered_writer(odom_r.reader).type_name, "nav_msgs::msg::dds_::Odometry_");

  LaserScan s;
  s.stamp_ns = 3 * kNsPerSecond;
  s.count = 1081;
  s.angle_min_rad = -2.356194490192345;
  s.angle_increment_rad = 0.004363323129985824;
  s.range_min_m = 0.023;
  s.range_max_m = 30.0;
  for (int i = 0; i < s.count; ++i) s.ranges_m[static_cast<std::size_t>(i)] = 0.01F * static_cast<float>(i);
  s.ranges_m[7] = std::numeric_limits<float>::infinity();
  pub->publish_scan(s);
  ASSERT_TRUE(take_one<sensor_msgs_msg_dds__LaserScan_>(scan_r.reader, [&](const auto& m) {
    EXPECT_STREQ(m.header.frame_id, "laser");
    ASSERT_EQ(m.ranges._length, 1081U);
    EXPECT_EQ(m.intensities._length, 0U);
    EXPECT_FLOAT_EQ(m.ranges._buffer[100], 1.0F);
    EXPECT_TRUE(std::isinf(m.ranges._buffer[7]));
    EXPECT_NEAR(m.angle_max, 2.356194490192345, 1e-5);
    EXPECT_FLOAT_EQ(m.range_max, 30.0F);
  }));

  OdometrySample o;
  o.stamp_ns = 4 * kNsPerSecond;
  o.odom_T_base = {1.0, 2.0, 0.3};
  o.vx_mps = 0.8;
  o.wz_radps = -0.1;
  o.pose_cov = {0.01, 0, 0, 0, 0.02, 0, 0, 0, 0.003};
  pub->publish_odometry(o);
  ASSERT_TRUE(take_one<nav_msgs_msg_dds__Odometry_>(odom_r.reader, [&](const auto& m) {
    EXPECT_STREQ(m.header.frame_id, "odom");
    EXPECT_STREQ(m.child_frame_id, "base_link");
    EXPECT_NEAR(m.pose.pose.position.y, 2.0, kEps);
    EXPECT_NEAR(m.twist.twist.linear.x, 0.8, kEps);
    EXPECT_NEAR(m.twist.twist.angular.z, -0.1, kEps);
    EXPECT_NEAR(m.pose.covariance[35], 0.003, kEps);
  }));
  ASSERT_TRUE(take_one<tf2_msgs_msg_dds__TFMessage_>(tf_r.reader, [&](const auto& m) {
    ASSERT_EQ(m.transforms._length, 1U);
    EXPECT_STREQ(m.transforms._buffer[0].header.frame_id, "odom");
    EXPECT_STREQ(m.transforms._buffer[0].child_frame_id, "base_link");
    EXPECT_EQ(m.transforms._buffer[0].header.stamp.sec, 4);  // odometry is not post-dated
  }));
}

TEST(DdsPublisher, OdometryIsOffByDefault) {
  const std::string ns = unique_ns("noodom");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  auto odom_r = make_reader(kDomain, ns, Topic::kOdom, {false, false, 10});
  auto pose_r = make_reader(kDomain, ns, Topic::kAmclPose, {false, false, 1});
  ASSERT_TRUE(wait_until([&] { return reader_matches(pose_r.reader) == 1; }));
  EXPECT_EQ(reader_matches(odom_r.reader), 0U);
  OdometrySample o;
  pub->publish_odometry(o);
  EXPECT_EQ(pub->stats().odom_written, 0U);
}

TEST(DdsPublisher, DiagnosticsCarryValuesAndInitialPoseCounters) {
  const std::string ns = unique_ns("diag");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kDiagnostics, {true, false, 10});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  const Discovered d = discovered_writer(r.reader);
  EXPECT_EQ(d.topic_name, "rt/" + ns + "/agriloc/diagnostics");
  EXPECT_EQ(d.type_name, "agriloc_msgs::msg::dds_::LocalizationDiagnostics_");
  EXPECT_EQ(d.user_data, "");  // no ROS package, no type hash
  LocalizationDiagnostics diag;
  diag.stamp_ns = 9 * kNsPerSecond;
  diag.state = LocalizationState::kAmbiguous;
  diag.scan_rate_hz = 39.5F;
  diag.deadline_misses = 3;
  diag.ndt_score = 0.75F;
  diag.std_along_m = 0.4F;
  diag.std_across_m = 0.05F;
  diag.initial_pose_accepted = 99;  // overwritten by the Publisher's own counters
  pub->publish_diagnostics(diag);
  ASSERT_TRUE(take_one<agriloc_msgs_msg_dds__LocalizationDiagnostics_>(r.reader, [&](const auto& m) {
    EXPECT_EQ(m.state, 3U);
    EXPECT_FLOAT_EQ(m.scan_rate_hz, 39.5F);
    EXPECT_EQ(m.deadline_misses, 3U);
    EXPECT_FLOAT_EQ(m.ndt_score, 0.75F);
    EXPECT_FLOAT_EQ(m.std_along_m, 0.4F);
    EXPECT_EQ(m.initial_pose_accepted, 0U);
    EXPECT_EQ(m.header.stamp.sec, 9);
  }));
}

TEST(DdsPublisher, DiagnosticsCarryTheSearchCandidates) {
  const std::string ns = unique_ns("diag_cand");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kDiagnostics, {true, false, 10});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  const std::array<Pose2, 3> poses{{{12.5, -3.25, 1.5}, {40.0, 7.75, -2.0}, {-8.0, 0.5, 3.0}}};
  const std::array<double, 3> weights{0.6, 0.3, 0.1};
  LocalizationDiagnostics diag;
  diag.stamp_ns = 11 * kNsPerSecond;
  diag.state = LocalizationState::kAmbiguous;
  diag.std_x_m = 2.0F;
  set_candidates(diag, poses, weights, true, 3.5);
  pub->publish_diagnostics(diag);
  ASSERT_TRUE(take_one<agriloc_msgs_msg_dds__LocalizationDiagnostics_>(r.reader, [&](const auto& m) {
    EXPECT_EQ(m.state, 3U);
    EXPECT_EQ(m.header.stamp.sec, 11);
    EXPECT_FLOAT_EQ(m.std_x_m, 2.0F);  // the old fields still decode in place
    ASSERT_EQ(m.candidate_count, 3U);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_FLOAT_EQ(m.candidate_x_m[i], static_cast<float>(poses[i].x)) << i;
      EXPECT_FLOAT_EQ(m.candidate_y_m[i], static_cast<float>(poses[i].y)) << i;
      EXPECT_FLOAT_EQ(m.candidate_yaw_rad[i], static_cast<float>(poses[i].yaw)) << i;
      EXPECT_FLOAT_EQ(m.candidate_weight[i], static_cast<float>(weights[i])) << i;
    }
    for (std::size_t i = 3; i < 8; ++i) EXPECT_EQ(m.candidate_x_m[i], 0.0F) << i;
    EXPECT_TRUE(m.search_active);
    EXPECT_FLOAT_EQ(m.search_lead_nats, 3.5F);
  }));

  // Tracking again: the reused struct is cleared; a hand-set count beyond the arrays is clamped.
  set_candidates(diag, {}, {}, false, 0.0);
  diag.state = LocalizationState::kTracking;
  pub->publish_diagnostics(diag);
  ASSERT_TRUE(take_one<agriloc_msgs_msg_dds__LocalizationDiagnostics_>(r.reader, [&](const auto& m) {
    EXPECT_EQ(m.candidate_count, 0U);
    EXPECT_EQ(m.candidate_x_m[0], 0.0F);
    EXPECT_EQ(m.candidate_weight[0], 0.0F);
    EXPECT_FALSE(m.search_active);
    EXPECT_EQ(m.search_lead_nats, 0.0F);
  }));
  diag.candidate_count = 200;
  pub->publish_diagnostics(diag);
  ASSERT_TRUE(take_one<agriloc_msgs_msg_dds__LocalizationDiagnostics_>(
      r.reader, [&](const auto& m) { EXPECT_EQ(m.candidate_count, 8U); }));
}

TEST(DdsPublisher, NonFiniteInputsAreNotWritten) {
  const std::string ns = unique_ns("nonfinite");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  pub->publish_pose(estimate(0, {std::nan(""), 0.0, 0.0}), Pose2{});
  LaserScan s;
  s.count = kMaxBeams + 1;
  pub->publish_scan(s);
  EXPECT_EQ(pub->stats().amcl_pose_written, 0U);
  EXPECT_EQ(pub->stats().tf_written, 0U);
  EXPECT_EQ(pub->stats().invalid_inputs, 2U);
}

TEST(DdsPublisher, NothingIsPublishedBeforeTheFilterIsInitialised) {
  const std::string ns = unique_ns("uninit");
  auto pub = make_publisher(params_for(ns));
  ASSERT_TRUE(pub);
  auto r = make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  ASSERT_TRUE(wait_until([&] { return reader_matches(r.reader) == 1; }));
  PoseEstimate e = estimate(kNsPerSecond, {1.0, 1.0, 0.0});
  e.state = LocalizationState::kUninitialized;
  pub->publish_pose(e, Pose2{});
  EXPECT_EQ(pub->stats().skipped_uninitialized, 1U);
  EXPECT_EQ(pub->stats().amcl_pose_written + pub->stats().tf_written, 0U);
  EXPECT_FALSE(take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(r.reader, [](const auto&) {}, 0.2));
  e.state = LocalizationState::kGlobal;  // global localisation running: published, as nav2_amcl does
  pub->publish_pose(e, Pose2{});
  EXPECT_TRUE(take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(r.reader, [](const auto&) {}));
}

TEST(DdsPublisher, CreateRejectsBadParameters) {
  DdsParams p = params_for("x");
  p.global_frame_id = "";
  auto a = Publisher::create(p, kBounds, 10);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().find("global_frame_id"), std::string::npos);
  auto b = Publisher::create(params_for("x"), MapBounds{}, 10);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().find("map bounds"), std::string::npos);
  DdsParams q = params_for("x");
  q.domain_id = 300;
  auto c = Publisher::create(q, kBounds, 10);
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("domain_id"), std::string::npos);
}

}  // namespace
}  // namespace agriloc::dds
