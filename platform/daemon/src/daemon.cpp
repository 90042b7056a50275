#include "agriloc/daemon/daemon.hpp"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <span>
#include <sstream>
#include <stdexcept>
#include <pthread.h>
#include <sys/resource.h>
#include <thread>

#include "agriloc/can/can_odometry.hpp"
#include "agriloc/can/candump_log.hpp"
#include "agriloc/can/replay_source.hpp"
#include "agriloc/daemon/carmen_provider.hpp"
#include "latency_histogram.hpp"
#include "links.hpp"
#include "can_source.hpp"
#include "lockstep.hpp"
#include "publish_stage.hpp"
#include "scan_log_source.hpp"
#include "scip_source.hpp"
#include "source.hpp"
#include "supervision.hpp"
#include "agriloc/dds/publisher.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/runtime/chunk_helper.hpp"
#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/doorbell.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/merger.hpp"
#include "agriloc/runtime/spsc_queue.hpp"
#include "agriloc/runtime/state_file.hpp"
#include "agriloc/runtime/threads.hpp"
#include "agriloc/scip/driver.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;
using runtime::ThreadId;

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
constexpr std::int64_t kSpinStallNs = kMs / 2;             ///< taken this late while spinning: the CPU did not run
constexpr std::int64_t kMinScanPeriodNs = 5 * kMs;       ///< periods outside [5, 200] ms: no prediction
constexpr std::int64_t kMaxScanPeriodNs = 200 * kMs;
constexpr std::int64_t kNominalScanPeriodNs = 25 * kMs;  ///< UTM-30LX, until the rate is measured
constexpr std::int64_t kSlowScanNs = 1 * kMs;            ///< scans slower than this are broken down by stage
constexpr std::int64_t kLogBurstNs = 2'000 * kMs;        ///< hot-path log rate limit
constexpr std::size_t kArrivalRing = 64;                ///< scan arrival times by sequence
// Degradation ladder: each level sheds more work; the estimator climbs one
// level when its compute time nears the budget and steps down when there is
// room again (after kDegradeHoldScans at a level either way).
struct DegradeStep {
  int beam_stride;         ///< feed every beam_stride-th beam
  int particle_divisor;    ///< particle cap = max_particles / divisor (1 = no cap)
  bool skip_ndt;
};
constexpr std::array<DegradeStep, 5> kLadder{{
    {1, 1, false},  // 0: full quality
    {2, 1, false},  // 1: half the beams (NDT points, and AMCL's beam pool)
    {2, 2, false},  // 2: + half the particles
    {4, 4, false},  // 3: a quarter of the beams and of the particles
    {4, 4, true},   // 4: + NDT skipped (odometry-tracked pose, then AMCL alone)
}};
constexpr int kMaxDegradeLevel = static_cast<int>(kLadder.size()) - 1;
constexpr double kDegradeUpFraction = 0.6;    ///< compute EWMA above this share of the deadline (or period): shed
constexpr double kDegradeDownFraction = 0.25; ///< below this (at the lower level's cost): restore
constexpr int kDegradeHoldScans = 40;

std::atomic<bool> g_signal_stop{false};
void on_signal(int) { g_signal_stop.store(true); }

/// Per-scan stage times (monotonic), kept by sequence number on the estimator.
struct ScanTimes {
  std::int64_t received_ns{0};  ///< first byte at the driver (log source: record read)
  std::int64_t arrival_ns{0};   ///< queued by the scip thread
  std::int64_t popped_ns{0};    ///< taken from the queue by the estimator
};
std::int64_t read_status_kib(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(key);
  while (std::getline(in, line))
    if (line.compare(0, n, key) == 0) return std::strtoll(line.c_str() + n, nullptr, 10);
  return 0;
}
std::int64_t read_vm_hwm_kib() { return read_status_kib("VmHWM:"); }

