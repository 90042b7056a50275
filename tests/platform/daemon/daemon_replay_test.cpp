// End-to-end tests of agrilocd: sim output served by the SCIP fake and the
// candump replay, through the daemon's real threads, drivers, queues, merger
// and estimator (in-process), plus the agrilocd binary's start-up contract.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "agriloc/daemon/replay.hpp"
#include "agriloc/dds/echo.hpp"
#include "agriloc/dds/ros_node.hpp"
#include "agriloc/dds/wire.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/merger.hpp"
#include "agriloc/runtime/state_file.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::daemon {
namespace {

namespace fs = std::filesystem;

class FakeNotifySink final : public runtime::NotifySink {
 public:
  void notify(const char* state) noexcept override {
    const std::string s(state);
    if (s.rfind("READY=1", 0) == 0) ++ready;
    if (s == "WATCHDOG=1") {
      ++pings;
      ping_ns.push_back(runtime::monotonic_ns());
    }
    if (s.rfind("STATUS=", 0) == 0 || s.find("\nSTATUS=") != std::string::npos) {
      last_status = s;
      statuses.push_back(s);
    }
  }
  [[nodiscard]] bool saw(const std::string& part) const {
    return std::any_of(statuses.begin(), statuses.end(), [&](const std::string& x) { return x.find(part) != std::string::npos; });
  }
  [[nodiscard]] std::int64_t max_ping_gap_ns() const {
    std::int64_t g = 0;
    for (std::size_t i = 1; i < ping_ns.size(); ++i) g = std::max(g, ping_ns[i] - ping_ns[i - 1]);
    return g;
  }
  int ready{0};
  int pings{0};
  std::string last_status;
  std::vector<std::string> statuses;
  std::vector<std::int64_t> ping_ns;
};

constexpr double kSimMinutes = 0.5;
constexpr double kSpeed = 2.0;

struct Sim {
  fs::path dir;
  sim::SimRun run;
};

Sim& shared_sim() {
  static std::unique_ptr<Sim> s = [] {
    auto p = std::make_unique<Sim>();
    p->dir = fs::temp_directory_path() / ("agriloc_daemon_sim_" + std::to_string(::getpid()));
    fs::remove_all(p->dir);
    sim::SimOptions o;
    o.seed = 7;
    o.minutes = kSimMinutes;
    p->run = sim::simulate(o);
    sim::write_run(p->run, p->dir.string());
    return p;
  }();
  return *s;
}

// Translation RMSE of a trajectory against the simulator's truth at the scan
// stamps (a pose is matched to the scan nearest in time, within 15 ms).
struct Ape {
  double rmse_m{0.0};
  std::size_t matched{0};
};
Ape ape(const std::vector<io::TumPose>& est, const sim::SimRun& run) {
  Ape a;
  double sum = 0.0;
  std::size_t j = 0;
  for (const auto& e : est) {
    const StampNs t = e.stamp_ns;
    while (j + 1 < run.scans.size() && std::llabs(run.scans[j + 1].stamp_ns - t) <= std::llabs(run.scans[j].stamp_ns - t)) ++j;
    if (std::llabs(run.scans[j].stamp_ns - t) > 15'000'000) continue;
    const Pose2 p = e.pose();
    const Pose2& g = run.scans[j].map_T_base;
    sum += (p.x - g.x) * (p.x - g.x) + (p.y - g.y) * (p.y - g.y);
    ++a.matched;
  }
  a.rmse_m = a.matched > 0 ? std::sqrt(sum / static_cast<double>(a.matched)) : 1e9;
  return a;
}

// What `agriloc replay` computes: the Localizer over the logged scans in
// order, odometry interpolated at each scan stamp, no threads.
// `only` (optional, sorted): feed only the scans with these stamps.
std::vector<io::TumPose> offline(const sim::SimRun& run, const config::Config& cfg,
                                 const std::vector<StampNs>* only = nullptr) {
  localizer::Localizer loc(run.map, cfg.amcl, cfg.ndt, cfg.localizer, cfg.laser);
  const Pose2 p0{cfg.daemon.initial_pose[0], cfg.daemon.initial_pose[1], cfg.daemon.initial_pose[2]};
  Cov3 cov{};
  for (std::size_t i = 0; i < 3; ++i) cov[i * 4] = cfg.daemon.initial_pose_std[i] * cfg.daemon.initial_pose_std[i];
  loc.init_gaussian(p0, cov);
  auto scan = std::make_unique<LaserScan>();
  std::vector<io::TumPose> out;
  std::size_t k = 0;
  for (std::size_t i = 0; i < run.scans.size(); ++i) {
    run.fill_scan(i, *scan);
    const StampNs t = scan->stamp_ns;
    if (only != nullptr && !std::binary_search(only->begin(), only->end(), t)) continue;
    while (k + 2 < run.odometry.size() && run.odometry[k + 1].stamp_ns <= t) ++k;
    const OdometrySample o = runtime::Merger::interpolate(run.odometry[k], run.odometry[k + 1], t);
    const auto& r = loc.process(o, *scan);
    out.push_back(io::TumPose::from_pose2(r.pose.estimate.stamp_ns, r.pose.estimate.map_T_base));
  }
  return out;
}

// The stamps of a trajectory, sorted (the scans the daemon processed).
std::vector<StampNs> stamps_of(const std::vector<io::TumPose>& est) {
  std::vector<StampNs> v;
  for (const auto& e : est) v.push_back(e.stamp_ns);
  std::sort(v.begin(), v.end());
  return v;
}

// Room for 80 s of odometry at 2x: however slowly the estimator works (a
// sanitizer build runs it 10-20x slower), short of a hang it sees every
// odometry sample, i.e. the same odometry as the offline replay.
constexpr std::int64_t kOdomQueueForAnySpeed = 8192;

// The ladder reacts to wall-clock compute time, so on a slow machine (or a
// sanitizer build) it would shed quality in one run and not the other: the
// accuracy comparisons run at full quality (the ladder has its own tests).
config::Config full_quality() {
  config::Config c;
  c.daemon.adaptive_degradation = false;
  c.daemon.odom_queue_capacity = kOdomQueueForAnySpeed;
  return c;
}

// Whether the offline estimator tracks on the scans the daemon processed.
// How many scans that is is the machine's speed (a paced replay drops what
// the estimator does not keep up with); absolute accuracy is asserted when
// those scans were enough to track, relative accuracy always.
constexpr double kTrackingApeM = 0.20;
bool offline_tracks(const Ape& offline_on_same_scans) {
  if (offline_on_same_scans.rmse_m < kTrackingApeM) return true;
  std::printf("the %zu scans processed were too few to track (offline APE %.3f m): absolute accuracy not checked\n",
              offline_on_same_scans.matched, offline_on_same_scans.rmse_m);
  return false;
}

// What every replay here shares: the sim directory, the TUM output, no signal
// handlers, no log output.
ReplayOptions replay_options(const fs::path& dir, const std::string& out_tum) {
  ReplayOptions o;
  o.dir = dir.string();
  o.out_tum = out_tum;
  o.hooks.handle_signals = false;
  o.hooks.quiet = true;
  return o;
}

TEST(DaemonReplay, EndToEndMatchesOfflineAccuracyWithoutAllocations) {
  Sim& s = shared_sim();
  runtime::set_allocation_probe(&test::thread_allocation_count);
  FakeNotifySink sink;
  ReplayOptions o = replay_options(s.dir, (s.dir / "est_daemon.tum").string());
  o.speed = kSpeed;
  o.config = full_quality();
  o.hooks.notify = &sink;
  const DaemonReport r = run_replay(o);
  runtime::set_allocation_probe(nullptr);
  std::printf("%s", format_report(r).c_str());

  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(sink.ready, 1);
  EXPECT_GT(sink.pings, 0);
  // Every scan that reached the daemon was processed or counted: how many the
  // driver and the estimator keep up with (the fake drops frames its client
  // does not read in time) is the machine's speed, not a pass/fail matter
  // (bench_daemon measures it).
  EXPECT_GT(r.scans_received, 0u);
  EXPECT_EQ(r.scans_processed + r.scan_queue_dropped + r.merger_late_scans, r.scans_received);
  EXPECT_EQ(r.poses_written, r.scans_processed);
  EXPECT_EQ(r.merger_out_of_order_odom, 0u);
  EXPECT_EQ(r.odom_queue_rejected, 0u);
  // Zero heap allocations after start-up on the real-time threads.
  EXPECT_EQ(r.allocations_after_start[0], 0u) << "scip";
  EXPECT_EQ(r.allocations_after_start[1], 0u) << "can";
  EXPECT_EQ(r.allocations_after_start[2], 0u) << "estimator";
  // estimator_helper is on by default (>= 2 CPUs); the converged 500-particle
  // set is below its threshold, so it mostly idles here.
  if (sysconf(_SC_NPROCESSORS_ONLN) >= 2) {
    EXPECT_TRUE(r.helper_running);
  }
  EXPECT_EQ(r.helper_allocations_after_start, 0u) << "est-helper";
  // publish_before_update is on: tracked filter-update scans queue their pose
  // first and run the update in finish(), timed apart from the latency.
  EXPECT_GT(r.early_poses, 0u);
  EXPECT_LE(r.early_poses, r.compute_filter_update.count);
  EXPECT_EQ(r.stage_finish.count, r.early_poses);
  // DDS off: no particle snapshot is taken, nothing is published.
  EXPECT_EQ(r.particle_clouds_published + r.particle_clouds_dropped, 0u);
  EXPECT_EQ(r.diagnostics_published, 0u);

  const config::Config cfg = replay_config(o, "127.0.0.1", 1, "");
  const auto est = io::read_tum(o.out_tum);
  const auto delivered = stamps_of(est);
  const Ape daemon_ape = ape(est, s.run);
  const Ape offline_ape = ape(offline(s.run, cfg, &delivered), s.run);
  std::printf("APE RMSE: daemon %.4f m (%zu poses), offline on the same scans %.4f m (%zu poses)\n",
              daemon_ape.rmse_m, daemon_ape.matched, offline_ape.rmse_m, offline_ape.matched);
  EXPECT_EQ(daemon_ape.matched, est.size());  // every pose carries its scan's log stamp
  EXPECT_EQ(est.size(), r.poses_written);
  // Same accuracy: within 25 % (+1 cm) of the offline replay of the same scans.
  EXPECT_LE(daemon_ape.rmse_m, 1.25 * offline_ape.rmse_m + 0.01);
  if (offline_tracks(offline_ape)) {
    EXPECT_LT(daemon_ape.rmse_m, 0.30);
    EXPECT_NE(sink.last_status.find("tracking"), std::string::npos) << sink.last_status;
  }
}

// daemon.estimator_helper with 1000 particles (pinned, so every sensor update
// is shared): the helper takes part, nothing allocates, accuracy as offline.
TEST(DaemonReplay, EstimatorHelperSharesTheSensorUpdate) {
  if (sysconf(_SC_NPROCESSORS_ONLN) < 2) GTEST_SKIP() << "one CPU online: the daemon starts no helper";
  Sim& s = shared_sim();
  runtime::set_allocation_probe(&test::thread_allocation_count);
  config::Config base;
  base.amcl.min_particles = base.amcl.max_particles = 1000;
  base.daemon.adaptive_degradation = false;
  base.daemon.estimator_helper = true;
  base.daemon.odom_queue_capacity = kOdomQueueForAnySpeed;
  ReplayOptions o = replay_options(s.dir, (s.dir / "est_helper.tum").string());
  o.speed = kSpeed;
  o.config = base;
  const DaemonReport r = run_replay(o);
  runtime::set_allocation_probe(nullptr);
  std::printf("%s", format_report(r).c_str());
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.odom_queue_rejected, 0u);
  ASSERT_TRUE(r.helper_running);
  EXPECT_EQ(r.helper_jobs, r.compute_filter_update.count) << "every filter update of a 1000-particle set is shared";
  // How many chunks the helper wins depends on the scheduler (chunk_helper_test
  // proves it takes part, with an event); here: never more than there were.
  std::printf("est-helper ran %llu of %llu chunks\n", static_cast<unsigned long long>(r.helper_chunks),
              static_cast<unsigned long long>(r.helper_chunks_total));
  EXPECT_LE(r.helper_chunks, r.helper_chunks_total);
  EXPECT_EQ(r.helper_allocations_after_start, 0u) << "est-helper";
  EXPECT_EQ(r.allocations_after_start[2], 0u) << "estimator";
  const config::Config cfg = replay_config(o, "127.0.0.1", 1, "");
  const auto est = io::read_tum(o.out_tum);
  const auto delivered = stamps_of(est);
  const Ape daemon_ape = ape(est, s.run);
  const Ape offline_ape = ape(offline(s.run, cfg, &delivered), s.run);
  std::printf("APE RMSE (1000 particles): daemon with est-helper %.4f m, offline on the same scans %.4f m\n",
              daemon_ape.rmse_m, offline_ape.rmse_m);
  EXPECT_LE(daemon_ape.rmse_m, 1.25 * offline_ape.rmse_m + 0.01);
}

