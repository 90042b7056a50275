#pragma once
// The links of the daemon's data path: the messages that travel between the
// stages, the queues and doorbells they travel on, and the counters a stage
// publishes for the others to read.
//
//   scan source --ScanMsg--> EstimatorInbox::scans --+
//   odom source --OdometrySample--> ::odometry -------+--> estimator thread
//   publish thread --dds::Command-------> ::reinit --+        |
//                                                              | PoseMsg
//   scan source --LaserScan (dds.publish_scan)--+              v
//   odom source --OdometrySample (publish_odom)-+--> PublishInbox (poses, scans, odometry, cloud)
//   estimator --PoseMsg--> PoseRecordQueue --> supervision (TUM, state file)
//
// Ownership: the wiring (daemon.cpp) owns every link and hands each stage
// references to the ones it reads or writes; stages own everything else.
// Every queue is single-producer single-consumer with the overflow policy
// written at its member. Messages are trivially copyable with fixed arrays.
// Allocation: all at start-up (constructors, capacities from the
// configuration); nothing here allocates after that.
// Frames: poses are map_T_base, odometry odom_T_base; stamps are the sensor
// time base (scan stamps), queue times the monotonic clock.

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <type_traits>

#include "agriloc/core/types.hpp"
#include "agriloc/dds/initial_pose.hpp"
#include "agriloc/dds/ros_node.hpp"
#include "agriloc/dds/publisher.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/runtime/doorbell.hpp"
#include "agriloc/runtime/runtime_params.hpp"
#include "agriloc/runtime/spsc_queue.hpp"

