#include "estimator_stage.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <unistd.h>

#include "agriloc/mapstore/map_source.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/threads.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;

constexpr std::int64_t kEstimatorIdleWaitNs = 20 * kMs;  ///< doorbell wait when idle
constexpr std::int64_t kEstimatorSpinNs = 100'000;       ///< spin before sleeping (hand-off without a futex wake)
// Predictive spin: scans come at a steady rate, so the estimator sleeps until
// kPreSpinNs before the next scan is due (last arrival + the mean period) and
// spins from then until kPostSpinNs after it. A sleeping (virtual) CPU can take
// a millisecond to wake; a spinning one takes the scan at once. Costs about
// (pre + post) / period of the estimator's CPU (12 % at 40 Hz). Arrivals
// measured against the prediction: p99 0.9 ms, p99.9 1.7 ms late.
constexpr std::int64_t kPreSpinNs = 2 * kMs;
constexpr std::int64_t kPostSpinNs = 3 * kMs;
constexpr std::int64_t kHelperLeadNs = 3 * kMs / 2;  ///< est-helper awake this long before a scan is due
constexpr std::int64_t kHelperTailNs = kMs;          ///< ... and until this long after the estimator's window
constexpr std::int64_t kHelperJobNs = 3 * kMs;       ///< est-helper woken for a filter update spins this long
constexpr std::int64_t kNominalScanPeriodNs = 25 * kMs;  ///< UTM-30LX, until the rate is measured
constexpr std::int64_t kLogBurstNs = 2'000 * kMs;        ///< hot-path log rate limit

std::int64_t read_status_kib(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(key);
  while (std::getline(in, line))
    if (line.compare(0, n, key) == 0) return std::strtoll(line.c_str() + n, nullptr, 10);
  return 0;
}

}  // namespace

EstimatorStage::EstimatorStage(const config::Config& cfg, const DaemonHooks& hooks, EstimatorInbox& in,
                               MergeStage& merge, PublishInbox& publish, PoseRecordQueue& records,
                               EstimatorStatus& status, const RunControl& run, OccupancyGrid* topic_map)
    : cfg_(cfg), hooks_(hooks), in_(in), merge_(merge), publish_(publish), records_(records), status_(status),
      run_(run) {
  budget_ns_.store(static_cast<std::int64_t>(cfg.daemon.deadline_ms * 1e6));
  // Map and estimator (every particle buffer is allocated here).
  const std::int64_t rss0 = read_status_kib("VmRSS:");
  OccupancyGrid map = topic_map != nullptr ? std::move(*topic_map)
                                           : mapstore::load_occupancy(cfg.map.yaml, cfg.map.max_cells);  // YAML or .agrimap
  const std::int64_t rss_map = read_status_kib("VmRSS:");
  loc_ = std::make_unique<localizer::Localizer>(map, cfg.amcl, cfg.ndt, cfg.localizer, cfg.laser);
  const std::int64_t rss_loc = read_status_kib("VmRSS:");
  map_bounds_ = dds::MapBounds::from_grid(map);
  runtime::log(LogLevel::kInfo, "map %s: %d x %d cells (%.1f MiB); estimator %.1f MiB; RSS %.1f MiB",
               topic_map != nullptr ? cfg.dds.map_topic.c_str() : cfg.map.yaml.c_str(), map.width(), map.height(), static_cast<double>(rss_map - rss0) / 1024.0,
               static_cast<double>(rss_loc - rss_map) / 1024.0, static_cast<double>(rss_loc) / 1024.0);
  // The start pose is checked against the map (a configured initial_pose off
  // it or inside an obstacle fails start-up, and so `agrilocd --check`).
  start_ = runtime::resolve_start_pose(cfg.daemon, runtime::wall_ns(), map);
  map_hash_ = runtime::map_hash(map);
  map = OccupancyGrid{};  // the estimator keeps what it needs (likelihood field, NDT map)
  if (start_.source == runtime::StartPoseSource::kGlobal) loc_->init_global();
  else loc_->init_gaussian(start_.map_T_base, start_.cov);
  if (publish_.cloud.capacity > 0)
    cloud_period_ns_ = static_cast<StampNs>(std::llround(1e9 / cfg.dds.particle_cloud_rate_hz));
}

EstimatorStage::~EstimatorStage() = default;

