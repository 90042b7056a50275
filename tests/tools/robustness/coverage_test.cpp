// The published covariance: the model's rules (CovarianceModel, pure) and its
// calibration on one deterministic simulated run and on the MIT CSAIL log,
// scored by `agriloc bench-coverage`'s own scoring (agriloc/bench/coverage.hpp).

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "agriloc/bench/coverage.hpp"
#include "agriloc/bench/robustness.hpp"
#include "agriloc/config/config.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/localizer/covariance.hpp"
#include "agriloc/localizer/localizer.hpp"

namespace agriloc {
namespace {

using localizer::CovarianceInputs;
using localizer::CovarianceModel;
using localizer::CovarianceParams;
using localizer::PoseSource;

constexpr StampNs kScanNs = 25'000'000;  // 40 Hz

CovarianceInputs registered(StampNs t, double x_m) {
  CovarianceInputs in;
  in.stamp_ns = t;
  in.odom_T_base = {x_m, 0.0, 0.0};
  in.published = {x_m, 0.0, 0.0};
  in.amcl_pose = in.published;
  in.source = PoseSource::kRegistered;
  in.ndt_cov = {1e-6, 0, 0, 0, 4e-6, 0, 0, 0, 1e-6};
  in.fitness_m2 = 0.5;
  in.inlier_fraction = 0.9;
  in.amcl_cov = {1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4};
  return in;
}

TEST(CovarianceModel, RegistrationReplacesTheStartAndTightensOnceConfirmed) {
  CovarianceModel m(CovarianceParams{}, 0.05);
  m.reset({0.25, 0, 0, 0, 0.25, 0, 0, 0, 0.0625});
  const Cov3 first = m.publish(registered(kScanNs, 0.0));
  EXPECT_LT(first[0], 0.25);
  EXPECT_GT(first[0], 0.0);
  Cov3 later{};
  for (int i = 2; i < 40; ++i) later = m.publish(registered(i * kScanNs, 0.0));
  EXPECT_LT(later[0], 0.5 * first[0]);  // the (re)initialisation inflation has decayed
  EXPECT_GT(later[4], later[0]);        // the weak axis of the registration stays weak
  // scan points the map does not explain raise it: the residual-based term
  CovarianceInputs worse = registered(40 * kScanNs, 0.0);
  worse.inlier_fraction = 0.5;
  EXPECT_GT(m.publish(worse)[0], later[0]);
}

TEST(CovarianceModel, SameScanTwiceAdvancesOnce) {
  CovarianceModel m(CovarianceParams{}, 0.05);
  m.reset({0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01});
  (void)m.publish(registered(kScanNs, 0.0));
  CovarianceInputs p = registered(2 * kScanNs, 1.0);
  p.source = PoseSource::kPropagated;
  p.registration_failed = true;
  const Cov3 once = m.publish(p);
  const Cov3 twice = m.publish(p);  // the early-publish path runs a scan twice
  EXPECT_EQ(once, twice);
}

TEST(CovarianceModel, WithoutAConfirmingRegistrationTheStdGrowsWithTime) {
  CovarianceParams params;
  CovarianceModel m(params, 0.05);
  m.reset({0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01});
  (void)m.publish(registered(kScanNs, 0.0));
  Cov3 c{};
  for (int i = 2; i <= 41; ++i) {  // 1 s of rejected registrations, the robot standing still
    CovarianceInputs p = registered(i * kScanNs, 0.0);
    p.source = PoseSource::kPropagated;
    p.registration_failed = true;
    c = m.publish(p);
  }
  EXPECT_GE(std::sqrt(c[0]), 0.9 * params.unconfirmed_mps * 1.0);
  EXPECT_LE(std::sqrt(c[0]), 1.2 * params.unconfirmed_mps * 1.0 + 0.05);
  // A registration accepted again brings it back to the registration's error.
  const Cov3 back = m.publish(registered(42 * kScanNs, 0.0));
  EXPECT_LT(back[0], 1e-2);
}

TEST(CovarianceModel, CoastingGrowsWithDistanceNotTime) {
  CovarianceModel m(CovarianceParams{}, 0.05);
  m.reset({0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01});
  const Cov3 reg = m.publish(registered(kScanNs, 0.0));
  CovarianceInputs still = registered(100 * kScanNs, 0.0);
  still.source = PoseSource::kPropagated;  // NDT not due: no evidence lost
  EXPECT_DOUBLE_EQ(m.publish(still)[0], reg[0]);
  CovarianceInputs moved = registered(101 * kScanNs, 2.0);
  moved.source = PoseSource::kPropagated;
  EXPECT_GT(m.publish(moved)[0], reg[0]);
}

TEST(CovarianceModel, AmclStandingInIsNeverTighterThanItsParticles) {
  CovarianceModel m(CovarianceParams{}, 0.05);
  m.reset({0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01});
  (void)m.publish(registered(kScanNs, 0.0));
  CovarianceInputs a = registered(2 * kScanNs, 0.0);
  a.source = PoseSource::kAmcl;
  a.amcl_cov = {0.09, 0, 0, 0, 0.04, 0, 0, 0, 0.01};
  const Cov3 c = m.publish(a);
  EXPECT_GE(c[0], 0.09);
  EXPECT_GE(c[4], 0.04);
}

TEST(CovarianceModel, DisagreementWithAmclBeyondThreeSigmaWidensTheEllipse) {
  CovarianceModel m(CovarianceParams{}, 0.05);
  m.reset({0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01});
  const Cov3 agree = m.publish(registered(kScanNs, 0.0));
  CovarianceInputs d = registered(2 * kScanNs, 0.0);
  d.amcl_pose = {1.0, 0.0, 0.0};  // 1 m away, AMCL std 1 cm
  const Cov3 c = m.publish(d);
  EXPECT_GT(c[0], agree[0] + 0.01);
  EXPECT_GT(c[4], agree[4] + 0.01);  // isotropic
}

void expect_calibrated(const bench::CoverageResult& r) {
  EXPECT_GE(r.in95, 0.90) << "NEES " << r.nees_mean;
  EXPECT_LE(r.in95, 0.98) << "NEES " << r.nees_mean;
  EXPECT_GE(r.in99, 0.97);
  EXPECT_LE(r.median_std_m, 3.0 * r.rmse_m) << "median std " << r.median_std_m << ", RMSE " << r.rmse_m;
}

// Tracking from a start 0.5 m / 0.25 rad off (bench::run_one), default configuration.
TEST(CovarianceCalibration, SimulatedPlantationRun) {
  bench::Coverage cov;
  const bench::RunResult run = bench::run_one(
      bench::condition("baseline", 60.0), 1, 1.0, config::Config{}, nullptr,
      [&](const sim::ScanRecord& rec, const localizer::LocalizerOutput& out) {
        cov.add(rec.map_T_base, out.pose.estimate.map_T_base, out.pose.estimate.cov);
      });
  ASSERT_TRUE(run.converged);
  const bench::CoverageResult r = cov.result();
  ASSERT_GT(r.scans, 2000);
  expect_calibrated(r);
}

// The MIT CSAIL log from its first reference pose. The reference is itself
// "about 5 cm accurate" (data README), read as a 2-sigma bound: 2.5 cm per
// axis is added when scoring (agriloc bench-coverage --ref-std 0.025).
TEST(CovarianceCalibration, MitCsailRun) {
  const std::string dir = AGRILOC_SHARED_DIR "/data/mit-csail/";
  const std::string cfg_path = AGRILOC_SOURCE_DIR "/tests/tools/agriloc/mit-csail.yaml";
  if (!std::filesystem::exists(dir + "mit-csail.clf")) GTEST_SKIP() << dir << " not present";
  const config::Config c = config::load_config(cfg_path);
  const OccupancyGrid map = io::load_map(dir + "mit-csail_map.yaml", c.map.max_cells);
  const std::vector<io::TumPose> gt = io::read_tum(dir + "mit-csail.gt.tum");
  ASSERT_FALSE(gt.empty());

  io::CarmenReader reader(dir + "mit-csail.clf", c.log);
  auto rec = std::make_unique<io::CarmenRecord>();
  std::unique_ptr<localizer::Localizer> loc;
  bench::Coverage cov;
  constexpr double kRefStdM = 0.025;
  std::size_t g = 0;
  while (reader.next(*rec)) {
    if (!rec->is_laser() || rec->stamp_ns < gt.front().stamp_ns) continue;
    if (!loc) {
      LaserParams laser = c.laser;
      const Pose2 m = rec->odom_pose.between(rec->laser_pose);
      laser.base_T_laser = {m.x, m.y, m.yaw};
      loc = std::make_unique<localizer::Localizer>(map, c.amcl, c.ndt, c.localizer, laser);
      loc->init_gaussian(gt.front().pose(), Cov3{0.25, 0, 0, 0, 0.25, 0, 0, 0, 0.0625});
    }
    OdometrySample odom;
    odom.stamp_ns = rec->stamp_ns;
    odom.odom_T_base = rec->odom_pose;
    odom.vx_mps = rec->tv_mps;
    odom.wz_radps = rec->rv_radps;
    const localizer::LocalizerOutput& out = loc->process(odom, rec->scan);
    while (g < gt.size() && gt[g].stamp_ns < rec->stamp_ns - 10'000'000) ++g;
    if (g < gt.size() && std::llabs(gt[g].stamp_ns - rec->stamp_ns) <= 10'000'000) {
      Cov3 pc = out.pose.estimate.cov;
      pc[0] += kRefStdM * kRefStdM;
      pc[4] += kRefStdM * kRefStdM;
      cov.add(gt[g].pose(), out.pose.estimate.map_T_base, pc);
    }
  }
  const bench::CoverageResult r = cov.result();
  ASSERT_GT(r.scans, 350);
  expect_calibrated(r);
}

}  // namespace
}  // namespace agriloc
