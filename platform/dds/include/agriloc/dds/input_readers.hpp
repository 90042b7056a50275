#pragma once
// The daemon's DDS inputs: laser scans, odometry, the laser mount and the map from ROS 2
// topics, so agrilocd runs beside urg_node, a robot base driver and map_server instead of
// owning the devices (daemon.scan_source dds, daemon.odom_source dds_odom | dds_tf,
// dds.map_from_topic).
//
//   topic (DDS name)            type                    reader QoS
//   rt/<ns>/<scan_topic>        sensor_msgs/LaserScan   best effort, volatile, keep last 5
//                                                       (SensorDataQoS: matches best-effort
//                                                       and reliable writers)
//   rt/<ns>/<odom_topic>        nav_msgs/Odometry       best effort, volatile, keep last 50
//   rt/<ns>/tf                  tf2_msgs/TFMessage      reliable, volatile, keep last 100
//                                                       (tf2_ros listener; dds_tf only; ignores
//                                                       Cyclone writers of its own process, so
//                                                       not agrilocd's own map -> odom)
//   rt/<ns>/tf_static           tf2_msgs/TFMessage      reliable, transient local, keep last 100
//                                                       (tf2_ros StaticListenerQoS)
//   rt/<ns>/<map_topic>         nav_msgs/OccupancyGrid  reliable, transient local, keep last 1
//                                                       (as map_server publishes it)
//
// MOUNT. At start-up ScanReader::wait_for_mount() collects tf_static until base_frame_id is
// linked to laser_frame_id, through any chain of static frames, composed in 3D. An empty
// laser_frame_id is the frame of the first scan received (what nav2_amcl does); that scan
// is dropped. A laser plane
// within dds.max_laser_tilt_rad of level is accepted, upside down included (laser z axis
// pointing down: its beams are mirrored, so the estimator sees the scan a level laser with
// the mount's yaw would see); a more tilted mount is refused with the tilt named. The
// estimator uses the planar part (x, y, yaw) as laser.base_T_laser. The mount is fixed from
// then on; a different one published later is counted (mounts_changed) and not applied.
//
// ODOMETRY from rt/<ns>/tf (dds_tf): the odom_frame_id -> base_frame_id transform of each
// TFMessage that carries it; the twist is the finite difference to the previous one
// (map->odom and every other transform are ignored).
//
// DECODING. Samples are taken serialized (dds_takecdr) and decoded by agriloc::bag::cdr,
// the same decoders `agriloc replay --bag` uses, into fixed structs owned by the reader,
// so a scan read from DDS and the same scan read from a bag give the same LaserScan.
//
// THREAD CONTRACT. create(), wait_for_mount() and receive_map() run at start-up on the main
// thread (they allocate and may wait). After that a ScanReader is used by one thread (the
// daemon's scan source) and an OdomReader by one thread (the odometry source); both may
// share a participant (Cyclone's API is thread-safe across entities).
// MEMORY. wait(), take() and the stats allocate nothing of agriloc's (proved by
// tests/platform/daemon/dds_source_alloc_test). Cyclone allocates each received sample's
// serialized copy on its receive thread and frees it when the reader takes it; see
// docs/dds.md for the full list.
// FAULTS (wrong frame, undecodable sample, too many beams, NaN) are counted, never fatal.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/dds/dds_params.hpp"
#include "agriloc/dds/inputs.hpp"
#include "agriloc/dds/wire.hpp"
#include "dds/dds.h"

namespace agriloc::dds {

/// Counters of one reader, written by its thread, readable from any (relaxed atomics).
struct InputReaderStats {
  std::atomic<std::uint64_t> taken{0};       ///< samples converted and handed on
  std::atomic<std::uint64_t> undecodable{0}; ///< CDR that did not decode (truncated, XCDR2, too long)
  std::atomic<std::uint64_t> wrong_frame{0}; ///< header / child frames not the configured ones
  std::atomic<std::uint64_t> invalid{0};     ///< NaN, bad angle increment, out-of-order stamps
  std::atomic<std::uint64_t> ignored{0};     ///< tf messages without odom -> base (dds_tf)
  std::atomic<std::uint64_t> mounts_changed{0};  ///< tf_static mounts differing from the one in use
};

/// One Cyclone participant for the inputs (start-up; errors name the Cyclone call).
[[nodiscard]] tl::expected<Entity, std::string> create_input_participant(const DdsParams& params);

class ScanReader {
 public:
  /// Readers for rt/<ns>/<scan_topic> and rt/<ns>/tf_static on `participant`.
  [[nodiscard]] static tl::expected<std::unique_ptr<ScanReader>, std::string> create(dds_entity_t participant,
                                                                                     const DdsParams& params);
  ~ScanReader();
  ScanReader(const ScanReader&) = delete;
  ScanReader& operator=(const ScanReader&) = delete;

