#include "agriloc/dds/echo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>

namespace agriloc::dds {
namespace {

constexpr dds_duration_t kPollPeriod = DDS_MSECS(100);
constexpr unsigned kCandidateSlots =
    sizeof(agriloc_msgs_msg_dds__LocalizationDiagnostics_::candidate_x_m) / sizeof(float);

struct Line {
  char* buf;
  std::size_t size;
  std::size_t len{0};
  void add(const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3))) {
    if (size == 0 || len >= size - 1) return;
    va_list ap;
    va_start(ap, fmt);
    const int n = std::vsnprintf(buf + len, size - len, fmt, ap);
    va_end(ap);
    if (n > 0) len = std::min(size - 1, len + static_cast<std::size_t>(n));
  }
};

const char* str(const char* s) noexcept { return s != nullptr ? s : ""; }
double yaw_of(const geometry_msgs_msg_dds__Quaternion_& q) noexcept { return quaternion_to_yaw(q.x, q.y, q.z, q.w); }
double std_of(double var) noexcept { return std::sqrt(std::max(var, 0.0)); }

const char* state_name(std::uint8_t s) noexcept {
  switch (s) {
    case 0: return "uninitialized";
    case 1: return "global";
    case 2: return "tracking";
    case 3: return "ambiguous";
    case 4: return "lost";
    default: return "unknown";
  }
}

void add_stamp(Line& l, const builtin_interfaces_msg_dds__Time_& t) noexcept {
  l.add(" t=%d.%09u", static_cast<int>(t.sec), static_cast<unsigned>(t.nanosec));
}

}  // namespace

std::optional<Topic> echo_topic_from_name(std::string_view name) noexcept {
  if (name == "amcl_pose") return Topic::kAmclPose;
  if (name == "tf") return Topic::kTf;
  if (name == "particle_cloud") return Topic::kParticleCloud;
  if (name == "diagnostics") return Topic::kDiagnostics;
  if (name == "scan") return Topic::kScan;
  if (name == "odom") return Topic::kOdom;
  return std::nullopt;
}

QosProfile echo_reader_profile(Topic t) noexcept {
  switch (t) {
    case Topic::kAmclPose: return {true, true, 1};
    case Topic::kTf: return {true, false, 100};
    case Topic::kParticleCloud:
    case Topic::kScan: return {false, false, 5};
    case Topic::kOdom:
    case Topic::kDiagnostics:
    case Topic::kInitialPose: return {true, false, 10};
  }
  return {true, false, 10};
}

std::size_t format_sample(Topic t, const void* sample, char* buf, std::size_t size) noexcept {
  Line l{buf, size};
  if (size > 0) buf[0] = '\0';
  switch (t) {
    case Topic::kAmclPose:
    case Topic::kInitialPose: {
      const auto& m = *static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(sample);
      l.add("%s", t == Topic::kAmclPose ? "amcl_pose" : "initialpose");
      add_stamp(l, m.header.stamp);
      const auto& p = m.pose.pose;
      l.add(" frame=%s x=%.3f y=%.3f yaw=%.4f std_x=%.3f std_y=%.3f std_yaw=%.4f", str(m.header.frame_id),
            p.position.x, p.position.y, yaw_of(p.orientation), std_of(m.pose.covariance[0]),
            std_of(m.pose.covariance[7]), std_of(m.pose.covariance[35]));
      break;
    }
    case Topic::kTf: {
      const auto& m = *static_cast<const tf2_msgs_msg_dds__TFMessage_*>(sample);
      l.add("tf");
      for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
        const auto& ts = m.transforms._buffer[i];
        if (i > 0) l.add(" ;");
        add_stamp(l, ts.header.stamp);
        l.add(" %s->%s x=%.3f y=%.3f yaw=%.4f", str(ts.header.frame_id), str(ts.child_frame_id),
              ts.transform.translation.x, ts.transform.translation.y, yaw_of(ts.transform.rotation));
      }
      break;
    }
    case Topic::kParticleCloud: {
      const auto& m = *static_cast<const nav2_msgs_msg_dds__ParticleCloud_*>(sample);
      double w = 0.0, x = 0.0, y = 0.0;
      for (std::uint32_t i = 0; i < m.particles._length; ++i) {
        const auto& p = m.particles._buffer[i];
        w += p.weight;
        x += p.weight * p.pose.position.x;
        y += p.weight * p.pose.position.y;
      }
      l.add("particle_cloud");
      add_stamp(l, m.header.stamp);
      l.add(" frame=%s n=%u weight_sum=%.4f mean_x=%.3f mean_y=%.3f", str(m.header.frame_id),
            static_cast<unsigned>(m.particles._length), w, w > 0.0 ? x / w : 0.0, w > 0.0 ? y / w : 0.0);
      break;
    }
    case Topic::kScan: {
      const auto& m = *static_cast<const sensor_msgs_msg_dds__LaserScan_*>(sample);
      unsigned finite = 0;
      for (std::uint32_t i = 0; i < m.ranges._length; ++i) finite += std::isfinite(m.ranges._buffer[i]) ? 1U : 0U;
      l.add("scan");
      add_stamp(l, m.header.stamp);
      l.add(" frame=%s beams=%u angle=[%.4f, %.4f] range=[%.3f, %.3f] finite=%u intensities=%u",
            str(m.header.frame_id), static_cast<unsigned>(m.ranges._length), static_cast<double>(m.angle_min),
            static_cast<double>(m.angle_max), static_cast<double>(m.range_min), static_cast<double>(m.range_max),
            finite, static_cast<unsigned>(m.intensities._length));
      break;
    }
    case Topic::kOdom: {
      const auto& m = *static_cast<const nav_msgs_msg_dds__Odometry_*>(sample);
      l.add("odom");
      add_stamp(l, m.header.stamp);
      const auto& p = m.pose.pose;
      l.add(" %s->%s x=%.3f y=%.3f yaw=%.4f vx=%.3f wz=%.4f", str(m.header.frame_id), str(m.child_frame_id),
            p.position.x, p.position.y, yaw_of(p.orientation), m.twist.twist.linear.x, m.twist.twist.angular.z);
      break;
    }
    case Topic::kDiagnostics: {
      const auto& m = *static_cast<const agriloc_msgs_msg_dds__LocalizationDiagnostics_*>(sample);
      l.add("diagnostics");
      add_stamp(l, m.header.stamp);
      l.add(" state=%s scan_hz=%.2f odom_hz=%.2f processed=%u dropped=%u deadline_misses=%u ndt_score=%.3f"
            " std_along=%.3f std_across=%.3f obs_along=%.2f obs_across=%.2f initialpose=%u/%u",
            state_name(m.state), static_cast<double>(m.scan_rate_hz), static_cast<double>(m.odom_rate_hz),
            static_cast<unsigned>(m.scans_processed), static_cast<unsigned>(m.scans_dropped),
            static_cast<unsigned>(m.deadline_misses), static_cast<double>(m.ndt_score),
            static_cast<double>(m.std_along_m), static_cast<double>(m.std_across_m),
            static_cast<double>(m.observability_along), static_cast<double>(m.observability_across),
            static_cast<unsigned>(m.initial_pose_accepted), static_cast<unsigned>(m.initial_pose_rejected));
      // A foreign writer may send a count beyond the arrays: print at most what they hold.
      const unsigned n = std::min<unsigned>(m.candidate_count, kCandidateSlots);
      l.add(" search=%s lead_nats=%.2f candidates=%u", m.search_active ? "active" : "off",
            static_cast<double>(m.search_lead_nats), static_cast<unsigned>(m.candidate_count));
      for (unsigned i = 0; i < n; ++i) {
        l.add(" [x=%.3f y=%.3f yaw=%.4f w=%.3f]", static_cast<double>(m.candidate_x_m[i]),
              static_cast<double>(m.candidate_y_m[i]), static_cast<double>(m.candidate_yaw_rad[i]),
              static_cast<double>(m.candidate_weight[i]));
      }
      break;
    }
  }
  return l.len;
}