TEST(DaemonReplay, SensorLossAndReturnIsReportedAndRecovered) {
  Sim& s = shared_sim();
  FakeNotifySink sink;
  ReplayOptions o = replay_options(s.dir, (s.dir / "est_loss.tum").string());
  o.speed = kSpeed;
  // After delivered frames 400 and 800 the laser falls silent for 1.5 s (the
  // fake keeps consuming the log meanwhile, as a real scan stream would be
  // lost), then the end of the log silences it for good.
  o.faults.stall_every = 400;
  o.faults.stall_ms = 1500;
  o.config = full_quality();
  o.hooks.notify = &sink;
  const DaemonReport r = run_replay(o);
  std::printf("%s", format_report(r).c_str());
  EXPECT_EQ(r.exit_code, 0);
  // Each stall ended with scans back; the end of the log is the last loss. (How
  // many stalls: one per 400 frames delivered, fewer if a slow client made the
  // fake drop frames.)
  EXPECT_GE(r.scan_recovered_events, 1u);
  EXPECT_EQ(r.scan_lost_events, r.scan_recovered_events + 1);
  // Every scan the driver delivered was processed or counted as dropped (a
  // re-localisation after the gap may take one long step: its overflow is counted).
  EXPECT_EQ(r.scans_processed + r.scan_queue_dropped + r.merger_late_scans, r.scans_received);
  // The fake consumed the log through both stalls: ~2 x 1.5 s x 2 x 40 Hz scans never left it.
  EXPECT_LT(static_cast<double>(r.scans_received), 0.9 * static_cast<double>(s.run.scans.size()));
  EXPECT_GT(sink.pings, 0);  // a lost sensor does not stop the watchdog
  // Scans after the last stall were processed and the robot is still localised.
  const auto est = io::read_tum(o.out_tum);
  ASSERT_FALSE(est.empty());
  EXPECT_GT(est.back().stamp_ns, s.run.scans.back().stamp_ns - 2 * kNsPerSecond);
  // Through the loss the daemon behaves exactly like the offline estimator fed
  // the same scans: the gaps are the only difference.
  const auto delivered = stamps_of(est);
  const config::Config cfg = replay_config(o, "127.0.0.1", 1, "");
  const auto off = offline(s.run, cfg, &delivered);
  // Daemon stamps are the exact log stamps: every pose found its scan.
  ASSERT_EQ(off.size(), est.size());
  const Ape a_daemon = ape(est, s.run);
  const Ape a_offline = ape(off, s.run);
  std::printf("APE RMSE with gaps: daemon %.4f m, offline on the same scans %.4f m\n", a_daemon.rmse_m,
              a_offline.rmse_m);
  EXPECT_LE(a_daemon.rmse_m, 1.25 * a_offline.rmse_m + 0.01);
}

