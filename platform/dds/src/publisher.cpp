#include "agriloc/dds/publisher.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <array>
#include <cstring>
#include <vector>

#include "agriloc/dds/log_limiter.hpp"
#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {
namespace {

bool finite_pose(const Pose2& p) noexcept {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}
bool finite_cov(const Cov3& c) noexcept {
  for (double v : c) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}
char* c_str(const std::string& s) noexcept { return const_cast<char*>(s.c_str()); }
bool is_power_of_two(std::uint64_t n) noexcept { return n != 0 && (n & (n - 1)) == 0; }

// The wire arrays and the plain struct's arrays have the same length.
using DiagMsg = agriloc_msgs_msg_dds__LocalizationDiagnostics_;
static_assert(sizeof(DiagMsg::candidate_x_m) / sizeof(float) == kMaxDiagnosticsCandidates);
static_assert(sizeof(DiagMsg::candidate_weight) / sizeof(float) == kMaxDiagnosticsCandidates);

constexpr int kMaxInitialPoseTakesPerPoll = 10;  // = the initialpose reader's history depth

// rt/diagnostics as diagnostic_updater publishes it (rclcpp QoS(1): reliable, volatile).
constexpr QosProfile kRosDiagnosticsQos{true, false, 1};
// ros_discovery_info as rmw_cyclonedds publishes it (reliable, transient local, keep last 1).
constexpr QosProfile kDiscoveryQos{true, true, 1};
// rmw_qos_profile_services_default: reliable, volatile, keep last 10.
constexpr QosProfile kServiceQos{true, false, 10};

constexpr dds_duration_t kReplyWaitNs = DDS_MSECS(2000);  // longest a request waits for its client's reply reader
constexpr char kDiscoveryTypeName[] = "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_";

// Descriptors without type information (matched by type name, like rmw's sertypes).
// bondcpp's publisher: rclcpp QoS(KeepLast(5)) = reliable, volatile.
constexpr QosProfile kBondQos{true, false, 5};
constexpr std::int64_t kBondPeriodNs = 100'000'000;  // nav2: setHeartbeatPeriod(0.10)
constexpr float kBondTimeoutS = 4.0F;                // nav2: setHeartbeatTimeout(4.0)
const dds_topic_descriptor_t kBondDesc = without_type_information(bond_msg_dds__Status__desc);
const dds_topic_descriptor_t kDiagArrayDesc = without_type_information(diagnostic_msgs_msg_dds__DiagnosticArray__desc);
const dds_topic_descriptor_t kDiscovery16Desc =
    without_type_information(agriloc_graph_ParticipantEntitiesInfo16_desc, kDiscoveryTypeName);
const dds_topic_descriptor_t kDiscovery24Desc =
    without_type_information(agriloc_graph_ParticipantEntitiesInfo24_desc, kDiscoveryTypeName);
const dds_topic_descriptor_t kChangeStateRqDesc =
    without_type_information(lifecycle_msgs_srv_dds__ChangeState_Request__desc);
const dds_topic_descriptor_t kChangeStateRrDesc =
    without_type_information(lifecycle_msgs_srv_dds__ChangeState_Response__desc);
const dds_topic_descriptor_t kGetStateRqDesc = without_type_information(lifecycle_msgs_srv_dds__GetState_Request__desc);
const dds_topic_descriptor_t kGetStateRrDesc = without_type_information(lifecycle_msgs_srv_dds__GetState_Response__desc);
const dds_topic_descriptor_t kEmptyRqDesc = without_type_information(std_srvs_srv_dds__Empty_Request__desc);
const dds_topic_descriptor_t kEmptyRrDesc = without_type_information(std_srvs_srv_dds__Empty_Response__desc);
const dds_topic_descriptor_t kSetPoseRqDesc = without_type_information(nav2_msgs_srv_dds__SetInitialPose_Request__desc);
const dds_topic_descriptor_t kSetPoseRrDesc = without_type_information(nav2_msgs_srv_dds__SetInitialPose_Response__desc);

/// One service: its request reader and reply writer.
struct ServiceEndpoints {
  dds_entity_t rq{0};
  dds_entity_t rr{0};
};
enum ServiceId : std::size_t { kSrvChangeState, kSrvGetState, kSrvGlobal, kSrvNoMotion, kSrvSetPose, kServiceCount };

/// "rq/<ns>/<name>Request" / "rr/<ns>/<name>Reply" (rmw_cyclonedds make_fqtopic).
std::string service_topic(bool request, const std::string& ns, const std::string& name) {
  std::string t = request ? "rq/" : "rr/";
  if (!ns.empty()) t += ns + "/";
  t += name;
  t += request ? "Request" : "Reply";
  return t;
}

const char* policy_name(std::uint32_t id) noexcept {
  switch (id) {
    case DDS_RELIABILITY_QOS_POLICY_ID: return "reliability (the reader wants reliable; this topic is best effort)";
    case DDS_DURABILITY_QOS_POLICY_ID: return "durability (the reader wants transient local; this topic is volatile)";
    case DDS_DEADLINE_QOS_POLICY_ID: return "deadline";
    case DDS_LIVELINESS_QOS_POLICY_ID: return "liveliness";
    case DDS_DATA_REPRESENTATION_QOS_POLICY_ID: return "data representation (the reader does not accept XCDR1)";
    default: return "other";
  }
}

}  // namespace

