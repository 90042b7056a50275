// Field robustness on short simulated runs (issue 9), with the definitions of
// `agriloc bench-robustness`: "confident" = kTracking with a translational std
// below 0.5 m; false confidence = confident and more than 1 m wrong.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "agriloc/config/config.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc {
namespace {

constexpr double kConfidentStdM = 0.5;
constexpr double kWrongM = 1.0;

struct Stats {
  double rmse_after_m{0.0};  // APE RMSE over scans after `settle_s`, before any kidnap
  std::int64_t false_confident{0};
  std::int64_t scans{0};
  double first_not_confident_after_kidnap_s{-1.0};
  double max_trace_mismatch_m2{0.0};  // |along^2 + cross^2 - (std_x^2 + std_y^2)|
};

sim::SimRun simulate(std::uint64_t seed, double minutes, const sim::ScenarioOptions& sc) {
  sim::SimOptions opt;
  opt.seed = seed;
  opt.minutes = minutes;
  opt.scenario = sc;
  const config::Config cfg{};
  opt.laser = cfg.laser;
  opt.can = cfg.can;
  return sim::simulate(opt);
}

Stats run(const sim::SimRun& run, bool global, double settle_s) {
  const config::Config cfg{};
  localizer::Localizer loc(run.map, cfg.amcl, cfg.ndt, cfg.localizer, run.options.laser);
  const Pose2 truth0 = run.scans.front().map_T_base;
  if (global) {
    loc.init_global();
  } else {
    // 0.4 m / 0.15 rad off, with the covariance saying 0.5 m / 0.25 rad.
    loc.init_gaussian({truth0.x + 0.3, truth0.y - 0.25, truth0.yaw + 0.15},
                      Cov3{0.25, 0, 0, 0, 0.25, 0, 0, 0, 0.0625});
  }
  const double t0 = ns_to_seconds(run.scans.front().stamp_ns);
  const bool kidnap = run.options.scenario.kidnap_time_s >= 0.0;
  auto scan = std::make_unique<LaserScan>();
  Stats s;
  double sse = 0.0;
  std::int64_t n = 0;
  for (std::size_t i = 0; i < run.scans.size(); ++i) {
    const sim::ScanRecord& rec = run.scans[i];
    const double t = ns_to_seconds(rec.stamp_ns) - t0;
    run.fill_scan(i, *scan);
    OdometrySample odom;
    odom.stamp_ns = rec.stamp_ns;
    odom.odom_T_base = rec.odom_T_base;
    odom.vx_mps = rec.v_mps;
    odom.wz_radps = rec.w_radps;
    const localizer::LocalizerOutput& out = loc.process(odom, *scan);
    const Pose2& e = out.pose.estimate.map_T_base;
    const double err = std::hypot(e.x - rec.map_T_base.x, e.y - rec.map_T_base.y);
    const bool confident = out.pose.estimate.state == LocalizationState::kTracking &&
                           std::max(out.pose.std_dev[0], out.pose.std_dev[1]) < kConfidentStdM;
    ++s.scans;
    s.max_trace_mismatch_m2 = std::max(
        s.max_trace_mismatch_m2,
        std::abs(out.pose.along_std_m * out.pose.along_std_m + out.pose.cross_std_m * out.pose.cross_std_m -
                 out.pose.std_dev[0] * out.pose.std_dev[0] - out.pose.std_dev[1] * out.pose.std_dev[1]));
    if (confident && err > kWrongM) ++s.false_confident;
    const bool after_kidnap = kidnap && t >= run.kidnap_time_s;
    if (after_kidnap && s.first_not_confident_after_kidnap_s < 0.0 && !confident) {
      s.first_not_confident_after_kidnap_s = t - run.kidnap_time_s;
    }
    if (!after_kidnap && t >= settle_s) {
      sse += err * err;
      ++n;
    }
  }
  s.rmse_after_m = n > 0 ? std::sqrt(sse / static_cast<double>(n)) : 1e9;
  return s;
}

TEST(Robustness, ClutterEighteenPercentTracksWithoutFalseConfidence) {
  sim::ScenarioOptions sc;
  sc.clutter_fraction = 0.18;
  const sim::SimRun r = simulate(11, 0.4, sc);
  const Stats s = run(r, false, 5.0);
  EXPECT_LT(s.rmse_after_m, 0.10);
  EXPECT_EQ(s.false_confident, 0);
  // The along/cross-row std is a rotation of the published covariance.
  EXPECT_LT(s.max_trace_mismatch_m2, 1e-9);
}

TEST(Robustness, MapChangeAndDynamicObjectsTrack) {
  sim::ScenarioOptions sc;
  sc.map_change_fraction = 0.05;
  sc.dynamic_objects = 12;
  const sim::SimRun r = simulate(12, 0.4, sc);
  const Stats s = run(r, false, 5.0);
  EXPECT_LT(s.rmse_after_m, 0.10);
  EXPECT_EQ(s.false_confident, 0);
}

TEST(Robustness, KidnappingIsDetectedWithinTenSeconds) {
  sim::ScenarioOptions sc;
  sc.kidnap_time_s = 15.0;
  const sim::SimRun r = simulate(13, 0.5, sc);
  ASSERT_GT(r.kidnap_time_s, 0.0);
  const Stats s = run(r, false, 5.0);
  EXPECT_LT(s.rmse_after_m, 0.10);  // tracking before the kidnap
  ASSERT_GE(s.first_not_confident_after_kidnap_s, 0.0) << "the kidnap was never noticed";
  EXPECT_LE(s.first_not_confident_after_kidnap_s, 10.0);
}

TEST(Robustness, GlobalInitIsNotConfidentAfterOneScan) {
  // A single lucky particle can take most of the weight after the first scan
  // of an aliased plantation: the filter must stay kGlobal for
  // global_min_updates sensor updates (not be reported as confident). This is
  // the particle-filter global mode (localizer.search.global: false); the
  // default multi-hypothesis search is tested in tests/estimator/localizer.
  const sim::SimRun r = simulate(14, 0.1, sim::ScenarioOptions{});
  config::Config cfg{};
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
