// The ROS 2 node side of the Publisher: its own endpoints (rt/diagnostics, bond, the
// lifecycle and localization services, ros_discovery_info), the service requests, the bond
// heartbeat.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "agriloc/dds/publisher.hpp"
#include "agriloc/dds/wire.hpp"
#include "publisher_impl.hpp"

namespace agriloc::dds {
namespace {

using detail::c_str;
using detail::ServiceId;
using detail::kSrvChangeState;
using detail::kSrvGetState;
using detail::kSrvGlobal;
using detail::kSrvNoMotion;
using detail::kSrvSetPose;

// rt/diagnostics as diagnostic_updater publishes it (rclcpp QoS(1): reliable, volatile).
constexpr QosProfile kRosDiagnosticsQos{true, false, 1};
// ros_discovery_info as rmw_cyclonedds publishes it (reliable, transient local, keep last 1).
constexpr QosProfile kDiscoveryQos{true, true, 1};
// rmw_qos_profile_services_default: reliable, volatile, keep last 10.
constexpr QosProfile kServiceQos{true, false, 10};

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

/// "rq/<ns>/<name>Request" / "rr/<ns>/<name>Reply" (rmw_cyclonedds make_fqtopic).
std::string service_topic(bool request, const std::string& ns, const std::string& name) {
  std::string t = request ? "rq/" : "rr/";
  if (!ns.empty()) t += ns + "/";
  t += name;
  t += request ? "Request" : "Reply";
  return t;
}

}  // namespace

tl::expected<void, std::string> Publisher::Impl::create_node_endpoints(Impl* impl, const DdsParams& params,
                                                                       dds_entity_t participant,
                                                                       dds_duration_t max_blocking) {
  tl::expected<void, std::string> ok;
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
    readers.insert(readers.end(), m.input_readers.begin(), m.input_readers.end());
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
  return {};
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

}  // namespace agriloc::dds
