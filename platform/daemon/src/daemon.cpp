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
#include "degradation_ladder.hpp"
#include "latency_histogram.hpp"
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

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kSupervisorTickNs = 50 * kMs;     ///< main loop period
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
constexpr std::int64_t kPublishIdleWaitNs = 10 * kMs;    ///< publish doorbell wait (also polls /initialpose)
constexpr std::int64_t kLockstepPollNs = 20'000;         ///< unpaced log replay: wait step of a source
constexpr StampNs kLockstepLeadNs = 200'000'000;         ///< unpaced replay: odometry at most this ahead of scans
constexpr std::int64_t kSlowScanNs = 1 * kMs;            ///< scans slower than this are broken down by stage
constexpr int kScipPollMs = 50;                          ///< driver poll timeout
constexpr double kFirstConnectTimeoutS = 5.0;            ///< start-up wait for the first scan
constexpr int kCanPollMs = 20;
constexpr std::int64_t kDiagnosticsPeriodNs = 1'000 * kMs;  ///< diagnostics + check_matches period
constexpr std::int64_t kDefaultPingPeriodNs = 250 * kMs;
constexpr std::int64_t kLogBurstNs = 2'000 * kMs;        ///< hot-path log rate limit
constexpr std::size_t kReinitQueueCapacity = 4;
/// Odometry samples waiting for the publish thread (dds.publish_odom); drop-oldest:
/// 8 samples = 160 ms of Husky odometry, far more than one publish-loop iteration.
constexpr std::size_t kPubOdomQueueCapacity = 8;
constexpr std::size_t kRecordQueueCapacity = 4096;      ///< estimator -> supervisor (TUM, state)
constexpr std::size_t kArrivalRing = 64;                ///< scan arrival times by sequence
// Degradation ladder: kLadder and its decision in degradation_ladder.hpp.

/// Unpaced replay: a push will succeed. The slot the consumer may still be
/// copying out of is the one just behind the head, so one slot is kept free.
template <typename T>
bool has_room(const runtime::SpscQueue<T>& q) noexcept {
  return q.size() + 1 < std::max<std::size_t>(q.capacity(), 2);
}

std::atomic<bool> g_signal_stop{false};
void on_signal(int) { g_signal_stop.store(true); }

/// Scan as queued by the scip thread: the scan plus when its first byte came
/// in and when it was queued (both monotonic).
struct ScanMsg {
  LaserScan scan;
  std::int64_t received_ns{0};
  std::int64_t arrival_ns{0};
};

/// Per-scan stage times (monotonic), kept by sequence number on the estimator.
struct ScanTimes {
  std::int64_t received_ns{0};  ///< first byte at the driver (log source: record read)
  std::int64_t arrival_ns{0};   ///< queued by the scip thread
  std::int64_t popped_ns{0};    ///< taken from the queue by the estimator
};
static_assert(std::is_trivially_copyable_v<ScanMsg>);

/// What the estimator hands to the publisher and the supervisor.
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
  std::int64_t received_ns{0};  ///< monotonic: the scan's first byte
  std::int64_t queued_ns{0};    ///< monotonic: pose queued for publishing
};
static_assert(std::is_trivially_copyable_v<PoseMsg>);

/// Particle snapshot handed from the estimator to the publish thread: one
/// preallocated slot (capacity amcl.max_particles). The estimator fills it only
/// while `full` is false and then releases it; the publish thread reads it only
/// while `full` is true and then clears it. A snapshot due while the previous
/// one is still unread is dropped and counted (the estimator never waits).
struct CloudSlot {
  std::unique_ptr<dds::WeightedPose[]> particles;
  std::size_t capacity{0};
  std::size_t count{0};
  StampNs stamp_ns{0};
  std::atomic<bool> full{false};
};

/// Diagnostics observability from the NDT translation information: the weak
/// axis relative to the strong one (1 = isotropic, 0 = unconstrained along the
/// row); the strong axis is 1 when NDT produced information, else both are 0.
void set_observability(dds::LocalizationDiagnostics& d, const PoseMsg& pm) noexcept {
  d.observability_along = 0.0F;
  d.observability_across = 0.0F;
  if (!pm.ndt_ran || !(pm.eig_cross > 0.0) || !std::isfinite(pm.eig_along)) return;
  d.observability_along = static_cast<float>(std::clamp(pm.eig_along / pm.eig_cross, 0.0, 1.0));
  d.observability_across = 1.0F;
}

LogLevel map_level(scip::LogLevel l) {
  switch (l) {
    case scip::LogLevel::kDebug: return LogLevel::kDebug;
    case scip::LogLevel::kInfo: return LogLevel::kInfo;
    case scip::LogLevel::kWarning: return LogLevel::kWarning;
    case scip::LogLevel::kError: return LogLevel::kErr;
  }
  return LogLevel::kInfo;
}

class ScipLog final : public scip::LogSink {
 public:
  void log(scip::LogLevel level, const char* message) noexcept override {
    runtime::log(map_level(level), "%s", message);
  }
};