void EstimatorStage::start_helper() {
  const runtime::RuntimeParams& d = cfg_.daemon;
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  if (cpus < 2) {
    runtime::log(LogLevel::kNotice, "estimator_helper: %ld CPU online, AMCL's sensor update stays on the estimator", cpus);
    return;
  }
  if (d.cpu_affinity >= 0 && d.cpu_affinity == d.io_cpu_affinity) {
    runtime::log(LogLevel::kNotice, "estimator_helper: cpu_affinity == io_cpu_affinity, no helper thread");
    return;
  }
  std::string err;
  std::string warning;
  if (!helper_.start(runtime::kEstimatorHelperSpec, d, err, warning)) {
    runtime::log(LogLevel::kWarning, "estimator_helper: %s; AMCL's sensor update stays on the estimator", err.c_str());
    return;
  }
  if (!warning.empty()) runtime::log(LogLevel::kWarning, "%s", warning.c_str());
  loc_->amcl().set_parallel(&helper_);
  helper_woken_per_update_ = loc_->publishes_before_update();
}

void EstimatorStage::set_deadline_ms(double ms) noexcept {
  budget_ns_.store(static_cast<std::int64_t>(std::clamp(ms, 0.1, 1000.0) * 1e6), std::memory_order_relaxed);
}

void EstimatorStage::run(runtime::Heartbeat& h) noexcept {
  dds::Command cmd;
  runtime::MergedInput in;
  runtime::RateLimit reinit_log(kLogBurstNs);
  getrusage(RUSAGE_THREAD, &ru0_);
  h.mark_started();
  while (!run_.stop.load(std::memory_order_relaxed)) {
    const std::uint32_t seen = in_.bell.value();
    bool work = false;
    while (in_.reinit.try_pop(cmd)) {
      switch (cmd.kind) {
        case dds::CommandKind::kSetPose: {
          const dds::InitialPoseRequest& req = cmd.pose;
          loc_->init_gaussian(req.map_T_base, req.cov);
          if (reinit_log.allow(runtime::monotonic_ns()))
            runtime::log(LogLevel::kNotice, "re-initialised at (%.3f, %.3f, %.3f) from /initialpose or set_initial_pose",
                         req.map_T_base.x, req.map_T_base.y, req.map_T_base.yaw);
          break;
        }
        case dds::CommandKind::kGlobalLocalization:
          loc_->init_global();
          runtime::log(LogLevel::kNotice, "global localisation requested (reinitialize_global_localization)");
          break;
        case dds::CommandKind::kNoMotionUpdate:
          loc_->amcl().request_update();  // the next scan runs the filter update without motion
          break;
      }
      work = true;
    }
    if (merge_.take()) work = true;
    const bool ended = run_.input_ended.load(std::memory_order_acquire);
    if (ended) merge_.flush();
    bool processed = false;
    while (merge_.next(in)) {
      process(in);
      work = processed = true;
    }
    if (processed) tell_helper();
    if (ended && !work && in_.scans.empty()) status_.drained.store(true, std::memory_order_release);
    injected_stall();
    h.beat();
    in_.wants_odom.store(merge_.waiting_scans() > 0, std::memory_order_seq_cst);
    if (!work) wait_for_input(seen);
  }
  getrusage(RUSAGE_THREAD, &ru1_);
  h.mark_finished();
}

// Paper order (the filter update before the pose): tell est-helper when the
// next filter update may come (around the next scan) so it is awake then:
// run() itself never wakes it. With publish_before_update, process() wakes it
// when a pose is out and its update is next.
void EstimatorStage::tell_helper() noexcept {
  if (!helper_.running() || helper_woken_per_update_) return;
  const ScanArrivals& a = merge_.arrivals();
  const std::int64_t due = a.predicted_ns();
  if (due > 0 && loc_->amcl().particles().size() >= amcl::Amcl::kParallelMinParticles)
    helper_.expect(due - kHelperLeadNs, due + kPostSpinNs + kHelperTailNs, static_cast<std::int64_t>(a.period_ns()));
  else
    helper_.expect(0, 0, 0);
}

