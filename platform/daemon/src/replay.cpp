#include "agriloc/daemon/replay.hpp"

#include <pthread.h>
#include <sched.h>

#include <filesystem>
#include <stdexcept>

#include "agriloc/daemon/carmen_provider.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/threads.hpp"

namespace agriloc::daemon {

namespace fs = std::filesystem;

namespace {
constexpr std::size_t kServedQueueCapacity = 4096;  ///< ~50 s of scans at 80 Hz if never drained
constexpr double kReplaySavePoseRateHz = 2.0;       ///< state file rate when the base config has it off
}

config::Config replay_config(const ReplayOptions& o, const std::string& scip_host, int scip_port,
                             const std::string& tty_device) {
  config::Config c = o.config ? *o.config : config::Config{};
  const fs::path dir(o.dir);
  for (const char* f : {"map.yaml", "run.clf", "can.log"})
    if (!fs::exists(dir / f)) throw std::runtime_error((dir / f).string() + ": missing (expected agriloc sim output)");
  c.map.yaml = (dir / "map.yaml").string();
  c.daemon.scan_source = runtime::ScanSource::kScip;
  c.daemon.odom_source = runtime::OdomSource::kCandump;
  c.daemon.candump_log = (dir / "can.log").string();
  c.can.replay_realtime = true;
  c.daemon.replay_log = (dir / "run.clf").string();
  c.daemon.replay_speed = o.speed;
  c.daemon.trajectory_tum = o.out_tum;
  c.daemon.exit_at_end_of_input = true;
  c.daemon.end_of_input_timeout_s = 1.0;
  c.daemon.global_localization = false;
  if (o.state_file.empty()) {
    c.daemon.initialize_at_saved_pose = false;
    c.daemon.save_pose_rate_hz = 0.0;
  } else {
    c.daemon.state_file = o.state_file;
    c.daemon.initialize_at_saved_pose = true;
    if (c.daemon.save_pose_rate_hz <= 0.0) c.daemon.save_pose_rate_hz = kReplaySavePoseRateHz;
  }
  if (o.scan_from_log || o.fast) {
    c.daemon.scan_source = runtime::ScanSource::kLog;
    c.daemon.replay_realtime = !o.fast;
    c.can.replay_realtime = !o.fast;
  }
  if (o.initial_pose) {
    c.daemon.initial_pose = *o.initial_pose;
  } else if (fs::exists(dir / "gt.tum")) {
    const auto gt = io::read_tum((dir / "gt.tum").string());
    if (!gt.empty()) {
      const Pose2 p = gt.front().pose();
      c.daemon.initial_pose = {p.x, p.y, p.yaw};
    }
  }
  c.dds.enabled = o.dds;
  if (tty_device.empty()) {
    c.scip.transport = scip::TransportKind::kTcp;
    c.scip.host = scip_host;
    c.scip.port = scip_port;
  } else {
    c.scip.transport = scip::TransportKind::kTty;
    c.scip.device = tty_device;
  }
  c.scip.serial = "";
  return c;
}

DaemonReport run_replay(const ReplayOptions& o) {
  // Validate the directory before starting anything.
  const config::Config direct = replay_config(o, "127.0.0.1", 1, "");
  if (direct.daemon.scan_source == runtime::ScanSource::kLog) {  // no fake: the daemon reads run.clf itself
    Daemon d(direct, o.hooks);
    return d.run();
  }
  // With io_cpu_affinity the fake's thread (the "sensor") joins the I/O CPU
  // too, away from the estimator; the caller's CPU mask is restored after.
  cpu_set_t caller_mask;
  CPU_ZERO(&caller_mask);
  const bool pin = direct.daemon.io_cpu_affinity >= 0 &&
                   pthread_getaffinity_np(pthread_self(), sizeof(caller_mask), &caller_mask) == 0;
  if (pin) (void)runtime::set_cpu_affinity(direct.daemon.io_cpu_affinity, "replay");
  struct RestoreMask {
    bool on;
    cpu_set_t mask;
    ~RestoreMask() {
      if (on) pthread_setaffinity_np(pthread_self(), sizeof(mask), &mask);
    }
  } restore{pin, caller_mask};
  // With realtime the fake (standing in for the sensor, which has its own
  // clock) emits at the drivers' SCHED_FIFO priority, so its frames are not
  // delayed by other processes; its thread inherits the caller's policy.
  int caller_policy = SCHED_OTHER;
  sched_param caller_param{};
  const bool fifo = direct.daemon.realtime &&
                    pthread_getschedparam(pthread_self(), &caller_policy, &caller_param) == 0;
  if (fifo) {
    sched_param sp{};
    sp.sched_priority = static_cast<int>(direct.daemon.driver_priority);
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0)
      runtime::log(runtime::LogLevel::kWarning, "replay: the fake runs with normal scheduling (no SCHED_FIFO)");
  }
  if (direct.daemon.realtime) {
    // The fake's threads are locked by the daemon's mlockall too: small stacks.
    const runtime::ApplyResult st = runtime::set_default_thread_stack(runtime::kThreadStackBytes);
    if (!st.ok) runtime::log(runtime::LogLevel::kWarning, "replay: %s", st.message);
  }
  ServedScanQueue served(kServedQueueCapacity);
  CarmenScanProvider provider((fs::path(o.dir) / "run.clf").string(),
                              o.config ? o.config->log : io::LogParams{}, &served);
  scip::FakeConfig fc;
  fc.speed = o.speed;
  fc.faults = o.faults;
  scip::FakeHokuyo fake(fc, provider, runtime::monotonic_ns());
  scip::FakeServerConfig sc;
  sc.transport = o.use_pty ? scip::FakeTransport::kPty : scip::FakeTransport::kTcp;
  sc.host = "127.0.0.1";
  sc.port = 0;
  scip::FakeServer server(fake, sc);
  std::string err;
  const auto started = server.start(err);
  if (fifo) pthread_setschedparam(pthread_self(), caller_policy, &caller_param);  // the daemon's main thread: normal
  if (!started) throw std::runtime_error("fake Hokuyo: " + err);
  const config::Config cfg =
      replay_config(o, "127.0.0.1", server.port(), o.use_pty ? server.device_path() : std::string());
  DaemonReport r;
  {
    DaemonHooks hooks = o.hooks;
    hooks.served_scans = &served;
    Daemon d(cfg, hooks);
    r = d.run();
  }
  server.stop();
  return r;
}

}  // namespace agriloc::daemon