struct Publisher::Impl {
  Impl(const DdsParams& p, std::string normalized_ns, const MapBounds& bounds, std::size_t max_particles,
       LogSink* sink)
      : params(p),
        ns(std::move(normalized_ns)),
        log(sink),
        filter(p, bounds),
        particles(max_particles),
        lifecycle(p.lifecycle == LifecycleMode::kManaged ? LifecycleState::kUnconfigured : LifecycleState::kActive),
        ros_diag(ns.empty() ? p.node_name : ns + "/" + p.node_name) {}

  DdsParams params;
  std::string ns;
  LogSink* log;
  InitialPoseFilter filter;
  /// Rejections come from any peer: rate-limited per verdict (each reason is
  /// still seen at once), the rest counted.
  std::array<LogLimiter, kInitialPoseVerdictCount> reject_log;
  Entity participant;
  dds_entity_t w_pose{0}, w_tf{0}, w_cloud{0}, w_scan{0}, w_odom{0}, w_diag{0}, r_initial{0};

  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose_msg{};
  geometry_msgs_msg_dds__TransformStamped_ map_odom{};
  geometry_msgs_msg_dds__TransformStamped_ odom_base{};
  tf2_msgs_msg_dds__TFMessage_ tf_msg{};
  std::vector<nav2_msgs_msg_dds__Particle_> particles;
  nav2_msgs_msg_dds__ParticleCloud_ cloud_msg{};
  sensor_msgs_msg_dds__LaserScan_ scan_msg{};
  nav_msgs_msg_dds__Odometry_ odom_msg{};
  agriloc_msgs_msg_dds__LocalizationDiagnostics_ diag_msg{};

  Lifecycle lifecycle;
  RosDiagnostics ros_diag;
  dds_entity_t w_ros_diag{0}, w_discovery{0}, w_bond{0};
  bond_msg_dds__Status_ bond_msg{};
  std::string bond_instance_id;
  bool bond_due_valid{false};
  std::int64_t bond_next_ns{0};
  std::array<ServiceEndpoints, kServiceCount> services{};

  PublisherStats stats{};
  StampNs cloud_period_ns{0};
  bool has_last_cloud{false};
  StampNs last_cloud_ns{0};
  bool cloud_open{false};
  bool cloud_truncated{false};