// Fault injection (watchdog test): a hung estimator, no heartbeat for
// stall_estimator_ms once stall_estimator_after_scans were processed.
void EstimatorStage::injected_stall() noexcept {
  if (hooks_.stall_estimator_ms <= 0 || injected_stall_done_ ||
      status_.scans_processed.load(std::memory_order_relaxed) < hooks_.stall_estimator_after_scans)
    return;
  injected_stall_done_ = true;
  const std::int64_t until = runtime::monotonic_ns() + hooks_.stall_estimator_ms * kMs;
  while (runtime::monotonic_ns() < until && !run_.stop.load(std::memory_order_relaxed)) runtime::sleep_ns(kMs);
}

// Nothing to do: sleep until kPreSpinNs before the next scan is due (odometry
// may ring earlier), spin through the window around it, or sleep with a
// short spin when no scan is expected.
void EstimatorStage::wait_for_input(std::uint32_t seen) noexcept {
  ScanArrivals& a = merge_.arrivals();
  const std::int64_t now = runtime::monotonic_ns();
  const std::int64_t due = a.predicted_ns();
  a.set_spin_start(0);
  if (due == 0 || now > due + kPostSpinNs) {
    in_.bell.wait(seen, kEstimatorIdleWaitNs, kEstimatorSpinNs);
  } else if (now < due - kPreSpinNs) {
    in_.bell.wait(seen, due - kPreSpinNs - now, 0);
  } else {
    a.set_spin_start(now);
    in_.bell.wait(seen, due + kPostSpinNs - now, due + kPostSpinNs - now);
    if (runtime::monotonic_ns() >= due + kPostSpinNs) a.set_spin_start(0);  // window over: a later scan waited for a wake
  }
}

// The scan at the current level's beam stride (a strided copy), or the scan.
const LaserScan& EstimatorStage::degraded(const LaserScan& scan) noexcept {
  const int stride = ladder_.step().beam_stride;
  if (stride <= 1) return scan;
  LaserScan& ds = *degraded_scan_;
  ds.stamp_ns = scan.stamp_ns;
  ds.angle_min_rad = scan.angle_min_rad;
  ds.angle_increment_rad = scan.angle_increment_rad * stride;
  ds.time_increment_s = scan.time_increment_s * stride;
  ds.scan_time_s = scan.scan_time_s;
  ds.range_min_m = scan.range_min_m;
  ds.range_max_m = scan.range_max_m;
  ds.has_intensities = false;
  ds.sequence = scan.sequence;
  std::int32_t n = 0;
  for (std::int32_t i = 0; i < scan.count; i += stride)
    ds.ranges_m[static_cast<std::size_t>(n++)] = scan.ranges_m[static_cast<std::size_t>(i)];
  ds.count = n;
  ++beam_reduced_;
  return ds;
}