class DdsLog final : public dds::LogSink {
 public:
  void log(dds::LogLevel level, const char* message) noexcept override {
    const LogLevel l = level == dds::LogLevel::kError ? LogLevel::kErr
                       : level == dds::LogLevel::kWarn ? LogLevel::kWarning
                                                       : LogLevel::kInfo;
    runtime::log(l, "dds: %s", message);
  }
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

/// Stamp of the first frame of a candump -l log, 0 if it has none (start-up).
StampNs first_candump_stamp(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const can::LogLine l = can::parse_candump_line(line);
    if (l.kind == can::LogLineKind::kFrame) return l.frame.stamp_ns;
  }
  return 0;
}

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
  DegradationLadder ladder;  // estimator thread: the level and its decision
  std::atomic<std::int64_t> budget_ns{0};
  std::int64_t particle_cap{0};  // effective cap of the current level (0 = none)
  std::uint64_t beam_reduced{0};
  std::uint64_t particle_limited{0};
  std::uint64_t ndt_skipped{0};
  std::uint64_t early_poses{0};       // poses queued before their scan's filter update (finish() after)
  std::uint64_t late_corrections{0};  // LocalizerOutput::late_corrections_total
  std::array<std::uint64_t, kLadder.size()> level_scans{};
  std::array<double, kLadder.size()> level_particles{};
  std::atomic<std::int64_t> particle_cap_shared{0};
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

  // Sources.
  ScipLog scip_log;
  DdsLog dds_log;
  std::unique_ptr<scip::ScipDriver> scip;
  std::unique_ptr<scip::DriverScan> driver_scan = std::make_unique<scip::DriverScan>();
  std::unique_ptr<ScanMsg> scan_out = std::make_unique<ScanMsg>();
  std::unique_ptr<can::CanOdometry> can;
  // scan_source log: the daemon reads the CARMEN log itself.
  bool scan_from_log{false};
  bool lockstep{false};  // both logs unpaced: sources wait for each other by stamp
  StampNs scan_pace_origin{0};  // paced: log time at the thread start (first odometry frame), 0 = first scan
  std::unique_ptr<io::CarmenReader> scan_log;
  std::unique_ptr<io::CarmenRecord> scan_record;
  std::atomic<bool> scans_finished{false};
  std::atomic<StampNs> scan_pending_stamp{INT64_MIN};  // lockstep: stamp the scan source wants to push
  std::atomic<StampNs> odom_next_stamp{INT64_MIN};     // lockstep: stamp of the sample the can thread holds
  bool replay_stamps{false};
  StampNs replay_log0{0};
  StampNs replay_host0{0};
  bool replay_anchored{false};
  ServedScanMatcher served;  // scip thread: frames the in-process fake sent
  std::uint64_t restamp_misses{0};

  // Publishing.
  std::unique_ptr<dds::Publisher> pub;
  CloudSlot cloud;
  StampNs cloud_period_ns{0};  // 0: particle cloud off
  StampNs cloud_last_ns{0};    // estimator-owned rate limiter (mirrors Publisher::particle_cloud_due)
  bool cloud_have_last{false};
  std::atomic<std::uint64_t> clouds_dropped{0};
  std::atomic<std::uint64_t> clouds_published{0};
  std::atomic<std::uint64_t> diagnostics_published{0};

  // Queues.
  std::unique_ptr<runtime::SpscQueue<ScanMsg>> scan_q;
  std::unique_ptr<runtime::SpscQueue<OdometrySample>> odom_q;
  std::unique_ptr<runtime::SpscQueue<PoseMsg>> pose_q;      // estimator -> publish
  std::unique_ptr<runtime::SpscQueue<PoseMsg>> record_q;    // estimator -> supervisor
  std::unique_ptr<runtime::SpscQueue<LaserScan>> pubscan_q; // scip -> publish (dds.publish_scan)
  std::unique_ptr<runtime::SpscQueue<OdometrySample>> pubodom_q;  // can -> publish (dds.publish_odom)
  std::unique_ptr<runtime::SpscQueue<dds::InitialPoseRequest>> reinit_q;  // publish -> estimator
  runtime::Doorbell bell;       // -> estimator
  runtime::Doorbell pose_bell;  // -> publish
  Histogram stage_publish;      // publish thread: pose queued -> written
  Histogram end_to_end;         // publish thread: first byte -> written

  // Threads and health.
  std::array<runtime::Heartbeat, runtime::kWorkerThreadCount> hb{};
  struct WorkerStart {
    Impl* self{nullptr};
    ThreadId id{ThreadId::kScip};
    void (Impl::*fn)() noexcept {nullptr};
  };
  std::array<WorkerStart, runtime::kWorkerThreadCount> worker_start{};
  std::array<pthread_t, runtime::kWorkerThreadCount> threads{};
  std::array<bool, runtime::kWorkerThreadCount> thread_running{};
  static void* worker_main(void* arg) noexcept {
    auto* w = static_cast<WorkerStart*>(arg);
    const runtime::ApplyResult r = runtime::apply_thread_settings(runtime::thread_spec(w->id), w->self->cfg.daemon);
    runtime::log_attach(w->id);
    if (!r.ok) runtime::log(LogLevel::kWarning, "%s", r.message);
    (w->self->*(w->fn))();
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
  std::atomic<bool> stop{false};
  std::atomic<bool> input_ended{false};
  std::atomic<bool> estimator_drained{false};
  std::atomic<bool> estimator_wants_odom{true};  // a scan waits in the merger: odometry rings the estimator
  std::atomic<bool> is_ready{false};
  std::atomic<std::uint64_t> scans_received{0};
  std::atomic<std::uint64_t> scans_processed{0};
  std::atomic<std::uint64_t> odom_received{0};
  std::atomic<std::uint64_t> deadline_misses{0};
  std::atomic<std::uint64_t> degraded_scans{0};
  std::atomic<std::int64_t> last_scan_ns{0};   // monotonic
  std::atomic<std::int64_t> last_odom_ns{0};
  std::atomic<bool> last_odom_degraded{false};
  std::atomic<bool> can_finished{false};
  std::atomic<int> degrade_level_shared{0};
  std::atomic<std::uint8_t> loc_state{0};
  DaemonReport report;

  // Supervisor-side outputs.
  std::unique_ptr<io::TumWriter> tum;
  std::unique_ptr<runtime::StateFileWriter> state_writer;
  PoseMsg last_pose{};
  PoseMsg last_good_pose{};  // the last pose with state kTracking (what the state file keeps)
  bool have_good_pose{false};

  Impl(const config::Config& c, DaemonHooks h) : cfg(c), hooks(h) {}

  void build();
  void scip_thread() noexcept;
  void scan_log_thread() noexcept;
  bool lockstep_wait_scan(runtime::Heartbeat& h, StampNs stamp) noexcept;
  void apply_degrade_level() noexcept;
  void can_thread() noexcept;
  void estimator_thread() noexcept;
  void publish_thread() noexcept;
  void process(const runtime::MergedInput& in) noexcept;
  void hand_over_cloud(const PoseEstimate& e) noexcept;
  bool save_pose() noexcept {
    runtime::SavedPose sp;
    sp.stamp_ns = last_good_pose.estimate.stamp_ns;
    sp.written_wall_ns = runtime::wall_ns();
    sp.map_T_base = last_good_pose.estimate.map_T_base;
    sp.cov = last_good_pose.estimate.cov;
    if (const int e = state_writer->write(sp); e != 0) {
      runtime::log(LogLevel::kWarning, "state file %s not written: %s", state_writer->path().c_str(), std::strerror(e));
      return false;
    }
    return true;
  }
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
  scan_from_log = d.scan_source == runtime::ScanSource::kLog;
  const bool odom_from_log = d.odom_source == runtime::OdomSource::kCandump || cfg.can.source == can::SourceKind::kReplay;
  if (scan_from_log) {
    if (d.replay_log.empty()) throw std::runtime_error("daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log)");
    if (!odom_from_log)
      throw std::runtime_error("daemon.scan_source 'log' needs odometry from a log too (daemon.odom_source "
                               "'candump' or can.source 'replay'): logged scans and live wheels share no clock");
    if (d.replay_realtime != cfg.can.replay_realtime)
      throw std::runtime_error(std::string("daemon.replay_realtime (") + (d.replay_realtime ? "true" : "false") +
                               ") must equal can.replay_realtime (" + (cfg.can.replay_realtime ? "true" : "false") +
                               "): both logs paced by their stamps, or both as fast as processed");
    lockstep = !d.replay_realtime;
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

  // Queues.
  scan_q = std::make_unique<runtime::SpscQueue<ScanMsg>>(static_cast<std::size_t>(d.scan_queue_capacity));
  odom_q = std::make_unique<runtime::SpscQueue<OdometrySample>>(static_cast<std::size_t>(d.odom_queue_capacity));
  pose_q = std::make_unique<runtime::SpscQueue<PoseMsg>>(static_cast<std::size_t>(d.pose_queue_capacity));
  record_q = std::make_unique<runtime::SpscQueue<PoseMsg>>(kRecordQueueCapacity);
  pubscan_q = std::make_unique<runtime::SpscQueue<LaserScan>>(2);
  pubodom_q = std::make_unique<runtime::SpscQueue<OdometrySample>>(kPubOdomQueueCapacity);
  reinit_q = std::make_unique<runtime::SpscQueue<dds::InitialPoseRequest>>(kReinitQueueCapacity);

  // Sources.
  if (scan_from_log) {
    (void)first_laser_stamp(d.replay_log, cfg.log);  // readable, has laser records
    scan_log = std::make_unique<io::CarmenReader>(d.replay_log, cfg.log);
    scan_record = std::make_unique<io::CarmenRecord>();
    // Paced: both replays start together at the thread start; the candump
    // replay puts its first frame there, so the scans are paced on the same
    // origin (a log whose laser starts later than its wheels keeps its offset).
    const std::string odom_log = d.odom_source == runtime::OdomSource::kCandump && !d.candump_log.empty() ? d.candump_log : cfg.can.replay_file;
    if (!lockstep && !odom_log.empty()) scan_pace_origin = first_candump_stamp(odom_log);

  } else {
    if (!d.replay_log.empty()) {
      replay_stamps = true;
      replay_log0 = first_laser_stamp(d.replay_log, cfg.log);
    }
    scip = std::make_unique<scip::ScipDriver>(cfg.scip, &scip_log);
  }
  can::CanParams cp = cfg.can;
  if (d.odom_source == runtime::OdomSource::kCandump) {
    cp.source = can::SourceKind::kReplay;
    if (!d.candump_log.empty()) cp.replay_file = d.candump_log;
  }
  if (cp.source == can::SourceKind::kReplay) {
    can::ReplayOptions ro;
    ro.path = cp.replay_file;
    ro.realtime = cp.replay_realtime;
    ro.speed = d.replay_speed;
    auto src = can::ReplaySource::open(ro);
    if (!src) throw std::runtime_error("can: " + src.error());
    can = std::make_unique<can::CanOdometry>(std::move(*src), cp);
  } else {
    auto o = can::CanOdometry::open(cp);
    if (!o) throw std::runtime_error("can: " + o.error());
    can = std::move(*o);
  }

  // Publisher.
  if (d.realtime) {
    // mlockall faults in every page of every thread stack mapped after it:
    // Cyclone's threads would each lock the default 8 MiB (RLIMIT_STACK).
    const runtime::ApplyResult st = runtime::set_default_thread_stack(runtime::kThreadStackBytes);
    if (!st.ok) runtime::log(LogLevel::kWarning, "%s", st.message);
  }
  if (cfg.dds.enabled) {
    auto p = dds::Publisher::create(cfg.dds, map_bounds,
                                    static_cast<std::size_t>(cfg.amcl.max_particles), &dds_log);
    if (!p) throw std::runtime_error("dds: " + p.error());
    pub = std::move(*p);
    if (cfg.dds.particle_cloud_rate_hz > 0.0) {
      cloud.capacity = static_cast<std::size_t>(cfg.amcl.max_particles);
      cloud.particles = std::make_unique<dds::WeightedPose[]>(cloud.capacity);
      cloud_period_ns = static_cast<StampNs>(std::llround(1e9 / cfg.dds.particle_cloud_rate_hz));
    }
  }

  // Supervisor outputs.
  if (!d.trajectory_tum.empty()) tum = std::make_unique<io::TumWriter>(d.trajectory_tum, "agrilocd trajectory (map_T_base)");
  if (d.save_pose_rate_hz > 0.0 && !d.state_file.empty())
    state_writer = std::make_unique<runtime::StateFileWriter>(d.state_file);
}

// ---- scip thread -------------------------------------------------------------
void Daemon::Impl::scip_thread() noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(ThreadId::kScip)];
  const runtime::RuntimeParams& d = cfg.daemon;
  const bool pub_scan = pub != nullptr && cfg.dds.publish_scan;
  // Start-up of this thread includes the first connection (opening the
  // transport allocates once), bounded so a missing sensor does not block
  // READY: the daemon then starts with "scan LOST" and keeps reconnecting.
  const std::int64_t connect_deadline = runtime::monotonic_ns() + seconds_to_ns(kFirstConnectTimeoutS);
  bool have_scan = false;
  while (!stop.load(std::memory_order_relaxed) && runtime::monotonic_ns() < connect_deadline) {
    h.beat();
    if (scip->poll(*driver_scan, kScipPollMs)) {
      have_scan = true;
      break;
    }
  }
  if (!have_scan) runtime::log(LogLevel::kErr, "no scan from the laser within %.0f s of start-up", kFirstConnectTimeoutS);
  h.mark_started();
  while (!stop.load(std::memory_order_relaxed)) {
    if (have_scan || scip->poll(*driver_scan, kScipPollMs)) {
      have_scan = false;
      ScanMsg& m = *scan_out;
      m.scan = driver_scan->scan;
      m.arrival_ns = runtime::monotonic_ns();
      // First byte on the monotonic clock (the driver stamps it on the wall clock).
      m.received_ns = m.arrival_ns - std::max<std::int64_t>(0, runtime::wall_ns() - driver_scan->receive_ns);
      if (replay_stamps && hooks.served_scans != nullptr) {
        // Exact: the log scan the fake sent in the frame with this SCIP time stamp.
        served.take(*hooks.served_scans);
        StampNs log_stamp = 0;
        if (served.match(driver_scan->sensor_time_ms, log_stamp)) {
          m.scan.stamp_ns = log_stamp;
        } else {
          ++restamp_misses;  // no match: keep the previous mapping
          if (!replay_anchored) replay_host0 = m.scan.stamp_ns;
          m.scan.stamp_ns = replay_log0 + static_cast<StampNs>(std::llround(
              static_cast<double>(m.scan.stamp_ns - replay_host0) * d.replay_speed));
        }
        replay_log0 = m.scan.stamp_ns;  // re-anchor the fallback on the last exact stamp
        replay_host0 = driver_scan->scan.stamp_ns;
        replay_anchored = true;
      } else if (replay_stamps) {
        if (!replay_anchored) {
          replay_host0 = m.scan.stamp_ns;
          replay_anchored = true;
        }
        const double dt = static_cast<double>(m.scan.stamp_ns - replay_host0) * d.replay_speed;
        m.scan.stamp_ns = replay_log0 + static_cast<StampNs>(std::llround(dt));
      }
      scan_q->push_drop_oldest(m);
      if (pub_scan) {
        pubscan_q->push_drop_oldest(m.scan);
        pose_bell.ring();
      }
      scans_received.fetch_add(1, std::memory_order_relaxed);
      last_scan_ns.store(m.arrival_ns, std::memory_order_relaxed);
      bell.ring();
    }
    h.beat();
  }
  scip->shutdown();
  if (restamp_misses > 0)
    runtime::log(LogLevel::kWarning, "replay: %llu scans had no matching served scan (stamp mapped by time)",
                 static_cast<unsigned long long>(restamp_misses));
  h.mark_finished();
}