  void logf(LogLevel level, const char* fmt, ...) noexcept __attribute__((format(printf, 3, 4))) {
    if (log == nullptr) return;
    char line[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    log->log(level, line);
  }

  /// Validate a received PoseWithCovarianceStamped (rt/initialpose or set_initial_pose) with
  /// the filter; log the verdict. True with `out` filled when accepted.
  bool check_pose(const geometry_msgs_msg_dds__PoseWithCovarianceStamped_& s, const char* source,
                  InitialPoseRequest& out) noexcept {
    if (!lifecycle.active()) {
      ++stats.skipped_inactive;
      logf(LogLevel::kWarn, "%s refused: lifecycle state is %s, not active", source,
           lifecycle_label(lifecycle.state()));
      return false;
    }
    InitialPoseMsg msg;
    msg.stamp_ns = from_ros_time(s.header.stamp);
    msg.frame_id = s.header.frame_id != nullptr ? std::string_view(s.header.frame_id) : std::string_view();
    msg.position = {s.pose.pose.position.x, s.pose.pose.position.y, s.pose.pose.position.z};
    const auto& q = s.pose.pose.orientation;
    msg.orientation = {q.x, q.y, q.z, q.w};
    for (std::size_t i = 0; i < 36; ++i) msg.covariance[i] = s.pose.covariance[i];
    const StampNs now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::steady_clock::now().time_since_epoch())
                               .count();
    const InitialPoseVerdict v = filter.check(msg, now_ns, out);
    const double yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w);
    const auto& c = msg.covariance;
    if (v == InitialPoseVerdict::kAccepted) {
      logf(LogLevel::kInfo, "%s accepted: x=%.3f y=%.3f yaw=%.4f std=(%.3f, %.3f, %.4f)", source, out.map_T_base.x,
           out.map_T_base.y, out.map_T_base.yaw, std::sqrt(out.cov[0]), std::sqrt(out.cov[4]), std::sqrt(out.cov[8]));
      return true;
    }
    if (LogLimiter& lim = reject_log[static_cast<std::size_t>(v)]; lim.allow(now_ns)) {
      const MapBounds& b = filter.bounds();
      logf(LogLevel::kWarn,
           "%s rejected (%s): frame='%.64s' (expected '%s') x=%g y=%g yaw=%g |q|=%g "
           "var=(%g, %g, %g) map=[%g, %g]x[%g, %g] (%llu rejected so far, %llu of this kind not logged since "
           "its last line)",
           source, to_string(v), s.header.frame_id != nullptr ? s.header.frame_id : "",
           params.global_frame_id.c_str(), msg.position[0], msg.position[1], yaw,
           std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w), c[0], c[7], c[35], b.min_x_m, b.max_x_m,
           b.min_y_m, b.max_y_m, static_cast<unsigned long long>(filter.stats().rejected()),
           static_cast<unsigned long long>(lim.suppressed()));
    }
    return false;
  }

  /// Take one request of service `id` into `req` (a generated C struct; strings in it
  /// point into Cyclone's loan until `give_back`). Returns the sample count taken (0 or 1).
  /// A request is answered only once the reply writer has matched a reader of the calling
  /// client's participant (found through the request writer's discovery data), or after
  /// kReplyWaitNs: discovery is asymmetric, and a volatile reply sent before the client's
  /// reply reader is known would be lost. rmw_cyclonedds waits for the same reason.
  /// Looking the endpoints up mallocs inside Cyclone (service calls only, not per scan).
  bool client_reachable(ServiceId id, const dds_sample_info_t& info) noexcept {
    if (dds_time() - info.source_timestamp > kReplyWaitNs) return true;  // give up waiting: reply anyway
    dds_builtintopic_endpoint_t* client = dds_get_matched_publication_data(services[id].rq, info.publication_handle);
    if (client == nullptr) return false;
    const dds_guid_t client_pp = client->participant_key;
    dds_builtintopic_free_endpoint(client);
    std::array<dds_instance_handle_t, 16> readers{};
    const dds_return_t n = dds_get_matched_subscriptions(services[id].rr, readers.data(), readers.size());
    bool found = false;
    for (dds_return_t i = 0; i < n && i < static_cast<dds_return_t>(readers.size()) && !found; ++i) {
      dds_builtintopic_endpoint_t* r = dds_get_matched_subscription_data(services[id].rr, readers[static_cast<std::size_t>(i)]);
      if (r == nullptr) continue;
      found = std::memcmp(&r->participant_key, &client_pp, sizeof client_pp) == 0;
      dds_builtintopic_free_endpoint(r);
    }
    return found;
  }

  /// Take the oldest request of service `id` whose client can receive the reply (above);
  /// returns the sample count taken (0 or 1). Strings in it point into Cyclone's loan.
  dds_return_t take_request(ServiceId id, void** sample, dds_sample_info_t& info) noexcept {
    if (services[id].rq <= 0) return 0;
    sample[0] = nullptr;
    dds_return_t n = dds_read(services[id].rq, sample, &info, 1, 1);
    if (n <= 0) return 0;
    const bool ready = !info.valid_data || client_reachable(id, info);
    dds_return_loan(services[id].rq, sample, n);
    if (!ready) return 0;  // stays in the reader for the next poll
    sample[0] = nullptr;
    n = dds_take(services[id].rq, sample, &info, 1, 1);
    return n < 0 ? 0 : n;
  }
  void reply(ServiceId id, const void* sample, const char* what) noexcept {
    std::uint64_t dummy = 0;
    if (write(services[id].rr, sample, dummy, what)) ++stats.service_requests;
  }

  bool write(dds_entity_t w, const void* sample, std::uint64_t& written, const char* what) noexcept {
    const dds_return_t rc = dds_write(w, sample);
    if (rc == DDS_RETCODE_OK) {
      ++written;
      return true;
    }
    std::uint64_t& failures = rc == DDS_RETCODE_TIMEOUT ? stats.write_timeouts : stats.write_errors;
    ++failures;
    if (is_power_of_two(failures)) {  // 1st, 2nd, 4th, ... failure: bounded log volume
      logf(LogLevel::kWarn, "dds: write to %s failed: %s (%llu such failures)", what, dds_strretcode(rc),
           static_cast<unsigned long long>(failures));
    }
    return false;
  }

  void set_tf(geometry_msgs_msg_dds__TransformStamped_& t, StampNs stamp, const Pose2& parent_T_child) noexcept {
    t.header.stamp = to_ros_time(stamp);
    t.transform.translation = {parent_T_child.x, parent_T_child.y, 0.0};
    t.transform.rotation = yaw_to_quaternion(parent_T_child.yaw);
  }

  bool write_tf(geometry_msgs_msg_dds__TransformStamped_& t) noexcept {
    tf_msg.transforms._buffer = &t;
    tf_msg.transforms._length = 1;
    tf_msg.transforms._maximum = 1;
    return write(w_tf, &tf_msg, stats.tf_written, "tf");
  }
};

Publisher::Publisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Publisher::~Publisher() = default;

