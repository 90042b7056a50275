#pragma once
// agriloc's ROS 2 face: publishes what nav2_amcl would publish, plus the laser scan, the
// optional wheel odometry and a diagnostics topic, and receives rt/<ns>/initialpose.
//
//   topic (DDS name)             type                                  QoS (see wire.hpp)
//   rt/<ns>/amcl_pose            geometry_msgs/PoseWithCovarianceStamped  reliable, transient local, 1
//   rt/<ns>/tf                   tf2_msgs/TFMessage (map->odom [, odom->base_link]) reliable, volatile, 100
//   rt/<ns>/particle_cloud       nav2_msgs/ParticleCloud               best effort, volatile, 5
//   rt/<ns>/scan                 sensor_msgs/LaserScan                 best effort, volatile, 5
//   rt/<ns>/odom                 nav_msgs/Odometry (publish_odom)      reliable, volatile, 10
//   rt/<ns>/agriloc/diagnostics  agriloc_msgs/LocalizationDiagnostics  reliable, volatile, 10
//   rt/diagnostics               diagnostic_msgs/DiagnosticArray       reliable, volatile, 1
//   ros_discovery_info           rmw_dds_common/ParticipantEntitiesInfo reliable, transient local, 1
//   rt/<ns>/initialpose (read)   geometry_msgs/PoseWithCovarianceStamped  reliable, volatile
//
// SERVICES (rmw_cyclonedds layout: request rq/<name>Request, reply rr/<name>Reply, each
// sample prefixed by the request header {client guid, sequence number}, which the reply
// echoes; reliable, volatile, depth 10 = rmw_qos_profile_services_default):
//   <ns>/<node>/change_state, <ns>/<node>/get_state   lifecycle_msgs (answered here)
//   <ns>/reinitialize_global_localization, <ns>/request_nomotion_update   std_srvs/Empty
//   <ns>/set_initial_pose                              nav2_msgs/SetInitialPose
// The nav2 services become Commands (poll_services) for the daemon's estimator.
//
// LIFECYCLE (dds.lifecycle). "autostart": active from create(). "managed": unconfigured
// until change_state configure + activate. While not active nothing is written on
// amcl_pose, tf, particle_cloud, scan and odom, and /initialpose and set_initial_pose are
// refused (as nav2_amcl does); the diagnostics topics, ros_discovery_info and the
// services keep working.
//
// BOND (dds.lifecycle managed): while active, tick() writes a bond/msg/Status heartbeat on
// rt/<ns>/bond every 0.1 s (id = node name, active, timeout 4 s: nav2's settings), so nav2's
// lifecycle manager sees the bond it creates after activating the node formed.
//
// ros_discovery_info: one ParticipantEntitiesInfo written at create() (transient local,
// so late joiners get it): the participant GID, node <node_name> in namespace "/<ns>",
// and the GIDs (DDS GUIDs, zero-padded to 24 bytes for humble) of every reader and writer
// above, service endpoints included, and of the daemon's DDS input readers (create()). That is what `ros2 node list` / `ros2 node info` read.
//
// THREAD CONTRACT. create() and the destructor run at start-up / shutdown. Every other
// member is called from ONE thread only, the daemon's publish thread. The estimator never
// calls the Publisher: it pushes PoseEstimate / scans / diagnostics into the daemon's SPSC
// queues and the publish thread drains them into the calls below. Cyclone runs its own
// network threads; nothing here is shared with the estimator.
//
// NEVER BLOCKS FOR LONG. Best-effort writes never wait. Reliable writers have a bounded
// max_blocking_time (DdsParams::max_blocking_time_ms, default 2 ms): if a slow reliable reader
// lets Cyclone's writer history fill up, the write returns after that time, the sample is
// dropped and counted in stats().write_timeouts. An absent subscriber costs nothing (no
// match, no send). All members after create() are noexcept.
//
// MEMORY. Samples, the particle buffer (capacity `max_particles`) and frame-id strings are
// allocated in create(); the publish_* members make no heap allocation of their own (proved
// by tests/platform/dds/dds_alloc_test). Cyclone serialises every write into a serdata it
// obtains with C malloc inside dds_write (not visible to the operator-new counter); see the
// README dds section. Scan ranges are not copied: the LaserScan's own arrays are serialised.
//
// VALUES. amcl_pose: frame global_frame_id, stamped with the scan stamp, covariance (x, y,
// yaw) at ROS 6x6 indices 0,1,5,6,7,11,30,31,35. tf map->odom = map_T_base * odom_T_base^-1,
// stamped scan stamp + transform_tolerance_s (as nav2_amcl). particle_cloud at most
// particle_cloud_rate_hz, judged on the stamps given. Non-finite inputs are not written
// (counted in stats().invalid_inputs).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include <tl/expected.hpp>

