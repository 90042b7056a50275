#pragma once
// PublishStage: the publish thread, the daemon's only DDS writer.
//
// Each pose from PublishInbox::poses goes out as rt/amcl_pose + tf, each scan
// from PublishInbox::scans as rt/scan (dds.publish_scan), a filled
// CloudSlot as rt/particle_cloud, each sample from PublishInbox::odometry as
// rt/odom + tf odom -> base_link (dds.publish_odom). Once a second (kDiagnosticsPeriodNs) it
// sends rt/agriloc/diagnostics: state and pose std of the last pose, scan /
// odometry rates over that second (InputCounters), processed / dropped
// scans and deadline misses (EstimatorStatus, EstimatorInbox::scans), the
// NDT inlier fraction as ndt_score and observability = NDT weak-axis
// information / strong-axis information; then Publisher::check_matches().
// /initialpose requests and the nav2 service calls (Publisher::poll_services)
// go to EstimatorInbox::reinit as dds::Commands (full: dropped and logged),
// ringing the estimator; Publisher::tick writes the bond heartbeat. With dds.enabled false the thread still
// drains its inbox (poses are timed for the report) and writes nothing.
//
// Thread rules: the constructor (start-up, main thread) creates the DDS
// participant and throws std::runtime_error("dds: ...") on failure. run() is
// the publish thread's body; it sleeps on PublishInbox::bell (at most
// kPublishIdleWaitNs, which also paces the /initialpose poll). fill() after
// that thread was joined.
// Allocation: the publisher's buffers at construction (max_particles for the
// cloud); run() allocates once at its start (a scan buffer) and then not.
// Frames: poses map_T_base (tf map -> odom from odom_T_base), stamps the
// scan's.

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>

#include "agriloc/config/config.hpp"
#include "agriloc/daemon/report.hpp"
#include "agriloc/dds/publisher.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "latency_histogram.hpp"
#include "links.hpp"

namespace agriloc::daemon {

class PublishStage {
 public:
  PublishStage(const config::Config& cfg, const dds::MapBounds& bounds, PublishInbox& in, EstimatorInbox& estimator,
               const InputCounters& inputs, const EstimatorStatus& status, const RunControl& run,
               std::span<const dds_entity_t> input_readers = {});  ///< DDS inputs, for ros_discovery_info
  ~PublishStage();
  PublishStage(const PublishStage&) = delete;
  PublishStage& operator=(const PublishStage&) = delete;

  /// True when DDS is on (a publisher exists).
  [[nodiscard]] bool enabled() const noexcept { return pub_ != nullptr; }
  /// Publish thread body: until RunControl::stop.
  void run(runtime::Heartbeat& h) noexcept;
  /// stage_publish, end_to_end, particle clouds published, diagnostics.
  void fill(DaemonReport& r) const;

 private:
  class Log;
  void publish_diagnostics(std::int64_t now, const PoseMsg* last) noexcept;

  const config::Config& cfg_;
  PublishInbox& in_;
  EstimatorInbox& estimator_;
  const InputCounters& inputs_;
  const EstimatorStatus& status_;
  const RunControl& run_;
  std::unique_ptr<Log> log_;
  std::unique_ptr<dds::Publisher> pub_;
  Histogram stage_publish_;  ///< pose queued -> written
  Histogram end_to_end_;     ///< first byte -> written
  std::uint64_t clouds_published_{0};
  std::uint64_t diagnostics_published_{0};
  // Diagnostics rates over the last period.
  dds::LocalizationDiagnostics diag_{};
  std::int64_t diag_t0_{0};
  std::uint64_t diag_scans0_{0};
  std::uint64_t diag_odom0_{0};
};

}  // namespace agriloc::daemon