// ---- scan log thread (scan_source log; runs as "scip") ----------------------
// Unpaced replay: wait until the odometry source has read up to this scan's
// stamp (or ended) and the scan queue has room, so neither source outruns the
// other or the estimator and nothing is dropped. False when stopping.
bool Daemon::Impl::lockstep_wait_scan(runtime::Heartbeat& h, StampNs stamp) noexcept {
  scan_pending_stamp.store(stamp, std::memory_order_release);
  while (!can_finished.load(std::memory_order_acquire) && odom_next_stamp.load(std::memory_order_acquire) < stamp) {
    if (stop.load(std::memory_order_relaxed)) return false;
    h.beat();
    runtime::sleep_ns(kLockstepPollNs);
  }
  while (!has_room(*scan_q)) {
    if (stop.load(std::memory_order_relaxed)) return false;
    h.beat();
    runtime::sleep_ns(kLockstepPollNs);
  }
  return true;
}

void Daemon::Impl::scan_log_thread() noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(ThreadId::kScip)];
  const runtime::RuntimeParams& d = cfg.daemon;
  const bool pub_scan = pub != nullptr && cfg.dds.publish_scan;
  bool anchored = false;
  std::int64_t mono0 = 0;
  StampNs log0 = 0;
  std::uint32_t sequence = 0;
  std::uint64_t read_errors = 0;
  auto next_laser = [&]() noexcept {
    try {
      while (scan_log->next(*scan_record)) {
        const io::CarmenKind k = scan_record->kind;
        if (k == io::CarmenKind::kFlaser || k == io::CarmenKind::kRawLaser || k == io::CarmenKind::kRobotLaser1)
          return true;
      }
    } catch (...) {
      ++read_errors;  // a read error ends the log, like its end
    }
    return false;
  };
  // Start-up of this thread includes the first record (the reader sizes its
  // line and token buffers on it), like the scip thread's first scan.
  bool got = next_laser();
  h.mark_started();
  while (got && !stop.load(std::memory_order_relaxed)) {
    const StampNs stamp = scan_record->stamp_ns;
    if (lockstep) {
      if (!lockstep_wait_scan(h, stamp)) break;
    } else {
      // Paced by the log's stamps at replay_speed, anchored at the first scan.
      if (!anchored) {
        anchored = true;
        mono0 = runtime::monotonic_ns();
        log0 = scan_pace_origin != 0 && scan_pace_origin <= stamp ? scan_pace_origin : stamp;
      }
      const std::int64_t due =
          mono0 + static_cast<std::int64_t>(static_cast<double>(stamp - log0) / d.replay_speed);
      for (std::int64_t now = runtime::monotonic_ns(); now < due && !stop.load(std::memory_order_relaxed);
           now = runtime::monotonic_ns()) {
        runtime::sleep_ns(std::min<std::int64_t>(due - now, static_cast<std::int64_t>(kScipPollMs) * kMs));
        h.beat();
      }
      if (stop.load(std::memory_order_relaxed)) break;
    }
    ScanMsg& m = *scan_out;
    m.scan = scan_record->scan;
    m.scan.stamp_ns = stamp;
    m.scan.sequence = sequence++;
    m.arrival_ns = runtime::monotonic_ns();
    m.received_ns = m.arrival_ns;
    scan_q->push_drop_oldest(m);
    if (pub_scan) {
      pubscan_q->push_drop_oldest(m.scan);
      pose_bell.ring();
    }
    scans_received.fetch_add(1, std::memory_order_relaxed);
    last_scan_ns.store(m.arrival_ns, std::memory_order_relaxed);
    bell.ring();
    h.beat();
    got = next_laser();
  }
  scans_finished.store(true, std::memory_order_release);
  if (read_errors > 0) runtime::log(LogLevel::kErr, "scan log %s: read error, treated as its end", d.replay_log.c_str());
  runtime::log(LogLevel::kNotice, "scan log %s ended after %u scans", d.replay_log.c_str(), sequence);
  // Keep beating until stopped: a finished replay source is not a hung thread.
  while (!stop.load(std::memory_order_relaxed)) {
    h.beat();
    runtime::sleep_ns(static_cast<std::int64_t>(kScipPollMs) * kMs);
  }
  h.mark_finished();
}