tl::expected<std::int64_t, std::string> run_echo(const EchoOptions& o, std::FILE* out, std::FILE* err,
                                                 const std::atomic<bool>* stop) {
  auto ns = normalize_ros_namespace(o.ros_namespace);
  if (!ns) return tl::make_unexpected(ns.error());
  auto pp = create_ros_participant(o.domain_id);
  if (!pp) return tl::make_unexpected(pp.error());
  auto topic = create_ros_topic(pp->get(), o.topic, *ns);
  if (!topic) return tl::make_unexpected(topic.error());
  Qos qos;
  fill_ros_qos(qos.get(), echo_reader_profile(o.topic), DDS_INFINITY);
  set_ros_endpoint_userdata(qos.get(), o.topic);
  const dds_entity_t reader = dds_create_reader(pp->get(), *topic, qos.get(), nullptr);
  if (reader < 0) return tl::make_unexpected(std::string("dds_create_reader failed: ") + dds_strretcode(reader));
  dds_set_status_mask(reader, DDS_DATA_AVAILABLE_STATUS);
  const dds_entity_t ws = dds_create_waitset(pp->get());
  dds_waitset_attach(ws, reader, reader);

  const std::string name = dds_topic_name(*ns, topic_spec(o.topic).ros_name);
  std::fprintf(err, "waiting for %s [%s] on domain %lld\n", name.c_str(), topic_spec(o.topic).type_name,
               static_cast<long long>(o.domain_id));
  std::fflush(err);

  const auto start = std::chrono::steady_clock::now();
  std::int64_t printed = 0;
  std::uint32_t incompatible_seen = 0;
  char line[1024];
  for (;;) {
    if (stop != nullptr && stop->load()) break;
    if (o.count > 0 && printed >= o.count) break;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (o.timeout_s > 0.0 && elapsed >= o.timeout_s) break;
    dds_waitset_wait(ws, nullptr, 0, kPollPeriod);

    dds_requested_incompatible_qos_status_t inc{};
    if (dds_get_requested_incompatible_qos_status(reader, &inc) == DDS_RETCODE_OK &&
        inc.total_count > incompatible_seen) {
      incompatible_seen = inc.total_count;
      std::fprintf(err, "warning: a writer on %s offers incompatible QoS (policy id %u); not matched\n",
                   name.c_str(), static_cast<unsigned>(inc.last_policy_id));
      std::fflush(err);
    }
    for (;;) {
      if (o.count > 0 && printed >= o.count) break;
      void* samples[1] = {nullptr};
      dds_sample_info_t info{};
      const dds_return_t n = dds_take(reader, samples, &info, 1, 1);
      if (n <= 0) break;
      if (info.valid_data) {
        format_sample(o.topic, samples[0], line, sizeof line);
        std::fprintf(out, "%s\n", line);
        ++printed;
      }
      dds_return_loan(reader, samples, n);
    }
    std::fflush(out);
  }
  return printed;
}

}  // namespace agriloc::dds