void EstimatorStage::process(const runtime::MergedInput& in) noexcept {
  const std::int64_t budget = budget_ns_.load(std::memory_order_relaxed);
  const int level = ladder_.level();
  const LaserScan& scan = degraded(*in.scan);
  if (level > 0) status_.degraded_scans.fetch_add(1, std::memory_order_relaxed);
  if (particle_cap_ > 0) ++particle_limited_;
  // The pose first (with publish_before_update the filter update of this scan
  // waits for finish(), after the pose is queued), then the rest of the scan.
  const std::int64_t t0 = runtime::monotonic_ns();
  const bool finish_pending = loc_->process_pose(in.odom, scan);
  const localizer::LocalizerOutput& out = loc_->output();
  const std::int64_t t1 = runtime::monotonic_ns();

  const ScanTimes& tm = merge_.times(in.scan->sequence);
  PoseMsg pm;
  pm.estimate = out.pose.estimate;
  pm.odom_T_base = in.odom.odom_T_base;
  pm.std_dev = out.pose.std_dev;
  pm.ndt_score = out.diag.ndt_score;
  pm.ndt_inlier_fraction = out.diag.ndt_inlier_fraction;
  pm.eig_along = out.diag.eig_along;
  pm.eig_cross = out.diag.eig_cross;
  pm.ndt_ran = out.diag.ndt_ran;
  pm.particles = out.diag.particle_count;
  const auto nc = std::min<std::size_t>(static_cast<std::size_t>(std::max(out.diag.candidate_count, 0)), pm.candidates.size());
  std::copy_n(out.diag.candidates.begin(), nc, pm.candidates.begin());
  pm.candidate_count = static_cast<std::int32_t>(nc);
  pm.search_active = out.diag.search_active;
  pm.search_lead_nats = out.diag.search_lead_nats;
  // Integrity: odometry older than the limit at this scan's stamp degrades
  // the pose and grows its covariance with the time without wheels.
  {
    runtime::IntegrityInputs ii;
    ii.now_ns = scan.stamp_ns;
    ii.estimator = out.pose.estimate.state;
    ii.last_odom_ns = merge_.last_odom_stamp_ns();
    ii.last_scan_ns = scan.stamp_ns;
    const runtime::Integrity before = integrity_.status().state;
    const runtime::IntegrityStatus& is = integrity_.update(ii);
    if (is.state == runtime::Integrity::kDegraded) {
      integrity_.inflate(pm.estimate.cov);
      for (std::size_t i = 0; i < 3; ++i) pm.std_dev[i] = std::sqrt(pm.estimate.cov[i * 4]);
      ++integrity_degraded_scans_;
    }
    if (is.state != before && is.transitions > 0) {
      char why[64] = "";
      if ((is.degraded & runtime::kDegradedOdometry) != 0)
        std::snprintf(why, sizeof why, " (odometry %.3f s old at the scan)", static_cast<double>(is.odom_age_ns) * 1e-9);
      runtime::log(is.state == runtime::Integrity::kTracking ? LogLevel::kNotice : LogLevel::kWarning,
                   "integrity: %s -> %s%s", runtime::to_string(before), runtime::to_string(is.state), why);
    }
    ++integrity_scans_[static_cast<std::size_t>(is.state)];
    if (is.state == runtime::Integrity::kTracking) last_tracking_stamp_ns_ = scan.stamp_ns;
    pm.integrity = static_cast<std::uint8_t>(is.state);
    pm.degraded_inputs = is.degraded;
    pm.integrity_since_ns = is.since_ns;
  }
  pm.received_ns = tm.received_ns > 0 ? tm.received_ns : t0;
  pm.queued_ns = t1;
  publish_.poses.push_drop_oldest(pm);
  records_.try_push(pm);
  publish_.bell.ring();
  status_.state.store(static_cast<std::uint8_t>(out.pose.estimate.state), std::memory_order_relaxed);
  if (finish_pending) {
    // The pose is out: a wake-up that takes long now delays nothing that counts.
    if (helper_.running() && loc_->amcl().particles().size() >= amcl::Amcl::kParallelMinParticles)
      helper_.wake(runtime::monotonic_ns() + kHelperJobNs);
    loc_->finish();
  }
  const std::int64_t t2 = runtime::monotonic_ns();
  if (cloud_period_ns_ > 0) hand_over_cloud(out.pose.estimate);
  // `out` now includes finish(): the counters are read after it.
  status_.scans_processed.fetch_add(1, std::memory_order_relaxed);
  if (out.diag.ndt_skipped) ++ndt_skipped_;
  if (finish_pending) ++early_poses_;
  late_corrections_ = out.totals.late_corrections_total;
  ++level_scans_[static_cast<std::size_t>(level)];
  level_particles_[static_cast<std::size_t>(level)] += static_cast<double>(out.diag.particle_count);

  const std::int64_t lat =
      latency_.add(tm, ScanTiming{t0, t1, t2, finish_pending, out.diag.filter_updated, out.diag.ndt_ran});
  if (lat > budget) status_.deadline_misses.fetch_add(1, std::memory_order_relaxed);

  // Adaptive degradation on the compute time (the part the estimator
  // controls): the pose's own compute against the deadline, the whole scan
  // (pose and finish() together) against the scan period.
  const double period = merge_.arrivals().period_ns() > 0.0 ? merge_.arrivals().period_ns()
                                                             : static_cast<double>(kNominalScanPeriodNs);
  const ScanCost cost{static_cast<double>(t1 - t0), static_cast<double>(t2 - t0), out.diag.filter_updated};
  if (ladder_.on_scan(cost, static_cast<double>(budget), period, cfg_.daemon.adaptive_degradation)) apply_level();
}

