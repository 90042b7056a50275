#pragma once
// Publisher::Impl, private to agriloc_dds: the state shared by publisher.cpp (create and the
// publish paths) and publisher_services.cpp (the ROS 2 node: services, lifecycle, bond,
// ros_discovery_info).

#include <array>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "agriloc/dds/log_limiter.hpp"
#include "agriloc/dds/publisher.hpp"
#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {
namespace detail {

inline char* c_str(const std::string& s) noexcept { return const_cast<char*>(s.c_str()); }
inline bool is_power_of_two(std::uint64_t n) noexcept { return n != 0 && (n & (n - 1)) == 0; }

inline constexpr dds_duration_t kReplyWaitNs = DDS_MSECS(2000);  // longest a request waits for its client's reply reader

/// One service: its request reader and reply writer.
struct ServiceEndpoints {
  dds_entity_t rq{0};
  dds_entity_t rr{0};
};
enum ServiceId : std::size_t { kSrvChangeState, kSrvGetState, kSrvGlobal, kSrvNoMotion, kSrvSetPose, kServiceCount };

}  // namespace detail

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
  std::vector<dds_entity_t> input_readers;  ///< the daemon's DDS inputs (other participant), for ros_discovery_info
  bond_msg_dds__Status_ bond_msg{};
  std::string bond_instance_id;
  bool bond_due_valid{false};
  std::int64_t bond_next_ns{0};
  std::array<detail::ServiceEndpoints, detail::kServiceCount> services{};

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
  bool client_reachable(detail::ServiceId id, const dds_sample_info_t& info) noexcept {
    if (dds_time() - info.source_timestamp > detail::kReplyWaitNs) return true;  // give up waiting: reply anyway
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
  dds_return_t take_request(detail::ServiceId id, void** sample, dds_sample_info_t& info) noexcept {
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
  void reply(detail::ServiceId id, const void* sample, const char* what) noexcept {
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
    if (detail::is_power_of_two(failures)) {  // 1st, 2nd, 4th, ... failure: bounded log volume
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

  /// The ROS 2 node's own endpoints (rt/diagnostics, bond, the services, ros_discovery_info)
  /// and the bond's constant fields; part of Publisher::create (publisher_services.cpp).
  static tl::expected<void, std::string> create_node_endpoints(Impl* impl, const DdsParams& params,
                                                               dds_entity_t participant,
                                                               dds_duration_t max_blocking);
};

}  // namespace agriloc::dds
