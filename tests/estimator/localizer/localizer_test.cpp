// The AMCL+NDT loop on a synthetic plantation drive: accuracy against AMCL
// alone, every fusion strategy, rejection leaves AMCL untouched, recovery from
// a large initial error, zero allocation per scan and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "agriloc/localizer/localizer.hpp"
#include "alloc_counter.hpp"
#include "drive.hpp"

namespace agriloc::localizer {
namespace {

struct Fixture {
  testing::World world = testing::plantation(60.0, 40.0);
  OccupancyGrid grid = testing::rasterize(world, 0.05);
  // Between the palm rows at y = 10.8 and 18.6.
  Pose2 start{5.0, 14.7, 0.0};
  std::vector<testing::DriveStep> steps = testing::drive(world, start, 300);
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

Cov3 diag(double sx, double sy, double syaw) { return {sx * sx, 0, 0, 0, sy * sy, 0, 0, 0, syaw * syaw}; }

struct RunResult {
  double rmse_m{0.0};
  double max_m{0.0};
  double final_err_m{0.0};
  std::vector<LocalizerOutput> outputs;
};

RunResult run(const std::string& mode, const std::string& fusion, Pose2 init, Cov3 cov,
              ndt::NdtParams np = {}, int skip_eval = 20) {
  const Fixture& f = fixture();
  amcl::AmclParams ap;
  LocalizerParams lp;
  lp.mode = *parse_name<Mode>(mode);
  lp.fusion = *parse_name<Fusion>(fusion);
  Localizer loc(f.grid, ap, np, lp, LaserParams{});
  loc.init_gaussian(init, cov);
  RunResult r;
  double sse = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < f.steps.size(); ++i) {
    const LocalizerOutput& o = loc.process(f.steps[i].odom, f.steps[i].scan);
    r.outputs.push_back(o);
    const double e = std::hypot(o.pose.estimate.map_T_base.x - f.steps[i].truth.x,
                                o.pose.estimate.map_T_base.y - f.steps[i].truth.y);
    r.final_err_m = e;
    if (static_cast<int>(i) < skip_eval) continue;
    sse += e * e;
    r.max_m = std::max(r.max_m, e);
    ++n;
  }
  r.rmse_m = std::sqrt(sse / n);
  return r;
}

TEST(Localizer, AmclNdtIsMoreAccurateThanAmcl) {
  const Pose2 init = fixture().start;
  const RunResult amcl = run("amcl", "observable", init, diag(0.1, 0.1, 0.05));
  const RunResult fused = run("amcl-ndt", "observable", init, diag(0.1, 0.1, 0.05));
  RecordProperty("amcl_rmse_m", std::to_string(amcl.rmse_m));
  RecordProperty("amcl_ndt_rmse_m", std::to_string(fused.rmse_m));
  EXPECT_LT(fused.rmse_m, 0.03);
  EXPECT_LT(fused.max_m, 0.15);
  EXPECT_LT(fused.rmse_m, amcl.rmse_m);
  int accepted = 0;
  for (const LocalizerOutput& o : fused.outputs) accepted += o.diag.ndt_accepted ? 1 : 0;
  EXPECT_GT(accepted, 280);
  const LocalizerOutput& last = fused.outputs.back();
  EXPECT_EQ(last.totals.scans, 300u);
  EXPECT_GT(last.totals.filter_updates, 50u);
  EXPECT_LT(last.totals.filter_updates, 300u);
  EXPECT_EQ(last.pose.estimate.stamp_ns, fixture().steps.back().scan.stamp_ns);
  EXPECT_GT(last.diag.eig_cross, 0.0);
  EXPECT_LE(last.diag.eig_along, last.diag.eig_cross);
}

TEST(Localizer, EveryFusionStrategyTracks) {
  const Pose2 init = fixture().start;
  for (const char* fusion : {"paper", "observable", "inject", "none"}) {
    SCOPED_TRACE(fusion);
    const RunResult r = run("amcl-ndt", fusion, init, diag(0.1, 0.1, 0.05));
    EXPECT_LT(r.rmse_m, 0.05);
    bool fed_back = false;
    for (const LocalizerOutput& o : r.outputs) fed_back = fed_back || o.diag.feedback_applied;
    EXPECT_EQ(fed_back, std::string(fusion) != "none");
  }
}

TEST(Localizer, RejectedNdtLeavesAmclUntouched) {
  // A fitness threshold of 0 rejects every registration: the AMCL estimates
  // must be bit-identical to mode "amcl" with the same seed.
  ndt::NdtParams np;
  np.fitness_score_threshold = 0.0;
  const Pose2 init = fixture().start;
  const RunResult amcl = run("amcl", "observable", init, diag(0.1, 0.1, 0.05));
  const RunResult rejected = run("amcl-ndt", "observable", init, diag(0.1, 0.1, 0.05), np);
  ASSERT_EQ(amcl.outputs.size(), rejected.outputs.size());
  for (std::size_t i = 0; i < amcl.outputs.size(); ++i) {
    EXPECT_TRUE(rejected.outputs[i].diag.ndt_ran);
    EXPECT_FALSE(rejected.outputs[i].diag.ndt_accepted);
    EXPECT_FALSE(rejected.outputs[i].diag.feedback_applied);
    EXPECT_EQ(std::memcmp(&amcl.outputs[i].pose.estimate.map_T_base, &rejected.outputs[i].pose.estimate.map_T_base,
                          sizeof(Pose2)), 0);
  }
  EXPECT_EQ(rejected.outputs.back().totals.ndt_rejected_total, 300u);
}

TEST(Localizer, ConvergesFromThreeMetresElevenDegreesOff) {
  const Pose2 truth = fixture().start;
  const Pose2 init{truth.x + 3.0 * std::cos(0.6), truth.y + 3.0 * std::sin(0.6), truth.yaw + 0.192};
  const RunResult r = run("amcl-ndt", "observable", init, diag(2.0, 2.0, 0.3), {}, 150);
  EXPECT_LT(r.final_err_m, 0.05);
  EXPECT_LT(r.rmse_m, 0.05);
}

TEST(Localizer, ZeroAllocationPerScanAndDeterministic) {
  const Fixture& f = fixture();
  for (const char* fusion : {"paper", "observable", "inject"}) {
    SCOPED_TRACE(fusion);
    LocalizerParams lp;
    lp.fusion = *parse_name<Fusion>(fusion);
    Localizer a(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, lp, LaserParams{});
    Localizer b(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, lp, LaserParams{});
    a.init_gaussian(f.start, diag(0.1, 0.1, 0.05));
    b.init_gaussian(f.start, diag(0.1, 0.1, 0.05));
    for (int i = 0; i < 10; ++i) {
      a.process(f.steps[static_cast<std::size_t>(i)].odom, f.steps[static_cast<std::size_t>(i)].scan);
      b.process(f.steps[static_cast<std::size_t>(i)].odom, f.steps[static_cast<std::size_t>(i)].scan);
    }
    std::uint64_t allocations = 0;
    for (std::size_t i = 10; i < 120; ++i) {
      const test::AllocCounter c;
      const LocalizerOutput oa = a.process(f.steps[i].odom, f.steps[i].scan);
      allocations += c.thread_allocations();
      const LocalizerOutput ob = b.process(f.steps[i].odom, f.steps[i].scan);
      EXPECT_TRUE(oa == ob) << "scan " << i;
    }
    EXPECT_EQ(allocations, 0u);
  }
}

TEST(Localizer, BudgetSkipsNdtAndCapsParticlesThenRestores) {
  const Fixture& f = fixture();
  amcl::AmclParams ap;
  ap.min_particles = 100;
  ap.max_particles = 2000;
  Localizer loc(f.grid, ap, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  loc.init_gaussian(f.start, diag(0.1, 0.1, 0.05));
  std::size_t i = 0;
  for (; i < 40; ++i) loc.process(f.steps[i].odom, f.steps[i].scan);
  loc.set_budget(Budget{true, 150});
  int skipped = 0;
  int ran = 0;
  double worst_m = 0.0;
  for (; i < 120; ++i) {
    const LocalizerOutput& o = loc.process(f.steps[i].odom, f.steps[i].scan);
    skipped += o.diag.ndt_skipped ? 1 : 0;
    ran += o.diag.ndt_ran ? 1 : 0;
    worst_m = std::max(worst_m, std::hypot(o.pose.estimate.map_T_base.x - f.steps[i].truth.x,
                                           o.pose.estimate.map_T_base.y - f.steps[i].truth.y));
    if (o.diag.filter_updated && i > 60) {
      EXPECT_LE(o.diag.particle_count, 150);
    }
  }
  EXPECT_EQ(ran, 0);
  EXPECT_EQ(skipped, 80);  // ndt_every_scan: every scan was due
  EXPECT_LT(worst_m, 0.3);  // odometry tracking + AMCL with 150 particles still hold
  loc.set_budget(Budget{});
  int ran_after = 0;
  for (; i < 160; ++i) ran_after += loc.process(f.steps[i].odom, f.steps[i].scan).diag.ndt_ran ? 1 : 0;
  EXPECT_EQ(ran_after, 40);
  EXPECT_EQ(loc.amcl().particle_limit(), 0u);
}

TEST(Localizer, BudgetParticleCapGoesBelowMinParticles) {
  // min = max (the daemon's 5000 / 5000 style): the cap must still bite.
  const Fixture& f = fixture();
  amcl::AmclParams ap;
  ap.min_particles = 2000;
  ap.max_particles = 2000;
  Localizer loc(f.grid, ap, ndt::NdtParams{}, LocalizerParams{}, LaserParams{});
  loc.init_gaussian(f.start, diag(0.1, 0.1, 0.05));
  std::size_t i = 0;
  for (; i < 20; ++i) loc.process(f.steps[i].odom, f.steps[i].scan);
  EXPECT_EQ(loc.output().diag.particle_count, 2000);
  loc.set_budget(Budget{false, 500});
  int capped_updates = 0;
  for (; i < 80; ++i) {
    const LocalizerOutput& o = loc.process(f.steps[i].odom, f.steps[i].scan);
    if (o.diag.filter_updated && i > 40) {
      EXPECT_LE(o.diag.particle_count, 500);
      ++capped_updates;
    }
  }
  EXPECT_GT(capped_updates, 3);
  loc.set_budget(Budget{});
  for (; i < 140; ++i) loc.process(f.steps[i].odom, f.steps[i].scan);
  EXPECT_EQ(loc.output().diag.particle_count, 2000);
}

bool same_pose(const Pose2& a, const Pose2& b) { return std::memcmp(&a, &b, sizeof(Pose2)) == 0; }

// Two localizers over the first `warm_up` scans, one publishing before the
// update (the default), one in the paper order.
struct EarlyAndPaper {
  Localizer a;
  Localizer b;
  std::size_t i{0};
  static LocalizerParams paper() {
    LocalizerParams p;
    p.publish_before_update = false;
    return p;
  }
  explicit EarlyAndPaper(const Fixture& f, std::size_t warm_up = 60)
      : a(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, LocalizerParams{}, LaserParams{}),
        b(f.grid, amcl::AmclParams{}, ndt::NdtParams{}, paper(), LaserParams{}) {
    a.init_gaussian(f.start, diag(0.1, 0.1, 0.05));
    b.init_gaussian(f.start, diag(0.1, 0.1, 0.05));
    for (; i < warm_up; ++i) {
      a.process(f.steps[i].odom, f.steps[i].scan);
      b.process(f.steps[i].odom, f.steps[i].scan);
    }
  }
  // Both publish the same poses from scan i to `end` (and AMCL agrees).
  // Returns the scans whose published state differed: an early pose carries
  // AMCL's state before the update (a late correction when it changes).
  int expect_same_until(const Fixture& f, std::size_t end) {
    int state_changes = 0;
    for (; i < end; ++i) {
      SCOPED_TRACE(i);
      const std::uint64_t late = a.output().totals.late_corrections_total;
      const LocalizerOutput& oa = a.process(f.steps[i].odom, f.steps[i].scan);
      const LocalizerOutput& ob = b.process(f.steps[i].odom, f.steps[i].scan);
      EXPECT_TRUE(same_pose(oa.pose.estimate.map_T_base, ob.pose.estimate.map_T_base));
      EXPECT_TRUE(same_pose(oa.diag.amcl_map_T_base, ob.diag.amcl_map_T_base));
      if (oa.pose.estimate.state != ob.pose.estimate.state) {
        ++state_changes;
        EXPECT_EQ(oa.totals.late_corrections_total, late + 1) << "a state change not counted";
      }
    }
    return state_changes;
  }
};

// publish_before_update (the daemon's order: process_pose, publish, finish)
// against the paper order (update, then register) on the same drive: AMCL's
// state is bit-identical after every scan, the published poses are equal, and
// the pose process_pose() leaves is the one finish() keeps.
TEST(Localizer, PublishBeforeUpdateGivesThePaperOrdersPoses) {
  const Fixture& f = fixture();
  EarlyAndPaper r(f, 0);
  Localizer& a = r.a;
  Localizer& b = r.b;
  int early = 0;
  std::uint64_t allocations = 0;
  for (std::size_t i = 0; i < f.steps.size(); ++i) {
    SCOPED_TRACE(i);
    const test::AllocCounter c;
    const bool pending = a.process_pose(f.steps[i].odom, f.steps[i].scan);
    const PoseEstimate published = a.output().pose.estimate;
    a.finish();
    allocations += c.thread_allocations();
    const LocalizerOutput& oa = a.output();
    const LocalizerOutput& ob = b.process(f.steps[i].odom, f.steps[i].scan);
    if (pending) {
      ++early;
      EXPECT_TRUE(oa.diag.filter_updated);  // only a filter update is worth deferring
      EXPECT_TRUE(oa.diag.ndt_accepted);
    }
    EXPECT_TRUE(same_pose(published.map_T_base, oa.pose.estimate.map_T_base));
    EXPECT_TRUE(same_pose(oa.pose.estimate.map_T_base, ob.pose.estimate.map_T_base));
    EXPECT_EQ(std::memcmp(&oa.pose.estimate.cov, &ob.pose.estimate.cov, sizeof(Cov3)), 0);
    EXPECT_TRUE(same_pose(oa.diag.amcl_map_T_base, ob.diag.amcl_map_T_base));
    EXPECT_EQ(oa.diag.filter_updated, ob.diag.filter_updated);
    EXPECT_EQ(oa.diag.particle_count, ob.diag.particle_count);
  }
  EXPECT_GT(early, 50);
  EXPECT_EQ(a.output().totals.early_poses_total, static_cast<std::uint64_t>(early));
  EXPECT_EQ(a.output().totals.late_corrections_total, 0u);
  EXPECT_EQ(b.output().totals.early_poses_total, 0u);
  EXPECT_EQ(allocations, 0u);
}

// When AMCL's update contradicts the tracked pose while its prior did not
// (here: its particles are moved 2 m away behind the Localizer's back, the
// estimate left where it was), the early pose of that scan is the tracked one
// and the paper order's reseed is published one scan later; the filter's state
// never differs, and poses go out early again after that one scan.
TEST(Localizer, PublishBeforeUpdateCorrectsOneScanLater) {
  const Fixture& f = fixture();
  EarlyAndPaper r(f);
  ASSERT_GT(r.a.output().totals.early_poses_total, 5u);
  for (amcl::Particle& p : r.a.amcl().particles()) p.pose.x += 2.0;
  for (amcl::Particle& p : r.b.amcl().particles()) p.pose.x += 2.0;
  bool pending = false;
  PoseEstimate early_pose{};
  for (; r.i < 120; ++r.i) {  // up to the next filter update
    pending = r.a.process_pose(f.steps[r.i].odom, f.steps[r.i].scan);
    early_pose = r.a.output().pose.estimate;
    r.a.finish();
    r.b.process(f.steps[r.i].odom, f.steps[r.i].scan);
    if (r.a.output().diag.filter_updated) break;
  }
  ASSERT_LT(r.i, 120u);
  const Pose2 t = f.steps[r.i].truth;
  const LocalizerOutput& ob = r.b.output();
  EXPECT_TRUE(pending);
  EXPECT_LT(std::hypot(early_pose.map_T_base.x - t.x, early_pose.map_T_base.y - t.y), 0.05);  // the tracked pose
  EXPECT_FALSE(same_pose(early_pose.map_T_base, ob.pose.estimate.map_T_base));
  EXPECT_TRUE(same_pose(r.a.output().pose.estimate.map_T_base, early_pose.map_T_base));
  EXPECT_EQ(r.a.output().totals.late_corrections_total, 1u);
  EXPECT_EQ(r.a.output().totals.reseeds_total, ob.totals.reseeds_total);
  EXPECT_TRUE(same_pose(r.a.output().diag.amcl_map_T_base, ob.diag.amcl_map_T_base));
  const std::uint64_t early_before = r.a.output().totals.early_poses_total;
  ++r.i;
  const int state_changes = r.expect_same_until(f, 180);
  EXPECT_GT(r.a.output().totals.early_poses_total, early_before + 5);
  EXPECT_EQ(r.a.output().totals.late_corrections_total, 1u + static_cast<std::uint64_t>(state_changes));
}

// Where AMCL's prior already disagrees with tracking (AMCL re-initialised 2 m
// away), the scan runs in the paper order: no early pose, no late correction.
TEST(Localizer, PublishBeforeUpdateWaitsWhenAmclsPriorDisagrees) {
  const Fixture& f = fixture();
  EarlyAndPaper r(f);
  const Pose2 t = f.steps[r.i].truth;
  const Pose2 off{t.x + 2.0, t.y, t.yaw};
  r.a.amcl().init_gaussian(off, diag(0.02, 0.02, 0.01));  // forces an update on the next scan
  r.b.amcl().init_gaussian(off, diag(0.02, 0.02, 0.01));
  const std::uint64_t early_before = r.a.output().totals.early_poses_total;
  EXPECT_FALSE(r.a.process_pose(f.steps[r.i].odom, f.steps[r.i].scan));
  r.a.finish();
  const LocalizerOutput& ob = r.b.process(f.steps[r.i].odom, f.steps[r.i].scan);
  EXPECT_TRUE(r.a.output().diag.filter_updated);
  EXPECT_TRUE(same_pose(r.a.output().pose.estimate.map_T_base, ob.pose.estimate.map_T_base));
  EXPECT_EQ(r.a.output().totals.early_poses_total, early_before);
  ++r.i;
  const int state_changes = r.expect_same_until(f, 120);
  EXPECT_EQ(r.a.output().totals.late_corrections_total, static_cast<std::uint64_t>(state_changes));
}

}  // namespace
}  // namespace agriloc::localizer
