// The daemon's wiring: the links between the stages, the stages in data-path
// order, their threads, and the report at the end. Each stage's own contract
// is in its header (see docs/daemon.md for the whole picture).
#include "agriloc/daemon/daemon.hpp"

#include <csignal>
#include <cstring>
#include <fstream>
#include <pthread.h>
#include <stdexcept>
#include <string>
#include <vector>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/threads.hpp"
#include "can_source.hpp"
#include "dds_source.hpp"
#include "estimator_stage.hpp"
#include "links.hpp"
#include "lockstep.hpp"
#include "merge_stage.hpp"
#include "publish_stage.hpp"
#include "scan_log_source.hpp"
#include "scip_source.hpp"
#include "source.hpp"
#include "supervision.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;
using runtime::ThreadId;

std::atomic<bool> g_signal_stop{false};
void on_signal(int) { g_signal_stop.store(true); }
/// SIGHUP and SIGUSR1 write the state file and change nothing else: a
/// stray `kill -HUP` (logrotate, a terminal closing) never kills the daemon
/// without its state, and reload is not implemented.
std::atomic<bool> g_signal_save{false};
void on_save_signal(int) { g_signal_save.store(true); }

std::int64_t read_vm_hwm_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.compare(0, 6, "VmHWM:") == 0) return std::strtoll(line.c_str() + 6, nullptr, 10);
  return 0;
}

/// Start-up checks of the source choice; true for an unpaced log replay
/// (the sources run in Lockstep).
bool check_sources(const config::Config& cfg) {
  const runtime::RuntimeParams& d = cfg.daemon;
  if (d.scan_source != runtime::ScanSource::kLog) return false;
  const bool odom_from_log =
      d.odom_source == runtime::OdomSource::kCandump || cfg.can.source == can::SourceKind::kReplay;
  if (d.replay_log.empty()) throw std::runtime_error("daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log)");
  if (!odom_from_log)
    throw std::runtime_error("daemon.scan_source 'log' needs odometry from a log too (daemon.odom_source "
                             "'candump' or can.source 'replay'): logged scans and live wheels share no clock");
  if (d.replay_realtime != cfg.can.replay_realtime)
    throw std::runtime_error(std::string("daemon.replay_realtime (") + (d.replay_realtime ? "true" : "false") +
                             ") must equal can.replay_realtime (" + (cfg.can.replay_realtime ? "true" : "false") +
                             "): both logs paced by their stamps, or both as fast as processed");
  return !d.replay_realtime;
}

/// The configuration, validated before any link is sized from it.
config::Config validated(const config::Config& c) {
  config::Config v = c;
  try {
    config::validate(v);
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  return v;
}

std::size_t cloud_capacity(const config::Config& c) {
  return c.dds.enabled && c.dds.particle_cloud_rate_hz > 0.0 ? static_cast<std::size_t>(c.amcl.max_particles) : 0;
}

}  // namespace

// ---------------------------------------------------------------------------
struct Daemon::Impl {
  config::Config cfg;
  DaemonHooks hooks;
  runtime::SdNotifySink sd_sink;
  runtime::NotifySink* sink{nullptr};
  std::atomic<bool> is_ready{false};

  // Links between the stages (links.hpp, source.hpp).
  RunControl ctl;
  EstimatorInbox est_in;
  PublishInbox pub_in;
  PoseRecordQueue records{kRecordQueueCapacity};
  InputCounters inputs;
  EstimatorStatus status;
  ScanOutlet scan_out{est_in, cfg.dds.enabled && cfg.dds.publish_scan ? &pub_in : nullptr, inputs};
  OdomOutlet odom_out{est_in, cfg.dds.enabled && cfg.dds.publish_odom ? &pub_in : nullptr, inputs};
  std::unique_ptr<Lockstep> lockstep;  // unpaced log replay only
  std::unique_ptr<DdsInputSet> dds_inputs;  // DDS sources / map (outlives the sources)

  // Stages, in data-path order.
  std::vector<std::unique_ptr<Source>> sources;
  std::unique_ptr<MergeStage> merge;
  std::unique_ptr<EstimatorStage> estimator;
  std::unique_ptr<PublishStage> publish;
  std::unique_ptr<Supervision> supervision;

