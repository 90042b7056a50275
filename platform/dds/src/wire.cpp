#include "agriloc/dds/wire.hpp"

#include <cmath>
#include <cstdio>

namespace agriloc::dds {
namespace {

constexpr QosProfile kLatched{true, true, 1};
constexpr QosProfile kTfQos{true, false, 100};
constexpr QosProfile kSensorData{false, false, 5};
constexpr QosProfile kDefault{true, false, 10};
constexpr QosProfile kInitialPoseReader{true, false, 10};

// Jazzy type hashes (REP-2016), from ../shared/specs/ros2-dds.md section 2.
constexpr const char* kHashPwcs = "RIHS01_26432f9803e43727d3c8f668d1fdb3c630f548af631e2f4e31382371bfea3b6e";
constexpr const char* kHashTf = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087";
constexpr const char* kHashParticleCloud = "RIHS01_193d8cb88ca2b98cd81ece15342744f054bb398ebfa8f6369914432303f42b11";
constexpr const char* kHashLaserScan = "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828";
constexpr const char* kHashOdometry = "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0";

const TopicSpec kSpecs[kTopicCount] = {
    {Topic::kAmclPose, "amcl_pose", "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_",
     &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, kLatched, kHashPwcs},
    {Topic::kTf, "tf", "tf2_msgs::msg::dds_::TFMessage_", &tf2_msgs_msg_dds__TFMessage__desc, kTfQos, kHashTf},
    {Topic::kParticleCloud, "particle_cloud", "nav2_msgs::msg::dds_::ParticleCloud_",
     &nav2_msgs_msg_dds__ParticleCloud__desc, kSensorData, kHashParticleCloud},
    {Topic::kScan, "scan", "sensor_msgs::msg::dds_::LaserScan_", &sensor_msgs_msg_dds__LaserScan__desc,
     kSensorData, kHashLaserScan},
    {Topic::kOdom, "odom", "nav_msgs::msg::dds_::Odometry_", &nav_msgs_msg_dds__Odometry__desc, kDefault, kHashOdometry},
    {Topic::kDiagnostics, "agriloc/diagnostics", "agriloc_msgs::msg::dds_::LocalizationDiagnostics_",
     &agriloc_msgs_msg_dds__LocalizationDiagnostics__desc, kDefault, nullptr},
    {Topic::kInitialPose, "initialpose", "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_",
     &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, kInitialPoseReader, kHashPwcs},
};

bool is_token_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

}  // namespace

const TopicSpec& topic_spec(Topic t) noexcept { return kSpecs[static_cast<std::size_t>(t)]; }

tl::expected<std::string, std::string> normalize_ros_namespace(std::string_view ns) {
  while (!ns.empty() && ns.front() == '/') ns.remove_prefix(1);
  while (!ns.empty() && ns.back() == '/') ns.remove_suffix(1);
  std::string out;
  if (ns.empty()) return out;
  std::size_t token_start = 0;
  for (std::size_t i = 0; i <= ns.size(); ++i) {
    if (i == ns.size() || ns[i] == '/') {
      if (i == token_start) {
        return tl::make_unexpected("ros_namespace '" + std::string(ns) + "': empty token ('//')");
      }
      if (ns[token_start] >= '0' && ns[token_start] <= '9') {
        return tl::make_unexpected("ros_namespace '" + std::string(ns) +
                                   "': a token may not start with a digit");
      }
      token_start = i + 1;
    } else if (!is_token_char(ns[i])) {
      return tl::make_unexpected("ros_namespace '" + std::string(ns) + "': character '" +
                                 std::string(1, ns[i]) + "' not allowed (use [A-Za-z0-9_] and '/')");
    }
  }
  out.assign(ns);
  return out;
}

std::string dds_topic_name(std::string_view normalized_ns, const char* ros_name) {
  std::string name = "rt/";
  if (!normalized_ns.empty()) {
    name.append(normalized_ns);
    name.push_back('/');
  }
  name.append(ros_name);
  return name;
}

dds_topic_descriptor_t without_type_information(const dds_topic_descriptor_t& g,
                                                const char* type_name) noexcept {
  return dds_topic_descriptor_t{g.m_size,
                                g.m_align,
                                g.m_flagset & ~static_cast<std::uint32_t>(DDS_TOPIC_XTYPES_METADATA),
                                g.m_nkeys,
                                type_name != nullptr ? type_name : g.m_typename,
                                g.m_keys,
                                g.m_nops,
                                g.m_ops,
                                g.m_meta,
                                {nullptr, 0},
                                {nullptr, 0},
                                g.restrict_data_representation};
}

const dds_topic_descriptor_t& ros_descriptor(Topic t) noexcept {
  static const dds_topic_descriptor_t kDescs[kTopicCount] = {
      without_type_information(*kSpecs[0].desc), without_type_information(*kSpecs[1].desc),
      without_type_information(*kSpecs[2].desc), without_type_information(*kSpecs[3].desc),
      without_type_information(*kSpecs[4].desc), without_type_information(*kSpecs[5].desc),
      without_type_information(*kSpecs[6].desc)};
  return kDescs[static_cast<std::size_t>(t)];
}

void fill_ros_qos(dds_qos_t* qos, const QosProfile& p, dds_duration_t max_blocking) noexcept {
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, p.depth);
  if (p.reliable) {
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, max_blocking);
  } else {
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  }
  if (p.transient_local) {
    dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_durability_service(qos, 0, DDS_HISTORY_KEEP_LAST, p.depth, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  } else {
    dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  }
  dds_qset_writer_data_lifecycle(qos, false);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos, 1, &xcdr1);
}