tl::expected<std::unique_ptr<Publisher>, std::string> Publisher::create(const DdsParams& params,
                                                                        const MapBounds& map_bounds,
                                                                        std::size_t max_particles,
                                                                        LogSink* log) {
  auto ns = normalize_ros_namespace(params.ros_namespace);
  if (!ns) return tl::make_unexpected("dds." + ns.error());
  if (params.global_frame_id.empty() || params.odom_frame_id.empty() || params.base_frame_id.empty() ||
      params.laser_frame_id.empty()) {
    return tl::make_unexpected("dds: global_frame_id, odom_frame_id, base_frame_id and laser_frame_id must not be empty");
  }
  if (!(map_bounds.max_x_m > map_bounds.min_x_m) || !(map_bounds.max_y_m > map_bounds.min_y_m)) {
    return tl::make_unexpected("dds: map bounds are empty (initial poses could never be accepted)");
  }
  auto impl = std::make_unique<Impl>(params, *ns, map_bounds, max_particles, log);
  auto pp = create_ros_participant(params.domain_id);
  if (!pp) return tl::make_unexpected(pp.error());
  impl->participant = std::move(*pp);
  const dds_entity_t participant = impl->participant.get();

  const dds_duration_t max_blocking = static_cast<dds_duration_t>(params.max_blocking_time_ms * 1e6);
  auto make_writer = [&](Topic t, dds_entity_t& out) -> tl::expected<void, std::string> {
    auto topic = create_ros_topic(participant, t, impl->ns);
    if (!topic) return tl::make_unexpected(topic.error());
    Qos qos;
    fill_ros_qos(qos.get(), topic_spec(t).qos, max_blocking);
    set_ros_endpoint_userdata(qos.get(), t);
    out = dds_create_writer(participant, *topic, qos.get(), nullptr);
    if (out < 0) {
      return tl::make_unexpected(std::string("dds_create_writer(") + topic_spec(t).ros_name +
                                 ") failed: " + dds_strretcode(out));
    }
    return {};
  };
  tl::expected<void, std::string> ok;
  if (ok) ok = make_writer(Topic::kAmclPose, impl->w_pose);
  if (ok && (params.tf_broadcast || params.publish_odom)) ok = make_writer(Topic::kTf, impl->w_tf);
  if (ok && params.particle_cloud_rate_hz > 0.0) ok = make_writer(Topic::kParticleCloud, impl->w_cloud);
  if (ok && params.publish_scan) ok = make_writer(Topic::kScan, impl->w_scan);
  if (ok && params.publish_odom) ok = make_writer(Topic::kOdom, impl->w_odom);
  if (ok && params.publish_diagnostics) ok = make_writer(Topic::kDiagnostics, impl->w_diag);
  if (!ok) return tl::make_unexpected(ok.error());
  {
    auto topic = create_ros_topic(participant, Topic::kInitialPose, impl->ns);
    if (!topic) return tl::make_unexpected(topic.error());
    Qos qos;
    fill_ros_qos(qos.get(), topic_spec(Topic::kInitialPose).qos, 0);
    set_ros_endpoint_userdata(qos.get(), Topic::kInitialPose);
    impl->r_initial = dds_create_reader(participant, *topic, qos.get(), nullptr);
    if (impl->r_initial < 0) {
      return tl::make_unexpected(std::string("dds_create_reader(initialpose) failed: ") +
                                 dds_strretcode(impl->r_initial));
    }
  }

  // The node's own endpoints: rt/diagnostics, the services, then ros_discovery_info.
  if (params.node_name.empty() || !normalize_ros_namespace(params.node_name) ||
      params.node_name.find('/') != std::string::npos) {
    return tl::make_unexpected("dds.node_name '" + params.node_name +
                               "': must be one ROS name token ([A-Za-z_][A-Za-z0-9_]*)");
  }
  auto make_endpoint = [&](const dds_topic_descriptor_t& desc, const std::string& name, const QosProfile& p,
                           bool writer, dds_entity_t& out) -> tl::expected<void, std::string> {
    const dds_entity_t topic = dds_create_topic(participant, &desc, name.c_str(), nullptr, nullptr);
    if (topic < 0) return tl::make_unexpected("dds_create_topic(" + name + ") failed: " + dds_strretcode(topic));
    Qos qos;
    fill_ros_qos(qos.get(), p, writer ? max_blocking : 0);
    out = writer ? dds_create_writer(participant, topic, qos.get(), nullptr)
                 : dds_create_reader(participant, topic, qos.get(), nullptr);
    if (out < 0) {
      return tl::make_unexpected(std::string(writer ? "dds_create_writer(" : "dds_create_reader(") + name +
                                 ") failed: " + dds_strretcode(out));
    }
    return {};
  };
  const std::string node_path = impl->ns.empty() ? params.node_name : impl->ns + "/" + params.node_name;
  if (ok && params.publish_ros_diagnostics) {
    ok = make_endpoint(kDiagArrayDesc, "rt/diagnostics", kRosDiagnosticsQos, true, impl->w_ros_diag);
  }
  if (ok && params.lifecycle == LifecycleMode::kManaged) {
    ok = make_endpoint(kBondDesc, dds_topic_name(impl->ns, "bond"), kBondQos, true, impl->w_bond);
  }
  struct SrvDef {
    ServiceId id;
    std::string name;
    const dds_topic_descriptor_t* rq;
    const dds_topic_descriptor_t* rr;
  };
  const SrvDef srv_defs[] = {
      {kSrvChangeState, node_path + "/change_state", &kChangeStateRqDesc, &kChangeStateRrDesc},
      {kSrvGetState, node_path + "/get_state", &kGetStateRqDesc, &kGetStateRrDesc},
      {kSrvGlobal, "reinitialize_global_localization", &kEmptyRqDesc, &kEmptyRrDesc},
      {kSrvNoMotion, "request_nomotion_update", &kEmptyRqDesc, &kEmptyRrDesc},
      {kSrvSetPose, "set_initial_pose", &kSetPoseRqDesc, &kSetPoseRrDesc},
  };
  for (const SrvDef& d : srv_defs) {
    const std::string ns_for = d.id == kSrvChangeState || d.id == kSrvGetState ? std::string() : impl->ns;
    if (ok) ok = make_endpoint(*d.rq, service_topic(true, ns_for, d.name), kServiceQos, false, impl->services[d.id].rq);
    if (ok) ok = make_endpoint(*d.rr, service_topic(false, ns_for, d.name), kServiceQos, true, impl->services[d.id].rr);
  }
  if (!ok) return tl::make_unexpected(ok.error());
  {
    const bool humble = params.ros_distro == RosDistro::kHumble;
    ok = make_endpoint(humble ? kDiscovery24Desc : kDiscovery16Desc, "ros_discovery_info", kDiscoveryQos, true,
                       impl->w_discovery);
    if (!ok) return tl::make_unexpected(ok.error());
    Impl& m = *impl;
    std::vector<dds_entity_t> readers{m.r_initial};
    std::vector<dds_entity_t> writers{m.w_pose, m.w_tf, m.w_cloud, m.w_scan, m.w_odom, m.w_diag, m.w_ros_diag, m.w_bond};
    for (const auto& sv : m.services) {
      readers.push_back(sv.rq);
      writers.push_back(sv.rr);
    }
    auto guid_of = [](dds_entity_t e, std::uint8_t* out, std::size_t size) {
      dds_guid_t g{};
      std::memset(out, 0, size);
      if (dds_get_guid(e, &g) == DDS_RETCODE_OK) std::memcpy(out, g.v, sizeof g.v);
    };
    auto fill_info = [&](auto& info, auto& node, auto& rd, auto& wr) {
      guid_of(participant, info.gid.data, sizeof info.gid.data);
      const std::string node_ns = "/" + m.ns;
      std::snprintf(node.node_namespace, sizeof node.node_namespace, "%s", node_ns.c_str());
      std::snprintf(node.node_name, sizeof node.node_name, "%s", m.params.node_name.c_str());
      for (dds_entity_t e : readers) {
        if (e <= 0) continue;
        rd.emplace_back();
        guid_of(e, rd.back().data, sizeof rd.back().data);
      }
      for (dds_entity_t e : writers) {
        if (e <= 0) continue;
        wr.emplace_back();
        guid_of(e, wr.back().data, sizeof wr.back().data);
      }
      node.reader_gid_seq = {static_cast<std::uint32_t>(rd.size()), static_cast<std::uint32_t>(rd.size()), rd.data(), false};
      node.writer_gid_seq = {static_cast<std::uint32_t>(wr.size()), static_cast<std::uint32_t>(wr.size()), wr.data(), false};
      info.node_entities_info_seq = {1, 1, &node, false};
      std::uint64_t n = 0;
      return m.write(m.w_discovery, &info, n, "ros_discovery_info");
    };
    bool written = false;
    if (humble) {
      agriloc_graph_ParticipantEntitiesInfo24 info{};
      agriloc_graph_NodeEntitiesInfo24 node{};
      std::vector<agriloc_graph_Gid24> rd, wr;
      written = fill_info(info, node, rd, wr);
    } else {
      agriloc_graph_ParticipantEntitiesInfo16 info{};
      agriloc_graph_NodeEntitiesInfo16 node{};
      std::vector<agriloc_graph_Gid16> rd, wr;
      written = fill_info(info, node, rd, wr);
    }
    if (!written) return tl::make_unexpected(std::string("dds: writing ros_discovery_info failed"));
  }

  // Constant parts of every sample; frame ids point into impl->params (stable for its life).
  Impl& m = *impl;
  {
    // The bond instance id: unique per process, from the participant's GUID.
    dds_guid_t g{};
    (void)dds_get_guid(participant, &g);
    char hex[33];
    for (std::size_t i = 0; i < 16; ++i) std::snprintf(hex + 2 * i, 3, "%02x", g.v[i]);
    m.bond_instance_id = hex;
    static char kNoFrame[] = "";
    m.bond_msg.header.frame_id = kNoFrame;
    m.bond_msg.id = c_str(m.params.node_name);
    m.bond_msg.instance_id = c_str(m.bond_instance_id);
    m.bond_msg.active = true;
    m.bond_msg.heartbeat_timeout = kBondTimeoutS;
    m.bond_msg.heartbeat_period = static_cast<float>(static_cast<double>(kBondPeriodNs) * 1e-9);
  }
  m.pose_msg.header.frame_id = c_str(m.params.global_frame_id);
  m.map_odom.header.frame_id = c_str(m.params.global_frame_id);
  m.map_odom.child_frame_id = c_str(m.params.odom_frame_id);
  m.odom_base.header.frame_id = c_str(m.params.odom_frame_id);
  m.odom_base.child_frame_id = c_str(m.params.base_frame_id);
  m.tf_msg.transforms._release = false;
  m.cloud_msg.header.frame_id = c_str(m.params.global_frame_id);
  m.cloud_msg.particles._buffer = m.particles.data();
  m.cloud_msg.particles._maximum = static_cast<std::uint32_t>(m.particles.size());
  m.cloud_msg.particles._release = false;
  m.scan_msg.header.frame_id = c_str(m.params.laser_frame_id);
  m.scan_msg.ranges._release = false;
  m.scan_msg.intensities._release = false;
  m.odom_msg.header.frame_id = c_str(m.params.odom_frame_id);
  m.odom_msg.child_frame_id = c_str(m.params.base_frame_id);
  m.diag_msg.header.frame_id = c_str(m.params.global_frame_id);
  if (params.particle_cloud_rate_hz > 0.0) {
    m.cloud_period_ns = static_cast<StampNs>(std::llround(1e9 / params.particle_cloud_rate_hz));
  }
  m.logf(LogLevel::kInfo, "dds: node /%s (lifecycle %s, %s), services %s/change_state, %s/get_state, "
         "reinitialize_global_localization, request_nomotion_update, set_initial_pose",
         node_path.c_str(), lifecycle_label(m.lifecycle.state()),
         params.lifecycle == LifecycleMode::kManaged ? "managed" : "autostart", node_path.c_str(),
         node_path.c_str());
  m.logf(LogLevel::kInfo, "dds: domain %lld, publishing %s, %s%s%s%s%s; listening on %s",
         static_cast<long long>(params.domain_id), dds_topic_name(m.ns, "amcl_pose").c_str(),
         m.w_tf > 0 ? "tf " : "", m.w_cloud > 0 ? "particle_cloud " : "", m.w_scan > 0 ? "scan " : "",
         m.w_odom > 0 ? "odom " : "", m.w_diag > 0 ? "agriloc/diagnostics" : "",
         dds_topic_name(m.ns, "initialpose").c_str());
  return std::unique_ptr<Publisher>(new Publisher(std::move(impl)));
}