// ---- can thread --------------------------------------------------------------
void Daemon::Impl::can_thread() noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(ThreadId::kCan)];
  OdometrySample s;
  const bool pub_odom = pub != nullptr && cfg.dds.publish_odom;
  h.mark_started();
  while (!stop.load(std::memory_order_relaxed)) {
    if (can->poll(s, kCanPollMs)) {
      if (lockstep) {
        // Unpaced replay: at most kLockstepLeadNs ahead of the scan source,
        // and wait for room instead of rejecting (nothing is lost).
        odom_next_stamp.store(s.stamp_ns, std::memory_order_release);
        for (;;) {
          if (stop.load(std::memory_order_relaxed) || scans_finished.load(std::memory_order_acquire)) break;
          const StampNs pending = scan_pending_stamp.load(std::memory_order_acquire);
          if (pending != INT64_MIN && s.stamp_ns <= pending + kLockstepLeadNs) break;
          h.beat();
          runtime::sleep_ns(kLockstepPollNs);
        }
        while (!has_room(*odom_q) && !stop.load(std::memory_order_relaxed)) {
          h.beat();
          runtime::sleep_ns(kLockstepPollNs);
        }
      }
      odom_q->try_push(s);  // full: rejected and counted (the estimator stalled)
      if (pub_odom) {
        pubodom_q->push_drop_oldest(s);
        pose_bell.ring();
      }
      odom_received.fetch_add(1, std::memory_order_relaxed);
      last_odom_ns.store(runtime::monotonic_ns(), std::memory_order_relaxed);
      last_odom_degraded.store(s.degraded, std::memory_order_relaxed);
      // Odometry matters to the estimator only when a scan waits for it; else
      // it is merged when the next scan wakes the estimator. Not waking it 50
      // times a second spares a futex call here and a wake-up of its CPU.
      if (estimator_wants_odom.load(std::memory_order_seq_cst)) bell.ring();
      else bell.poke();
    } else if (can->finished()) {
      can_finished.store(true, std::memory_order_release);
      runtime::sleep_ns(kCanPollMs * kMs);  // keep beating; nothing more will come
    }
    h.beat();
  }
  h.mark_finished();
}

