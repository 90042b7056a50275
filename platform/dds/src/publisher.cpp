#include "agriloc/dds/publisher.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "agriloc/dds/wire.hpp"
#include "publisher_impl.hpp"

namespace agriloc::dds {
namespace {

using detail::c_str;

bool finite_pose(const Pose2& p) noexcept {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}
bool finite_cov(const Cov3& c) noexcept {
  for (double v : c) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// The wire arrays and the plain struct's arrays have the same length.
using DiagMsg = agriloc_msgs_msg_dds__LocalizationDiagnostics_;
static_assert(sizeof(DiagMsg::candidate_x_m) / sizeof(float) == kMaxDiagnosticsCandidates);
static_assert(sizeof(DiagMsg::candidate_weight) / sizeof(float) == kMaxDiagnosticsCandidates);

constexpr int kMaxInitialPoseTakesPerPoll = 10;  // = the initialpose reader's history depth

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

Publisher::Publisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Publisher::~Publisher() = default;

tl::expected<std::unique_ptr<Publisher>, std::string> Publisher::create(const DdsParams& params,
                                                                        const MapBounds& map_bounds,
                                                                        std::size_t max_particles,
                                                                        LogSink* log,
                                                                        std::span<const dds_entity_t> input_readers) {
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
  impl->input_readers.assign(input_readers.begin(), input_readers.end());
  if (auto node = Impl::create_node_endpoints(impl.get(), params, participant, max_blocking); !node) {
    return tl::make_unexpected(node.error());
  }

  // Constant parts of every sample; frame ids point into impl->params (stable for its life).
  Impl& m = *impl;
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
  const std::string node_path = impl->ns.empty() ? params.node_name : impl->ns + "/" + params.node_name;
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