void Publisher::publish_pose(const PoseEstimate& e, const Pose2& odom_T_base) noexcept {
  Impl& m = *impl_;
  if (!m.lifecycle.active()) {
    ++m.stats.skipped_inactive;
    return;
  }
  if (e.state == LocalizationState::kUninitialized) {
    ++m.stats.skipped_uninitialized;
    return;
  }
  if (!finite_pose(e.map_T_base) || !finite_pose(odom_T_base) || !finite_cov(e.cov)) {
    ++m.stats.invalid_inputs;
    return;
  }
  m.pose_msg.header.stamp = to_ros_time(e.stamp_ns);
  m.pose_msg.pose.pose = to_ros_pose(e.map_T_base);
  cov3_to_ros(e.cov, m.pose_msg.pose.covariance);
  m.write(m.w_pose, &m.pose_msg, m.stats.amcl_pose_written, "amcl_pose");
  if (m.params.tf_broadcast) {
    const Pose2 map_T_odom = e.map_T_base * odom_T_base.inverse();
    m.set_tf(m.map_odom, e.stamp_ns + seconds_to_ns(m.params.transform_tolerance_s), map_T_odom);
    m.write_tf(m.map_odom);
  }
}

void Publisher::publish_scan(const LaserScan& s) noexcept {
  Impl& m = *impl_;
  if (m.w_scan <= 0) return;
  if (!m.lifecycle.active()) {
    ++m.stats.skipped_inactive;
    return;
  }
  if (s.count < 0 || s.count > kMaxBeams) {
    ++m.stats.invalid_inputs;
    return;
  }
  const auto n = static_cast<std::uint32_t>(s.count);
  auto& msg = m.scan_msg;
  msg.header.stamp = to_ros_time(s.stamp_ns);
  msg.angle_min = static_cast<float>(s.angle_min_rad);
  msg.angle_max = static_cast<float>(s.angle_min_rad + (s.count > 0 ? s.count - 1 : 0) * s.angle_increment_rad);
  msg.angle_increment = static_cast<float>(s.angle_increment_rad);
  msg.time_increment = static_cast<float>(s.time_increment_s);
  msg.scan_time = static_cast<float>(s.scan_time_s);
  msg.range_min = static_cast<float>(s.range_min_m);
  msg.range_max = static_cast<float>(s.range_max_m);
  // Serialised straight from the caller's arrays (dds_write only reads the sample).
  msg.ranges._buffer = const_cast<float*>(s.ranges_m.data());
  msg.ranges._length = n;
  msg.ranges._maximum = n;
  const std::uint32_t ni = s.has_intensities ? n : 0U;
  msg.intensities._buffer = const_cast<float*>(s.intensities.data());
  msg.intensities._length = ni;
  msg.intensities._maximum = ni;
  m.write(m.w_scan, &msg, m.stats.scan_written, "scan");
}

