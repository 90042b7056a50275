// The daemon's stages on their own, without threads: the merge stage's
// intake and arrival prediction, Lockstep's non-blocking cases, the pose
// recorder's TUM and state-file output, the outlets' counters and doorbells,
// the supervision's end-of-input drain (on a clock the test passes in).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <unistd.h>

#include "agriloc/runtime/state_file.hpp"
#include "links.hpp"
#include "lockstep.hpp"
#include "merge_stage.hpp"
#include "pose_recorder.hpp"
#include "source.hpp"
#include "supervision.hpp"

namespace agriloc::daemon {
namespace {

namespace fs = std::filesystem;
constexpr StampNs kMsNs = 1'000'000;

OdometrySample odom_at(StampNs t, double x) {
  OdometrySample s;
  s.stamp_ns = t;
  s.odom_T_base = Pose2{x, 0.0, 0.0};
  s.vx_mps = 10.0;
  return s;
}

std::unique_ptr<ScanMsg> scan_at(StampNs t, std::uint32_t sequence, std::int64_t arrival_ns) {
  auto m = std::make_unique<ScanMsg>();
  m->scan.stamp_ns = t;
  m->scan.sequence = sequence;
  m->scan.count = 1;
  m->scan.ranges_m[0] = 1.0F;
  m->received_ns = arrival_ns - 10;
  m->arrival_ns = arrival_ns;
  return m;
}

TEST(MergeStage, ReleasesScansInStampOrderWithOdometryAtEachStamp) {
  runtime::RuntimeParams d;
  EstimatorInbox in(d);
  MergeStage merge(d, in);
  // Scans queued out of stamp order, odometry every 100 ms moving 1 m.
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(in.odometry.try_push(odom_at(k * 100 * kMsNs, k)));
  ASSERT_TRUE(in.scans.try_push(*scan_at(150 * kMsNs, 1, 2'000)));
  ASSERT_TRUE(in.scans.try_push(*scan_at(50 * kMsNs, 0, 1'000)));
  ASSERT_TRUE(merge.take());
  EXPECT_TRUE(in.odometry.empty());
  EXPECT_TRUE(in.scans.empty());

  runtime::MergedInput out;
  ASSERT_TRUE(merge.next(out));
  EXPECT_EQ(out.scan->stamp_ns, 50 * kMsNs);
  EXPECT_EQ(out.quality, runtime::OdomQuality::kInterpolated);
  EXPECT_NEAR(out.odom.odom_T_base.x, 0.5, 1e-9);
  ASSERT_TRUE(merge.next(out));
  EXPECT_EQ(out.scan->stamp_ns, 150 * kMsNs);
  EXPECT_NEAR(out.odom.odom_T_base.x, 1.5, 1e-9);
  EXPECT_FALSE(merge.next(out));
  EXPECT_FALSE(merge.take());  // nothing queued

  // Stage times are kept by sequence number.
  EXPECT_EQ(merge.times(0).arrival_ns, 1'000);
  EXPECT_EQ(merge.times(0).received_ns, 990);
  EXPECT_EQ(merge.times(1).arrival_ns, 2'000);
  EXPECT_GT(merge.times(1).popped_ns, 0);
}

TEST(MergeStage, ScanWaitsForItsOdometryAcrossTakes) {
  runtime::RuntimeParams d;
  EstimatorInbox in(d);
  MergeStage merge(d, in);
  ASSERT_TRUE(in.odometry.try_push(odom_at(0, 0.0)));
  ASSERT_TRUE(in.scans.try_push(*scan_at(40 * kMsNs, 0, 1'000)));
  ASSERT_TRUE(merge.take());
  runtime::MergedInput out;
  EXPECT_FALSE(merge.next(out));  // not covered yet
  EXPECT_EQ(merge.waiting_scans(), 1u);
  ASSERT_TRUE(in.odometry.try_push(odom_at(100 * kMsNs, 1.0)));
  ASSERT_TRUE(merge.take());
  ASSERT_TRUE(merge.next(out));
  EXPECT_EQ(out.quality, runtime::OdomQuality::kInterpolated);
  EXPECT_NEAR(out.odom.odom_T_base.x, 0.4, 1e-9);
  EXPECT_EQ(merge.waiting_scans(), 0u);
}

TEST(ScanArrivals, PredictsTheNextScanFromTheMeasuredPeriod) {
  ScanArrivals a;
  EXPECT_EQ(a.predicted_ns(), 0);  // rate unknown
  const std::int64_t t0 = 1'000'000'000;
  a.note(t0);
  EXPECT_EQ(a.predicted_ns(), 0);
  a.note(t0 + 25 * kMsNs);
  EXPECT_DOUBLE_EQ(a.period_ns(), 25.0 * kMsNs);
  EXPECT_EQ(a.predicted_ns(), t0 + 50 * kMsNs);
  a.note(t0 + 50 * kMsNs);
  EXPECT_DOUBLE_EQ(a.period_ns(), 25.0 * kMsNs);
  // A gap beyond 200 ms (sensor lost) does not count as a period.
  a.note(t0 + 1'050 * kMsNs);
  EXPECT_DOUBLE_EQ(a.period_ns(), 25.0 * kMsNs);
  EXPECT_EQ(a.predicted_ns(), t0 + 1'075 * kMsNs);
  // A scan taken 1 ms after it arrived while the estimator spun for it is a stall.
  a.set_spin_start(t0);
  a.taken(t0 + 10 * kMsNs, t0 + 11 * kMsNs);
  a.taken(t0 + 20 * kMsNs, t0 + 20 * kMsNs + 100'000);  // 0.1 ms: not one
  a.set_spin_start(0);
  a.taken(t0 + 30 * kMsNs, t0 + 40 * kMsNs);  // it slept: not one
  DaemonReport r;
  a.fill(r);
  EXPECT_EQ(r.spin_stalls, 1u);
  EXPECT_DOUBLE_EQ(r.spin_stall_max_ms, 1.0);
  EXPECT_EQ(r.arrival_jitter.count, 2u);  // the arrivals at 50 ms and 1.05 s (once a prediction existed)
  EXPECT_NEAR(r.arrival_jitter.max_ms, 975.0, 1e-9);  // 1.05 s against the 75 ms predicted
}

TEST(Lockstep, ScanWaitsForOdometryUntilItEndsOrStops) {
  Lockstep ls;
  runtime::SpscQueue<ScanMsg> q(4);
  runtime::Heartbeat h;
  std::atomic<bool> stop{true};
  // Odometry has not reached the stamp: only a stop ends the wait.
  EXPECT_FALSE(ls.wait_scan(100, q, h, stop));
  stop.store(false);
  ls.odom_ended();
  EXPECT_TRUE(ls.wait_scan(100, q, h, stop));
  // A full queue blocks until stopped.
  auto m = scan_at(0, 0, 1);
  for (int i = 0; i < 4; ++i) (void)q.try_push(*m);
  stop.store(true);
  EXPECT_FALSE(ls.wait_scan(200, q, h, stop));
}

TEST(Lockstep, OdometryRunsAtMostTheLeadAheadOfThePendingScan) {
  Lockstep ls;
  runtime::SpscQueue<OdometrySample> q(8);
  runtime::SpscQueue<ScanMsg> sq(4);
  runtime::Heartbeat h;
  std::atomic<bool> stop{false};
  ls.odom_ended();                               // lets wait_scan return at once
  ASSERT_TRUE(ls.wait_scan(1'000 * kMsNs, sq, h, stop));  // pending scan at 1 s
  ls.wait_odom(1'000 * kMsNs + kLockstepLeadNs, q, h, stop);  // within the lead: returns
  // Beyond the lead it waits until the scans end: with them ended it returns
  // (returning is the assertion; a wrong bound hangs until the test timeout).
  ls.scans_ended();
  ls.wait_odom(5'000 * kMsNs, q, h, stop);
}

TEST(Outlets, PushQueueCountAndRing) {
  runtime::RuntimeParams d;
  EstimatorInbox est(d);
  PublishInbox pub(d, 0);
  InputCounters c;
  ScanOutlet scans(est, &pub, c);
  OdomOutlet odom(est, nullptr, c);
  const std::uint32_t est_bell = est.bell.value();
  const std::uint32_t pub_bell = pub.bell.value();
  scans.push(*scan_at(5, 0, 1'234));
  EXPECT_EQ(est.scans.size(), 1u);
  EXPECT_EQ(pub.scans.size(), 1u);  // dds.publish_scan
  EXPECT_EQ(c.scans_received.load(), 1u);
  EXPECT_EQ(c.last_scan_ns.load(), 1'234);
  EXPECT_NE(est.bell.value(), est_bell);
  EXPECT_NE(pub.bell.value(), pub_bell);
  OdometrySample s = odom_at(7, 0.0);
  s.degraded = true;
  odom.push(s);
  EXPECT_EQ(est.odometry.size(), 1u);
  EXPECT_EQ(pub.odometry.size(), 0u);  // dds.publish_odom off
  EXPECT_EQ(c.odom_received.load(), 1u);
  EXPECT_TRUE(c.last_odom_degraded.load());
}

PoseMsg pose(StampNs t, double x, LocalizationState st) {
  PoseMsg pm;
  pm.estimate.stamp_ns = t;
  pm.estimate.map_T_base = Pose2{x, 2.0, 0.25};
  pm.estimate.state = st;
  pm.estimate.cov[0] = pm.estimate.cov[4] = 0.01;
  pm.estimate.cov[8] = 0.001;
  return pm;
}

TEST(PoseRecorder, WritesEveryPoseAndKeepsTheLastTrackingPoseInTheStateFile) {
  const fs::path dir = fs::temp_directory_path() / ("agriloc_stages_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  runtime::RuntimeParams d;
  d.trajectory_tum = (dir / "est.tum").string();
  d.state_file = (dir / "pose.yaml").string();
  d.save_pose_rate_hz = 1.0;
  PoseRecordQueue q(16);
  {
    PoseRecorder rec(d);
    rec.start(0);
    ASSERT_TRUE(q.try_push(pose(1 * kMsNs, 1.0, LocalizationState::kTracking)));
    ASSERT_TRUE(q.try_push(pose(2 * kMsNs, 2.0, LocalizationState::kTracking)));
    rec.drain(q);
    rec.save_if_due(0);  // not due yet
    ASSERT_TRUE(q.try_push(pose(3 * kMsNs, 3.0, LocalizationState::kLost)));
    rec.finish(q);  // the final save
    EXPECT_EQ(rec.last_pose().estimate.map_T_base.x, 3.0);
    DaemonReport r;
    rec.fill(r);
    EXPECT_EQ(r.poses_written, 3u);
    EXPECT_EQ(r.state_file_writes, 1u);
  }
  std::ifstream in(d.trajectory_tum);
  std::string line;
  int poses = 0;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') ++poses;
  EXPECT_EQ(poses, 3);
  const auto saved = runtime::load_state_file(d.state_file);
  ASSERT_TRUE(saved.has_value());
  EXPECT_EQ(saved->stamp_ns, 2 * kMsNs);  // the last tracking pose, not the lost one
  EXPECT_EQ(saved->map_T_base.x, 2.0);
  EXPECT_GT(saved->good_wall_ns, 0);
  EXPECT_LE(saved->good_wall_ns, saved->written_wall_ns);
  fs::remove_all(dir);
}


// A replayed source that is over from the start.
class EndedSource final : public Source {
 public:
  [[nodiscard]] runtime::ThreadId thread() const noexcept override { return runtime::ThreadId::kScip; }
  void run(runtime::Heartbeat&) noexcept override {}
  [[nodiscard]] bool ended(std::int64_t) const noexcept override { return true; }
};

class NullSink final : public runtime::NotifySink {
 public:
  void notify(const char*) noexcept override {}
};

// End of input: the run waits for the estimator to drain however slowly it
// works (a sanitizer build runs it 10-20x slower); the timeout only catches an
// estimator that stopped making progress.
TEST(Supervision, EndOfInputWaitsForASlowDrainAndGivesUpOnlyWithoutProgress) {
  runtime::RuntimeParams d;
  d.exit_at_end_of_input = true;
  NullSink sink;
  PoseRecordQueue records(4);
  InputCounters inputs;
  EstimatorStatus status;
  EstimatorInbox inbox(d);
  std::vector<std::unique_ptr<Source>> sources;
  sources.push_back(std::make_unique<EndedSource>());
  Supervision sup(d, sink, records, inputs, status, inbox, sources, nullptr);
  RunControl run;
  constexpr std::int64_t kS = 1'000'000'000;
  std::int64_t t = 1 * kS;
  EXPECT_FALSE(sup.done(t, run, inbox));
  EXPECT_TRUE(run.input_ended.load()) << "every source ended";
  // One scan every 5 s for a minute: never 10 s without progress, never done.
  for (int i = 0; i < 12; ++i) {
    t += 5 * kS;
    status.scans_processed.fetch_add(1);
    EXPECT_FALSE(sup.done(t, run, inbox)) << "after " << (t / kS) << " s";
  }
  // Drained: done at once.
  status.drained.store(true);
  EXPECT_TRUE(sup.done(t, run, inbox));
  // Not drained and no progress: the hang guard ends the run after 10 s.
  status.drained.store(false);
  EXPECT_FALSE(sup.done(t + 9 * kS, run, inbox));
  EXPECT_TRUE(sup.done(t + 11 * kS, run, inbox));
}

}  // namespace
}  // namespace agriloc::daemon