// A fake that runs late sends its frames in bursts of four: every scan still
// gets its own log stamp (the frame's SCIP time stamp names it; arrival times
// do not), so the daemon's poses are the offline estimator's on the same scans.
TEST(DaemonReplay, LateBurstsOfFramesKeepTheirExactLogStamps) {
  Sim& s = shared_sim();
  ReplayOptions o = replay_options(s.dir, (s.dir / "est_burst.tum").string());
  o.speed = kSpeed;
  o.faults.burst = 4;
  o.config = full_quality();
  const DaemonReport r = run_replay(o);
  EXPECT_EQ(r.exit_code, 0);
  const auto est = io::read_tum(o.out_tum);
  ASSERT_EQ(est.size(), r.poses_written);
  ASSERT_GT(est.size(), 0u);
  std::vector<StampNs> log_stamps;
  for (const auto& sc : s.run.scans) log_stamps.push_back(sc.stamp_ns);
  std::size_t inexact = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    if (!std::binary_search(log_stamps.begin(), log_stamps.end(), est[i].stamp_ns)) ++inexact;
    if (i > 0) {
      ASSERT_GT(est[i].stamp_ns, est[i - 1].stamp_ns) << "pose " << i;
    }
  }
  EXPECT_EQ(inexact, 0u) << "of " << est.size() << " poses";
  std::vector<StampNs> delivered;
  for (const auto& e : est) delivered.push_back(e.stamp_ns);
  const config::Config cfg = replay_config(o, "127.0.0.1", 1, "");
  const auto off = offline(s.run, cfg, &delivered);
  ASSERT_EQ(off.size(), est.size());
  const Ape a_daemon = ape(est, s.run);
  const Ape a_offline = ape(off, s.run);
  std::printf("APE RMSE with bursts of 4: daemon %.4f m, offline on the same scans %.4f m\n", a_daemon.rmse_m,
              a_offline.rmse_m);
  EXPECT_LE(a_daemon.rmse_m, 1.25 * a_offline.rmse_m + 0.01);
}

// One in-process `agriloc echo` subscriber (ROS 2 names and QoS, no type
// information) collecting its lines until stopped.
struct EchoCapture {
  dds::Topic topic;
  std::FILE* out{std::tmpfile()};
  std::thread thread;
  std::atomic<bool>& stop_flag;
  bool ok{true};
  std::string error;
  EchoCapture(dds::Topic t, std::int64_t domain, const std::string& ns, std::atomic<bool>& stop)
      : topic(t), stop_flag(stop) {
    thread = std::thread([this, domain, ns, &stop] {
      dds::EchoOptions eo;
      eo.topic = topic;
      eo.domain_id = domain;
      eo.ros_namespace = ns;
      std::FILE* err = std::tmpfile();
      const auto r = dds::run_echo(eo, out, err, &stop);
      if (!r) {
        ok = false;
        error = r.error();
      }
      std::fclose(err);
    });
  }
  EchoCapture(const EchoCapture&) = delete;
  EchoCapture& operator=(const EchoCapture&) = delete;
  ~EchoCapture() {  // an assertion or exception before lines(): stop and join, never std::terminate
    if (thread.joinable()) {
      stop_flag.store(true);
      thread.join();
      std::fclose(out);
    }
  }
  std::vector<std::string> lines() {
    thread.join();
    std::vector<std::string> v;
    std::rewind(out);
    char buf[1024];
    while (std::fgets(buf, sizeof(buf), out) != nullptr) v.emplace_back(buf);
    std::fclose(out);
    return v;
  }
};

// The number after " key=" in an echo line (NaN if absent).
double field(const std::string& line, const std::string& key) {
  const auto p = line.find(" " + key + "=");
  if (p == std::string::npos) return std::nan("");
  return std::strtod(line.c_str() + p + key.size() + 2, nullptr);
}