  // Worker threads (runtime::kThreadTable).
  struct WorkerStart {
    Impl* self{nullptr};
    ThreadId id{ThreadId::kScip};
  };
  std::array<runtime::Heartbeat, runtime::kWorkerThreadCount> hb{};
  std::array<WorkerStart, runtime::kWorkerThreadCount> worker_start{};
  std::array<pthread_t, runtime::kWorkerThreadCount> threads{};
  std::array<bool, runtime::kWorkerThreadCount> thread_running{};

  Impl(const config::Config& c, DaemonHooks h)
      : cfg(validated(c)), hooks(h), est_in(cfg.daemon), pub_in(cfg.daemon, cloud_capacity(cfg)) {}

  void build();
  void make_sources(bool lockstep_on);
  static void* worker_main(void* arg) noexcept;
  void run_worker(ThreadId id) noexcept;
  void start_workers();
  void join_threads() noexcept;
  DaemonReport supervise();
  DaemonReport report() const;
};

// The wiring (start-up, after the constructor validated the configuration
// and sized the links; every stage throws std::runtime_error naming the file,
// key or device it could not use).
void Daemon::Impl::build() {
  const runtime::RuntimeParams& d = cfg.daemon;
  runtime::log_init(static_cast<std::size_t>(d.log_queue_capacity));
  runtime::log_set_max_level(hooks.quiet ? LogLevel::kWarning : LogLevel::kInfo);
  sink = hooks.notify != nullptr ? hooks.notify : &sd_sink;
  const bool lockstep_on = check_sources(cfg);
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

  merge = std::make_unique<MergeStage>(d, est_in);
  // DDS inputs before the estimator: the laser mount (tf_static) and the map may come from them.
  dds_inputs = open_dds_inputs(cfg);
  OccupancyGrid* topic_map = dds_inputs && dds_inputs->map ? &*dds_inputs->map : nullptr;
  estimator = std::make_unique<EstimatorStage>(cfg, hooks, est_in, *merge, pub_in, records, status, ctl, topic_map);
  if (dds_inputs) dds_inputs->map.reset();  // the estimator keeps what it needs
  make_sources(lockstep_on);
  if (d.realtime) {
    // mlockall faults in every page of every thread stack mapped after it:
    // Cyclone's threads would each lock the default 8 MiB (RLIMIT_STACK).
    const runtime::ApplyResult st = runtime::set_default_thread_stack(runtime::kThreadStackBytes);
    if (!st.ok) runtime::log(LogLevel::kWarning, "%s", st.message);
  }
  std::vector<dds_entity_t> input_readers;  // listed under the node in ros_discovery_info
  if (dds_inputs && dds_inputs->scan) dds_inputs->scan->append_readers(input_readers);
  if (dds_inputs && dds_inputs->odom) dds_inputs->odom->append_readers(input_readers);
  publish = std::make_unique<PublishStage>(cfg, estimator->map_bounds(), pub_in, est_in, inputs, status, ctl,
                                           input_readers);
  supervision = std::make_unique<Supervision>(d, *sink, records, inputs, status, est_in, sources,
                                              hooks.handle_signals ? &g_signal_stop : nullptr);
  supervision->set_map_hash(estimator->map_hash());
  if (hooks.handle_signals) supervision->set_save_request(&g_signal_save);
}

// One scan source and one odometry source, chosen from the configuration,
// pushing through scan_out / odom_out.
void Daemon::Impl::make_sources(bool lockstep_on) {
  if (lockstep_on) lockstep = std::make_unique<Lockstep>();
  if (cfg.daemon.scan_source == runtime::ScanSource::kLog)
    sources.push_back(std::make_unique<ScanLogSource>(cfg, scan_out, lockstep.get(), ctl));
  else if (cfg.daemon.scan_source == runtime::ScanSource::kDds)
    sources.push_back(std::make_unique<DdsScanSource>(cfg, scan_out, *dds_inputs->scan, ctl));
  else
    sources.push_back(std::make_unique<ScipSource>(cfg, scan_out, hooks.served_scans, ctl));
  if (dds_inputs && dds_inputs->odom)
    sources.push_back(std::make_unique<DdsOdomSource>(cfg, odom_out, *dds_inputs->odom, ctl));
  else
    sources.push_back(std::make_unique<CanSource>(cfg, odom_out, lockstep.get(), ctl));
}

// ---- threads -------------------------------------------------------------------
void* Daemon::Impl::worker_main(void* arg) noexcept {
  auto* w = static_cast<WorkerStart*>(arg);
  const runtime::ApplyResult r = runtime::apply_thread_settings(runtime::thread_spec(w->id), w->self->cfg.daemon);
  runtime::log_attach(w->id);
  if (!r.ok) runtime::log(LogLevel::kWarning, "%s", r.message);
  w->self->run_worker(w->id);
  runtime::log_detach();
  return nullptr;
}

