// Integrity faults through the whole daemon, deterministically: the candump
// and CARMEN logs are replayed unpaced (`fast`), so the result depends only on
// the logs. The CAN feed stops 10 s into a simulated run: every pose after
// that is published degraded with a covariance that grows with the time
// without odometry, and the state file keeps the last pose that was good.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "agriloc/daemon/daemon.hpp"
#include "agriloc/daemon/replay.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/runtime/state_file.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::daemon {
namespace {

namespace fs = std::filesystem;

/// Keep the lines of a candump log stamped before `until_s` (seconds from its first line).
void cut_candump(const fs::path& path, double until_s) {
  std::ifstream in(path);
  std::string text;
  std::string line;
  double first = -1.0;
  while (std::getline(in, line)) {
    const double t = std::stod(line.substr(1));  // "(1699999999.994000) vcan0 ..."
    if (first < 0.0) first = t;
    if (t - first >= until_s) break;
    text += line + "\n";
  }
  in.close();
  std::ofstream(path, std::ios::trunc) << text;
}

TEST(DaemonIntegrity, CanFeedStopsPosesDegradeAndTheStateFileKeepsTheLastGoodOne) {
  const fs::path dir = fs::temp_directory_path() / ("agriloc_integrity_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::SimOptions so;
  so.seed = 11;
  so.minutes = 0.5;
  const sim::SimRun run = sim::simulate(so);
  sim::write_run(run, dir.string());
  constexpr double kCutS = 10.0;
  cut_candump(dir / "can.log", kCutS);

  ReplayOptions o;
  o.dir = dir.string();
  o.out_tum = (dir / "est.tum").string();
  o.fast = true;
  o.state_file = (dir / "pose.yaml").string();
  o.hooks.handle_signals = false;
  o.hooks.quiet = true;
  const DaemonReport r = run_replay(o);
  std::printf("%s", format_report(r).c_str());
  EXPECT_EQ(r.exit_code, 0);
  // No pose after the cut (+ the 0.2 s limit and one scan) is published as
  // tracking: each is degraded (covariance inflated) or, once the estimator
  // gives up, lost.
  const StampNs t0 = run.scans.front().stamp_ns;
  const StampNs cut = t0 + seconds_to_ns(kCutS);
  EXPECT_GT(r.integrity_degraded_scans, 0u);
  EXPECT_EQ(r.integrity_scans[1], r.integrity_degraded_scans);
  EXPECT_GT(r.last_tracking_stamp_ns, cut - seconds_to_ns(1.0));
  EXPECT_LE(r.last_tracking_stamp_ns, cut + seconds_to_ns(0.25));
  std::size_t after = 0;
  for (const auto& s : run.scans) after += s.stamp_ns > cut + seconds_to_ns(0.25) ? 1 : 0;
  EXPECT_GE(r.integrity_scans[1] + r.integrity_scans[2], after - after / 20);
  // The largest error while published as tracking (for docs/integrity.md).
  double worst = 0.0;
  std::size_t k = 0;
  for (const auto& e : io::read_tum(o.out_tum)) {
    if (e.stamp_ns > r.last_tracking_stamp_ns) break;
    while (k + 1 < run.scans.size() && run.scans[k].stamp_ns < e.stamp_ns) ++k;
    const Pose2& g = run.scans[k].map_T_base;
    worst = std::max(worst, std::hypot(e.x - g.x, e.y - g.y));
  }
  std::printf("CAN stops at %.1f s: last tracking pose at %+.3f s after it, max error while tracking %.3f m, "
              "degraded %llu, lost %llu poses\n", kCutS, ns_to_seconds(r.last_tracking_stamp_ns - cut), worst,
              static_cast<unsigned long long>(r.integrity_scans[1]), static_cast<unsigned long long>(r.integrity_scans[2]));
  EXPECT_NE(r.input_skipped.find("can skipped"), std::string::npos) << r.input_skipped;
  EXPECT_NE(r.input_skipped.find("carmen skipped: none"), std::string::npos) << r.input_skipped;

  // The state file holds a pose from before the cut, close to the truth.
  const auto saved = runtime::load_state_file(o.state_file);
  ASSERT_TRUE(saved) << saved.error().message;
  EXPECT_LE(saved->stamp_ns, t0 + seconds_to_ns(kCutS + 0.25));
  EXPECT_NE(saved->map_hash, 0u);
  std::size_t j = 0;
  while (j + 1 < run.scans.size() && run.scans[j].stamp_ns < saved->stamp_ns) ++j;
  const Pose2& g = run.scans[j].map_T_base;
  EXPECT_LT(std::hypot(saved->map_T_base.x - g.x, saved->map_T_base.y - g.y), 0.2);
  EXPECT_LE(saved->good_wall_ns, saved->written_wall_ns);
  fs::remove_all(dir);
}

// What `agrilocd --check` does (construct the daemon) fails with one clear
// line for a configured initial pose that is absurd, off the map or in an obstacle.
TEST(DaemonIntegrity, InitialPoseOffTheMapFailsTheCheck) {
  const fs::path dir = fs::temp_directory_path() / ("agriloc_check_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::SimOptions so;
  so.seed = 13;
  so.minutes = 0.1;
  const sim::SimRun run = sim::simulate(so);
  sim::write_run(run, dir.string());
  ReplayOptions o;
  o.dir = dir.string();
  o.fast = true;
  o.hooks.handle_signals = false;
  o.hooks.quiet = true;
  const config::Config good = replay_config(o, "127.0.0.1", 1, "");
  EXPECT_NO_THROW(Daemon(good, o.hooks));
  // A trunk: the first occupied cell of the map.
  Point2 trunk{0.0, 0.0};
  for (int r = 0, found = 0; r < run.map.height() && !found; ++r)
    for (int c = 0; c < run.map.width() && !found; ++c)
      if (run.map.at(c, r) == OccupancyGrid::kOccupied) trunk = run.map.cell_center(c, r), found = 1;
  // 1e300 is already refused by the configuration's range check; both say initial_pose.
  for (const auto& [pose, what] : std::vector<std::pair<std::array<double, 3>, std::string>>{
           {{1e300, 0.0, 0.0}, "initial_pose"},
           {{-500.0, 3.0, 0.0}, "off the map"},
           {{trunk.x, trunk.y, 0.0}, "inside an obstacle"}}) {
    config::Config c = good;
    c.daemon.initial_pose = pose;
    try {
      Daemon d(c, o.hooks);
      ADD_FAILURE() << "accepted initial_pose " << pose[0];
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find("initial_pose"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

// SIGHUP and SIGUSR1 while running: the daemon writes its state and keeps
// going (without handlers either signal would end this test process).
TEST(DaemonIntegrity, SighupAndSigusr1WriteTheStateAndKillNothing) {
  const fs::path dir = fs::temp_directory_path() / ("agriloc_sighup_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::SimOptions so;
  so.seed = 12;
  so.minutes = 0.5;
  const sim::SimRun run = sim::simulate(so);
  sim::write_run(run, dir.string());
  ReplayOptions o;
  o.dir = dir.string();
  o.out_tum = (dir / "est.tum").string();
  o.scan_from_log = true;  // paced: the run lasts ~30 s
  o.speed = 4.0;
  o.state_file = (dir / "pose.yaml").string();
  o.hooks.handle_signals = true;
  o.hooks.quiet = true;
  std::atomic<bool> sent{false};
  std::thread poker([&] {
    // Wait (event: poses being written, hang-bounded) for the daemon to run.
    for (int i = 0; i < 3000 && (!fs::exists(o.out_tum) || fs::file_size(o.out_tum) < 4096); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ::kill(::getpid(), SIGHUP);
    ::kill(::getpid(), SIGUSR1);
    sent.store(true);
  });
  const DaemonReport r = run_replay(o);
  poker.join();
  ASSERT_TRUE(sent.load());
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_GT(r.scans_processed, 500u);  // it ran to the end of the log, not stopped by the signals
  EXPECT_TRUE(runtime::load_state_file(o.state_file).has_value());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace agriloc::daemon