void set_ros_endpoint_userdata(dds_qos_t* qos, Topic t) noexcept {
  const char* hash = topic_spec(t).type_hash;
  if (hash == nullptr) return;
  char buf[96];
  const int n = std::snprintf(buf, sizeof buf, "typehash=%s;", hash);
  if (n > 0 && static_cast<std::size_t>(n) < sizeof buf) dds_qset_userdata(qos, buf, static_cast<std::size_t>(n));
}

tl::expected<Entity, std::string> create_ros_participant(std::int64_t domain_id) {
  if (domain_id < 0 || domain_id > 232) {
    return tl::make_unexpected("dds.domain_id " + std::to_string(domain_id) + " outside [0, 232]");
  }
  Qos qos;
  static constexpr char kEnclave[] = "enclave=/;";
  dds_qset_userdata(qos.get(), kEnclave, sizeof(kEnclave) - 1);
  const dds_entity_t pp = dds_create_participant(static_cast<dds_domainid_t>(domain_id), qos.get(), nullptr);
  if (pp < 0) {
    return tl::make_unexpected("dds_create_participant(domain " + std::to_string(domain_id) +
                               ") failed: " + dds_strretcode(pp) +
                               " (check CYCLONEDDS_URI and the network interface)");
  }
  return Entity(pp);
}

tl::expected<dds_entity_t, std::string> create_ros_topic(dds_entity_t participant, Topic t,
                                                         std::string_view normalized_ns) {
  const std::string name = dds_topic_name(normalized_ns, topic_spec(t).ros_name);
  const dds_entity_t topic = dds_create_topic(participant, &ros_descriptor(t), name.c_str(), nullptr, nullptr);
  if (topic < 0) {
    return tl::make_unexpected("dds_create_topic(" + name + ") failed: " + dds_strretcode(topic));
  }
  return topic;
}

builtin_interfaces_msg_dds__Time_ to_ros_time(StampNs t) noexcept {
  StampNs sec = t / kNsPerSecond;
  StampNs nsec = t % kNsPerSecond;
  if (nsec < 0) {
    nsec += kNsPerSecond;
    sec -= 1;
  }
  return {static_cast<std::int32_t>(sec), static_cast<std::uint32_t>(nsec)};
}

StampNs from_ros_time(const builtin_interfaces_msg_dds__Time_& t) noexcept {
  return static_cast<StampNs>(t.sec) * kNsPerSecond + static_cast<StampNs>(t.nanosec);
}

geometry_msgs_msg_dds__Quaternion_ yaw_to_quaternion(double yaw_rad) noexcept {
  return {0.0, 0.0, std::sin(0.5 * yaw_rad), std::cos(0.5 * yaw_rad)};
}

double quaternion_to_yaw(double x, double y, double z, double w) noexcept {
  return normalize_angle(std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)));
}

namespace {
constexpr int kRos[3] = {0, 1, 5};  // (x, y, yaw) -> row/column of the ROS 6x6
}

void cov3_to_ros(const Cov3& c, double (&out)[36]) noexcept {
  for (double& v : out) v = 0.0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      out[kRos[i] * 6 + kRos[j]] = c[static_cast<std::size_t>(i * 3 + j)];
    }
  }
}

Cov3 ros_to_cov3(const double (&in)[36]) noexcept {
  Cov3 c{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) c[static_cast<std::size_t>(i * 3 + j)] = in[kRos[i] * 6 + kRos[j]];
  }
  return c;
}

Cov3 ros_to_cov3(const std::array<double, 36>& in) noexcept {
  Cov3 c{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      c[static_cast<std::size_t>(i * 3 + j)] = in[static_cast<std::size_t>(kRos[i] * 6 + kRos[j])];
    }
  }
  return c;
}

geometry_msgs_msg_dds__Pose_ to_ros_pose(const Pose2& p) noexcept {
  return {{p.x, p.y, 0.0}, yaw_to_quaternion(p.yaw)};
}

}  // namespace agriloc::dds