#include "agriloc/core/types.hpp"
#include "agriloc/dds/dds_params.hpp"
#include "agriloc/dds/diagnostics.hpp"
#include "agriloc/dds/initial_pose.hpp"
#include "agriloc/dds/log_sink.hpp"
#include "agriloc/dds/ros_node.hpp"
#include "dds/dds.h"

namespace agriloc::dds {

/// One particle as the cloud carries it.
struct WeightedPose {
  Pose2 pose{};
  double weight{0.0};
};

struct PublisherStats {
  std::uint64_t amcl_pose_written{0};
  std::uint64_t tf_written{0};          ///< TFMessages (map->odom and odom->base_link each count)
  std::uint64_t particle_cloud_written{0};
  std::uint64_t scan_written{0};
  std::uint64_t odom_written{0};
  std::uint64_t diagnostics_written{0};
  std::uint64_t write_timeouts{0};      ///< reliable writes dropped after max_blocking_time
  std::uint64_t write_errors{0};        ///< any other dds_write failure
  std::uint64_t invalid_inputs{0};      ///< non-finite pose / odometry, scan with bad count
  std::uint64_t skipped_uninitialized{0};  ///< publish_pose calls with state kUninitialized
  std::uint64_t particles_truncated{0}; ///< clouds larger than max_particles (tail dropped)
  std::uint64_t ros_diagnostics_written{0};  ///< rt/diagnostics DiagnosticArrays
  std::uint64_t bond_written{0};        ///< bond heartbeats (managed lifecycle, active)
  std::uint64_t skipped_inactive{0};    ///< pose/tf/cloud/scan/odom not written: lifecycle not active
  std::uint64_t service_requests{0};    ///< requests answered, all services
  std::uint64_t service_rejected{0};    ///< answered with failure / refused (bad transition, bad pose, inactive)
  std::uint32_t matched_readers{0};      ///< readers currently matched, all topics (check_matches)
  std::uint32_t incompatible_readers{0}; ///< readers refused for incompatible QoS since start (check_matches)
  InitialPoseStats initial_pose{};
};

class Publisher {
 public:
  /// Creates the participant (domain params.domain_id), topics, writers and the
  /// rt/<ns>/initialpose reader. `map_bounds` bounds accepted initial poses; `max_particles`
  /// is the particle-cloud capacity (amcl max_particles). `log` (may be null) must outlive
  /// the Publisher. Errors name the parameter or the Cyclone call that failed.
  /// `input_readers`: readers of this process on other participants (the daemon's DDS
  /// inputs) listed under the node in ros_discovery_info, so `ros2 node info` shows them.
  [[nodiscard]] static tl::expected<std::unique_ptr<Publisher>, std::string> create(
      const DdsParams& params, const MapBounds& map_bounds, std::size_t max_particles,
      LogSink* log = nullptr, std::span<const dds_entity_t> input_readers = {});
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// rt/amcl_pose and (tf_broadcast) map->odom on rt/tf for one processed scan.
  /// `odom_T_base` is the odometry pose at the scan stamp (the one the estimator used).
  /// Nothing is written while estimate.state is kUninitialized (like nav2_amcl before its
  /// first initial pose), so Nav2 never sees a map->odom from a filter that has no belief.
  void publish_pose(const PoseEstimate& estimate, const Pose2& odom_T_base) noexcept;