// ---- estimator thread --------------------------------------------------------
void Daemon::Impl::apply_degrade_level() noexcept {
  const DegradeStep& st = ladder.step();
  localizer::Budget b;
  b.skip_ndt = st.skip_ndt;
  particle_cap = 0;
  if (st.particle_divisor > 1) {
    // Amcl clamps the cap to [min_particles, max_particles].
    particle_cap = std::max(cfg.amcl.max_particles / st.particle_divisor, cfg.amcl.min_particles);
    b.particle_limit = static_cast<std::int32_t>(particle_cap);
  }
  loc->set_budget(b);
  degrade_level_shared.store(ladder.level(), std::memory_order_relaxed);
  particle_cap_shared.store(particle_cap, std::memory_order_relaxed);
}

void Daemon::Impl::process(const runtime::MergedInput& in) noexcept {
  const runtime::RuntimeParams& d = cfg.daemon;
  const std::int64_t budget = budget_ns.load(std::memory_order_relaxed);
  const LaserScan* scan = in.scan;
  const DegradeStep& step = ladder.step();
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
  if (ladder.level() > 0) degraded_scans.fetch_add(1, std::memory_order_relaxed);
  if (particle_cap > 0) ++particle_limited;
  // The pose first (with publish_before_update the filter update of this scan
  // waits for finish(), after the pose is queued), then the rest of the scan.
  const std::int64_t t0 = runtime::monotonic_ns();
  const bool finish_pending = loc->process_pose(in.odom, *scan);
  const localizer::LocalizerOutput& out = loc->output();
  const std::int64_t t1 = runtime::monotonic_ns();

  const ScanTimes& tm = times[in.scan->sequence % kArrivalRing];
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
  {
    const auto nc = std::min<std::size_t>(static_cast<std::size_t>(std::max(out.diag.candidate_count, 0)), pm.candidates.size());
    std::copy_n(out.diag.candidates.begin(), nc, pm.candidates.begin());
    pm.candidate_count = static_cast<std::int32_t>(nc);
    pm.search_active = out.diag.search_active;
    pm.search_lead_nats = out.diag.search_lead_nats;
  }
  pm.received_ns = tm.received_ns > 0 ? tm.received_ns : t0;
  pm.queued_ns = t1;
  pose_q->push_drop_oldest(pm);
  record_q->try_push(pm);
  pose_bell.ring();
  loc_state.store(static_cast<std::uint8_t>(out.pose.estimate.state), std::memory_order_relaxed);
  if (finish_pending) {
    // The pose is out: a wake-up that takes long now delays nothing that counts.
    if (helper.running() && loc->amcl().particles().size() >= amcl::Amcl::kParallelMinParticles)
      helper.wake(runtime::monotonic_ns() + kHelperJobNs);
    loc->finish();
  }
  const std::int64_t t2 = runtime::monotonic_ns();
  if (cloud_period_ns > 0) hand_over_cloud(out.pose.estimate);
  scans_processed.fetch_add(1, std::memory_order_relaxed);
  if (out.diag.ndt_skipped) ++ndt_skipped;
  if (finish_pending) ++early_poses;
  late_corrections = out.totals.late_corrections_total;
  ++level_scans[static_cast<std::size_t>(ladder.level())];
  level_particles[static_cast<std::size_t>(ladder.level())] += static_cast<double>(out.diag.particle_count);

  // Stage accounting (arrival -> popped -> released by the merger -> computed).
  const bool timed = tm.arrival_ns > 0;
  const std::int64_t lat = timed ? t1 - tm.arrival_ns : t1 - t0;
  latency.add(lat);
  compute.add(t1 - t0);
  (out.diag.filter_updated ? compute_update : compute_predict).add(t1 - t0);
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
    if (out.diag.filter_updated) ++slow.filter_updates;
    if (out.diag.ndt_ran) ++slow.ndt_runs;
  }
  if (lat > budget) deadline_misses.fetch_add(1, std::memory_order_relaxed);

  // Adaptive degradation on the compute time (the part the estimator
  // controls). Two limits: the pose's own compute against the deadline, and
  // the whole scan (pose and finish() together: the work after the pose still
  // delays the next scan) against the scan period. A scan with an AMCL filter
  // update costs ~10x one without, and both limits hold per scan, so each kind
  // has its own EWMA and the more expensive one decides.
  const double period = period_ewma_ns > 0.0 ? period_ewma_ns : static_cast<double>(kNominalScanPeriodNs);
  const ScanCost cost{static_cast<double>(t1 - t0), static_cast<double>(t2 - t0), out.diag.filter_updated};
  if (ladder.on_scan(cost, static_cast<double>(budget), period, d.adaptive_degradation)) apply_degrade_level();
}