runtime::MergerConfig merger_config(const runtime::RuntimeParams& p) {
  runtime::MergerConfig m;
  m.max_odom_gap_ns = seconds_to_ns(p.max_odom_gap_s);
  m.max_extrapolation_ns = seconds_to_ns(p.max_extrapolation_s);
  m.max_scan_wait_ns = seconds_to_ns(p.max_scan_wait_s);
  m.scan_capacity = 8;
  m.odom_capacity = 512;
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------
struct Daemon::Impl {
  config::Config cfg;
  DaemonHooks hooks;
  runtime::SdNotifySink sd_sink;
  runtime::NotifySink* sink{nullptr};

  // Estimator.
  OccupancyGrid map;
  dds::MapBounds map_bounds{};
  std::unique_ptr<localizer::Localizer> loc;
  runtime::ChunkHelper helper;  // after loc: stopped before loc goes
  runtime::StartPose start;
  std::unique_ptr<runtime::Merger> merger;
  std::unique_ptr<LaserScan> degraded_scan = std::make_unique<LaserScan>();
  std::unique_ptr<ScanMsg> scan_in = std::make_unique<ScanMsg>();
  std::array<ScanTimes, kArrivalRing> times{};
  Histogram latency;
  Histogram compute;
  Histogram compute_update;   // scans with an AMCL filter update
  Histogram compute_predict;  // scans without one (odometry + NDT)
  Histogram stage_finish;     // Localizer::finish() after the pose was queued
  Histogram stage_driver;
  Histogram stage_handoff;
  Histogram stage_merge;
  SlowScans slow{};
  double compute_ewma_ns{0.0};  // scans without an AMCL filter update
  double update_ewma_ns{0.0};   // scans with one
  double update_busy_ewma_ns{0.0};  // scans with one, pose and finish() together
  int degrade_level{0};
  int degrade_hold{0};
  std::atomic<std::int64_t> budget_ns{0};
  std::int64_t particle_cap{0};  // effective cap of the current level (0 = none)
  std::uint64_t beam_reduced{0};
  std::uint64_t particle_limited{0};
  std::uint64_t ndt_skipped{0};
  std::uint64_t early_poses{0};       // poses queued before their scan's filter update (finish() after)
  std::uint64_t late_corrections{0};  // LocalizerOutput::late_corrections_total
  std::uint64_t degrade_up{0};
  std::uint64_t degrade_down{0};
  int degrade_max_seen{0};
  std::array<std::uint64_t, kLadder.size()> level_scans{};
  std::array<double, kLadder.size()> level_particles{};
  bool injected_stall_done{false};
  // Scan arrival prediction (estimator thread).
  std::int64_t last_arrival_ns{0};
  double period_ewma_ns{0.0};
  Histogram arrival_jitter;  // |arrival - predicted arrival|
  void note_arrival(std::int64_t t) noexcept {
    if (const std::int64_t due = predicted_arrival_ns(); due > 0) arrival_jitter.add(std::llabs(t - due));
    if (last_arrival_ns > 0) {
      const auto dt = static_cast<double>(t - last_arrival_ns);
      if (dt >= static_cast<double>(kMinScanPeriodNs) && dt <= static_cast<double>(kMaxScanPeriodNs))
        period_ewma_ns = period_ewma_ns == 0.0 ? dt : 0.95 * period_ewma_ns + 0.05 * dt;
    }
    last_arrival_ns = t;
  }
  /// When the next scan is due (monotonic), 0 when the rate is not known.
  [[nodiscard]] std::int64_t predicted_arrival_ns() const noexcept {
    if (period_ewma_ns == 0.0 || last_arrival_ns == 0) return 0;
    return last_arrival_ns + static_cast<std::int64_t>(period_ewma_ns);
  }
  // Steal evidence: a scan that arrived while the estimator was spinning for
  // it yet was taken late means the estimator's CPU did not run (the guest
  // saw no preemption: the hypervisor did not run the virtual CPU).
  std::int64_t spin_start_ns{0};  // start of the current / last spin, 0 = it slept
  std::uint64_t spin_stalls{0};
  std::int64_t spin_stall_max_ns{0};
  rusage est_ru0{};
  rusage est_ru1{};

  StampNs cloud_period_ns{0};  // 0: particle cloud off
  StampNs cloud_last_ns{0};    // estimator-owned rate limiter (mirrors Publisher::particle_cloud_due)
  bool cloud_have_last{false};
  std::atomic<std::uint64_t> clouds_dropped{0};

  // Threads and health.
  std::array<runtime::Heartbeat, runtime::kWorkerThreadCount> hb{};
  struct WorkerStart {
    Impl* self{nullptr};
    ThreadId id{ThreadId::kScip};
  };
  std::array<WorkerStart, runtime::kWorkerThreadCount> worker_start{};
  std::array<pthread_t, runtime::kWorkerThreadCount> threads{};
  std::array<bool, runtime::kWorkerThreadCount> thread_running{};
  static void* worker_main(void* arg) noexcept {
    auto* w = static_cast<WorkerStart*>(arg);
    const runtime::ApplyResult r = runtime::apply_thread_settings(runtime::thread_spec(w->id), w->self->cfg.daemon);
    runtime::log_attach(w->id);
    if (!r.ok) runtime::log(LogLevel::kWarning, "%s", r.message);
    w->self->run_worker(w->id);
    runtime::log_detach();
    return nullptr;
  }
  // est-helper: shares AMCL's per-particle scoring with the estimator.
  void start_helper() {
    const runtime::RuntimeParams& d = cfg.daemon;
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
    if (!helper.start(runtime::kEstimatorHelperSpec, d, err, warning)) {
      runtime::log(LogLevel::kWarning, "estimator_helper: %s; AMCL's sensor update stays on the estimator", err.c_str());
      return;
    }
    if (!warning.empty()) runtime::log(LogLevel::kWarning, "%s", warning.c_str());
    loc->amcl().set_parallel(&helper);
    helper_woken_per_update = loc->publishes_before_update();
  }
  /// est-helper is woken by process() for each filter update that follows an
  /// early pose; otherwise it is told the window around each scan (expect()).
  bool helper_woken_per_update{false};
  void join_threads() noexcept {
    for (std::size_t i = 0; i < threads.size(); ++i)
      if (thread_running[i]) {
        pthread_join(threads[i], nullptr);
        thread_running[i] = false;
      }
  }
  std::atomic<bool> is_ready{false};

  // Links between the stages (links.hpp, source.hpp).
  RunControl ctl;
  EstimatorInbox est_in;
  PublishInbox pub_in;
  PoseRecordQueue records{kRecordQueueCapacity};
  InputCounters inputs;
  EstimatorStatus status;
  ScanOutlet scan_out{est_in, cfg.dds.enabled && cfg.dds.publish_scan ? &pub_in : nullptr, inputs};
  OdomOutlet odom_out{est_in, inputs};
  std::unique_ptr<Lockstep> lockstep;  // unpaced log replay only
  // Stages.
  std::vector<std::unique_ptr<Source>> sources;
  std::unique_ptr<PublishStage> publish;
  std::unique_ptr<Supervision> supervision;

  static std::size_t cloud_capacity(const config::Config& c) {
    return c.dds.enabled && c.dds.particle_cloud_rate_hz > 0.0 ? static_cast<std::size_t>(c.amcl.max_particles) : 0;
  }
  Impl(const config::Config& c, DaemonHooks h)
      : cfg(c), hooks(h), est_in(cfg.daemon), pub_in(cfg.daemon, cloud_capacity(cfg)) {}

  void build();
  /// The body of worker thread `id` (each stage runs its own loop).
  void run_worker(ThreadId id) noexcept {
    runtime::Heartbeat& h = hb[static_cast<std::size_t>(id)];
    if (id == ThreadId::kEstimator) return estimator_thread();
    if (id == ThreadId::kPublish) return publish->run(h);
    for (const auto& src : sources)
      if (src->thread() == id) return src->run(h);
  }
  void apply_degrade_level() noexcept;
  void estimator_thread() noexcept;
  void process(const runtime::MergedInput& in) noexcept;
  void hand_over_cloud(const PoseEstimate& e) noexcept;
  void start_workers();
  DaemonReport supervise();
};

void Daemon::Impl::build() {
  const runtime::RuntimeParams& d = cfg.daemon;
  runtime::log_init(static_cast<std::size_t>(d.log_queue_capacity));
  runtime::log_set_max_level(hooks.quiet ? LogLevel::kWarning : LogLevel::kInfo);
  sink = hooks.notify != nullptr ? hooks.notify : &sd_sink;
  try {
    config::validate(cfg);
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  budget_ns.store(static_cast<std::int64_t>(d.deadline_ms * 1e6));
  const bool scan_from_log = d.scan_source == "log";
  bool lockstep_on = false;
  const bool odom_from_log = d.odom_source == "candump" || cfg.can.source == "replay";
  if (scan_from_log) {
    if (d.replay_log.empty()) throw std::runtime_error("daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log)");
    if (!odom_from_log)
      throw std::runtime_error("daemon.scan_source 'log' needs odometry from a log too (daemon.odom_source "
                               "'candump' or can.source 'replay'): logged scans and live wheels share no clock");
    if (d.replay_realtime != cfg.can.replay_realtime)
      throw std::runtime_error(std::string("daemon.replay_realtime (") + (d.replay_realtime ? "true" : "false") +
                               ") must equal can.replay_realtime (" + (cfg.can.replay_realtime ? "true" : "false") +
                               "): both logs paced by their stamps, or both as fast as processed");
    lockstep_on = !d.replay_realtime;
  }
  if (d.cpu_affinity >= 0 && !d.realtime)
    runtime::log(LogLevel::kWarning,
                 "daemon.cpu_affinity %lld without daemon.realtime: the estimator is pinned to a CPU it shares with "
                 "every other process at normal priority and cannot move away (measured here: p99.9 latency "
                 "100 ms instead of 5 ms); use it with realtime: true",
                 static_cast<long long>(d.cpu_affinity));
  // The main thread's CPU is inherited by every thread it creates later
  // (Cyclone DDS's, the in-process fake's are created before or here).
  if (const runtime::ApplyResult a = runtime::set_cpu_affinity(d.io_cpu_affinity, "main"); !a.ok)
    runtime::log(LogLevel::kWarning, "%s", a.message);

  // Map and estimator (every particle buffer is allocated here).
  const std::int64_t rss0 = read_status_kib("VmRSS:");
  map = io::load_map(cfg.map);
  const std::int64_t rss_map = read_status_kib("VmRSS:");
  loc = std::make_unique<localizer::Localizer>(map, cfg.amcl, cfg.ndt, cfg.localizer, cfg.laser);
  const std::int64_t rss_loc = read_status_kib("VmRSS:");
  map_bounds = dds::MapBounds::from_grid(map);
  runtime::log(LogLevel::kInfo, "map %s: %d x %d cells (%.1f MiB); estimator %.1f MiB; RSS %.1f MiB",
               cfg.map.yaml.c_str(), map.width(), map.height(), static_cast<double>(rss_map - rss0) / 1024.0,
               static_cast<double>(rss_loc - rss_map) / 1024.0, static_cast<double>(rss_loc) / 1024.0);
  map = OccupancyGrid{};  // the estimator keeps what it needs (likelihood field, NDT map)
  start = runtime::resolve_start_pose(d, runtime::wall_ns());
  if (start.source == runtime::StartPoseSource::kGlobal) loc->init_global();
  else loc->init_gaussian(start.map_T_base, start.cov);
  merger = std::make_unique<runtime::Merger>(merger_config(d));

  // Sources.
  if (lockstep_on) lockstep = std::make_unique<Lockstep>();
  if (scan_from_log) sources.push_back(std::make_unique<ScanLogSource>(cfg, scan_out, lockstep.get(), ctl));
  else sources.push_back(std::make_unique<ScipSource>(cfg, scan_out, hooks.served_scans, ctl));
  sources.push_back(std::make_unique<CanSource>(cfg, odom_out, lockstep.get(), ctl));

  // Publisher.
  if (d.realtime) {
    // mlockall faults in every page of every thread stack mapped after it:
    // Cyclone's threads would each lock the default 8 MiB (RLIMIT_STACK).
    const runtime::ApplyResult st = runtime::set_default_thread_stack(runtime::kThreadStackBytes);
    if (!st.ok) runtime::log(LogLevel::kWarning, "%s", st.message);
  }
  publish = std::make_unique<PublishStage>(cfg, map_bounds, pub_in, est_in, inputs, status, ctl);
  if (publish->enabled() && cfg.dds.particle_cloud_rate_hz > 0.0)
    cloud_period_ns = static_cast<StampNs>(std::llround(1e9 / cfg.dds.particle_cloud_rate_hz));

  // Supervision (opens the TUM file).
  supervision = std::make_unique<Supervision>(d, *sink, records, inputs, status, est_in, sources,
                                              hooks.handle_signals ? &g_signal_stop : nullptr);
}

// ---- estimator thread --------------------------------------------------------
void Daemon::Impl::apply_degrade_level() noexcept {
  const DegradeStep& st = kLadder[static_cast<std::size_t>(degrade_level)];
  localizer::Budget b;
  b.skip_ndt = st.skip_ndt;
  particle_cap = 0;
  if (st.particle_divisor > 1) {
    // Amcl clamps the cap to [min_particles, max_particles].
    particle_cap = std::max(cfg.amcl.max_particles / st.particle_divisor, cfg.amcl.min_particles);
    b.particle_limit = static_cast<std::int32_t>(particle_cap);
  }
  loc->set_budget(b);
  status.degrade_level.store(degrade_level, std::memory_order_relaxed);
  status.particle_cap.store(particle_cap, std::memory_order_relaxed);
  status.beam_stride.store(st.beam_stride, std::memory_order_relaxed);
  status.ndt_skipped.store(st.skip_ndt, std::memory_order_relaxed);
  degrade_max_seen = std::max(degrade_max_seen, degrade_level);
}

void Daemon::Impl::process(const runtime::MergedInput& in) noexcept {
  const runtime::RuntimeParams& d = cfg.daemon;
  const std::int64_t budget = budget_ns.load(std::memory_order_relaxed);
  const LaserScan* scan = in.scan;
  const DegradeStep& step = kLadder[static_cast<std::size_t>(degrade_level)];
  if (step.beam_stride > 1) {
    const int stride = step.beam_stride;
    LaserScan& ds = *degraded_scan;
    ds.stamp_ns = scan->stamp_ns;
    ds.angle_min_rad = scan->angle_min_rad;
    ds.angle_increment_rad = scan->angle_increment_rad * stride;
    ds.time_increment_s = scan->time_increment_s * stride;
    ds.scan_time_s = scan->scan_time_s;
    ds.range_min_m = scan->range_min_m;
    ds.range_max_m = scan->range_max_m;
    ds.has_intensities = false;
    ds.sequence = scan->sequence;
    std::int32_t n = 0;
    for (std::int32_t i = 0; i < scan->count; i += stride) ds.ranges_m[static_cast<std::size_t>(n++)] = scan->ranges_m[static_cast<std::size_t>(i)];
    ds.count = n;
    scan = &ds;
    ++beam_reduced;
  }
  if (degrade_level > 0) status.degraded_scans.fetch_add(1, std::memory_order_relaxed);
  if (particle_cap > 0) ++particle_limited;
  // The pose first (with publish_before_update the filter update of this scan
  // waits for finish(), after the pose is queued), then the rest of the scan.
  const std::int64_t t0 = runtime::monotonic_ns();
  const bool finish_pending = loc->process_pose(in.odom, *scan);
  const localizer::LocalizerOutput& out = loc->output();
  const std::int64_t t1 = runtime::monotonic_ns();

  const ScanTimes& tm = times[in.scan->sequence % kArrivalRing];
  PoseMsg pm;
  pm.estimate = out.estimate;
  pm.odom_T_base = in.odom.odom_T_base;
  pm.std_dev = out.std_dev;
  pm.ndt_score = out.ndt_score;
  pm.ndt_inlier_fraction = out.ndt_inlier_fraction;
  pm.eig_along = out.eig_along;
  pm.eig_cross = out.eig_cross;
  pm.ndt_ran = out.ndt_ran;
  pm.particles = out.particle_count;
  {
    const auto nc = std::min<std::size_t>(static_cast<std::size_t>(std::max(out.candidate_count, 0)), pm.candidates.size());
    std::copy_n(out.candidates.begin(), nc, pm.candidates.begin());
    pm.candidate_count = static_cast<std::int32_t>(nc);
    pm.search_active = out.search_active;
    pm.search_lead_nats = out.search_lead_nats;
  }
  pm.received_ns = tm.received_ns > 0 ? tm.received_ns : t0;
  pm.queued_ns = t1;
  pub_in.poses.push_drop_oldest(pm);
  records.try_push(pm);
  pub_in.bell.ring();
  status.state.store(static_cast<std::uint8_t>(out.estimate.state), std::memory_order_relaxed);
  if (finish_pending) {
    // The pose is out: a wake-up that takes long now delays nothing that counts.
    if (helper.running() && loc->amcl().particles().size() >= amcl::Amcl::kParallelMinParticles)
      helper.wake(runtime::monotonic_ns() + kHelperJobNs);
    loc->finish();
  }
  const std::int64_t t2 = runtime::monotonic_ns();
  if (cloud_period_ns > 0) hand_over_cloud(out.estimate);
  status.scans_processed.fetch_add(1, std::memory_order_relaxed);
  if (out.ndt_skipped) ++ndt_skipped;
  if (finish_pending) ++early_poses;
  late_corrections = out.late_corrections_total;
  ++level_scans[static_cast<std::size_t>(degrade_level)];
  level_particles[static_cast<std::size_t>(degrade_level)] += static_cast<double>(out.particle_count);

  // Stage accounting (arrival -> popped -> released by the merger -> computed).
  const bool timed = tm.arrival_ns > 0;
  const std::int64_t lat = timed ? t1 - tm.arrival_ns : t1 - t0;
  latency.add(lat);
  compute.add(t1 - t0);
  (out.filter_updated ? compute_update : compute_predict).add(t1 - t0);
  if (finish_pending) stage_finish.add(t2 - t1);
  if (timed) {
    stage_driver.add(tm.arrival_ns - tm.received_ns);
    stage_handoff.add(tm.popped_ns - tm.arrival_ns);
    stage_merge.add(t0 - tm.popped_ns);
  }
  if (lat > kSlowScanNs) {
    ++slow.count;
    if (timed) {
      slow.handoff_ms += static_cast<double>(tm.popped_ns - tm.arrival_ns) * 1e-6;
      slow.merge_ms += static_cast<double>(t0 - tm.popped_ns) * 1e-6;
    }
    slow.compute_ms += static_cast<double>(t1 - t0) * 1e-6;
    if (out.filter_updated) ++slow.filter_updates;
    if (out.ndt_ran) ++slow.ndt_runs;
  }
  if (lat > budget) status.deadline_misses.fetch_add(1, std::memory_order_relaxed);

  // Adaptive degradation on the compute time (the part the estimator
  // controls). Two limits: the pose's own compute against the deadline, and
  // the whole scan (pose and finish() together: the work after the pose still
  // delays the next scan) against the scan period. A scan with an AMCL filter
  // update costs ~10x one without, and both limits hold per scan, so each kind
  // has its own EWMA and the more expensive one decides.
  const auto c = static_cast<double>(t1 - t0);
  double& ewma = out.filter_updated ? update_ewma_ns : compute_ewma_ns;
  ewma = ewma == 0.0 ? c : 0.9 * ewma + 0.1 * c;
  if (out.filter_updated) {
    const auto cb = static_cast<double>(t2 - t0);
    update_busy_ewma_ns = update_busy_ewma_ns == 0.0 ? cb : 0.9 * update_busy_ewma_ns + 0.1 * cb;
  }
  if (d.adaptive_degradation) {
    if (degrade_hold > 0) --degrade_hold;
    const double b = static_cast<double>(budget);
    const double period = period_ewma_ns > 0.0 ? period_ewma_ns : static_cast<double>(kNominalScanPeriodNs);
    const double load = std::max(std::max(compute_ewma_ns, update_ewma_ns) / b,
                                 std::max(compute_ewma_ns, update_busy_ewma_ns) / period);
    const bool up = load > kDegradeUpFraction && degrade_level < kMaxDegradeLevel;
    const bool down = degrade_level > 0 && load * 2.0 < kDegradeDownFraction;
    if (degrade_hold == 0 && (up || down)) {
      degrade_level += up ? 1 : -1;
      ++(up ? degrade_up : degrade_down);
      degrade_hold = kDegradeHoldScans;
      compute_ewma_ns = 0.0;
      update_ewma_ns = 0.0;
      update_busy_ewma_ns = 0.0;
      apply_degrade_level();
    }
  }
}

void Daemon::Impl::hand_over_cloud(const PoseEstimate& e) noexcept {
  if (e.state == LocalizationState::kUninitialized) return;
  const StampNs t = e.stamp_ns;
  if (cloud_have_last && t >= cloud_last_ns && t - cloud_last_ns < cloud_period_ns) return;  // not due
  cloud_have_last = true;
  cloud_last_ns = t;
  if (pub_in.cloud.full.load(std::memory_order_acquire)) {  // previous snapshot not published yet
    clouds_dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const auto ps = loc->amcl().particles();
  const std::size_t n = std::min(ps.size(), pub_in.cloud.capacity);
  for (std::size_t i = 0; i < n; ++i) pub_in.cloud.particles[i] = dds::WeightedPose{ps[i].pose, ps[i].weight};
  pub_in.cloud.count = n;
  pub_in.cloud.stamp_ns = t;
  pub_in.cloud.full.store(true, std::memory_order_release);
}

void Daemon::Impl::estimator_thread() noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(ThreadId::kEstimator)];
  OdometrySample s;
  dds::InitialPoseRequest req;
  runtime::MergedInput in;
  runtime::RateLimit reinit_log(kLogBurstNs);
  getrusage(RUSAGE_THREAD, &est_ru0);
  h.mark_started();
  while (!ctl.stop.load(std::memory_order_relaxed)) {
    const std::uint32_t seen = est_in.bell.value();
    bool work = false;
    while (est_in.reinit.try_pop(req)) {
      loc->init_gaussian(req.map_T_base, req.cov);
      if (reinit_log.allow(runtime::monotonic_ns()))
        runtime::log(LogLevel::kNotice, "re-initialised at (%.3f, %.3f, %.3f) from /initialpose", req.map_T_base.x,
                     req.map_T_base.y, req.map_T_base.yaw);
      work = true;
    }
    while (est_in.odometry.try_pop(s)) {
      merger->add_odometry(s);
      work = true;
    }
    while (est_in.scans.try_pop(*scan_in)) {
      times[scan_in->scan.sequence % kArrivalRing] =
          ScanTimes{scan_in->received_ns, scan_in->arrival_ns, runtime::monotonic_ns()};
      note_arrival(scan_in->arrival_ns);
      if (spin_start_ns != 0 && scan_in->arrival_ns >= spin_start_ns) {
        const std::int64_t late = times[scan_in->scan.sequence % kArrivalRing].popped_ns - scan_in->arrival_ns;
        if (late > kSpinStallNs) {
          ++spin_stalls;
          spin_stall_max_ns = std::max(spin_stall_max_ns, late);
        }
      }
      merger->add_scan(scan_in->scan);
      work = true;
    }
    const bool ended = ctl.input_ended.load(std::memory_order_acquire);
    if (ended) merger->flush();
    bool processed = false;
    while (merger->next(in)) {
      process(in);
      work = processed = true;
    }
    if (processed && helper.running() && !helper_woken_per_update) {
      // Paper order (the filter update before the pose): tell est-helper when
      // the next filter update may come (around the next scan) so it is awake
      // then: run() itself never wakes it. With publish_before_update,
      // process() wakes it when a pose is out and its update is next.
      const std::int64_t due = predicted_arrival_ns();
      if (due > 0 && loc->amcl().particles().size() >= amcl::Amcl::kParallelMinParticles)
        helper.expect(due - kHelperLeadNs, due + kPostSpinNs + kHelperTailNs, static_cast<std::int64_t>(period_ewma_ns));
      else
        helper.expect(0, 0, 0);
    }
    if (ended && !work && est_in.scans.empty()) status.drained.store(true, std::memory_order_release);
    if (hooks.stall_estimator_ms > 0 && !injected_stall_done &&
        status.scans_processed.load(std::memory_order_relaxed) >= hooks.stall_estimator_after_scans) {
      injected_stall_done = true;  // a hung estimator: no heartbeat for stall_estimator_ms
      const std::int64_t until = runtime::monotonic_ns() + hooks.stall_estimator_ms * kMs;
      while (runtime::monotonic_ns() < until && !ctl.stop.load(std::memory_order_relaxed)) runtime::sleep_ns(kMs);
    }
    h.beat();
    est_in.wants_odom.store(merger->waiting_scans() > 0, std::memory_order_seq_cst);
    if (!work) {
      const std::int64_t now = runtime::monotonic_ns();
      const std::int64_t due = predicted_arrival_ns();
      spin_start_ns = 0;
      if (due == 0 || now > due + kPostSpinNs) {
        est_in.bell.wait(seen, kEstimatorIdleWaitNs, kEstimatorSpinNs);
      } else if (now < due - kPreSpinNs) {
        est_in.bell.wait(seen, due - kPreSpinNs - now, 0);  // odometry may ring earlier
      } else {
        spin_start_ns = now;
        est_in.bell.wait(seen, due + kPostSpinNs - now, due + kPostSpinNs - now);  // spin through the window
        if (runtime::monotonic_ns() >= due + kPostSpinNs) spin_start_ns = 0;  // window over: a later scan waited for a wake
      }
    }
  }
  getrusage(RUSAGE_THREAD, &est_ru1);
  h.mark_finished();
}

// ---- supervisor (main thread) ------------------------------------------------
void Daemon::Impl::start_workers() {
  auto start_thread = [&](ThreadId id) {
    WorkerStart& w = worker_start[static_cast<std::size_t>(id)];
    w = WorkerStart{this, id};
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    // A small fixed stack: with mlockall(MCL_FUTURE) every stack page is resident.
    pthread_attr_setstacksize(&attr, runtime::kThreadStackBytes);
    const int e = pthread_create(&threads[static_cast<std::size_t>(id)], &attr, &worker_main, &w);
    pthread_attr_destroy(&attr);
    if (e != 0) throw std::runtime_error(std::string("cannot start thread ") + runtime::thread_spec(id).name + ": " + std::strerror(e));
    thread_running[static_cast<std::size_t>(id)] = true;
  };
  const std::int64_t now = runtime::monotonic_ns();
  inputs.last_scan_ns.store(now);
  inputs.last_odom_ns.store(now);
  start_thread(ThreadId::kEstimator);
  start_thread(ThreadId::kPublish);
  for (const auto& src : sources) start_thread(src->thread());
  for (const auto& spec : runtime::kThreadTable) {
    while (!hb[static_cast<std::size_t>(spec.id)].started()) runtime::sleep_ns(kMs);
    supervision->watch(spec.name, hb[static_cast<std::size_t>(spec.id)], runtime::monotonic_ns());
  }
}

DaemonReport Daemon::Impl::supervise() {
  const runtime::ApplyResult lm = runtime::lock_memory(cfg.daemon);
  if (!lm.ok) runtime::log(LogLevel::kWarning, "%s", lm.message);
  if (cfg.daemon.estimator_helper) start_helper();
  start_workers();
  runtime::log(LogLevel::kNotice, "%s", start.reason.c_str());
  supervision->ready(runtime::monotonic_ns());
  is_ready.store(true);
  runtime::log(LogLevel::kNotice, "agrilocd ready: threads scip, can, estimator, publish running");
  for (;;) {
    const std::int64_t now = runtime::monotonic_ns();
    supervision->step(now);
    if (supervision->done(now, ctl, est_in)) break;
    runtime::sleep_ns(kSupervisorTickNs);
  }
  supervision->stopping();
  ctl.stop.store(true);
  est_in.bell.ring();
  join_threads();
  supervision->finish();
  runtime::log_drain();

  DaemonReport r;
  r.scans_received = inputs.scans_received.load();
  r.scans_processed = status.scans_processed.load();
  r.scan_queue_dropped = est_in.scans.dropped() + est_in.scans.rejected();
  r.odom_received = inputs.odom_received.load();
  r.odom_queue_rejected = est_in.odometry.rejected();
  const auto& mc = merger->counters();
  r.merger_late_scans = mc.scans_late + mc.scans_overflow;
  r.merger_out_of_order_odom = mc.odom_out_of_order;
  r.odom_extrapolated = mc.odom_extrapolated;
  r.odom_stale = mc.odom_stale;
  r.odom_interpolated = mc.scans_released - mc.odom_extrapolated - mc.odom_stale;
  r.deadline_misses = status.deadline_misses.load();
  r.degraded_scans = status.degraded_scans.load();
  r.beam_reduced_scans = beam_reduced;
  r.particle_limited_scans = particle_limited;
  r.ndt_skipped_scans = ndt_skipped;
  r.early_poses = early_poses;
  r.late_corrections = late_corrections;
  r.degrade_steps_up = degrade_up;
  r.degrade_steps_down = degrade_down;
  r.degrade_max_level = degrade_max_seen;
  r.final_degrade_level = degrade_level;
  for (std::size_t i = 0; i < kLadder.size() && i < r.scans_at_level.size(); ++i) {
    r.scans_at_level[i] = level_scans[i];
    r.mean_particles_at_level[i] = level_scans[i] > 0 ? level_particles[i] / static_cast<double>(level_scans[i]) : 0.0;
  }
  r.start_source = start.source;
  r.start_reason = start.reason;
  supervision->fill(r);
  for (std::size_t i = 0; i < hb.size(); ++i) r.allocations_after_start[i] = hb[i].allocations_after_start();
  r.helper_running = helper.running();
  r.helper_jobs = helper.jobs();
  r.helper_chunks_total = helper.chunks_total();
  r.helper_chunks = helper.helper_chunks();
  r.helper_allocations_after_start = helper.heartbeat().allocations_after_start();
  r.helper_long_waits = helper.long_waits();
  r.helper_max_wait_ms = static_cast<double>(helper.max_wait_ns()) / 1e6;
  r.latency = latency.report();
  r.compute = compute.report();
  r.compute_filter_update = compute_update.report();
  r.compute_no_filter_update = compute_predict.report();
  r.stage_finish = stage_finish.report();
  r.stage_driver = stage_driver.report();
  r.stage_handoff = stage_handoff.report();
  r.stage_merge = stage_merge.report();
  r.arrival_jitter = arrival_jitter.report();
  r.spin_stalls = spin_stalls;
  r.spin_stall_max_ms = static_cast<double>(spin_stall_max_ns) / 1e6;
  r.slow = slow;
  if (slow.count > 0) {
    const double n = static_cast<double>(slow.count);
    r.slow.handoff_ms /= n;
    r.slow.merge_ms /= n;
    r.slow.compute_ms /= n;
  }
  r.estimator_minor_faults = static_cast<std::uint64_t>(est_ru1.ru_minflt - est_ru0.ru_minflt);
  r.estimator_major_faults = static_cast<std::uint64_t>(est_ru1.ru_majflt - est_ru0.ru_majflt);
  r.estimator_involuntary_switches = static_cast<std::uint64_t>(est_ru1.ru_nivcsw - est_ru0.ru_nivcsw);
  r.estimator_voluntary_switches = static_cast<std::uint64_t>(est_ru1.ru_nvcsw - est_ru0.ru_nvcsw);
  r.vm_hwm_kib = read_vm_hwm_kib();
  r.particle_clouds_dropped = clouds_dropped.load();
  publish->fill(r);
  r.final_state = static_cast<LocalizationState>(status.state.load());
  r.exit_code = 0;
  return r;
}

// ---------------------------------------------------------------------------
Daemon::Daemon(const config::Config& cfg, DaemonHooks hooks) : impl_(std::make_unique<Impl>(cfg, hooks)) {
  impl_->build();
}
Daemon::~Daemon() {
  if (impl_) {
    impl_->ctl.stop.store(true);
    impl_->est_in.bell.ring();
    impl_->join_threads();
  }
}

DaemonReport Daemon::run() {
  if (impl_->hooks.handle_signals) {
    g_signal_stop.store(false);
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
  }
  return impl_->supervise();
}

void Daemon::request_stop() noexcept { impl_->ctl.stop.store(true); }
void Daemon::set_deadline_ms(double ms) noexcept {
  impl_->budget_ns.store(static_cast<std::int64_t>(std::clamp(ms, 0.1, 1000.0) * 1e6), std::memory_order_relaxed);
}
std::uint64_t Daemon::scans_processed() const noexcept { return impl_->status.scans_processed.load(); }
int Daemon::degrade_level() const noexcept { return impl_->status.degrade_level.load(); }
void Daemon::notify_end_of_input() noexcept {
  impl_->ctl.input_ended.store(true);
  impl_->est_in.bell.ring();
}
bool Daemon::ready() const noexcept { return impl_->is_ready.load(); }

}  // namespace agriloc::daemon
