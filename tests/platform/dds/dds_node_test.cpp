// agriloc as a ROS 2 node, end to end over Cyclone against endpoints built the way
// rmw_cyclonedds builds them (no type information, rmw's QoS): the lifecycle and nav2_amcl
// services (request header echoed), lifecycle gating of the published topics,
// ros_discovery_info and rt/diagnostics. Domain 41, a unique namespace per test; the
// absolute topics (rt/diagnostics, ros_discovery_info) are told apart by the node name.

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <thread>
#include <cstring>
#include <string>
#include <vector>

#include "agriloc/dds/publisher.hpp"
#include "agriloc/dds/ros_node.hpp"
#include "agriloc/dds/wire.hpp"
#include "dds_test_util.hpp"

namespace agriloc::dds {
namespace {

using test::reader_matches;
using test::unique_ns;
using test::wait_until;
using test::writer_matches;

constexpr std::int64_t kDomain = 41;
const MapBounds kBounds{-10.0, -5.0, 30.0, 25.0};

/// A service client as rmw_cyclonedds makes one: request writer + reply reader.
template <class Rq, class Rr>
struct Client {
  Entity pp;
  dds_topic_descriptor_t rq_desc;
  dds_topic_descriptor_t rr_desc;
  dds_entity_t writer{0};
  dds_entity_t reader{0};
  std::uint64_t guid{0x0123456789abcdefULL};
  std::int64_t seq{0};