void Publisher::publish_odometry(const OdometrySample& o) noexcept {
  Impl& m = *impl_;
  if (m.w_odom <= 0) return;
  if (!m.lifecycle.active()) {
    ++m.stats.skipped_inactive;
    return;
  }
  if (!finite_pose(o.odom_T_base) || !finite_cov(o.pose_cov) || !std::isfinite(o.vx_mps) ||
      !std::isfinite(o.wz_radps)) {
    ++m.stats.invalid_inputs;
    return;
  }
  auto& msg = m.odom_msg;
  msg.header.stamp = to_ros_time(o.stamp_ns);
  msg.pose.pose = to_ros_pose(o.odom_T_base);
  cov3_to_ros(o.pose_cov, msg.pose.covariance);
  msg.twist.twist.linear = {o.vx_mps, 0.0, 0.0};
  msg.twist.twist.angular = {0.0, 0.0, o.wz_radps};
  m.write(m.w_odom, &msg, m.stats.odom_written, "odom");
  m.set_tf(m.odom_base, o.stamp_ns, o.odom_T_base);
  m.write_tf(m.odom_base);
}

bool Publisher::particle_cloud_due(StampNs stamp_ns) const noexcept {
  const Impl& m = *impl_;
  if (m.w_cloud <= 0 || !m.lifecycle.active()) return false;
  if (!m.has_last_cloud || stamp_ns < m.last_cloud_ns) return true;  // first, or time went back
  return stamp_ns - m.last_cloud_ns >= m.cloud_period_ns;
}

bool Publisher::begin_particle_cloud(StampNs stamp_ns) noexcept {
  Impl& m = *impl_;
  if (!particle_cloud_due(stamp_ns)) return false;
  m.cloud_msg.header.stamp = to_ros_time(stamp_ns);
  m.cloud_msg.particles._length = 0;
  m.cloud_open = true;
  m.cloud_truncated = false;
  m.has_last_cloud = true;
  m.last_cloud_ns = stamp_ns;
  return true;
}