void Daemon::Impl::hand_over_cloud(const PoseEstimate& e) noexcept {
  if (e.state == LocalizationState::kUninitialized) return;
  const StampNs t = e.stamp_ns;
  if (cloud_have_last && t >= cloud_last_ns && t - cloud_last_ns < cloud_period_ns) return;  // not due
  cloud_have_last = true;
  cloud_last_ns = t;
  if (cloud.full.load(std::memory_order_acquire)) {  // previous snapshot not published yet
    clouds_dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const auto ps = loc->amcl().particles();
  const std::size_t n = std::min(ps.size(), cloud.capacity);
  for (std::size_t i = 0; i < n; ++i) cloud.particles[i] = dds::WeightedPose{ps[i].pose, ps[i].weight};
  cloud.count = n;
  cloud.stamp_ns = t;
  cloud.full.store(true, std::memory_order_release);
}

void Daemon::Impl::estimator_thread() noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(ThreadId::kEstimator)];
  OdometrySample s;
  dds::InitialPoseRequest req;
  runtime::MergedInput in;
  runtime::RateLimit reinit_log(kLogBurstNs);
  getrusage(RUSAGE_THREAD, &est_ru0);
  h.mark_started();
  while (!stop.load(std::memory_order_relaxed)) {
    const std::uint32_t seen = bell.value();
    bool work = false;
    while (reinit_q->try_pop(req)) {
      loc->init_gaussian(req.map_T_base, req.cov);
      if (reinit_log.allow(runtime::monotonic_ns()))
        runtime::log(LogLevel::kNotice, "re-initialised at (%.3f, %.3f, %.3f) from /initialpose", req.map_T_base.x,
                     req.map_T_base.y, req.map_T_base.yaw);
      work = true;
    }
    while (odom_q->try_pop(s)) {
      merger->add_odometry(s);
      work = true;
    }
    while (scan_q->try_pop(*scan_in)) {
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
    const bool ended = input_ended.load(std::memory_order_acquire);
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
    if (ended && !work && scan_q->empty()) estimator_drained.store(true, std::memory_order_release);
    if (hooks.stall_estimator_ms > 0 && !injected_stall_done &&
        scans_processed.load(std::memory_order_relaxed) >= hooks.stall_estimator_after_scans) {
      injected_stall_done = true;  // a hung estimator: no heartbeat for stall_estimator_ms
      const std::int64_t until = runtime::monotonic_ns() + hooks.stall_estimator_ms * kMs;
      while (runtime::monotonic_ns() < until && !stop.load(std::memory_order_relaxed)) runtime::sleep_ns(kMs);
    }
    h.beat();
    estimator_wants_odom.store(merger->waiting_scans() > 0, std::memory_order_seq_cst);
    if (!work) {
      const std::int64_t now = runtime::monotonic_ns();
      const std::int64_t due = predicted_arrival_ns();
      spin_start_ns = 0;
      if (due == 0 || now > due + kPostSpinNs) {
        bell.wait(seen, kEstimatorIdleWaitNs, kEstimatorSpinNs);
      } else if (now < due - kPreSpinNs) {
        bell.wait(seen, due - kPreSpinNs - now, 0);  // odometry may ring earlier
      } else {
        spin_start_ns = now;
        bell.wait(seen, due + kPostSpinNs - now, due + kPostSpinNs - now);  // spin through the window
        if (runtime::monotonic_ns() >= due + kPostSpinNs) spin_start_ns = 0;  // window over: a later scan waited for a wake
      }
    }
  }
  getrusage(RUSAGE_THREAD, &est_ru1);
  h.mark_finished();
}

// ---- publish thread ----------------------------------------------------------
void Daemon::Impl::publish_thread() noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(ThreadId::kPublish)];
  PoseMsg pm;
  std::unique_ptr<LaserScan> sc = std::make_unique<LaserScan>();
  OdometrySample od;
  dds::InitialPoseRequest req;
  PoseMsg last{};
  bool have_pose = false;
  dds::LocalizationDiagnostics diag{};
  std::int64_t diag_t0 = runtime::monotonic_ns();
  std::uint64_t diag_scans0 = scans_received.load();
  std::uint64_t diag_odom0 = odom_received.load();
  h.mark_started();
  while (!stop.load(std::memory_order_relaxed)) {
    const std::uint32_t seen = pose_bell.value();
    bool work = false;
    while (pose_q->try_pop(pm)) {
      if (pub) pub->publish_pose(pm.estimate, pm.odom_T_base);
      const std::int64_t done = runtime::monotonic_ns();
      stage_publish.add(done - pm.queued_ns);
      end_to_end.add(done - pm.received_ns);
      last = pm;
      have_pose = true;
      work = true;
    }
    if (cloud.full.load(std::memory_order_acquire)) {
      if (pub && pub->publish_particle_cloud(cloud.stamp_ns, std::span<const dds::WeightedPose>(
                                                                 cloud.particles.get(), cloud.count)))
        clouds_published.fetch_add(1, std::memory_order_relaxed);
      cloud.full.store(false, std::memory_order_release);
      work = true;
    }
    const std::int64_t now = runtime::monotonic_ns();
    if (pub && now - diag_t0 >= kDiagnosticsPeriodNs) {
      const double dt = static_cast<double>(now - diag_t0) * 1e-9;
      const std::uint64_t n_scans = scans_received.load(std::memory_order_relaxed);
      const std::uint64_t n_odom = odom_received.load(std::memory_order_relaxed);
      diag.scan_rate_hz = static_cast<float>(static_cast<double>(n_scans - diag_scans0) / dt);
      diag.odom_rate_hz = static_cast<float>(static_cast<double>(n_odom - diag_odom0) / dt);
      diag_t0 = now;
      diag_scans0 = n_scans;
      diag_odom0 = n_odom;
      if (have_pose) {
        dds::set_pose_fields(diag, last.estimate);
        dds::set_candidates(diag, std::span(last.candidates.data(), static_cast<std::size_t>(last.candidate_count)),
                            last.search_active, last.search_lead_nats);
      } else {
        diag.stamp_ns = runtime::wall_ns();
        diag.state = LocalizationState::kUninitialized;
        dds::set_candidates(diag, std::span<const Pose2>{}, std::span<const double>{}, false, 0.0);
      }
      diag.scans_processed = static_cast<std::uint32_t>(scans_processed.load(std::memory_order_relaxed));
      diag.scans_dropped = static_cast<std::uint32_t>(scan_q->dropped() + scan_q->rejected());
      diag.deadline_misses = static_cast<std::uint32_t>(deadline_misses.load(std::memory_order_relaxed));
      diag.ndt_score = have_pose && last.ndt_ran ? static_cast<float>(last.ndt_inlier_fraction)
                                                 : std::numeric_limits<float>::quiet_NaN();
      set_observability(diag, last);
      if (cfg.dds.publish_diagnostics) {
        pub->publish_diagnostics(diag);
        diagnostics_published.fetch_add(1, std::memory_order_relaxed);
      }
      pub->check_matches();
    }
    while (pubscan_q->try_pop(*sc)) {
      if (pub) pub->publish_scan(*sc);
      work = true;
    }
    while (pubodom_q->try_pop(od)) {
      if (pub) pub->publish_odometry(od);
      work = true;
    }
    if (pub) {
      while (pub->poll_initial_pose(req)) {
        if (!reinit_q->try_push(req)) runtime::log(LogLevel::kWarning, "initial pose dropped: re-init queue full");
        bell.ring();
      }
    }
    h.beat();
    if (!work) pose_bell.wait(seen, kPublishIdleWaitNs);
  }
  h.mark_finished();
}