void Daemon::Impl::run_worker(ThreadId id) noexcept {
  runtime::Heartbeat& h = hb[static_cast<std::size_t>(id)];
  if (id == ThreadId::kEstimator) return estimator->run(h);
  if (id == ThreadId::kPublish) return publish->run(h);
  for (const auto& src : sources)
    if (src->thread() == id) return src->run(h);
}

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
    if (e != 0)
      throw std::runtime_error(std::string("cannot start thread ") + runtime::thread_spec(id).name + ": " +
                               std::strerror(e));
    thread_running[static_cast<std::size_t>(id)] = true;
  };
  const std::int64_t now = runtime::monotonic_ns();
  inputs.last_scan_ns.store(now);
  inputs.last_odom_ns.store(now);
  start_thread(ThreadId::kEstimator);
  start_thread(ThreadId::kPublish);
  // Odometry first, then scans (make_sources() built them the other way
  // round): a paced log replay anchors both on their threads' start.
  for (auto it = sources.rbegin(); it != sources.rend(); ++it) start_thread((*it)->thread());
  // Each thread finishes its own start-up (first connection, first record).
  for (const auto& spec : runtime::kThreadTable) {
    while (!hb[static_cast<std::size_t>(spec.id)].started()) runtime::sleep_ns(kMs);
    supervision->watch(spec.name, hb[static_cast<std::size_t>(spec.id)], runtime::monotonic_ns());
  }
}

void Daemon::Impl::join_threads() noexcept {
  for (std::size_t i = 0; i < threads.size(); ++i)
    if (thread_running[i]) {
      pthread_join(threads[i], nullptr);
      thread_running[i] = false;
    }
}

// ---- run -----------------------------------------------------------------------
DaemonReport Daemon::Impl::supervise() {
  const runtime::ApplyResult lm = runtime::lock_memory(cfg.daemon);
  if (!lm.ok) runtime::log(LogLevel::kWarning, "%s", lm.message);
  if (cfg.daemon.estimator_helper) estimator->start_helper();
  start_workers();
  runtime::log(LogLevel::kNotice, "%s", estimator->start().reason.c_str());
  supervision->ready(runtime::monotonic_ns());
  is_ready.store(true);
  runtime::log(LogLevel::kNotice, "agrilocd ready: threads scip, can, estimator, publish running%s",
               dds_inputs ? " (scip and can read DDS topics where configured)" : "");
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
  return report();
}

DaemonReport Daemon::Impl::report() const {
  DaemonReport r;
  r.scans_received = inputs.scans_received.load();
  r.scan_queue_dropped = est_in.scans.dropped() + est_in.scans.rejected();
  r.odom_received = inputs.odom_received.load();
  r.odom_queue_rejected = est_in.odometry.rejected();
  merge->fill(r);
  for (const auto& s : sources) s->fill(r);
  estimator->fill(r);
  publish->fill(r);
  supervision->fill(r);
  for (std::size_t i = 0; i < hb.size(); ++i) r.allocations_after_start[i] = hb[i].allocations_after_start();
  r.vm_hwm_kib = read_vm_hwm_kib();
  r.exit_code = 0;
  return r;
}

// ---- Daemon --------------------------------------------------------------------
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
    g_signal_save.store(false);
    struct sigaction sv {};
    sv.sa_handler = on_save_signal;
    sigemptyset(&sv.sa_mask);
    sv.sa_flags = SA_RESTART;
    sigaction(SIGHUP, &sv, nullptr);
    sigaction(SIGUSR1, &sv, nullptr);
  }
  return impl_->supervise();
}

void Daemon::request_stop() noexcept { impl_->ctl.stop.store(true); }
void Daemon::set_deadline_ms(double ms) noexcept { impl_->estimator->set_deadline_ms(ms); }
std::uint64_t Daemon::scans_processed() const noexcept { return impl_->status.scans_processed.load(); }
int Daemon::degrade_level() const noexcept { return impl_->status.degrade_level.load(); }
void Daemon::notify_end_of_input() noexcept {
  impl_->ctl.input_ended.store(true);
  impl_->est_in.bell.ring();
}
bool Daemon::ready() const noexcept { return impl_->is_ready.load(); }

}  // namespace agriloc::daemon