void Publisher::add_particle(const Pose2& pose, double weight) noexcept {
  Impl& m = *impl_;
  auto& seq = m.cloud_msg.particles;
  if (seq._length >= seq._maximum) {
    m.cloud_truncated = true;
    return;
  }
  seq._buffer[seq._length] = {to_ros_pose(pose), weight};
  ++seq._length;
}

bool Publisher::end_particle_cloud() noexcept {
  Impl& m = *impl_;
  if (!m.cloud_open) return false;
  m.cloud_open = false;
  if (m.cloud_truncated) ++m.stats.particles_truncated;
  return m.write(m.w_cloud, &m.cloud_msg, m.stats.particle_cloud_written, "particle_cloud");
}

bool Publisher::publish_particle_cloud(StampNs stamp_ns, std::span<const WeightedPose> particles) noexcept {
  return publish_particle_cloud_range(stamp_ns, particles);
}

void Publisher::publish_diagnostics(const LocalizationDiagnostics& d, const InputHealth& inputs) noexcept {
  Impl& m = *impl_;
  if (m.w_ros_diag > 0) {
    LocalizationDiagnostics full = d;
    full.initial_pose_accepted = static_cast<std::uint32_t>(m.filter.stats().accepted());
    full.initial_pose_rejected = static_cast<std::uint32_t>(m.filter.stats().rejected());
    m.ros_diag.fill(d.stamp_ns, full, inputs, m.lifecycle.state());
    m.write(m.w_ros_diag, &m.ros_diag.msg(), m.stats.ros_diagnostics_written, "diagnostics");
  }
  if (m.w_diag <= 0) return;
  auto& msg = m.diag_msg;
  msg.header.stamp = to_ros_time(d.stamp_ns);
  msg.state = static_cast<std::uint8_t>(d.state);
  msg.scan_rate_hz = d.scan_rate_hz;
  msg.odom_rate_hz = d.odom_rate_hz;
  msg.scans_processed = d.scans_processed;
  msg.scans_dropped = d.scans_dropped;
  msg.deadline_misses = d.deadline_misses;
  msg.ndt_score = d.ndt_score;
  msg.std_x_m = d.std_x_m;
  msg.std_y_m = d.std_y_m;
  msg.std_yaw_rad = d.std_yaw_rad;
  msg.std_along_m = d.std_along_m;
  msg.std_across_m = d.std_across_m;
  msg.observability_along = d.observability_along;
  msg.observability_across = d.observability_across;
  msg.initial_pose_accepted = static_cast<std::uint32_t>(m.filter.stats().accepted());
  msg.initial_pose_rejected = static_cast<std::uint32_t>(m.filter.stats().rejected());
  // Clamped: a hand-filled struct with a count beyond the arrays must not index past them.
  const std::size_t n = std::min<std::size_t>(d.candidate_count, kMaxDiagnosticsCandidates);
  msg.candidate_count = static_cast<std::uint8_t>(n);
  for (std::size_t i = 0; i < kMaxDiagnosticsCandidates; ++i) {
    const bool listed = i < n;
    msg.candidate_x_m[i] = listed ? d.candidate_x_m[i] : 0.0F;
    msg.candidate_y_m[i] = listed ? d.candidate_y_m[i] : 0.0F;
    msg.candidate_yaw_rad[i] = listed ? d.candidate_yaw_rad[i] : 0.0F;
    msg.candidate_weight[i] = listed ? d.candidate_weight[i] : 0.0F;
  }
  msg.search_active = d.search_active;
  msg.search_lead_nats = d.search_lead_nats;
  m.write(m.w_diag, &msg, m.stats.diagnostics_written, "agriloc/diagnostics");
}

bool Publisher::poll_initial_pose(InitialPoseRequest& out) noexcept {
  Impl& m = *impl_;
  // Bounded: a sender flooding faster than we poll cannot keep the publish thread here.
  for (int taken = 0; taken < kMaxInitialPoseTakesPerPoll; ++taken) {
    void* samples[1] = {nullptr};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(m.r_initial, samples, &info, 1, 1);
    if (n <= 0) return false;
    bool accepted = false;
    if (info.valid_data) {
      accepted = m.check_pose(*static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(samples[0]),
                              "initialpose", out);
    }
    dds_return_loan(m.r_initial, samples, n);
    if (accepted) return true;
  }
  return false;
}