// The current level as the Localizer's budget (Amcl clamps the cap to
// [min_particles, max_particles]), published in EstimatorStatus.
void EstimatorStage::apply_level() noexcept {
  const DegradeStep& st = ladder_.step();
  localizer::Budget b;
  b.skip_ndt = st.skip_ndt;
  particle_cap_ = 0;
  if (st.particle_divisor > 1) {
    particle_cap_ = std::max(cfg_.amcl.max_particles / st.particle_divisor, cfg_.amcl.min_particles);
    b.particle_limit = static_cast<std::int32_t>(particle_cap_);
  }
  loc_->set_budget(b);
  status_.degrade_level.store(ladder_.level(), std::memory_order_relaxed);
  status_.particle_cap.store(particle_cap_, std::memory_order_relaxed);
  status_.beam_stride.store(st.beam_stride, std::memory_order_relaxed);
  status_.ndt_skipped.store(st.skip_ndt, std::memory_order_relaxed);
}

void EstimatorStage::hand_over_cloud(const PoseEstimate& e) noexcept {
  if (e.state == LocalizationState::kUninitialized) return;
  const StampNs t = e.stamp_ns;
  if (cloud_have_last_ && t >= cloud_last_ns_ && t - cloud_last_ns_ < cloud_period_ns_) return;  // not due
  cloud_have_last_ = true;
  cloud_last_ns_ = t;
  CloudSlot& cloud = publish_.cloud;
  if (cloud.full.load(std::memory_order_acquire)) {  // previous snapshot not published yet
    ++clouds_dropped_;
    return;
  }
  const auto ps = loc_->amcl().particles();
  const std::size_t n = std::min(ps.size(), cloud.capacity);
  for (std::size_t i = 0; i < n; ++i) cloud.particles[i] = dds::WeightedPose{ps[i].pose, ps[i].weight};
  cloud.count = n;
  cloud.stamp_ns = t;
  cloud.full.store(true, std::memory_order_release);
}

void EstimatorStage::fill(DaemonReport& r) const {
  r.scans_processed = status_.scans_processed.load();
  r.deadline_misses = status_.deadline_misses.load();
  r.degraded_scans = status_.degraded_scans.load();
  r.beam_reduced_scans = beam_reduced_;
  r.particle_limited_scans = particle_limited_;
  r.ndt_skipped_scans = ndt_skipped_;
  r.early_poses = early_poses_;
  r.late_corrections = late_corrections_;
  r.degrade_steps_up = ladder_.steps_up();
  r.degrade_steps_down = ladder_.steps_down();
  r.degrade_max_level = ladder_.max_level();
  r.final_degrade_level = ladder_.level();
  for (std::size_t i = 0; i < kLadder.size() && i < r.scans_at_level.size(); ++i) {
    r.scans_at_level[i] = level_scans_[i];
    r.mean_particles_at_level[i] =
        level_scans_[i] > 0 ? level_particles_[i] / static_cast<double>(level_scans_[i]) : 0.0;
  }
  r.start_source = start_.source;
  r.integrity_degraded_scans = integrity_degraded_scans_;
  r.integrity_scans = integrity_scans_;
  r.last_tracking_stamp_ns = last_tracking_stamp_ns_;
  r.start_reason = start_.reason;
  r.helper_running = helper_.running();
  r.helper_jobs = helper_.jobs();
  r.helper_chunks_total = helper_.chunks_total();
  r.helper_chunks = helper_.helper_chunks();
  r.helper_allocations_after_start = helper_.heartbeat().allocations_after_start();
  r.helper_long_waits = helper_.long_waits();
  r.helper_max_wait_ms = static_cast<double>(helper_.max_wait_ns()) / 1e6;
  latency_.fill(r);
  r.estimator_minor_faults = static_cast<std::uint64_t>(ru1_.ru_minflt - ru0_.ru_minflt);
  r.estimator_major_faults = static_cast<std::uint64_t>(ru1_.ru_majflt - ru0_.ru_majflt);
  r.estimator_involuntary_switches = static_cast<std::uint64_t>(ru1_.ru_nivcsw - ru0_.ru_nivcsw);
  r.estimator_voluntary_switches = static_cast<std::uint64_t>(ru1_.ru_nvcsw - ru0_.ru_nvcsw);
  r.particle_clouds_dropped = clouds_dropped_;
  r.final_state = static_cast<LocalizationState>(status_.state.load());
}

}  // namespace agriloc::daemon
