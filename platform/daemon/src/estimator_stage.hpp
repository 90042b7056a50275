#pragma once
// EstimatorStage: the estimator thread. It owns the Localizer (AMCL + NDT,
// every particle buffer), est-helper (runtime::ChunkHelper, sharing AMCL's
// per-particle scoring on a second CPU), the per-scan deadline and the
// degradation ladder.
//
// Each loop: /initialpose requests re-initialise the filter; MergeStage takes
// the queued odometry and scans and releases merged inputs in stamp order;
// for each, process(): the pose first (Localizer::process_pose; with
// publish_before_update the filter update of that scan waits for finish(),
// after the pose is queued), the PoseMsg to the publish stage and the pose
// record, then finish(), a particle-cloud snapshot when due, the accounting.
// Then it waits on EstimatorInbox::bell: it sleeps until kPreSpinNs before
// the next scan is due (ScanArrivals) and spins until kPostSpinNs after it.
//
// Deadline (daemon.deadline_ms, default 10 ms; set_deadline_ms() at run
// time): from the moment the source queued the scan until the pose is queued
// for publishing; misses are counted (EstimatorStatus::deadline_misses).
// Degradation (daemon.adaptive_degradation): DegradationLadder on the
// measured compute times (the costlier of scans with and without an AMCL
// filter update decides), applied as a localizer::Budget: fewer beams
// (a strided copy of the scan), a particle cap, NDT skipped. Every scan is
// still processed and published.
//
// Thread rules: the constructor and start_helper() run at start-up on the
// main thread (they throw std::runtime_error naming the map or the
// configuration key); run() is the estimator thread's body; set_deadline_ms()
// from any thread; fill() after the thread was joined.
// Allocation: everything at construction; run() allocates nothing (proven
// by the replay tests' allocation counter).
// Frames: poses map_T_base, odometry odom_T_base, scans in the laser frame
// (base_T_laser from the laser configuration).

#include <atomic>
#include <cstdint>
#include <memory>
#include <sys/resource.h>

#include "agriloc/config/config.hpp"
#include "agriloc/daemon/daemon.hpp"
#include "agriloc/dds/initial_pose.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/runtime/chunk_helper.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/integrity.hpp"
#include "agriloc/runtime/merger.hpp"
#include "agriloc/runtime/state_file.hpp"
#include "degradation_ladder.hpp"
#include "agriloc/core/occupancy_grid.hpp"
#include "links.hpp"
#include "merge_stage.hpp"
#include "scan_latency.hpp"

namespace agriloc::daemon {

class EstimatorStage {
 public:
  EstimatorStage(const config::Config& cfg, const DaemonHooks& hooks, EstimatorInbox& in, MergeStage& merge,
                 PublishInbox& publish, PoseRecordQueue& records, EstimatorStatus& status, const RunControl& run,
                 OccupancyGrid* map = nullptr);  ///< map: taken instead of loading map.yaml (rt/map)
  ~EstimatorStage();
  EstimatorStage(const EstimatorStage&) = delete;
  EstimatorStage& operator=(const EstimatorStage&) = delete;

  /// The map's extent (for /initialpose checks) and the resolved start pose.
  [[nodiscard]] const dds::MapBounds& map_bounds() const noexcept { return map_bounds_; }
  [[nodiscard]] const runtime::StartPose& start() const noexcept { return start_; }
  /// runtime::map_hash() of the map (what the state file records).
  [[nodiscard]] std::uint64_t map_hash() const noexcept { return map_hash_; }
  /// Start est-helper (daemon.estimator_helper; needs two CPUs, and not with
  /// cpu_affinity == io_cpu_affinity): main thread, before run().
  void start_helper();
  /// The estimator thread's body: until RunControl::stop.
  void run(runtime::Heartbeat& h) noexcept;
  /// The per-scan budget [ms], clamped to [0.1, 1000] (any thread).
  void set_deadline_ms(double ms) noexcept;
  /// Latency, deadline, degradation, est-helper and thread figures.
  void fill(DaemonReport& r) const;

 private:
  void process(const runtime::MergedInput& in) noexcept;
  [[nodiscard]] const LaserScan& degraded(const LaserScan& scan) noexcept;
  void apply_level() noexcept;
  void hand_over_cloud(const PoseEstimate& e) noexcept;
  void tell_helper() noexcept;
  void wait_for_input(std::uint32_t seen) noexcept;
  void injected_stall() noexcept;

  const config::Config& cfg_;
  const DaemonHooks& hooks_;
  EstimatorInbox& in_;
  MergeStage& merge_;
  PublishInbox& publish_;
  PoseRecordQueue& records_;
  EstimatorStatus& status_;
  const RunControl& run_;

  dds::MapBounds map_bounds_{};
  std::unique_ptr<localizer::Localizer> loc_;
  runtime::ChunkHelper helper_;  ///< after loc_: stopped before loc_ goes
  /// est-helper is woken by process() for each filter update that follows an
  /// early pose; otherwise it is told the window around each scan (expect()).
  bool helper_woken_per_update_{false};
  runtime::StartPose start_;
  std::uint64_t map_hash_{0};
  /// On the sensor time base: a scan's stamp against the newest odometry stamp.
  runtime::IntegrityMonitor integrity_{};
  StampNs prev_scan_stamp_ns_{0};          ///< stamp of the previous processed scan (laser gaps)
  std::uint64_t clock_faults_seen_{0};     ///< EstimatorInbox::clock_faults at the last scan
  StampNs last_clock_fault_stamp_ns_{0};   ///< scan stamp at which the last clock fault was seen
  std::uint64_t integrity_degraded_scans_{0};
  std::array<std::uint64_t, 4> integrity_scans_{};
  StampNs last_tracking_stamp_ns_{0};

  std::atomic<std::int64_t> budget_ns_{0};
  DegradationLadder ladder_;
  std::int64_t particle_cap_{0};  ///< effective cap of the current level (0 = none)
  std::unique_ptr<LaserScan> degraded_scan_ = std::make_unique<LaserScan>();
  ScanLatency latency_;
  std::uint64_t beam_reduced_{0};
  std::uint64_t particle_limited_{0};
  std::uint64_t ndt_skipped_{0};
  std::uint64_t early_poses_{0};       ///< poses queued before their scan's filter update
  std::uint64_t late_corrections_{0};  ///< LocalizerOutput::late_corrections_total
  std::array<std::uint64_t, kLadder.size()> level_scans_{};
  std::array<double, kLadder.size()> level_particles_{};

  // Particle cloud: estimator-owned rate limiter (mirrors Publisher::particle_cloud_due).
  StampNs cloud_period_ns_{0};  ///< 0: particle cloud off
  StampNs cloud_last_ns_{0};
  bool cloud_have_last_{false};
  std::uint64_t clouds_dropped_{0};

  bool injected_stall_done_{false};
  rusage ru0_{};
  rusage ru1_{};
};

}  // namespace agriloc::daemon
