#pragma once
// DDS sources: scans and odometry from ROS 2 topics, next to ScipSource and
// CanSource, chosen by daemon.scan_source dds and daemon.odom_source
// dds_odom | dds_tf (topics, QoS and conversions: agriloc/dds/input_readers.hpp).
//
//   DdsScanSource   rt/<ns>/<dds.scan_topic> LaserScan        -> ScanOutlet  (thread "scip")
//   DdsOdomSource   rt/<ns>/<dds.odom_topic> Odometry, or the
//                   odom -> base transform on rt/<ns>/tf      -> OdomOutlet  (thread "can")
//
// Start-up (open_dds_inputs(), main thread, before the estimator is built):
// one participant for every input, the laser mount from tf_static (it
// replaces laser.base_T_laser, logged), and with dds.map_from_topic the map
// from rt/<ns>/<dds.map_topic>; both waits are bounded by dds.input_wait_s
// and fail start-up with a message naming the topic, the frames and what
// was received.
//
// Run: each source thread blocks on its reader's waitset (at most
// kDdsWaitNs, so it beats its heartbeat), takes every waiting sample and
// pushes it. Stamps are the messages' header stamps (ROS time, sim time from
// a bag player included), never checked against the host clock: both inputs
// are on the same time base, which is all the merger needs. Staleness goes
// through the same supervision as SCIP and CAN (the outlets' counters); the
// source adds one log line naming the topic and its matched publishers when
// its input goes silent for daemon.scan_timeout_s / odom_timeout_s, and one
// when it is back. A DDS input never ends, except with
// daemon.exit_at_end_of_input after daemon.end_of_input_timeout_s of
// silence following the first sample (a bag played into the daemon).
// Thread rules and allocation: see source.hpp (nothing after mark_started:
// the reader takes into fixed buffers; tests/platform/daemon/dds_source_alloc_test).

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>

#include "agriloc/config/config.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/dds/input_readers.hpp"
#include "source.hpp"

namespace agriloc::daemon {

inline constexpr std::int64_t kDdsWaitNs = 50 * kMs;  ///< longest waitset wait (heartbeat period)

/// What open_dds_inputs() set up; owned by the wiring, outlives the sources.
struct DdsInputSet {
  dds::Entity participant;
  std::unique_ptr<dds::ScanReader> scan;  ///< scan_source dds
  std::unique_ptr<dds::OdomReader> odom;  ///< odom_source dds_odom / dds_tf
  std::optional<OccupancyGrid> map;       ///< dds.map_from_topic
};

/// True if the configuration reads any DDS input.
[[nodiscard]] bool uses_dds_inputs(const config::Config& cfg) noexcept;
/// Start-up: the readers the configuration asks for, the mount (written into
/// cfg.laser.base_T_laser) and the map; nullptr when no DDS input is used.
/// Throws std::runtime_error "dds: ..." naming the topic.
[[nodiscard]] std::unique_ptr<DdsInputSet> open_dds_inputs(config::Config& cfg);

class DdsScanSource final : public Source {
 public:
  DdsScanSource(const config::Config& cfg, ScanOutlet& out, dds::ScanReader& reader, const RunControl& run);
  [[nodiscard]] runtime::ThreadId thread() const noexcept override { return runtime::ThreadId::kScip; }
  void run(runtime::Heartbeat& h) noexcept override;
  void fill(DaemonReport& r) const override;
  [[nodiscard]] bool ended(std::int64_t now_ns) const noexcept override;

 private:
  const runtime::RuntimeParams& d_;
  std::string laser_frame_;
  ScanOutlet& out_;
  dds::ScanReader& reader_;
  const RunControl& run_;
  std::unique_ptr<ScanMsg> msg_ = std::make_unique<ScanMsg>();
  std::atomic<std::int64_t> last_ns_{0};  ///< monotonic: last scan pushed, 0 = none yet
};

class DdsOdomSource final : public Source {
 public:
  DdsOdomSource(const config::Config& cfg, OdomOutlet& out, dds::OdomReader& reader, const RunControl& run);
  [[nodiscard]] runtime::ThreadId thread() const noexcept override { return runtime::ThreadId::kCan; }
  void run(runtime::Heartbeat& h) noexcept override;
  void fill(DaemonReport& r) const override;
  [[nodiscard]] bool ended(std::int64_t now_ns) const noexcept override;

 private:
  const runtime::RuntimeParams& d_;
  OdomOutlet& out_;
  dds::OdomReader& reader_;
  const RunControl& run_;
  std::atomic<std::int64_t> last_ns_{0};
};

}  // namespace agriloc::daemon