TEST(DaemonReplay, PublishesPoseParticleCloudAndDiagnosticsOverDds) {
  Sim& s = shared_sim();
  constexpr std::int64_t kDomain = 31;
  const std::string ns = "agriloc_daemon_test_" + std::to_string(static_cast<long>(::getpid()));
  std::atomic<bool> stop{false};
  EchoCapture pose(dds::Topic::kAmclPose, kDomain, ns, stop);
  EchoCapture cloud(dds::Topic::kParticleCloud, kDomain, ns, stop);
  EchoCapture diag(dds::Topic::kDiagnostics, kDomain, ns, stop);
  EchoCapture odom(dds::Topic::kOdom, kDomain, ns, stop);
  EchoCapture tf(dds::Topic::kTf, kDomain, ns, stop);

  ReplayOptions o = replay_options(s.dir, (s.dir / "est_dds.tum").string());
  o.speed = kSpeed;
  o.dds = true;
  config::Config base;
  base.dds.domain_id = kDomain;
  base.dds.ros_namespace = ns;
  base.dds.particle_cloud_rate_hz = 2.0;
  base.dds.publish_diagnostics = true;
  base.dds.publish_odom = true;
  o.config = base;
  FakeNotifySink sink;
  o.hooks.notify = &sink;
  runtime::set_allocation_probe(&test::thread_allocation_count);
  const DaemonReport r = run_replay(o);
  runtime::set_allocation_probe(nullptr);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the last samples arrive
  stop.store(true);
  const auto pose_lines = pose.lines();
  const auto cloud_lines = cloud.lines();
  const auto diag_lines = diag.lines();
  const auto odom_lines = odom.lines();
  const auto tf_lines = tf.lines();
  ASSERT_TRUE(odom.ok) << odom.error;
  ASSERT_TRUE(tf.ok) << tf.error;
  ASSERT_TRUE(pose.ok) << pose.error;
  ASSERT_TRUE(cloud.ok) << cloud.error;
  ASSERT_TRUE(diag.ok) << diag.error;
  std::printf("%s", format_report(r).c_str());
  std::printf("received: amcl_pose %zu, particle_cloud %zu, diagnostics %zu\n", pose_lines.size(),
              cloud_lines.size(), diag_lines.size());
  EXPECT_EQ(r.exit_code, 0);
  // The particle snapshot hand-over does not allocate on the estimator thread.
  EXPECT_EQ(r.allocations_after_start[0], 0u) << "scip";
  EXPECT_EQ(r.allocations_after_start[1], 0u) << "can";
  EXPECT_EQ(r.allocations_after_start[2], 0u) << "estimator";
  // Our publish-thread code makes no operator-new allocation either (Cyclone's
  // own C malloc inside dds_write is not counted by the probe).
  EXPECT_EQ(r.allocations_after_start[3], 0u) << "publish";

  const Pose2& truth_end = s.run.scans.back().map_T_base;
  // amcl_pose: in frame map, ends near the true pose.
  ASSERT_GE(pose_lines.size(), 10u);
  EXPECT_NE(pose_lines.back().find("frame=map"), std::string::npos) << pose_lines.back();
  EXPECT_NEAR(field(pose_lines.back(), "x"), truth_end.x, 0.5) << pose_lines.back();
  EXPECT_NEAR(field(pose_lines.back(), "y"), truth_end.y, 0.5) << pose_lines.back();

  // particle_cloud: about particle_cloud_rate_hz by scan stamp over the log,
  // normalised weights, the cloud around the truth, every written cloud received.
  const double log_s = static_cast<double>(s.run.scans.back().stamp_ns - s.run.scans.front().stamp_ns) * 1e-9;
  EXPECT_GE(static_cast<double>(r.particle_clouds_published), 0.6 * 2.0 * log_s);
  EXPECT_LE(static_cast<double>(r.particle_clouds_published + r.particle_clouds_dropped), 2.0 * log_s + 2.0);
  EXPECT_GE(cloud_lines.size() + 2, r.particle_clouds_published);
  EXPECT_LE(cloud_lines.size(), r.particle_clouds_published);
  ASSERT_FALSE(cloud_lines.empty());
  const std::string& c = cloud_lines.back();
  EXPECT_NE(c.find("frame=map"), std::string::npos) << c;
  EXPECT_GT(field(c, "n"), 0.0) << c;
  EXPECT_LE(field(c, "n"), static_cast<double>(base.amcl.max_particles)) << c;
  EXPECT_NEAR(field(c, "weight_sum"), 1.0, 0.01) << c;
  EXPECT_NEAR(field(c, "mean_x"), truth_end.x, 1.0) << c;
  EXPECT_NEAR(field(c, "mean_y"), truth_end.y, 1.0) << c;

  // diagnostics at ~1 Hz over the wall-clock run, tracking with sane values.
  ASSERT_GE(diag_lines.size(), 4u);
  EXPECT_GE(diag_lines.size() + 1, r.diagnostics_published);
  std::size_t tracking = 0;
  std::size_t flowing = 0;
  for (const auto& l : diag_lines) {
    if (l.find("state=tracking") == std::string::npos) continue;
    ++tracking;
    // Rates are over the last wall-clock second: 0 once the log has ended.
    if (field(l, "scan_hz") > 5.0 && field(l, "odom_hz") > 5.0) ++flowing;
    EXPECT_LT(field(l, "scan_hz"), 200.0) << l;
    EXPECT_GT(field(l, "processed"), 0.0) << l;
    const double score = field(l, "ndt_score");
    if (!std::isnan(score)) {
      EXPECT_GE(score, 0.0) << l;
      EXPECT_LE(score, 1.0) << l;
    }
    EXPECT_GE(field(l, "obs_along"), 0.0) << l;
    EXPECT_LE(field(l, "obs_along"), 1.0) << l;
    EXPECT_GT(field(l, "std_along"), 0.0) << l;
    EXPECT_LT(field(l, "std_along"), 1.0) << l;
    EXPECT_LT(field(l, "std_across"), 1.0) << l;
  }
  EXPECT_GE(tracking, diag_lines.size() / 2) << diag_lines.back();
  EXPECT_GE(flowing + 3, tracking) << diag_lines.back();

  // publish_odom: every wheel sample on rt/odom (odom -> base_link) and the same pose as
  // odom -> base_link on rt/tf; map->odom composed with the last odom->base_link is the pose.
  std::printf("received: odom %zu, tf %zu (odometry samples %llu)\n", odom_lines.size(), tf_lines.size(),
              static_cast<unsigned long long>(r.odom_received));
  ASSERT_GE(odom_lines.size(), 10u);
  EXPECT_GE(static_cast<double>(odom_lines.size()), 0.9 * static_cast<double>(r.odom_received));
  EXPECT_LE(odom_lines.size(), r.odom_received);
  EXPECT_NE(odom_lines.back().find(" odom->base_link "), std::string::npos) << odom_lines.back();
  std::string last_map_odom;
  std::string last_odom_base;
  std::size_t odom_base_tfs = 0;
  for (const auto& l : tf_lines) {
    if (l.find(" map->odom ") != std::string::npos) last_map_odom = l;
    if (l.find(" odom->base_link ") != std::string::npos) {
      last_odom_base = l;
      ++odom_base_tfs;
    }
  }
  ASSERT_FALSE(last_map_odom.empty());
  ASSERT_FALSE(last_odom_base.empty());
  EXPECT_GE(static_cast<double>(odom_base_tfs), 0.9 * static_cast<double>(odom_lines.size()));
  // The last odom message and the last odom->base_link transform carry the same sample.
  const std::string& ol = odom_lines.back();
  const std::string t_odom = ol.substr(ol.find(" t=") + 3, ol.find(' ', ol.find(" t=") + 3) - ol.find(" t=") - 3);
  EXPECT_NE(last_odom_base.find("t=" + t_odom + " odom->base_link"), std::string::npos) << ol << " / " << last_odom_base;
  EXPECT_DOUBLE_EQ(field(ol, "x"), field(last_odom_base, "x"));
  EXPECT_DOUBLE_EQ(field(ol, "y"), field(last_odom_base, "y"));
  EXPECT_DOUBLE_EQ(field(ol, "yaw"), field(last_odom_base, "yaw"));
  const Pose2 map_T_odom{field(last_map_odom, "x"), field(last_map_odom, "y"), field(last_map_odom, "yaw")};
  const Pose2 odom_T_base{field(last_odom_base, "x"), field(last_odom_base, "y"), field(last_odom_base, "yaw")};
  const Pose2 map_T_base = map_T_odom * odom_T_base;
  EXPECT_NEAR(map_T_base.x, truth_end.x, 0.5) << last_map_odom << " / " << last_odom_base;
  EXPECT_NEAR(map_T_base.y, truth_end.y, 0.5) << last_map_odom << " / " << last_odom_base;
}

