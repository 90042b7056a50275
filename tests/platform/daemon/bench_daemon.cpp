// bench_daemon: scan-to-pose latency and peak memory of agrilocd, measured
// through the real daemon (in-process replay: SCIP fake over loopback TCP at
// 40 Hz, candump replay at recorded timing, threads, queues, merger,
// Localizer). One iteration = one replay of a simulated run; the figures are
// reported as counters (ms, MiB). The simulation is generated in a child
// process so its memory does not count in VmHWM.
//
//   bench_daemon [--benchmark_filter=...]      env: AGRILOC_BENCH_MINUTES (default 1),
//                                              AGRILOC_BENCH_PARTICLES (default 5000: max_particles),
//                                              AGRILOC_BENCH_MIN_PARTICLES (default: = max, KLD pinned),
//                                              AGRILOC_BENCH_REALTIME (default 1: SCHED_FIFO + mlockall),
//                                              AGRILOC_BENCH_CPU / AGRILOC_BENCH_IO_CPU (default -1: the
//                                              estimator's / the other threads' CPU, e.g. 1 and 0),
//                                              AGRILOC_BENCH_DDS (default 0; 1: publish over DDS on loopback),
//                                              AGRILOC_BENCH_DEADLINE_MS (default 10: daemon.deadline_ms),
//                                              AGRILOC_BENCH_HELPER (default 1: daemon.estimator_helper)
#include <benchmark/benchmark.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "agriloc/daemon/replay.hpp"
#include "agriloc/sim/simulator.hpp"
#include "dds_loopback.hpp"

namespace {

const bool kDdsOnLoopback = agriloc::test::pin_dds_to_loopback();  // before any participant exists

namespace fs = std::filesystem;

double env_or(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::atof(v) : fallback;
}

fs::path make_sim(double minutes) {
  const fs::path dir = fs::temp_directory_path() / ("agriloc_bench_daemon_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const pid_t pid = ::fork();
  if (pid == 0) {
    agriloc::sim::SimOptions o;
    o.seed = 3;
    o.minutes = minutes;
    agriloc::sim::write_run(agriloc::sim::simulate(o), dir.string());
    ::_exit(0);
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  return dir;
}

void BM_DaemonReplay40Hz(benchmark::State& state) {
  const fs::path dir = make_sim(env_or("AGRILOC_BENCH_MINUTES", 1.0));
  agriloc::config::Config cfg;
  cfg.amcl.max_particles = static_cast<std::int64_t>(env_or("AGRILOC_BENCH_PARTICLES", 5000));
  cfg.amcl.min_particles = static_cast<std::int64_t>(
      env_or("AGRILOC_BENCH_MIN_PARTICLES", static_cast<double>(cfg.amcl.max_particles)));
  cfg.daemon.realtime = env_or("AGRILOC_BENCH_REALTIME", 1.0) != 0.0;
  cfg.daemon.cpu_affinity = static_cast<std::int64_t>(env_or("AGRILOC_BENCH_CPU", -1.0));
  cfg.daemon.deadline_ms = env_or("AGRILOC_BENCH_DEADLINE_MS", 10.0);
  cfg.daemon.estimator_helper = env_or("AGRILOC_BENCH_HELPER", 1.0) != 0.0;
  cfg.daemon.io_cpu_affinity = static_cast<std::int64_t>(env_or("AGRILOC_BENCH_IO_CPU", -1.0));
  agriloc::daemon::DaemonReport r;
  for (auto _ : state) {
    agriloc::daemon::ReplayOptions o;
    o.dir = dir.string();
    o.out_tum = (dir / "est.tum").string();
    o.speed = 1.0;  // the UTM-30LX's 40 Hz
    o.dds = env_or("AGRILOC_BENCH_DDS", 0.0) != 0.0;
    o.config = cfg;
    o.hooks.quiet = env_or("AGRILOC_BENCH_VERBOSE", 0.0) == 0.0;
    o.hooks.handle_signals = false;
    r = agriloc::daemon::run_replay(o);
  }
  state.counters["scans"] = static_cast<double>(r.scans_processed);
  state.counters["p50_ms"] = r.latency.p50_ms;
  state.counters["p99_ms"] = r.latency.p99_ms;
  state.counters["p999_ms"] = r.latency.p999_ms;
  state.counters["max_ms"] = r.latency.max_ms;
  state.counters["compute_p99_ms"] = r.compute.p99_ms;
  state.counters["compute_p999_ms"] = r.compute.p999_ms;
  state.counters["handoff_p999_ms"] = r.stage_handoff.p999_ms;
  state.counters["merge_p999_ms"] = r.stage_merge.p999_ms;
  state.counters["e2e_p999_ms"] = r.end_to_end.p999_ms;
  state.counters["spin_stalls"] = static_cast<double>(r.spin_stalls);
  state.counters["est_preemptions"] = static_cast<double>(r.estimator_involuntary_switches);
  state.counters["deadline_misses"] = static_cast<double>(r.deadline_misses);
  state.counters["scan_drops"] = static_cast<double>(r.scan_queue_dropped);
  state.counters["degraded_scans"] = static_cast<double>(r.degraded_scans);
  state.counters["VmHWM_MiB"] = static_cast<double>(r.vm_hwm_kib) / 1024.0;
  std::fprintf(stderr, "%s", agriloc::daemon::format_report(r).c_str());
  fs::remove_all(dir);
}
BENCHMARK(BM_DaemonReplay40Hz)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