  Client(const std::string& service, const dds_topic_descriptor_t& rq, const dds_topic_descriptor_t& rr)
      : rq_desc(without_type_information(rq)), rr_desc(without_type_information(rr)) {
    pp = std::move(*create_ros_participant(kDomain));
    const std::string rq_name = "rq/" + service + "Request";
    const std::string rr_name = "rr/" + service + "Reply";
    const dds_entity_t t_rq = dds_create_topic(pp.get(), &rq_desc, rq_name.c_str(), nullptr, nullptr);
    const dds_entity_t t_rr = dds_create_topic(pp.get(), &rr_desc, rr_name.c_str(), nullptr, nullptr);
    Qos q;
    fill_ros_qos(q.get(), QosProfile{true, false, 10}, DDS_INFINITY);
    writer = dds_create_writer(pp.get(), t_rq, q.get(), nullptr);
    reader = dds_create_reader(pp.get(), t_rr, q.get(), nullptr);
  }
  bool matched() { return writer_matches(writer) > 0 && reader_matches(reader) > 0; }
  /// Send `rq` (header filled here) and wait for the reply with the same header.
  bool call(Rq rq, Rr& out) {
    rq.request_guid = guid;
    rq.request_seq = ++seq;
    if (dds_write(writer, &rq) != DDS_RETCODE_OK) return false;
    bool got = false;
    wait_until([&] {
      void* s[1] = {nullptr};
      dds_sample_info_t info{};
      const dds_return_t n = dds_take(reader, s, &info, 1, 1);
      if (n <= 0) return false;
      const auto* r = static_cast<const Rr*>(s[0]);
      if (info.valid_data && r->request_guid == guid && r->request_seq == seq) {
        out = *r;  // strings are not kept past the loan (tests read only scalars)
        got = true;
      }
      dds_return_loan(reader, s, n);
      return got;
    });
    return got;
  }
};

using ChangeState = Client<lifecycle_msgs_srv_dds__ChangeState_Request_, lifecycle_msgs_srv_dds__ChangeState_Response_>;
using GetState = Client<lifecycle_msgs_srv_dds__GetState_Request_, lifecycle_msgs_srv_dds__GetState_Response_>;
using EmptySrv = Client<std_srvs_srv_dds__Empty_Request_, std_srvs_srv_dds__Empty_Response_>;
using SetPose = Client<nav2_msgs_srv_dds__SetInitialPose_Request_, nav2_msgs_srv_dds__SetInitialPose_Response_>;

DdsParams params_for(const std::string& ns, LifecycleMode lifecycle) {
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  p.lifecycle = lifecycle;
  p.initial_pose_min_interval_s = 0.0;
  return p;
}

std::uint8_t get_state(GetState& c) {
  lifecycle_msgs_srv_dds__GetState_Response_ r{};
  EXPECT_TRUE(c.call({}, r));
  return r.current_state.id;
}

bool change(ChangeState& c, std::uint8_t id, const char* label = "") {
  lifecycle_msgs_srv_dds__ChangeState_Request_ rq{};
  rq.transition.id = id;
  rq.transition.label = const_cast<char*>(label);
  lifecycle_msgs_srv_dds__ChangeState_Response_ r{};
  EXPECT_TRUE(c.call(rq, r));
  return r.success;
}

/// Poll the publisher's services (the daemon's publish thread does this) while `pred` waits.
template <class Pred>
bool serve_until(Publisher& pub, std::vector<Command>& commands, Pred&& pred) {
  return wait_until([&] {
    std::array<Command, kMaxCommandsPerPoll> out{};
    const std::size_t n = pub.poll_services(out);
    for (std::size_t i = 0; i < n; ++i) commands.push_back(out[i]);
    return pred();
  });
}

TEST(DdsNode, PureLifecycleFollowsTheManagedNodeStateMachine) {
  Lifecycle l(LifecycleState::kUnconfigured);
  EXPECT_FALSE(l.apply(3, ""));  // activate before configure
  EXPECT_EQ(l.state(), LifecycleState::kUnconfigured);
  EXPECT_TRUE(l.apply(1, ""));
  EXPECT_EQ(l.state(), LifecycleState::kInactive);
  EXPECT_TRUE(l.apply(0, "activate"));
  EXPECT_TRUE(l.active());
  EXPECT_FALSE(l.apply(1, ""));  // configure while active
  EXPECT_TRUE(l.apply(4, ""));
  EXPECT_TRUE(l.apply(2, ""));
  EXPECT_EQ(l.state(), LifecycleState::kUnconfigured);
  EXPECT_FALSE(l.apply(0, "dance"));
  EXPECT_FALSE(l.apply(6, ""));  // inactive_shutdown from unconfigured
  EXPECT_TRUE(l.apply(0, "shutdown"));
  EXPECT_EQ(l.state(), LifecycleState::kFinalized);
  EXPECT_FALSE(l.apply(1, ""));
}

TEST(DdsNode, LifecycleServicesGateThePublishedTopics) {
  const std::string ns = unique_ns("lifecycle");
  auto made = Publisher::create(params_for(ns, LifecycleMode::kManaged), kBounds, 10);
  ASSERT_TRUE(made) << made.error();
  Publisher& pub = **made;
  ChangeState cs(ns + "/amcl/change_state", lifecycle_msgs_srv_dds__ChangeState_Request__desc,
                 lifecycle_msgs_srv_dds__ChangeState_Response__desc);
  GetState gs(ns + "/amcl/get_state", lifecycle_msgs_srv_dds__GetState_Request__desc,
              lifecycle_msgs_srv_dds__GetState_Response__desc);
  auto pose_reader = test::make_reader(kDomain, ns, Topic::kAmclPose, {true, true, 1});
  std::vector<Command> commands;
  ASSERT_TRUE(serve_until(pub, commands, [&] { return cs.matched() && gs.matched(); }));
  ASSERT_TRUE(wait_until([&] { return reader_matches(pose_reader.reader) > 0; }));

  // The service call runs while the test thread also serves: one helper thread calls.
  std::uint8_t state = 0;
  auto with_server = [&](auto&& call) {
    std::atomic<bool> done{false};
    std::thread t([&] {
      call();
      done = true;
    });
    serve_until(pub, commands, [&] { return done.load(); });
    t.join();
  };
  with_server([&] { state = get_state(gs); });
  EXPECT_EQ(state, 1) << "managed: starts unconfigured";

  PoseEstimate e;
  e.stamp_ns = 5'000'000'000;
  e.map_T_base = {1.0, 2.0, 0.3};
  e.cov = {0.04, 0, 0, 0, 0.04, 0, 0, 0, 0.01};
  e.state = LocalizationState::kTracking;
  pub.publish_pose(e, Pose2{});
  EXPECT_EQ(pub.stats().amcl_pose_written, 0u);
  EXPECT_EQ(pub.stats().skipped_inactive, 1u);

  bool ok = false;
  with_server([&] { ok = change(cs, 3); });
  EXPECT_FALSE(ok) << "activate before configure is refused";
  with_server([&] { ok = change(cs, 1); });
  EXPECT_TRUE(ok);
  with_server([&] { state = get_state(gs); });
  EXPECT_EQ(state, 2);
  with_server([&] { ok = change(cs, 0, "activate"); });
  EXPECT_TRUE(ok);
  with_server([&] { state = get_state(gs); });
  EXPECT_EQ(state, 3);
  EXPECT_EQ(pub.lifecycle_state(), LifecycleState::kActive);

  // Active: the bond heartbeat nav2's lifecycle manager waits for, at most one per period.
  Entity bond_pp = std::move(*create_ros_participant(kDomain));
  const dds_topic_descriptor_t bond_desc = without_type_information(bond_msg_dds__Status__desc);
  const dds_entity_t bond_t =
      dds_create_topic(bond_pp.get(), &bond_desc, dds_topic_name(ns, "bond").c_str(), nullptr, nullptr);
  Qos bq;
  fill_ros_qos(bq.get(), QosProfile{true, false, 100}, DDS_INFINITY);
  const dds_entity_t bond_r = dds_create_reader(bond_pp.get(), bond_t, bq.get(), nullptr);
  ASSERT_TRUE(wait_until([&] { return reader_matches(bond_r) > 0; }));
  pub.tick(1'000'000'000);
  pub.tick(1'050'000'000);  // within the 0.1 s period: nothing
  EXPECT_EQ(pub.stats().bond_written, 1u);
  pub.tick(1'100'000'000);
  EXPECT_EQ(pub.stats().bond_written, 2u);
  std::string bond_id;
  bool bond_active = false;
  float period = 0.0F, timeout = 0.0F;
  ASSERT_TRUE(test::take_one<bond_msg_dds__Status_>(bond_r, [&](const auto& m) {
    bond_id = m.id;
    bond_active = m.active;
    period = m.heartbeat_period;
    timeout = m.heartbeat_timeout;
  }));
  EXPECT_EQ(bond_id, "amcl");
  EXPECT_TRUE(bond_active);
  EXPECT_FLOAT_EQ(period, 0.1F);
  EXPECT_FLOAT_EQ(timeout, 4.0F);

  pub.publish_pose(e, Pose2{});
  EXPECT_EQ(pub.stats().amcl_pose_written, 1u);
  double x = 0.0;
  ASSERT_TRUE(test::take_one<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(
      pose_reader.reader, [&](const auto& m) { x = m.pose.pose.position.x; }));
  EXPECT_DOUBLE_EQ(x, 1.0);

  with_server([&] { ok = change(cs, 4); });
  EXPECT_TRUE(ok);
  pub.publish_pose(e, Pose2{});
  EXPECT_EQ(pub.stats().amcl_pose_written, 1u) << "deactivated: nothing more is written";
  pub.tick(2'000'000'000);
  EXPECT_EQ(pub.stats().bond_written, 2u) << "no heartbeat while inactive";
  EXPECT_EQ(pub.stats().service_rejected, 1u);
  EXPECT_TRUE(commands.empty()) << "lifecycle calls are answered inside the Publisher";
}

TEST(DdsNode, Nav2ServicesBecomeCommandsAndRepliesEchoTheHeader) {
  const std::string ns = unique_ns("nav2srv");
  auto made = Publisher::create(params_for(ns, LifecycleMode::kAutostart), kBounds, 10);
  ASSERT_TRUE(made) << made.error();
  Publisher& pub = **made;
  EmptySrv global(ns + "/reinitialize_global_localization", std_srvs_srv_dds__Empty_Request__desc,
                  std_srvs_srv_dds__Empty_Response__desc);
  EmptySrv nomotion(ns + "/request_nomotion_update", std_srvs_srv_dds__Empty_Request__desc,
                    std_srvs_srv_dds__Empty_Response__desc);
  SetPose setpose(ns + "/set_initial_pose", nav2_msgs_srv_dds__SetInitialPose_Request__desc,
                  nav2_msgs_srv_dds__SetInitialPose_Response__desc);
  setpose.guid = 0xfeedface00000001ULL;
  std::vector<Command> commands;
  ASSERT_TRUE(serve_until(pub, commands, [&] { return global.matched() && nomotion.matched() && setpose.matched(); }));

  auto with_server = [&](auto&& call) {
    std::atomic<bool> done{false};
    std::thread t([&] {
      call();
      done = true;
    });
    serve_until(pub, commands, [&] { return done.load(); });
    t.join();
  };
  bool replied = false;
  with_server([&] {
    std_srvs_srv_dds__Empty_Response_ r{};
    replied = global.call({}, r);
  });
  EXPECT_TRUE(replied);
  with_server([&] {
    std_srvs_srv_dds__Empty_Response_ r{};
    replied = nomotion.call({}, r) && nomotion.call({}, r);  // second call: seq 2 is echoed too
  });
  EXPECT_TRUE(replied);
  static char kMap[] = "map";
  nav2_msgs_srv_dds__SetInitialPose_Request_ rq{};
  rq.pose.header.frame_id = kMap;
  rq.pose.pose.pose.position = {3.0, 4.0, 0.0};
  rq.pose.pose.pose.orientation = yaw_to_quaternion(0.5);
  rq.pose.pose.covariance[0] = 0.25;
  rq.pose.pose.covariance[7] = 0.25;
  rq.pose.pose.covariance[35] = 0.07;
  with_server([&] {
    nav2_msgs_srv_dds__SetInitialPose_Response_ r{};
    replied = setpose.call(rq, r);
  });
  EXPECT_TRUE(replied);
  // Off the map: answered (the response has no fields) but no command.
  rq.pose.pose.pose.position.x = 500.0;
  with_server([&] {
    nav2_msgs_srv_dds__SetInitialPose_Response_ r{};
    replied = setpose.call(rq, r);
  });
  EXPECT_TRUE(replied);

  ASSERT_EQ(commands.size(), 4u);
  EXPECT_EQ(commands[0].kind, CommandKind::kGlobalLocalization);
  EXPECT_EQ(commands[1].kind, CommandKind::kNoMotionUpdate);
  EXPECT_EQ(commands[2].kind, CommandKind::kNoMotionUpdate);
  EXPECT_EQ(commands[3].kind, CommandKind::kSetPose);
  EXPECT_NEAR(commands[3].pose.map_T_base.x, 3.0, 1e-12);
  EXPECT_NEAR(commands[3].pose.map_T_base.y, 4.0, 1e-12);
  EXPECT_NEAR(commands[3].pose.map_T_base.yaw, 0.5, 1e-12);
  EXPECT_NEAR(commands[3].pose.cov[0], 0.25, 1e-12);
  EXPECT_NEAR(commands[3].pose.cov[8], 0.07, 1e-12);
  EXPECT_EQ(pub.stats().service_requests, 5u);
  EXPECT_EQ(pub.stats().service_rejected, 1u);
}

TEST(DdsNode, DiscoveryInfoListsTheNodeAndItsEndpoints) {
  for (const RosDistro distro_id : {RosDistro::kJazzy, RosDistro::kHumble}) {
    const char* distro = distro_id == RosDistro::kHumble ? "humble" : "jazzy";
    SCOPED_TRACE(distro);
    const std::string ns = unique_ns(std::string("graph_") + distro);
    DdsParams p = params_for(ns, LifecycleMode::kAutostart);
    p.ros_distro = distro_id;
    p.node_name = "amcl";
    auto made = Publisher::create(p, kBounds, 10);
    ASSERT_TRUE(made) << made.error();
    const bool humble = std::string(distro) == "humble";

    Entity pp = std::move(*create_ros_participant(kDomain));
    const dds_topic_descriptor_t desc = without_type_information(
        humble ? agriloc_graph_ParticipantEntitiesInfo24_desc : agriloc_graph_ParticipantEntitiesInfo16_desc,
        "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_");
    const dds_entity_t topic = dds_create_topic(pp.get(), &desc, "ros_discovery_info", nullptr, nullptr);
    Qos q;
    fill_ros_qos(q.get(), QosProfile{true, true, 1}, DDS_INFINITY);
    const dds_entity_t reader = dds_create_reader(pp.get(), topic, q.get(), nullptr);
    // The publications of agriloc's amcl_pose writer, as the DDS builtin topic reports them.
    const dds_entity_t pubs = dds_create_reader(pp.get(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);

    std::vector<std::array<std::uint8_t, 16>> writers;
    std::array<std::uint8_t, 16> participant{};
    std::string node_ns, node_name;
    std::size_t readers = 0;
    bool padding_zero = true;
    ASSERT_TRUE(wait_until([&] {
      void* s[4] = {};
      dds_sample_info_t info[4];
      const dds_return_t n = dds_take(reader, s, info, 4, 4);
      bool found = false;
      for (dds_return_t i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        auto take = [&](const auto& m) {
          if (m.node_entities_info_seq._length != 1) return;
          const auto& node = m.node_entities_info_seq._buffer[0];
          if (std::string(node.node_namespace) != "/" + ns) return;  // another test's node
          found = true;
          node_ns = node.node_namespace;
          node_name = node.node_name;
          std::memcpy(participant.data(), m.gid.data, 16);
          for (std::size_t b = 16; b < sizeof m.gid.data; ++b) padding_zero = padding_zero && m.gid.data[b] == 0;
          readers = node.reader_gid_seq._length;
          for (std::uint32_t k = 0; k < node.writer_gid_seq._length; ++k) {
            std::array<std::uint8_t, 16> g{};
            std::memcpy(g.data(), node.writer_gid_seq._buffer[k].data, 16);
            writers.push_back(g);
          }
        };
        if (humble) take(*static_cast<const agriloc_graph_ParticipantEntitiesInfo24*>(s[i]));
        else take(*static_cast<const agriloc_graph_ParticipantEntitiesInfo16*>(s[i]));
      }
      if (n > 0) dds_return_loan(reader, s, n);
      return found;
    }));
    EXPECT_EQ(node_name, "amcl");
    EXPECT_EQ(node_ns, "/" + ns);
    EXPECT_TRUE(padding_zero);
    // initialpose + 5 service request readers; amcl_pose, tf, particle_cloud, scan,
    // agriloc/diagnostics, diagnostics + 5 reply writers (odom is off by default).
    EXPECT_EQ(readers, 6u);
    EXPECT_EQ(writers.size(), 11u);

    // The amcl_pose writer's GUID (from DDS discovery) is among the node's writer GIDs,
    // and its participant is the GID the message names.
    const std::string pose_topic = dds_topic_name(ns, "amcl_pose");
    bool pose_writer_listed = false;
    bool same_participant = false;
    ASSERT_TRUE(wait_until([&] {
      void* s[8] = {};
      dds_sample_info_t info[8];
      const dds_return_t n = dds_take(pubs, s, info, 8, 8);
      for (dds_return_t i = 0; i < n; ++i) {
        const auto* ep = static_cast<const dds_builtintopic_endpoint_t*>(s[i]);
        if (!info[i].valid_data || ep->topic_name == nullptr || pose_topic != ep->topic_name) continue;
        for (const auto& g : writers) pose_writer_listed = pose_writer_listed || std::memcmp(g.data(), ep->key.v, 16) == 0;
        same_participant = std::memcmp(participant.data(), ep->participant_key.v, 16) == 0;
      }
      if (n > 0) dds_return_loan(pubs, s, n);
      return pose_writer_listed;
    }));
    EXPECT_TRUE(same_participant);
  }
}

// The daemon's integrity state on the DiagnosticArray: a tracking estimator
// with stale inputs is WARN and names them.
TEST(DdsNode, RosDiagnosticsCarryTheIntegrityState) {
  const std::string ns = unique_ns("rosinteg");
  auto made = Publisher::create(params_for(ns, LifecycleMode::kAutostart), kBounds, 10);
  ASSERT_TRUE(made) << made.error();
  Publisher& pub = **made;
  Entity pp = std::move(*create_ros_participant(kDomain));
  const dds_topic_descriptor_t desc = without_type_information(diagnostic_msgs_msg_dds__DiagnosticArray__desc);
  const dds_entity_t topic = dds_create_topic(pp.get(), &desc, "rt/diagnostics", nullptr, nullptr);
  Qos q;
  fill_ros_qos(q.get(), QosProfile{true, false, 10}, DDS_INFINITY);
  const dds_entity_t reader = dds_create_reader(pp.get(), topic, q.get(), nullptr);
  ASSERT_TRUE(wait_until([&] { return reader_matches(reader) > 0; }));

  LocalizationDiagnostics d;
  d.stamp_ns = 9'000'000'000;
  d.state = LocalizationState::kTracking;
  d.integrity = 1;        // degraded
  d.degraded_inputs = 5;  // odometry and clock
  d.integrity_age_s = 1.5F;
  InputHealth in;
  in.scan_age_s = 0.02;
  in.odom_age_s = 0.3;
  pub.publish_diagnostics(d, in);

  std::uint8_t level = 0;
  std::string message, integrity, age;
  ASSERT_TRUE(wait_until([&] {
    void* s[1] = {};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(reader, s, &info, 1, 1);
    if (n <= 0) return false;
    const auto& m = *static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(s[0]);
    bool got = false;
    if (info.valid_data && m.status._length > 0 && std::string(m.status._buffer[0].name).find(ns) != std::string::npos) {
      const auto& st = m.status._buffer[0];
      level = st.level;
      message = st.message;
      for (std::uint32_t k = 0; k < st.values._length; ++k) {
        if (std::string(st.values._buffer[k].key) == "integrity") integrity = st.values._buffer[k].value;
        if (std::string(st.values._buffer[k].key) == "integrity_for_s") age = st.values._buffer[k].value;
      }
      got = true;
    }
    dds_return_loan(reader, s, n);
    return got;
  }));
  EXPECT_EQ(level, 1) << "degraded is a warning";
  EXPECT_NE(message.find("degraded"), std::string::npos) << message;
  EXPECT_EQ(integrity, "degraded: odometry clock");
  EXPECT_EQ(age, "1.50");
}

TEST(DdsNode, RosDiagnosticsCarryLevelsMessagesAndValues) {
  const std::string ns = unique_ns("rosdiag");
  auto made = Publisher::create(params_for(ns, LifecycleMode::kAutostart), kBounds, 10);
  ASSERT_TRUE(made) << made.error();
  Publisher& pub = **made;
  Entity pp = std::move(*create_ros_participant(kDomain));
  const dds_topic_descriptor_t desc = without_type_information(diagnostic_msgs_msg_dds__DiagnosticArray__desc);
  const dds_entity_t topic = dds_create_topic(pp.get(), &desc, "rt/diagnostics", nullptr, nullptr);
  Qos q;
  fill_ros_qos(q.get(), QosProfile{true, false, 10}, DDS_INFINITY);
  const dds_entity_t reader = dds_create_reader(pp.get(), topic, q.get(), nullptr);
  ASSERT_TRUE(wait_until([&] { return reader_matches(reader) > 0; }));

  LocalizationDiagnostics d;
  d.stamp_ns = 7'000'000'000;
  d.state = LocalizationState::kLost;
  d.scan_rate_hz = 39.5F;
  d.odom_rate_hz = 50.0F;
  d.std_x_m = 0.125F;
  d.scans_processed = 42;
  InputHealth in;
  in.scan_age_s = 2.5;
  in.scan_stale = true;
  in.odom_age_s = 0.01;
  pub.publish_diagnostics(d, in);

  struct Row {
    std::uint8_t level;
    std::string name, message, hardware_id;
    std::vector<std::pair<std::string, std::string>> values;
  };
  std::vector<Row> rows;
  std::int32_t sec = 0;
  ASSERT_TRUE(wait_until([&] {
    void* s[1] = {};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(reader, s, &info, 1, 1);
    if (n <= 0) return false;
    const auto& m = *static_cast<const diagnostic_msgs_msg_dds__DiagnosticArray_*>(s[0]);
    if (info.valid_data && m.status._length > 0 && std::string(m.status._buffer[0].name).find(ns) != std::string::npos) {
      sec = m.header.stamp.sec;
      for (std::uint32_t i = 0; i < m.status._length; ++i) {
        const auto& st = m.status._buffer[i];
        Row r{st.level, st.name, st.message, st.hardware_id, {}};
        for (std::uint32_t k = 0; k < st.values._length; ++k) r.values.emplace_back(st.values._buffer[k].key, st.values._buffer[k].value);
        rows.push_back(r);
      }
    }
    dds_return_loan(reader, s, n);
    return !rows.empty();
  }));
  EXPECT_EQ(sec, 7);
  ASSERT_EQ(rows.size(), 3u);
  auto value = [](const Row& r, const std::string& k) {
    for (const auto& kv : r.values)
      if (kv.first == k) return kv.second;
    return std::string("<missing>");
  };
  EXPECT_EQ(rows[0].name, ns + "/amcl: localization");
  EXPECT_EQ(rows[0].hardware_id, "agriloc");
  EXPECT_EQ(rows[0].level, 2) << "lost is an error";
  EXPECT_NE(rows[0].message.find("lost"), std::string::npos) << rows[0].message;
  EXPECT_EQ(value(rows[0], "state"), "lost");
  EXPECT_EQ(value(rows[0], "lifecycle"), "active");
  EXPECT_EQ(value(rows[0], "std_x_m"), "0.125");
  EXPECT_EQ(value(rows[0], "ndt_score"), "n/a");
  EXPECT_EQ(rows[1].name, ns + "/amcl: laser scans");
  EXPECT_EQ(rows[1].level, 2) << "stale scans are an error";
  EXPECT_EQ(rows[1].message, "no scan for 2.5 s");
  EXPECT_EQ(value(rows[1], "rate_hz"), "39.50");
  EXPECT_EQ(value(rows[1], "age_s"), "2.500");
  EXPECT_EQ(value(rows[1], "scans_processed"), "42");
  EXPECT_EQ(rows[2].name, ns + "/amcl: odometry");
  EXPECT_EQ(rows[2].level, 0);
  EXPECT_EQ(rows[2].message, "50.0 Hz");
  EXPECT_EQ(pub.stats().ros_diagnostics_written, 1u);
}

TEST(DdsNode, BadNodeParametersNameTheKey) {
  DdsParams p = params_for(unique_ns("badnode"), LifecycleMode::kAutostart);
  p.node_name = "am/cl";
  auto a = Publisher::create(p, kBounds, 10);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().find("dds.node_name"), std::string::npos) << a.error();
  p.node_name = "2amcl";
  auto b = Publisher::create(p, kBounds, 10);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().find("dds.node_name"), std::string::npos) << b.error();
}

}  // namespace
}  // namespace agriloc::dds