// dds.lifecycle managed, end to end through the daemon: nothing on amcl_pose until a
// lifecycle client (the role of nav2's lifecycle manager) configures and activates the node,
// then poses flow; a set_initial_pose call reaches the estimator through the command queue
// (the next poses take the requested heading). Clients are built like rmw_cyclonedds ones.
template <class Rq, class Rr>
struct SrvClient {
  dds::Entity pp;
  dds_topic_descriptor_t rq_desc;
  dds_topic_descriptor_t rr_desc;
  dds_entity_t w{0};
  dds_entity_t r{0};
  std::int64_t seq{0};
  SrvClient(std::int64_t domain, const std::string& name, const dds_topic_descriptor_t& rq,
            const dds_topic_descriptor_t& rr)
      : rq_desc(dds::without_type_information(rq)), rr_desc(dds::without_type_information(rr)) {
    pp = std::move(*dds::create_ros_participant(domain));
    const dds_entity_t trq = dds_create_topic(pp.get(), &rq_desc, ("rq/" + name + "Request").c_str(), nullptr, nullptr);
    const dds_entity_t trr = dds_create_topic(pp.get(), &rr_desc, ("rr/" + name + "Reply").c_str(), nullptr, nullptr);
    dds::Qos q;
    dds::fill_ros_qos(q.get(), dds::QosProfile{true, false, 10}, DDS_INFINITY);
    w = dds_create_writer(pp.get(), trq, q.get(), nullptr);
    r = dds_create_reader(pp.get(), trr, q.get(), nullptr);
  }
  /// Send and wait (bounded, a hang guard) for the reply with our header.
  bool call(Rq rq, Rr& out) {
    rq.request_guid = 0x77;
    rq.request_seq = ++seq;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    dds_publication_matched_status_t pm{};
    dds_subscription_matched_status_t sm{};
    while (std::chrono::steady_clock::now() < end) {  // the daemon's endpoints must be known first
      dds_get_publication_matched_status(w, &pm);
      dds_get_subscription_matched_status(r, &sm);
      if (pm.current_count > 0 && sm.current_count > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (dds_write(w, &rq) != DDS_RETCODE_OK) return false;
    while (std::chrono::steady_clock::now() < end) {
      void* s[1] = {nullptr};
      dds_sample_info_t info{};
      if (dds_take(r, s, &info, 1, 1) > 0) {
        const auto* m = static_cast<const Rr*>(s[0]);
        const bool mine = info.valid_data && m->request_guid == 0x77 && m->request_seq == seq;
        if (mine) out = *m;
        dds_return_loan(r, s, 1);
        if (mine) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
};

TEST(DaemonReplay, ManagedLifecycleAndSetInitialPoseOverDds) {
  Sim& s = shared_sim();
  constexpr std::int64_t kDomain = 33;
  const std::string ns = "agriloc_lifecycle_test_" + std::to_string(static_cast<long>(::getpid()));
  ReplayOptions o = replay_options(s.dir, (s.dir / "est_lifecycle.tum").string());
  o.speed = kSpeed;
  o.dds = true;
  config::Config base;
  base.dds.domain_id = kDomain;
  base.dds.ros_namespace = ns;
  base.dds.lifecycle = dds::LifecycleMode::kManaged;
  base.dds.initial_pose_min_interval_s = 0.0;
  o.config = base;
  FakeNotifySink sink;
  o.hooks.notify = &sink;

  // An amcl_pose reader (volatile: only what is written after it matched).
  dds::Entity pp = std::move(*dds::create_ros_participant(kDomain));
  const std::string pose_topic = dds::dds_topic_name(ns, "amcl_pose");
  const dds_entity_t t_pose =
      dds_create_topic(pp.get(), &dds::ros_descriptor(dds::Topic::kAmclPose), pose_topic.c_str(), nullptr, nullptr);
  dds::Qos q;
  dds::fill_ros_qos(q.get(), dds::QosProfile{true, false, 100}, DDS_INFINITY);
  const dds_entity_t pose_r = dds_create_reader(pp.get(), t_pose, q.get(), nullptr);
  const std::string diag_topic = dds::dds_topic_name(ns, "agriloc/diagnostics");
  const dds_entity_t t_diag = dds_create_topic(pp.get(), &dds::ros_descriptor(dds::Topic::kDiagnostics),
                                               diag_topic.c_str(), nullptr, nullptr);
  const dds_entity_t diag_r = dds_create_reader(pp.get(), t_diag, q.get(), nullptr);
  bool scans_seen_unconfigured = false;
  std::atomic<int> poses{0};
  std::vector<double> yaws_after_set;
  std::atomic<bool> after_set{false};
  auto drain = [&] {
    void* smp[8] = {};
    dds_sample_info_t info[8];
    const dds_return_t n = dds_take(pose_r, smp, info, 8, 8);
    for (dds_return_t i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      ++poses;
      const auto& m = *static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(smp[i]);
      const auto& qq = m.pose.pose.orientation;
      if (after_set) yaws_after_set.push_back(dds::quaternion_to_yaw(qq.x, qq.y, qq.z, qq.w));
    }
    if (n > 0) dds_return_loan(pose_r, smp, n);
  };

  using ChangeState = SrvClient<lifecycle_msgs_srv_dds__ChangeState_Request_, lifecycle_msgs_srv_dds__ChangeState_Response_>;
  using GetState = SrvClient<lifecycle_msgs_srv_dds__GetState_Request_, lifecycle_msgs_srv_dds__GetState_Response_>;
  using SetPose = SrvClient<nav2_msgs_srv_dds__SetInitialPose_Request_, nav2_msgs_srv_dds__SetInitialPose_Response_>;
  ChangeState change(kDomain, ns + "/amcl/change_state", lifecycle_msgs_srv_dds__ChangeState_Request__desc,
                     lifecycle_msgs_srv_dds__ChangeState_Response__desc);
  GetState get(kDomain, ns + "/amcl/get_state", lifecycle_msgs_srv_dds__GetState_Request__desc,
               lifecycle_msgs_srv_dds__GetState_Response__desc);
  SetPose setpose(kDomain, ns + "/set_initial_pose", nav2_msgs_srv_dds__SetInitialPose_Request__desc,
                  nav2_msgs_srv_dds__SetInitialPose_Response__desc);

  std::uint8_t first_state = 0, active_state = 0;
  bool configured = false, activated = false, set_replied = false;
  int poses_while_unconfigured = -1;
  double requested_yaw = 0.0;
  std::thread client([&] {
    lifecycle_msgs_srv_dds__GetState_Response_ gr{};
    if (!get.call({}, gr)) return;
    first_state = gr.current_state.id;
    // Wait until the daemon reports processed scans (its diagnostics flow in every
    // lifecycle state), then check that none of them was published.
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    bool processed = false;
    while (!processed && std::chrono::steady_clock::now() < end) {
      void* smp[1] = {};
      dds_sample_info_t info{};
      if (dds_take(diag_r, smp, &info, 1, 1) > 0) {
        const auto& m = *static_cast<const agriloc_msgs_msg_dds__LocalizationDiagnostics_*>(smp[0]);
        processed = info.valid_data && m.scans_processed >= 10;
        dds_return_loan(diag_r, smp, 1);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    scans_seen_unconfigured = processed;
    drain();
    poses_while_unconfigured = poses.load();
    lifecycle_msgs_srv_dds__ChangeState_Request_ rq{};
    lifecycle_msgs_srv_dds__ChangeState_Response_ rr{};
    static char kEmpty[] = "";
    rq.transition.label = kEmpty;
    rq.transition.id = 1;
    configured = change.call(rq, rr) && rr.success;
    rq.transition.id = 3;
    activated = change.call(rq, rr) && rr.success;
    if (!get.call({}, gr)) return;
    active_state = gr.current_state.id;
    while (poses.load() < 5 && std::chrono::steady_clock::now() < end + std::chrono::seconds(20)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    // set_initial_pose at the current position with the heading turned by 90 degrees.
    void* smp[1] = {};
    dds_sample_info_t info{};
    nav2_msgs_srv_dds__SetInitialPose_Request_ sp{};
    static char kMap[] = "map";
    sp.pose.header.frame_id = kMap;
    // The last pose received gives a position on the map.
    dds::Qos lq;
    dds::fill_ros_qos(lq.get(), dds::QosProfile{true, true, 1}, DDS_INFINITY);
    const dds_entity_t latched = dds_create_reader(pp.get(), t_pose, lq.get(), nullptr);
    double x = 0.0, y = 0.0, yaw = 0.0;
    bool have = false;
    while (!have && std::chrono::steady_clock::now() < end + std::chrono::seconds(40)) {
      if (dds_take(latched, smp, &info, 1, 1) > 0) {
        const auto& m = *static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(smp[0]);
        if (info.valid_data) {
          x = m.pose.pose.position.x;
          y = m.pose.pose.position.y;
          const auto& qq = m.pose.pose.orientation;
          yaw = dds::quaternion_to_yaw(qq.x, qq.y, qq.z, qq.w);
          have = true;
        }
        dds_return_loan(latched, smp, 1);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    requested_yaw = normalize_angle(yaw + std::numbers::pi / 2.0);
    sp.pose.pose.pose.position = {x, y, 0.0};
    sp.pose.pose.pose.orientation = dds::yaw_to_quaternion(requested_yaw);
    sp.pose.pose.covariance[0] = 0.01;
    sp.pose.pose.covariance[7] = 0.01;
    sp.pose.pose.covariance[35] = 0.001;
    drain();
    after_set = true;
    nav2_msgs_srv_dds__SetInitialPose_Response_ spr{};
    set_replied = setpose.call(sp, spr);
    while (yaws_after_set.size() < 20 && std::chrono::steady_clock::now() < end + std::chrono::seconds(60)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  const DaemonReport r = run_replay(o);
  client.join();
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(first_state, 1) << "managed: unconfigured at start";
  EXPECT_TRUE(scans_seen_unconfigured) << "the daemon processed scans while unconfigured";
  EXPECT_EQ(poses_while_unconfigured, 0);
  EXPECT_TRUE(configured);
  EXPECT_TRUE(activated);
  EXPECT_EQ(active_state, 3);
  EXPECT_GE(poses.load(), 5);
  EXPECT_TRUE(set_replied);
  // Some pose after the call carries the requested heading (the estimator re-initialised).
  bool turned = false;
  for (double yw : yaws_after_set) turned = turned || std::abs(normalize_angle(yw - requested_yaw)) < 0.2;
  EXPECT_TRUE(turned) << yaws_after_set.size() << " poses after set_initial_pose, requested yaw " << requested_yaw;
}

// ---- scan_source log, degradation, resume ------------------------------------

ReplayOptions direct_options(const fs::path& dir, const std::string& out, FakeNotifySink& sink, bool fast) {
  ReplayOptions o = replay_options(dir, out);
  o.scan_from_log = true;
  o.fast = fast;
  o.hooks.notify = &sink;
  return o;
}

// The daemon reads run.clf itself, both logs unpaced: every scan is processed
// (the sources wait for each other and for queue room, nothing is dropped),
// nothing allocates, the accuracy is the offline one, and two runs give the
// same trajectory bit for bit (same estimator calls in the same order).
TEST(DaemonReplay, DirectLogUnpacedIsCompleteAndDeterministic) {
  Sim& s = shared_sim();
  // Degradation reacts to wall-clock compute time (a loaded CI machine could
  // trigger it in one run and not the other): off, so only the order matters.
  config::Config base;
  base.daemon.adaptive_degradation = false;
  auto opts = [&](const std::string& out, FakeNotifySink& k) {
    ReplayOptions o = direct_options(s.dir, (s.dir / out).string(), k, true);
    o.config = base;
    return o;
  };
  runtime::set_allocation_probe(&test::thread_allocation_count);
  FakeNotifySink sink;
  const DaemonReport r = run_replay(opts("est_direct1.tum", sink));
  runtime::set_allocation_probe(nullptr);
  std::printf("%s", format_report(r).c_str());
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(sink.ready, 1);
  EXPECT_EQ(r.scans_received, s.run.scans.size());
  EXPECT_EQ(r.scans_processed, s.run.scans.size());
  EXPECT_EQ(r.poses_written, s.run.scans.size());
  EXPECT_EQ(r.scan_queue_dropped, 0u);
  EXPECT_EQ(r.odom_queue_rejected, 0u);
  EXPECT_EQ(r.merger_late_scans, 0u);
  EXPECT_GE(static_cast<double>(r.odom_received), 0.99 * static_cast<double>(s.run.odometry.size()));
  EXPECT_LE(r.odom_extrapolated + r.odom_stale, 2u);  // at most the log's edges
  EXPECT_EQ(r.allocations_after_start[0], 0u) << "scip (log reader)";
  EXPECT_EQ(r.allocations_after_start[1], 0u) << "can";
  EXPECT_EQ(r.allocations_after_start[2], 0u) << "estimator";

  FakeNotifySink sink2;
  const DaemonReport r2 = run_replay(opts("est_direct2.tum", sink2));
  const auto a = io::read_tum((s.dir / "est_direct1.tum").string());
  const auto b = io::read_tum((s.dir / "est_direct2.tum").string());
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].stamp_ns != b[i].stamp_ns || a[i].pose().x != b[i].pose().x || a[i].pose().y != b[i].pose().y) ++differ;
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(r2.scans_processed, r.scans_processed);

  const config::Config cfg = replay_config(opts("", sink), "127.0.0.1", 1, "");
  const Ape d = ape(a, s.run);
  const Ape off = ape(offline(s.run, cfg), s.run);
  std::printf("APE RMSE: direct unpaced daemon %.4f m, offline %.4f m\n", d.rmse_m, off.rmse_m);
  EXPECT_LE(d.rmse_m, 1.25 * off.rmse_m + 0.01);
}

// An impossible budget (0.1 ms) makes the daemon shed work while it still
// processes and publishes every scan. How far down the ladder it goes and when
// it climbs back depend on the machine's speed: that contract is tested with
// chosen costs in degradation_ladder_test. Here only what holds on any
// machine: both logs unpaced (the sources wait for queue room, nothing is
// dropped), the ladder engaged, its per-level counters consistent and the
// STATUS line saying so.
TEST(DaemonReplay, TinyDeadlineDegradesAndStillPublishesEveryScan) {
  Sim& s = shared_sim();
  FakeNotifySink sink;
  ReplayOptions o = direct_options(s.dir, (s.dir / "est_degrade.tum").string(), sink, true);
  config::Config base;
  base.daemon.deadline_ms = 0.1;
  base.daemon.status_rate_hz = 20.0;
  // KLD asks for many particles (a small error bound), so a particle cap shows.
  base.amcl.min_particles = 100;
  base.amcl.max_particles = 2000;
  base.amcl.pf_err = 0.002;
  o.config = base;
  const DaemonReport r = run_replay(o);
  std::printf("%s", format_report(r).c_str());
  EXPECT_EQ(r.exit_code, 0);
  // Degraded or not, every scan was processed and its pose written.
  EXPECT_EQ(r.scans_processed, s.run.scans.size());
  EXPECT_EQ(r.scan_queue_dropped, 0u);
  EXPECT_EQ(r.poses_written, r.scans_processed);
  EXPECT_GT(r.deadline_misses, 0u);
  // The ladder engaged (the first scan alone, a 2000-particle filter update, is far over 0.1 ms).
  ASSERT_GE(r.degrade_max_level, 1);
  EXPECT_GE(r.degrade_steps_up, 1u);
  EXPECT_GE(r.final_degrade_level, 1) << "0.1 ms never allows a restore";
  // Per-level accounting: every scan at exactly one level, each level's work shed as the ladder says.
  std::uint64_t all = 0;
  std::uint64_t from1 = 0;
  std::uint64_t from2 = 0;
  for (std::size_t l = 0; l < r.scans_at_level.size(); ++l) {
    all += r.scans_at_level[l];
    if (l >= 1) from1 += r.scans_at_level[l];
    if (l >= 2) from2 += r.scans_at_level[l];
  }
  EXPECT_EQ(all, r.scans_processed);
  EXPECT_EQ(r.degraded_scans, from1);
  EXPECT_EQ(r.beam_reduced_scans, from1);
  EXPECT_EQ(r.particle_limited_scans, from2);
  EXPECT_GE(r.ndt_skipped_scans, r.scans_at_level[4] > 0 ? 1u : 0u);
  // The cap is applied: max_particles / 2 at level 2, / 4 at levels 3-4 (from
  // the next resampling on, so checked at the level the run ended at, if long).
  const double cap[5] = {2000.0, 2000.0, 1000.0, 500.0, 500.0};
  const auto fl = static_cast<std::size_t>(r.final_degrade_level);
  if (r.scans_at_level[fl] >= 400) {
    EXPECT_LE(r.mean_particles_at_level[fl], 1.1 * cap[fl]) << "level " << fl;
  }
  EXPECT_TRUE(sink.saw("| degraded ")) << sink.last_status;
  EXPECT_TRUE(sink.saw(": beams 1/")) << sink.last_status;
  const Ape a = ape(io::read_tum(o.out_tum), s.run);
  std::printf("APE RMSE through the degradation: %.4f m (max level %d)\n", a.rmse_m, r.degrade_max_level);
  EXPECT_LT(a.rmse_m, 0.30);
}

// Copy DIR's map and the part of run.clf / can.log / gt.tum stamped before
// (first) or from (second) t_split [s] into OUT: a run stopped and restarted.
void split_run(const fs::path& dir, double t_split, bool first, const fs::path& out) {
  fs::create_directories(out);
  for (const char* f : {"map.yaml", "map.pgm"}) fs::copy_file(dir / f, out / f, fs::copy_options::overwrite_existing);
  auto keep = [&](double t) { return first ? t < t_split : t >= t_split; };
  {  // CARMEN: the IPC timestamp is the third field from the end
    std::ifstream in(dir / "run.clf");
    std::ofstream o(out / "run.clf");
    std::string line;
    while (std::getline(in, line)) {
      std::vector<std::string> tok;
      std::size_t p = 0;
      while (p < line.size()) {
        const std::size_t q = line.find(' ', p);
        tok.push_back(line.substr(p, q == std::string::npos ? std::string::npos : q - p));
        if (q == std::string::npos) break;
        p = q + 1;
      }
      if (line.empty() || line[0] == '#' || tok.size() < 4 || tok[0] == "PARAM" || keep(std::atof(tok[tok.size() - 3].c_str())))
        o << line << "\n";
    }
  }
  {  // candump -l: "(SECONDS.MICROS) iface frame"
    std::ifstream in(dir / "can.log");
    std::ofstream o(out / "can.log");
    std::string line;
    while (std::getline(in, line))
      if (line.size() > 1 && line[0] == '(' && keep(std::atof(line.c_str() + 1))) o << line << "\n";
  }
  {  // TUM: stamp first
    std::ifstream in(dir / "gt.tum");
    std::ofstream o(out / "gt.tum");
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && (line[0] == '#' || keep(std::atof(line.c_str())))) o << line << "\n";
  }
}

// Stop the daemon mid-run and start it again without a usable initial pose:
// it resumes from the state file the first run wrote and keeps tracking.
TEST(DaemonReplay, ResumesFromStateFileEndToEnd) {
  Sim& s = shared_sim();
  const double t0 = static_cast<double>(s.run.scans.front().stamp_ns) * 1e-9;
  const double t1 = static_cast<double>(s.run.scans.back().stamp_ns) * 1e-9;
  const double t_split = 0.5 * (t0 + t1);
  const fs::path a = s.dir / "first_half";
  const fs::path b = s.dir / "second_half";
  split_run(s.dir, t_split, true, a);
  split_run(s.dir, t_split, false, b);
  const std::string state = (s.dir / "resume_pose.yaml").string();
  fs::remove(state);

  FakeNotifySink sink1;
  ReplayOptions o1 = direct_options(a, (a / "est.tum").string(), sink1, true);
  o1.state_file = state;
  const DaemonReport r1 = run_replay(o1);
  EXPECT_EQ(r1.exit_code, 0);
  EXPECT_EQ(r1.final_state, LocalizationState::kTracking);
  EXPECT_GE(r1.state_file_writes, 1u);  // at least the write at the clean stop
  const auto saved = runtime::load_state_file(state);
  ASSERT_TRUE(saved) << saved.error().message;
  const auto first = io::read_tum((a / "est.tum").string());
  ASSERT_FALSE(first.empty());
  EXPECT_EQ(saved->stamp_ns, first.back().stamp_ns);  // the very last pose
  EXPECT_NEAR(saved->map_T_base.x, first.back().pose().x, 1e-6);

  // Second start: the configured initial pose is 3 m and 0.5 rad off.
  const auto gt_b = io::read_tum((b / "gt.tum").string());
  ASSERT_FALSE(gt_b.empty());
  const Pose2 truth_b = gt_b.front().pose();
  const std::array<double, 3> wrong{truth_b.x + 3.0, truth_b.y - 2.0, truth_b.yaw + 0.5};
  FakeNotifySink sink2;
  ReplayOptions o2 = direct_options(b, (b / "est.tum").string(), sink2, true);
  o2.state_file = state;
  o2.initial_pose = wrong;
  const DaemonReport r2 = run_replay(o2);
  EXPECT_EQ(r2.exit_code, 0);
  EXPECT_EQ(r2.start_source, runtime::StartPoseSource::kSaved) << r2.start_reason;
  EXPECT_EQ(r2.final_state, LocalizationState::kTracking);
  const Ape resumed = ape(io::read_tum((b / "est.tum").string()), s.run);

  // Control: the same second start without the state file starts at the wrong pose.
  FakeNotifySink sink3;
  ReplayOptions o3 = direct_options(b, (b / "est_cold.tum").string(), sink3, true);
  o3.initial_pose = wrong;
  const DaemonReport r3 = run_replay(o3);
  EXPECT_EQ(r3.start_source, runtime::StartPoseSource::kConfigured) << r3.start_reason;
  const Ape cold = ape(io::read_tum((b / "est_cold.tum").string()), s.run);
  std::printf("second half: resumed APE RMSE %.4f m (%zu poses), cold start at the wrong pose %.4f m; %s\n",
              resumed.rmse_m, resumed.matched, cold.rmse_m, r2.start_reason.c_str());
  EXPECT_GE(static_cast<double>(resumed.matched), 0.45 * static_cast<double>(s.run.scans.size()));
  EXPECT_LT(resumed.rmse_m, 0.05);
  EXPECT_GT(cold.rmse_m, 10.0 * resumed.rmse_m);
}

// A hung estimator (fault injected: no heartbeat for 2 s) stops WATCHDOG=1
// for as long as it hangs, the other threads keep beating, and the pings come
// back when it resumes; the run still completes.
TEST(DaemonReplay, StalledEstimatorWithholdsTheWatchdog) {
  Sim& s = shared_sim();
  FakeNotifySink sink;
  ReplayOptions o = direct_options(s.dir, (s.dir / "est_stall.tum").string(), sink, false);
  // 15 s of replay; the hang starts after the first 10 scans the estimator
  // processed (a second or two even at a sanitizer's speed), so it ends well
  // before the log and the pings must resume.
  o.speed = 2.0;
  config::Config base;
  base.daemon.thread_stall_timeout_s = 0.5;
  o.config = base;
  o.hooks.stall_estimator_after_scans = 10;
  o.hooks.stall_estimator_ms = 4000;
  const DaemonReport r = run_replay(o);
  std::printf("watchdog pings %d, longest gap %.2f s\n", sink.pings, static_cast<double>(sink.max_ping_gap_ns()) * 1e-9);
  EXPECT_EQ(r.exit_code, 0);
  // Pings every 250 ms otherwise; withheld from 0.5 s into the 4 s hang until
  // it ends: at least 3.5 s minus one ping period (a busy machine only makes
  // it longer; the upper bound only catches a watchdog that never resumes).
  EXPECT_GE(sink.max_ping_gap_ns(), 3'200'000'000);
  EXPECT_LE(sink.max_ping_gap_ns(), 40'000'000'000);
  ASSERT_GE(sink.ping_ns.size(), 4u);
  std::size_t gap_end = 0;  // the ping that ended the longest gap
  for (std::size_t i = 1; i < sink.ping_ns.size(); ++i)
    if (sink.ping_ns[i] - sink.ping_ns[i - 1] == sink.max_ping_gap_ns()) gap_end = i;
  EXPECT_LT(gap_end + 1, sink.ping_ns.size()) << "pinging again after the hang";
  // The scip thread kept reading while the estimator hung: its queue overflowed (drop oldest), counted.
  EXPECT_GT(r.scan_queue_dropped, 0u);
  EXPECT_EQ(r.scans_processed + r.scan_queue_dropped, r.scans_received);
  // ... and the estimator went on to the end of the log (8 s of log time were
  // lost at 2x, so whether it still tracks is not the point here).
  const auto est = io::read_tum(o.out_tum);
  ASSERT_FALSE(est.empty());
  EXPECT_GT(est.back().stamp_ns, s.run.scans.back().stamp_ns - kNsPerSecond);

  // Control: the same run without the hang never withholds a ping that long.
  FakeNotifySink calm;
  ReplayOptions c = direct_options(s.dir, (s.dir / "est_calm.tum").string(), calm, false);
  c.speed = 4.0;  // how fast makes no difference here: 7.5 s of replay
  c.config = base;
  (void)run_replay(c);
  std::printf("calm run: longest ping gap %.2f s\n", static_cast<double>(calm.max_ping_gap_ns()) * 1e-9);
  // 10 ping periods: far below the hang's gap, far above any scheduling delay.
  EXPECT_LT(calm.max_ping_gap_ns(), 2'500'000'000);
}

TEST(DaemonReplay, ScanSourceLogConfigurationErrorsNameTheKeys) {
  Sim& s = shared_sim();
  FakeNotifySink sink;
  const ReplayOptions o = direct_options(s.dir, "", sink, false);
  auto expect_error = [&](config::Config c, const std::string& part) {
    try {
      Daemon d(c, o.hooks);
      ADD_FAILURE() << "no exception for " << part;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  config::Config c = replay_config(o, "127.0.0.1", 1, "");
  c.daemon.replay_realtime = false;  // unpaced scans, paced odometry
  expect_error(c, "daemon.replay_realtime must equal can.replay_realtime");
  c = replay_config(o, "127.0.0.1", 1, "");
  c.daemon.odom_source = runtime::OdomSource::kCan;
  c.can.source = can::SourceKind::kSocket;
  expect_error(c, "needs odometry from a log too");
  c = replay_config(o, "127.0.0.1", 1, "");
  c.daemon.replay_log = "";
  expect_error(c, "daemon.scan_source 'log' needs daemon.replay_log");
  c = replay_config(o, "127.0.0.1", 1, "");
  c.daemon.replay_log = (s.dir / "can.log").string();  // not a CARMEN log
  expect_error(c, "no laser records");
}

TEST(DaemonReplay, MissingInputNamesTheFile) {
  ReplayOptions o;
  o.dir = "/nonexistent/sim";
  try {
    (void)run_replay(o);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/sim/map.yaml: missing"), std::string::npos) << e.what();
  }
}

// The binary: a bad configuration exits 1 before READY with a message naming the file and key.
int run_agrilocd(const std::string& args, std::string& err) {
  const std::string cmd = std::string(AGRILOCD_PATH) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  char buf[512];
  while (std::fgets(buf, sizeof(buf), p) != nullptr) err += buf;
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST(Agrilocd, StartupFailuresExitNonZeroWithMessage) {
  const fs::path d = fs::temp_directory_path() / ("agrilocd_cfg_" + std::to_string(::getpid()));
  fs::create_directories(d);
  {
    std::ofstream(d / "bad.yaml") << "daemon:\n  deadline_ms: 5000\n";
  }
  std::string err;
  EXPECT_EQ(run_agrilocd("--config " + (d / "bad.yaml").string(), err), 1);
  EXPECT_NE(err.find("deadline_ms"), std::string::npos) << err;
  EXPECT_NE(err.find("<3>"), std::string::npos) << err;
  err.clear();
  {
    std::ofstream(d / "nomap.yaml") << "map:\n  yaml: " << (d / "missing_map.yaml").string() << "\n";
  }
  EXPECT_EQ(run_agrilocd("--config " + (d / "nomap.yaml").string(), err), 1);
  EXPECT_NE(err.find("missing_map.yaml"), std::string::npos) << err;
  err.clear();
  EXPECT_EQ(run_agrilocd("--bogus", err), 2);
  fs::remove_all(d);
}

}  // namespace
}  // namespace agriloc::daemon