  /// Start-up: the base -> laser mount from tf_static, waiting at most `timeout_s`. The error
  /// names the frames, the topic and what tf_static did carry (or that nothing came).
  [[nodiscard]] tl::expected<LaserMount, std::string> wait_for_mount(double timeout_s);
  /// The laser frame scans must carry (learned from the first scan when configured empty).
  [[nodiscard]] const std::string& laser_frame() const noexcept;
  /// Blocks until a scan is waiting or `timeout_ns` passed; true if one is waiting.
  bool wait(std::int64_t timeout_ns) noexcept;
  /// Takes the next waiting scan and converts it (mirrored for an upside-down mount); false
  /// when none is waiting. Rejected samples are counted and skipped.
  bool take(LaserScan& out) noexcept;
  /// Writers matched on the scan topic (for "no publisher" diagnostics).
  [[nodiscard]] std::uint32_t matched_writers() const noexcept;
  [[nodiscard]] const InputReaderStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const std::string& topic_name() const noexcept { return topic_; }
  /// The scan and tf_static readers (for ros_discovery_info).
  void append_readers(std::vector<dds_entity_t>& out) const;

 private:
  struct Impl;
  explicit ScanReader(std::unique_ptr<Impl> impl);
  void check_tf_static() noexcept;
  std::unique_ptr<Impl> impl_;
  InputReaderStats stats_;
  std::string topic_;
};

class OdomReader {
 public:
  /// nav_msgs/Odometry on rt/<ns>/<odom_topic> (`from_tf` false) or the odom -> base
  /// transform on rt/<ns>/tf (`from_tf` true; `tf_from_own_process` also reads rt/tf
  /// writers of this process, which only a test wants).
  [[nodiscard]] static tl::expected<std::unique_ptr<OdomReader>, std::string> create(
      dds_entity_t participant, const DdsParams& params, bool from_tf, bool tf_from_own_process = false);
  ~OdomReader();
  OdomReader(const OdomReader&) = delete;
  OdomReader& operator=(const OdomReader&) = delete;

  bool wait(std::int64_t timeout_ns) noexcept;
  /// Takes samples until one converts into `out`; false when none is waiting.
  bool take(OdometrySample& out) noexcept;
  [[nodiscard]] std::uint32_t matched_writers() const noexcept;
  [[nodiscard]] const InputReaderStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const std::string& topic_name() const noexcept { return topic_; }
  /// The odometry (or tf) reader (for ros_discovery_info).
  void append_readers(std::vector<dds_entity_t>& out) const;

 private:
  struct Impl;
  explicit OdomReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  InputReaderStats stats_;
  std::string topic_;
};

/// Start-up: the map on rt/<ns>/<map_topic> (transient local: map_server's latched map),
/// waiting at most `timeout_s`; more than `max_cells` cells, a non-positive resolution, a
/// rotated origin, or data of the wrong length is an error naming the topic and the field.
[[nodiscard]] tl::expected<OccupancyGrid, std::string> receive_map(dds_entity_t participant, const DdsParams& params,
                                                                   double timeout_s, std::int64_t max_cells);

/// A nav_msgs/OccupancyGrid as agriloc's grid (same convention; exposed for tests).
/// Values outside [-1, 100] are read as unknown.
[[nodiscard]] tl::expected<OccupancyGrid, std::string> grid_from_message(const nav_msgs_msg_dds__OccupancyGrid_& m,
                                                                         std::int64_t max_cells);

}  // namespace agriloc::dds