std::size_t Publisher::poll_services(std::array<Command, kMaxCommandsPerPoll>& out) noexcept {
  Impl& m = *impl_;
  std::size_t commands = 0;
  void* sample[1] = {nullptr};
  dds_sample_info_t info{};

  if (dds_return_t n = m.take_request(kSrvChangeState, sample, info); n > 0) {
    if (info.valid_data) {
      const auto& rq = *static_cast<const lifecycle_msgs_srv_dds__ChangeState_Request_*>(sample[0]);
      const LifecycleState before = m.lifecycle.state();
      const char* label = rq.transition.label != nullptr ? rq.transition.label : "";
      const bool ok = m.lifecycle.apply(rq.transition.id, label);
      if (!ok) ++m.stats.service_rejected;
      m.logf(ok ? LogLevel::kInfo : LogLevel::kWarn, "lifecycle: transition %u '%.32s' %s: %s -> %s",
             static_cast<unsigned>(rq.transition.id), label, ok ? "done" : "refused", lifecycle_label(before),
             lifecycle_label(m.lifecycle.state()));
      lifecycle_msgs_srv_dds__ChangeState_Response_ rr{rq.request_guid, rq.request_seq, ok};
      m.reply(kSrvChangeState, &rr, "change_state reply");
    }
    dds_return_loan(m.services[kSrvChangeState].rq, sample, n);
  }
  if (dds_return_t n = m.take_request(kSrvGetState, sample, info); n > 0) {
    if (info.valid_data) {
      const auto& rq = *static_cast<const lifecycle_msgs_srv_dds__GetState_Request_*>(sample[0]);
      lifecycle_msgs_srv_dds__GetState_Response_ rr{};
      rr.request_guid = rq.request_guid;
      rr.request_seq = rq.request_seq;
      rr.current_state.id = static_cast<std::uint8_t>(m.lifecycle.state());
      rr.current_state.label = const_cast<char*>(lifecycle_label(m.lifecycle.state()));
      m.reply(kSrvGetState, &rr, "get_state reply");
    }
    dds_return_loan(m.services[kSrvGetState].rq, sample, n);
  }
  for (const ServiceId id : {kSrvGlobal, kSrvNoMotion}) {
    if (dds_return_t n = m.take_request(id, sample, info); n > 0) {
      if (info.valid_data) {
        const auto& rq = *static_cast<const std_srvs_srv_dds__Empty_Request_*>(sample[0]);
        const char* what = id == kSrvGlobal ? "reinitialize_global_localization" : "request_nomotion_update";
        if (m.lifecycle.active()) {
          out[commands++].kind = id == kSrvGlobal ? CommandKind::kGlobalLocalization : CommandKind::kNoMotionUpdate;
          m.logf(LogLevel::kInfo, "%s requested", what);
        } else {
          ++m.stats.service_rejected;
          m.logf(LogLevel::kWarn, "%s refused: lifecycle state is %s, not active", what,
                 lifecycle_label(m.lifecycle.state()));
        }
        std_srvs_srv_dds__Empty_Response_ rr{rq.request_guid, rq.request_seq, 0};
        m.reply(id, &rr, what);
      }
      dds_return_loan(m.services[id].rq, sample, n);
    }
  }
  if (dds_return_t n = m.take_request(kSrvSetPose, sample, info); n > 0) {
    if (info.valid_data) {
      const auto& rq = *static_cast<const nav2_msgs_srv_dds__SetInitialPose_Request_*>(sample[0]);
      InitialPoseRequest pose;
      if (m.check_pose(rq.pose, "set_initial_pose", pose)) {
        out[commands].kind = CommandKind::kSetPose;
        out[commands].pose = pose;
        ++commands;
      } else {
        ++m.stats.service_rejected;
      }
      nav2_msgs_srv_dds__SetInitialPose_Response_ rr{rq.request_guid, rq.request_seq, 0};
      m.reply(kSrvSetPose, &rr, "set_initial_pose reply");
    }
    dds_return_loan(m.services[kSrvSetPose].rq, sample, n);
  }
  return commands;
}

LifecycleState Publisher::lifecycle_state() const noexcept { return impl_->lifecycle.state(); }

void Publisher::tick(std::int64_t now_ns) noexcept {
  Impl& m = *impl_;
  if (m.w_bond <= 0) return;
  if (!m.lifecycle.active()) {
    m.bond_due_valid = false;  // the next activation beats at once
    return;
  }
  if (m.bond_due_valid && now_ns < m.bond_next_ns) return;
  m.bond_due_valid = true;
  m.bond_next_ns = now_ns + kBondPeriodNs;
  m.bond_msg.header.stamp = to_ros_time(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                            std::chrono::system_clock::now().time_since_epoch())
                                            .count());
  m.write(m.w_bond, &m.bond_msg, m.stats.bond_written, "bond");
}

void Publisher::check_matches() noexcept {
  Impl& m = *impl_;
  const struct {
    dds_entity_t w;
    Topic t;
  } writers[] = {{m.w_pose, Topic::kAmclPose}, {m.w_tf, Topic::kTf},     {m.w_cloud, Topic::kParticleCloud},
                 {m.w_scan, Topic::kScan},     {m.w_odom, Topic::kOdom}, {m.w_diag, Topic::kDiagnostics}};
  std::uint32_t matched = 0;
  std::uint32_t incompatible = 0;
  for (const auto& w : writers) {
    if (w.w <= 0) continue;
    dds_publication_matched_status_t pm{};
    if (dds_get_publication_matched_status(w.w, &pm) == DDS_RETCODE_OK) matched += pm.current_count;
    dds_offered_incompatible_qos_status_t inc{};
    if (dds_get_offered_incompatible_qos_status(w.w, &inc) == DDS_RETCODE_OK) {
      incompatible += inc.total_count;
      if (inc.total_count_change > 0) {
        m.logf(LogLevel::kWarn, "dds: %u reader(s) of %s refused, incompatible QoS: %s",
               static_cast<unsigned>(inc.total_count_change), topic_spec(w.t).ros_name, policy_name(inc.last_policy_id));
      }
    }
  }
  m.stats.matched_readers = matched;
  m.stats.incompatible_readers = incompatible;
}

PublisherStats Publisher::stats() const noexcept {
  PublisherStats s = impl_->stats;
  s.initial_pose = impl_->filter.stats();
  return s;
}

const std::string& Publisher::ros_namespace() const noexcept { return impl_->ns; }

}  // namespace agriloc::dds