  /// rt/scan (publish_scan): frame laser_frame_id, ranges[0..count), intensities if present,
  /// angle_max = angle_min + (count - 1) * increment.
  void publish_scan(const LaserScan& scan) noexcept;

  /// rt/odom and odom->base_link on rt/tf (publish_odom; otherwise does nothing).
  void publish_odometry(const OdometrySample& odom) noexcept;

  /// rt/particle_cloud if at least 1 / particle_cloud_rate_hz passed since the last cloud
  /// (by `stamp_ns`); returns true if written. At most max_particles are sent.
  bool publish_particle_cloud(StampNs stamp_ns, std::span<const WeightedPose> particles) noexcept;
  /// Same for any range of objects with `.pose` (Pose2) and `.weight` (double) members, so
  /// the filter's own particle array can be sent without copying it first.
  template <class Range>
  bool publish_particle_cloud_range(StampNs stamp_ns, const Range& particles) noexcept {
    if (!begin_particle_cloud(stamp_ns)) return false;
    for (const auto& p : particles) add_particle(p.pose, static_cast<double>(p.weight));
    return end_particle_cloud();
  }
  /// True if a cloud stamped `stamp_ns` would be published (lets the caller skip work).
  [[nodiscard]] bool particle_cloud_due(StampNs stamp_ns) const noexcept;

  /// rt/agriloc/diagnostics (publish_diagnostics) and rt/diagnostics (publish_ros_diagnostics,
  /// RosDiagnostics in ros_node.hpp, with `inputs` for the input ages). The initial_pose_*
  /// fields are taken from this Publisher's counters. Written in every lifecycle state.
  void publish_diagnostics(const LocalizationDiagnostics& diagnostics, const InputHealth& inputs = {}) noexcept;

  /// Answers at most one waiting request per service (lifecycle ones here, by the
  /// Lifecycle state machine) and returns the commands the nav2 services ask for, in `out`
  /// (at most kMaxCommandsPerPoll). set_initial_pose is validated like /initialpose (same
  /// filter, same rate limit, refused while not active). Every reply echoes the request
  /// header. Call it every publish-loop iteration; it does not wait.
  std::size_t poll_services(std::array<Command, kMaxCommandsPerPoll>& out) noexcept;
  [[nodiscard]] LifecycleState lifecycle_state() const noexcept;

  /// Periodic duties by the monotonic clock `now_ns`: the bond heartbeat (above). Call it
  /// every publish-loop iteration; it writes at most one sample per call.
  void tick(std::int64_t now_ns) noexcept;

  /// Takes the samples waiting on rt/initialpose, validates them (InitialPoseFilter, rate
  /// limit on the steady clock) and returns true with the first accepted one. Each rejection
  /// is logged (LogLevel::kWarn, naming the reason and the offending value) and counted.
  /// Call it every publish-loop iteration; it does not wait and takes at most 10 samples per
  /// call (the reader's depth), so a flood cannot hold the publish thread. While the
  /// lifecycle is not active every sample is refused (logged, counted as rejected).
  bool poll_initial_pose(InitialPoseRequest& out) noexcept;

  /// Reads each writer's match and offered-incompatible-QoS status; logs (kWarn) every new
  /// reader refused for incompatible QoS, naming the topic and the policy (e.g. an rviz2
  /// LaserScan display set to Reliable on best-effort rt/scan) and updates the match counters
  /// in stats(). A few microseconds; call it about once a second.
  void check_matches() noexcept;

  [[nodiscard]] PublisherStats stats() const noexcept;
  /// The normalised namespace ("" or e.g. "robot1") the topics were created in.
  [[nodiscard]] const std::string& ros_namespace() const noexcept;

 private:
  struct Impl;
  explicit Publisher(std::unique_ptr<Impl> impl);
  bool begin_particle_cloud(StampNs stamp_ns) noexcept;
  void add_particle(const Pose2& pose, double weight) noexcept;
  bool end_particle_cloud() noexcept;

  std::unique_ptr<Impl> impl_;
};

}  // namespace agriloc::dds