// ---- supervisor (main thread) ------------------------------------------------
DaemonReport Daemon::Impl::supervise() {
  const runtime::RuntimeParams& d = cfg.daemon;
  runtime::Supervisor sup(*sink, runtime::SupervisorConfig{seconds_to_ns(d.thread_stall_timeout_s),
                                                           seconds_to_ns(1.0 / d.status_rate_hz)});
  const std::int64_t wd = runtime::SdNotifySink::watchdog_interval_ns();
  const std::int64_t ping_period = wd > 0 ? wd / 4 : kDefaultPingPeriodNs;
  const std::int64_t save_period = d.save_pose_rate_hz > 0.0 ? seconds_to_ns(1.0 / d.save_pose_rate_hz) : 0;

  const runtime::ApplyResult lm = runtime::lock_memory(d);
  if (!lm.ok) runtime::log(LogLevel::kWarning, "%s", lm.message);

  auto start_thread = [&](ThreadId id, void (Impl::*fn)() noexcept) {
    WorkerStart& w = worker_start[static_cast<std::size_t>(id)];
    w = WorkerStart{this, id, fn};
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    // A small fixed stack: with mlockall(MCL_FUTURE) every stack page is resident.
    pthread_attr_setstacksize(&attr, runtime::kThreadStackBytes);
    const int e = pthread_create(&threads[static_cast<std::size_t>(id)], &attr, &worker_main, &w);
    pthread_attr_destroy(&attr);
    if (e != 0) throw std::runtime_error(std::string("cannot start thread ") + runtime::thread_spec(id).name + ": " + std::strerror(e));
    thread_running[static_cast<std::size_t>(id)] = true;
  };
  if (d.estimator_helper) start_helper();
  std::int64_t now = runtime::monotonic_ns();
  last_scan_ns.store(now);
  last_odom_ns.store(now);
  start_thread(ThreadId::kEstimator, &Impl::estimator_thread);
  start_thread(ThreadId::kPublish, &Impl::publish_thread);
  start_thread(ThreadId::kCan, &Impl::can_thread);
  start_thread(ThreadId::kScip, scan_from_log ? &Impl::scan_log_thread : &Impl::scip_thread);
  for (const auto& spec : runtime::kThreadTable) {
    while (!hb[static_cast<std::size_t>(spec.id)].started()) runtime::sleep_ns(kMs);
    sup.watch(spec.name, hb[static_cast<std::size_t>(spec.id)], runtime::monotonic_ns());
  }
  runtime::log(LogLevel::kNotice, "%s", start.reason.c_str());
  sup.ready("starting | scan 0.0 Hz | odom 0.0 Hz");
  is_ready.store(true);
  runtime::log(LogLevel::kNotice, "agrilocd ready: threads scip, can, estimator, publish running");

  std::int64_t next_ping = 0;
  std::int64_t next_save = save_period > 0 ? runtime::monotonic_ns() + save_period : INT64_MAX;
  std::int64_t rate_t0 = runtime::monotonic_ns();
  std::uint64_t rate_scans0 = 0;
  std::uint64_t rate_odom0 = 0;
  double scan_hz = 0.0;
  double odom_hz = 0.0;
  bool scan_lost = false;
  bool odom_stale = false;
  auto last_state = LocalizationState::kUninitialized;
  std::int64_t ended_since = 0;
  PoseMsg pm;
  std::uint64_t poses = 0;
  std::uint64_t state_writes = 0;

  for (;;) {
    now = runtime::monotonic_ns();
    // Poses: trajectory and the last good pose.
    while (record_q->try_pop(pm)) {
      if (tum) {
        try {
          tum->write(pm.estimate.stamp_ns, pm.estimate.map_T_base);
          ++poses;
        } catch (const std::exception& e) {
          runtime::log(LogLevel::kErr, "trajectory: %s", e.what());
          tum.reset();
        }
      }
      last_pose = pm;
      if (pm.estimate.state == LocalizationState::kTracking) {
        have_good_pose = true;
        last_good_pose = pm;
      }
    }
    if (state_writer && have_good_pose && now >= next_save) {
      if (save_pose()) ++state_writes;
      next_save = now + save_period;
    }

    // Health.
    const bool sl = now - last_scan_ns.load() > seconds_to_ns(d.scan_timeout_s);
    const bool os = now - last_odom_ns.load() > seconds_to_ns(d.odom_timeout_s) || last_odom_degraded.load();
    if (sl != scan_lost) {
      if (sl) {
        ++report.scan_lost_events;
        runtime::log(LogLevel::kErr, "laser scans lost: none for %.1f s (driver keeps reconnecting)", d.scan_timeout_s);
      } else {
        ++report.scan_recovered_events;
        runtime::log(LogLevel::kNotice, "laser scans are back");
      }
      scan_lost = sl;
    }
    if (os != odom_stale) {
      if (os) {
        ++report.odom_stale_events;
        runtime::log(LogLevel::kWarning, "wheel odometry stale or degraded");
      } else {
        runtime::log(LogLevel::kNotice, "wheel odometry is back");
      }
      odom_stale = os;
    }
    const auto st = static_cast<LocalizationState>(loc_state.load());
    if (st != last_state) {
      runtime::log(st == LocalizationState::kLost ? LogLevel::kErr : LogLevel::kNotice, "localisation: %s -> %s",
                   runtime::state_name(last_state), runtime::state_name(st));
      last_state = st;
    }
    if (now - rate_t0 >= kNsPerSecond) {
      const std::uint64_t sc = scans_received.load();
      const std::uint64_t od = odom_received.load();
      const double dt = static_cast<double>(now - rate_t0) * 1e-9;
      scan_hz = static_cast<double>(sc - rate_scans0) / dt;
      odom_hz = static_cast<double>(od - rate_odom0) / dt;
      rate_t0 = now;
      rate_scans0 = sc;
      rate_odom0 = od;
    }
    runtime::StatusSummary ss;
    ss.state = st;
    ss.scan_rate_hz = scan_hz;
    ss.odom_rate_hz = odom_hz;
    ss.std_xy_m = std::max(last_pose.std_dev[0], last_pose.std_dev[1]);
    ss.std_yaw_rad = last_pose.std_dev[2];
    ss.deadline_misses = deadline_misses.load();
    ss.scans_dropped = scan_q->dropped() + scan_q->rejected();
    ss.scan_lost = scan_lost;
    ss.odom_stale = odom_stale;
    ss.degrade_level = degrade_level_shared.load();
    ss.beam_stride = kLadder[static_cast<std::size_t>(ss.degrade_level)].beam_stride;
    ss.particle_limit = particle_cap_shared.load();
    ss.ndt_skipped = kLadder[static_cast<std::size_t>(ss.degrade_level)].skip_ndt;
    char line[256];
    runtime::format_status(ss, line);
    sup.status(line, now);
    if (now >= next_ping) {
      sup.tick(now);
      next_ping = now + ping_period;
    }
    runtime::log_drain();

    // Stop conditions.
    if (stop.load() || (hooks.handle_signals && g_signal_stop.load())) break;
    if (d.exit_at_end_of_input && !input_ended.load()) {
      const bool silent = scan_from_log ? scans_finished.load()
                                        : now - last_scan_ns.load() > seconds_to_ns(d.end_of_input_timeout_s);
      if (can_finished.load() && silent) {
        runtime::log(LogLevel::kNotice, "end of replayed input");
        input_ended.store(true);
        bell.ring();
      }
    }
    if (input_ended.load()) {
      if (ended_since == 0) ended_since = now;
      if ((estimator_drained.load() && record_q->empty()) || now - ended_since > 10 * kNsPerSecond) break;
    }
    runtime::sleep_ns(kSupervisorTickNs);
  }

  sup.stopping();
  stop.store(true);
  bell.ring();
  join_threads();
  while (record_q->try_pop(pm)) {
    if (tum) {
      tum->write(pm.estimate.stamp_ns, pm.estimate.map_T_base);
      ++poses;
    }
    last_pose = pm;
    if (pm.estimate.state == LocalizationState::kTracking) {
      have_good_pose = true;
      last_good_pose = pm;
    }
  }
  if (tum) tum->close();
  // A clean stop saves the last pose once more, so a restart resumes exactly
  // where the robot stopped (a crash resumes from the last periodic write).
  if (state_writer && have_good_pose && save_pose()) ++state_writes;
  runtime::log_drain();

  DaemonReport& r = report;
  r.scans_received = scans_received.load();
  r.scans_processed = scans_processed.load();
  r.scan_queue_dropped = scan_q->dropped() + scan_q->rejected();
  r.odom_received = odom_received.load();
  r.odom_queue_rejected = odom_q->rejected();
  const auto& mc = merger->counters();
  r.merger_late_scans = mc.scans_late + mc.scans_overflow;
  r.merger_out_of_order_odom = mc.odom_out_of_order;
  r.odom_extrapolated = mc.odom_extrapolated;
  r.odom_stale = mc.odom_stale;
  r.odom_interpolated = mc.scans_released - mc.odom_extrapolated - mc.odom_stale;
  r.deadline_misses = deadline_misses.load();
  r.degraded_scans = degraded_scans.load();
  r.beam_reduced_scans = beam_reduced;
  r.particle_limited_scans = particle_limited;
  r.ndt_skipped_scans = ndt_skipped;
  r.early_poses = early_poses;
  r.late_corrections = late_corrections;
  r.degrade_steps_up = ladder.steps_up();
  r.degrade_steps_down = ladder.steps_down();
  r.degrade_max_level = ladder.max_level();
  r.final_degrade_level = ladder.level();
  for (std::size_t i = 0; i < kLadder.size() && i < r.scans_at_level.size(); ++i) {
    r.scans_at_level[i] = level_scans[i];
    r.mean_particles_at_level[i] = level_scans[i] > 0 ? level_particles[i] / static_cast<double>(level_scans[i]) : 0.0;
  }
  r.start_source = start.source;
  r.start_reason = start.reason;
  r.poses_written = poses;
  r.watchdog_pings = sup.pings();
  r.state_file_writes = state_writes;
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
  r.stage_publish = stage_publish.report();
  r.arrival_jitter = arrival_jitter.report();
  r.spin_stalls = spin_stalls;
  r.spin_stall_max_ms = static_cast<double>(spin_stall_max_ns) / 1e6;
  r.end_to_end = end_to_end.report();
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
  r.particle_clouds_published = clouds_published.load();
  r.particle_clouds_dropped = clouds_dropped.load();
  r.diagnostics_published = diagnostics_published.load();
  r.final_state = static_cast<LocalizationState>(loc_state.load());
  r.exit_code = 0;
  return r;
}

// ---------------------------------------------------------------------------
Daemon::Daemon(const config::Config& cfg, DaemonHooks hooks) : impl_(std::make_unique<Impl>(cfg, hooks)) {
  impl_->build();
}
Daemon::~Daemon() {
  if (impl_) {
    impl_->stop.store(true);
    impl_->bell.ring();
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

void Daemon::request_stop() noexcept { impl_->stop.store(true); }
void Daemon::set_deadline_ms(double ms) noexcept {
  impl_->budget_ns.store(static_cast<std::int64_t>(std::clamp(ms, 0.1, 1000.0) * 1e6), std::memory_order_relaxed);
}
std::uint64_t Daemon::scans_processed() const noexcept { return impl_->scans_processed.load(); }
int Daemon::degrade_level() const noexcept { return impl_->degrade_level_shared.load(); }
void Daemon::notify_end_of_input() noexcept {
  impl_->input_ended.store(true);
  impl_->bell.ring();
}
bool Daemon::ready() const noexcept { return impl_->is_ready.load(); }

}  // namespace agriloc::daemon
