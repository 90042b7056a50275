// The filter under semantics nav2 (nav2_amcl's models): tracks a simulated run
// with each laser model, allocates nothing per update, and is deterministic.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "agriloc/amcl/amcl.hpp"
#include "agriloc/amcl/rng.hpp"
#include "alloc_counter.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

struct SimCircle {
  std::vector<Pose2> truth;
  std::vector<OdometrySample> odom;
  std::vector<LaserScan> scans;
};

/// A 1.5 m circle round (5, 5) in the pillar room, 0.05 m steps, odometry with 2% scale error.
SimCircle circle(const OccupancyGrid& g, const LaserParams& l, int steps, std::uint64_t seed) {
  SimCircle r;
  Rng rng(seed);
  Pose2 odom{};
  Pose2 prev{};
  for (int k = 0; k < steps; ++k) {
    const double a = 0.05 * k / 1.5;
    const Pose2 t{5.0 + 1.5 * std::cos(a), 5.0 + 1.5 * std::sin(a), normalize_angle(a + 1.5707963267948966)};
    if (k > 0) {
      Pose2 inc = prev.between(t);
      inc.x = inc.x * 1.02 + rng.normal(0.002);
      inc.yaw += rng.normal(0.002);
      odom = odom * inc;
    }
    prev = t;
    const StampNs stamp = static_cast<StampNs>(k) * 25'000'000;
    r.truth.push_back(t);
    r.odom.push_back(test::odom_at(odom, stamp));
    r.scans.push_back(test::simulate_scan(g, t, l, stamp));
  }
  return r;
}

AmclParams nav2_params(LaserModel model) {
  AmclParams p;  // nav2_amcl's defaults where agriloc's differ
  p.semantics = Semantics::kNav2;
  p.laser_model_type = model;
  p.min_particles = 300;
  p.max_particles = 1000;
  p.max_beams = 60;
  p.z_hit = 0.5;
  p.z_rand = 0.5;
  p.sigma_hit = 0.2;
  p.update_min_d = 0.25;
  p.update_min_a = 0.2;
  p.lost_ll_drop = 0.0;
  return p;
}

class Nav2Filter : public ::testing::TestWithParam<LaserModel> {};

TEST_P(Nav2Filter, TracksASimulatedCircle) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams l = test::test_laser(361);
  const SimCircle run = circle(g, l, 160, 7);
  Amcl f(g, nav2_params(GetParam()), l);
  f.update_odometry(run.odom.front());
  f.init_gaussian(run.truth.front(), test::diag_cov(0.2, 0.2, 0.1));
  double worst = 0.0;
  for (std::size_t k = 0; k < run.truth.size(); ++k) {
    f.update(run.odom[k], run.scans[k]);
    if (k >= 40) {
      const Pose2 e = f.estimate().map_T_base;
      worst = std::max(worst, std::hypot(e.x - run.truth[k].x, e.y - run.truth[k].y));
    }
  }
  RecordProperty("worst_m", std::to_string(worst));
  EXPECT_LT(worst, 0.25);  // measured 0.03 - 0.09 m
  EXPECT_GT(f.stats().filter_updates, 10U);
}

TEST_P(Nav2Filter, NoAllocationPerUpdateAndDeterministic) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams l = test::test_laser(361);
  const SimCircle run = circle(g, l, 80, 11);
  AmclParams p = nav2_params(GetParam());
  p.recovery_alpha_slow = 0.001;
  p.recovery_alpha_fast = 0.1;
  p.do_beamskip = true;
  std::vector<Pose2> first;
  for (int pass = 0; pass < 2; ++pass) {
    Amcl f(g, p, l);
    f.update_odometry(run.odom.front());
    std::vector<Pose2> poses;
    poses.reserve(run.truth.size() + 10);
    const agriloc::test::AllocCounter c;
    f.init_gaussian(run.truth.front(), test::diag_cov(0.2, 0.2, 0.1));
    for (std::size_t k = 0; k < run.truth.size(); ++k) {
      f.update(run.odom[k], run.scans[k], k % 4 == 0);
      if (k == 40) {  // scans from elsewhere: w_fast drops, particles are injected
        for (std::size_t j = 0; j < 8; ++j) f.update(run.odom[k], run.scans[(k + 30 + j) % run.scans.size()], true);
      }
      poses.push_back(f.estimate().map_T_base);
    }
    EXPECT_EQ(c.thread_allocations(), 0U);
    if (pass == 0) {
      first = poses;
    } else {
      ASSERT_EQ(first.size(), poses.size());
      for (std::size_t k = 0; k < poses.size(); ++k) {
        EXPECT_EQ(first[k].x, poses[k].x);
        EXPECT_EQ(first[k].yaw, poses[k].yaw);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Models, Nav2Filter,
                         ::testing::Values(LaserModel::kLikelihoodField, LaserModel::kBeam,
                                           LaserModel::kLikelihoodFieldProb));

}  // namespace
}  // namespace agriloc::amcl