namespace agriloc::daemon {

inline constexpr std::int64_t kMs = 1'000'000;
inline constexpr std::size_t kReinitQueueCapacity = 4;
inline constexpr std::size_t kRecordQueueCapacity = 4096;  ///< estimator -> supervision (TUM, state file)
inline constexpr std::size_t kPublishScanQueueCapacity = 2;
/// Odometry samples waiting for the publish thread (dds.publish_odom): 8 samples
/// = 160 ms of Husky odometry, far more than one publish-loop iteration.
inline constexpr std::size_t kPublishOdomQueueCapacity = 8;

/// Unpaced replay: a push will succeed. The slot the consumer may still be
/// copying out of is the one just behind the head, so one slot is kept free.
template <typename T>
bool has_room(const runtime::SpscQueue<T>& q) noexcept {
  return q.size() + 1 < std::max<std::size_t>(q.capacity(), 2);
}

/// Scan as queued by a scan source: the scan plus when its first byte came
/// in and when it was queued (both monotonic).
struct ScanMsg {
  LaserScan scan;
  std::int64_t received_ns{0};
  std::int64_t arrival_ns{0};
};
static_assert(std::is_trivially_copyable_v<ScanMsg>);

/// What the estimator hands to the publisher and the supervision.
struct PoseMsg {
  PoseEstimate estimate{};
  Pose2 odom_T_base{};
  std::array<double, 3> std_dev{};
  double ndt_score{0.0};
  double ndt_inlier_fraction{0.0};  ///< diagnostics' ndt_score (fitness in [0, 1])
  double eig_along{0.0};            ///< NDT translation information, weak / strong axis
  double eig_cross{0.0};
  bool ndt_ran{false};
  std::int32_t particles{0};
  // Multi-hypothesis search (global localisation, lost belief): the candidate
  // poses for the diagnostics topic, best first (at most 8 travel).
  std::array<localizer::PoseCandidate, dds::kMaxDiagnosticsCandidates> candidates{};
  std::int32_t candidate_count{0};
  bool search_active{false};
  double search_lead_nats{0.0};
  /// runtime::Integrity of this pose, its DegradedInput bits and since when
  /// (sensor time base); the covariance is already inflated when degraded.
  std::uint8_t integrity{0};
  std::uint8_t degraded_inputs{0};
  std::int64_t integrity_since_ns{0};
  std::int64_t received_ns{0};  ///< monotonic: the scan's first byte
  std::int64_t queued_ns{0};    ///< monotonic: pose queued for publishing
};
static_assert(std::is_trivially_copyable_v<PoseMsg>);

/// Particle snapshot handed from the estimator to the publish thread: one
/// preallocated slot (capacity amcl.max_particles, 0 when the cloud is off).
/// The estimator fills it only while `full` is false and then releases it;
/// the publish thread reads it only while `full` is true and then clears it.
/// A snapshot due while the previous one is still unread is dropped and
/// counted (the estimator never waits).
struct CloudSlot {
  std::unique_ptr<dds::WeightedPose[]> particles;
  std::size_t capacity{0};
  std::size_t count{0};
  StampNs stamp_ns{0};
  std::atomic<bool> full{false};
};

/// Run-wide flags: written by the wiring / supervision (main thread) and
/// Daemon's public calls, read by every thread.
struct RunControl {
  std::atomic<bool> stop{false};
  std::atomic<bool> input_ended{false};  ///< replayed input over: the merger flushes, queues drain
};

/// Everything the estimator thread consumes.
struct EstimatorInbox {
  explicit EstimatorInbox(const runtime::RuntimeParams& d)
      : scans(static_cast<std::size_t>(d.scan_queue_capacity)),
        odometry(static_cast<std::size_t>(d.odom_queue_capacity)),
        reinit(kReinitQueueCapacity) {}
  runtime::SpscQueue<ScanMsg> scans;            ///< scan source -> estimator; drop oldest (counted)
  runtime::SpscQueue<OdometrySample> odometry;  ///< odometry source -> estimator; reject newest (counted)
  /// publish thread -> estimator: /initialpose and the nav2 services; reject newest (logged)
  runtime::SpscQueue<dds::Command> reinit;
  runtime::Doorbell bell;                       ///< rung by every producer above
  /// Written by the estimator: a scan waits in the merger, so odometry rings
  /// the doorbell (else it only pokes it and is merged with the next scan).
  std::atomic<bool> wants_odom{true};
  /// Written by the live sources: stamps the StampGuard found jumping or
  /// out of line (the estimator degrades integrity to "clock" for a while).
  std::atomic<std::uint64_t> clock_faults{0};
};

/// Everything the publish thread consumes.
struct PublishInbox {
  PublishInbox(const runtime::RuntimeParams& d, std::size_t cloud_capacity)
      : poses(static_cast<std::size_t>(d.pose_queue_capacity)),
        scans(kPublishScanQueueCapacity),
        odometry(kPublishOdomQueueCapacity) {
    if (cloud_capacity > 0) {
      cloud.capacity = cloud_capacity;
      cloud.particles = std::make_unique<dds::WeightedPose[]>(cloud_capacity);
    }
  }
  runtime::SpscQueue<PoseMsg> poses;    ///< estimator -> publish; drop oldest
  runtime::SpscQueue<LaserScan> scans;  ///< scan source -> publish (dds.publish_scan); drop oldest
  runtime::SpscQueue<OdometrySample> odometry;  ///< odometry source -> publish (dds.publish_odom); drop oldest
  CloudSlot cloud;                      ///< estimator -> publish (see CloudSlot)
  runtime::Doorbell bell;               ///< rung by both producers
};

/// estimator -> supervision: every pose for the TUM trajectory and the state
/// file; reject newest when full (the supervision drains it every 50 ms).
using PoseRecordQueue = runtime::SpscQueue<PoseMsg>;

/// Written by the sources (one writer each), read by the publish thread
/// (diagnostics rates) and the supervision (health, STATUS=).
struct InputCounters {
  std::atomic<std::uint64_t> scans_received{0};
  std::atomic<std::int64_t> last_scan_ns{0};  ///< monotonic: last scan queued
  std::atomic<std::uint64_t> odom_received{0};
  std::atomic<std::int64_t> last_odom_ns{0};  ///< monotonic: last odometry sample queued
  std::atomic<bool> last_odom_degraded{false};
};

/// Written by the estimator thread, read by any (publish diagnostics,
/// supervision, Daemon's public getters).
struct EstimatorStatus {
  std::atomic<std::uint64_t> scans_processed{0};
  std::atomic<std::uint64_t> deadline_misses{0};
  std::atomic<std::uint64_t> degraded_scans{0};
  std::atomic<int> degrade_level{0};
  std::atomic<std::int64_t> particle_cap{0};  ///< cap of the current level, 0 = none
  std::atomic<int> beam_stride{1};            ///< beam stride of the current level
  std::atomic<bool> ndt_skipped{false};       ///< the current level skips NDT
  std::atomic<std::uint8_t> state{0};         ///< LocalizationState of the last pose
  std::atomic<bool> drained{false};           ///< input ended and every queued scan processed
};

}  // namespace agriloc::daemon
