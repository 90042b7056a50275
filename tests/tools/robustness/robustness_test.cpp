// Field robustness on short simulated runs, scored by `agriloc bench-robustness`'s
// own scoring (agriloc/bench/robustness.hpp has the definitions).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "agriloc/bench/robustness.hpp"
#include "agriloc/config/config.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc {
namespace {

constexpr double kMinutes = 0.4;

// The scoring of `agriloc bench-robustness` itself (bench::run_one), default configuration.
bench::RunResult score(const bench::Condition& c, std::uint64_t seed, double minutes,
                       const bench::ScanObserver& observer = {}) {
  const config::Config cfg{};
  return bench::run_one(c, seed, minutes, cfg, nullptr, observer);
}

TEST(Robustness, ClutterEighteenPercentTracksWithoutFalseConfidence) {
  double max_trace_mismatch_m2 = 0.0;  // |along^2 + cross^2 - (std_x^2 + std_y^2)|
  const bench::RunResult r =
      score(bench::condition("clutter", 15.0), 11, kMinutes,
            [&](const sim::ScanRecord&, const localizer::LocalizerOutput& out) {
              max_trace_mismatch_m2 = std::max(
                  max_trace_mismatch_m2,
                  std::abs(out.pose.along_std_m * out.pose.along_std_m + out.pose.cross_std_m * out.pose.cross_std_m -
                           out.pose.std_dev[0] * out.pose.std_dev[0] - out.pose.std_dev[1] * out.pose.std_dev[1]));
            });
  EXPECT_TRUE(r.converged);
  EXPECT_FALSE(r.diverged);
  EXPECT_LT(r.ape_rmse_m, 0.10);
  EXPECT_EQ(r.false_confident_scans, 0);
  // The along/cross-row std is a rotation of the published covariance.
  EXPECT_LT(max_trace_mismatch_m2, 1e-9);
}

TEST(Robustness, MapChangeAndDynamicObjectsTrack) {
  bench::Condition c = bench::condition("map-change", 15.0);
  c.scenario.dynamic_objects = 12;
  const bench::RunResult r = score(c, 12, kMinutes);
  EXPECT_TRUE(r.converged);
  EXPECT_FALSE(r.diverged);
  EXPECT_LT(r.ape_rmse_m, 0.10);
  EXPECT_EQ(r.false_confident_scans, 0);
}

TEST(Robustness, KidnappingIsDetectedWithinTenSeconds) {
  const bench::RunResult r = score(bench::condition("kidnap", 15.0), 13, 0.5);
  EXPECT_TRUE(r.detected) << "the kidnap was never noticed";
  EXPECT_LE(r.detect_delay_s, bench::kDetectWindowS);
}

TEST(Robustness, UnknownConditionIsRejectedByName) {
  EXPECT_THROW((void)bench::condition("no-such-condition", 15.0), std::invalid_argument);
}

TEST(Robustness, GlobalInitIsNotConfidentAfterOneScan) {
  // A single lucky particle can take most of the weight after the first scan
  // of an aliased plantation: the filter must stay kGlobal for
  // global_min_updates sensor updates (not be reported as confident). This is
  // the particle-filter global mode (localizer.search.global: false); the
  // default multi-hypothesis search is tested in tests/estimator/localizer.
  sim::SimOptions opt;
  opt.seed = 14;
  opt.minutes = 0.1;
  config::Config cfg{};
  opt.laser = cfg.laser;
  opt.can = cfg.can;
  const sim::SimRun r = sim::simulate(opt);
  cfg.localizer.search.global = false;
  localizer::Localizer loc(r.map, cfg.amcl, cfg.ndt, cfg.localizer, r.options.laser);
  loc.init_global();
  auto scan = std::make_unique<LaserScan>();
  int confident_early = 0;
  for (std::size_t i = 0; i < r.scans.size(); ++i) {
    r.fill_scan(i, *scan);
    OdometrySample odom;
    odom.stamp_ns = r.scans[i].stamp_ns;
    odom.odom_T_base = r.scans[i].odom_T_base;
    const localizer::LocalizerOutput& out = loc.process(odom, *scan);
    if (loc.amcl().estimate().filter_updates < static_cast<std::uint64_t>(cfg.amcl.global_min_updates) &&
        out.pose.estimate.state == LocalizationState::kTracking) {
      ++confident_early;
    }
  }
  EXPECT_GT(loc.amcl().estimate().filter_updates, 1U);
  EXPECT_EQ(confident_early, 0);
}

}  // namespace
}  // namespace agriloc
