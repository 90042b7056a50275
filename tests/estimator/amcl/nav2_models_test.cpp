// nav2 semantics (AmclParams::semantics kNav2): nav2_amcl's maths, checked
// against values derived by hand, and through the filter on a tiny grid.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "agriloc/amcl/amcl.hpp"
#include "agriloc/amcl/kld.hpp"
#include "agriloc/amcl/nav2_models.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Nav2Trigger, EachAxisSeparatelyAndStrictly) {
  const Pose2 ref{1.0, 2.0, 0.3};
  // |dx| = |dy| = 0.15: the norm (0.212) passes 0.2, nav2's per-axis check does not.
  EXPECT_FALSE(nav2::update_due(ref, {1.15, 2.15, 0.3}, 0.2, 0.5));
  EXPECT_TRUE(nav2::update_due(ref, {1.21, 2.0, 0.3}, 0.2, 0.5));
  EXPECT_TRUE(nav2::update_due(ref, {1.0, 1.79, 0.3}, 0.2, 0.5));
  EXPECT_FALSE(nav2::update_due(ref, {1.0, 2.0, 0.79}, 0.2, 0.5));  // dyaw 0.49
  EXPECT_TRUE(nav2::update_due(ref, {1.0, 2.0, 0.81}, 0.2, 0.5));
  EXPECT_FALSE(nav2::update_due(ref, {1.25, 2.0, 0.3}, 0.25, 0.5));  // exactly the threshold: not >
  // Yaw difference across +-pi is the short way round (0.083 rad).
  EXPECT_FALSE(nav2::update_due({0.0, 0.0, 3.1}, {0.0, 0.0, -3.1}, 0.2, 0.1));
}

TEST(Nav2Beams, StepOverAllBeamsWithIntegerDivision) {
  // UTM-30LX, nav2's default 60: step 1080 / 59 = 18, beams 0, 18, ..., 1080 = 61.
  EXPECT_EQ(nav2::beam_step(1081, 60), 18);
  EXPECT_EQ(nav2::beams_visited(1081, 60), 61);
  // 361 beams, 60: step 360 / 59 = 6 -> 61 beams.
  EXPECT_EQ(nav2::beam_step(361, 60), 6);
  EXPECT_EQ(nav2::beams_visited(361, 60), 61);
  // 361 beams, 100: step 360 / 99 = 3 -> ceil(361 / 3) = 121 beams.
  EXPECT_EQ(nav2::beams_visited(361, 100), 121);
  // Fewer beams than max_beams: step 1, every beam.
  EXPECT_EQ(nav2::beam_step(30, 60), 1);
  EXPECT_EQ(nav2::beams_visited(30, 60), 30);
}

TEST(Nav2Beams, ShortReadingsCountAsMaxRange) {
  EXPECT_DOUBLE_EQ(nav2::effective_range(0.05, 0.1, 30.0), 30.0);
  EXPECT_DOUBLE_EQ(nav2::effective_range(0.1, 0.1, 30.0), 30.0);  // at range_min too
  EXPECT_DOUBLE_EQ(nav2::effective_range(4.0, 0.1, 30.0), 4.0);
}

TEST(Nav2Models, LikelihoodFieldPz) {
  const nav2::MixtureParams p{0.5, 0.05, 0.05, 0.5, 0.2, 0.1, 100.0};
  // d = 0: z_hit + z_rand / range_max = 0.5 + 0.005.
  EXPECT_NEAR(nav2::likelihood_field_pz(0.0, p), 0.505, 1e-15);
  // d = sigma: 0.5 exp(-1/2) + 0.005 (unnormalised Gaussian, as nav2).
  EXPECT_NEAR(nav2::likelihood_field_pz(0.2, p), 0.5 * std::exp(-0.5) + 0.005, 1e-15);
  // d = 1 m: 0.5 exp(-1 / 0.08) + 0.005.
  EXPECT_NEAR(nav2::likelihood_field_pz(1.0, p), 0.5 * std::exp(-12.5) + 0.005, 1e-15);
}

TEST(Nav2Models, BeamPzParts) {
  const nav2::MixtureParams p{0.5, 0.05, 0.05, 0.5, 0.2, 0.1, 100.0};
  // Hit as predicted: z_hit + z_rand / range_max.
  EXPECT_NEAR(nav2::beam_pz(5.0, 5.0, p), 0.505, 1e-15);
  // 2 m short of the map: the hit part is exp(-4 / 0.08) (negligible), the short part
  // z_short * lambda * exp(-lambda * 3) (no eta, as nav2), plus z_rand / range_max.
  EXPECT_NEAR(nav2::beam_pz(3.0, 5.0, p), 0.5 * std::exp(-50.0) + 0.05 * 0.1 * std::exp(-0.3) + 0.005, 1e-15);
  // Beyond the map: no short part.
  EXPECT_NEAR(nav2::beam_pz(7.0, 5.0, p), 0.5 * std::exp(-50.0) + 0.005, 1e-15);
  // A max-range reading where the map predicts max range: z_hit + z_max, no z_rand.
  EXPECT_NEAR(nav2::beam_pz(100.0, 100.0, p), 0.55, 1e-15);
}

TEST(Nav2Models, KeyTablesHoldCubeAndLog) {
  const nav2::MixtureParams p{0.5, 0.05, 0.05, 0.5, 0.2, 0.1, 100.0};
  const std::array<float, 3> d{0.0F, 0.2F, 2.0F};
  std::array<float, 3> cube{};
  std::array<float, 3> lg{};
  nav2::fill_key_tables(d, p, cube, lg);
  for (std::size_t k = 0; k < d.size(); ++k) {
    const double pz = nav2::likelihood_field_pz(d[k], p);
    EXPECT_FLOAT_EQ(cube[k], static_cast<float>(pz * pz * pz));
    EXPECT_FLOAT_EQ(lg[k], static_cast<float>(std::log(pz)));
  }
  EXPECT_FLOAT_EQ(cube[0], static_cast<float>(0.505 * 0.505 * 0.505));
}

TEST(Nav2Kld, PfZIsTheQuantileItself) {
  // k = 2: b = 2/9, x = 1 - 2/9 + sqrt(2/9) z; n = 1 / (2 * 0.05) * x^3.
  //   z = 0.99: x = 1.244466, x^3 = 1.927310 -> ceil(19.27) = 20.
  //   z = 3.0:  x = 2.191985, x^3 = 10.53214 -> ceil(105.32) = 106.
  EXPECT_EQ(nav2::kld_limit(2, 0.05, 0.99, 1, 100000), 20);
  EXPECT_EQ(nav2::kld_limit(2, 0.05, 3.0, 1, 100000), 106);
  // k = 11: b = 2/90, x = 0.977778 + 0.149071 z; n = 10 / 0.1 * x^3.
  //   z = 0.99: x = 1.125358 -> 142.52 -> 143;  z = 3.0: x = 1.424991 -> 289.36 -> 290.
  EXPECT_EQ(nav2::kld_limit(11, 0.05, 0.99, 1, 100000), 143);
  EXPECT_EQ(nav2::kld_limit(11, 0.05, 3.0, 1, 100000), 290);
  // agriloc's pf_z 0.99 is a probability: z = 2.3263 gives 233 for k = 11.
  EXPECT_EQ(kld_sample_count(11, 0.05, normal_quantile(0.99)), 233);
  // One occupied bin: nav2 asks for max_particles; the result is clamped.
  EXPECT_EQ(nav2::kld_limit(1, 0.05, 0.99, 500, 2000), 2000);
  EXPECT_EQ(nav2::kld_limit(11, 0.05, 0.99, 500, 2000), 500);
  EXPECT_EQ(nav2::kld_limit(11, 0.05, 3.0, 1, 200), 200);
}

TEST(Nav2BeamSkip, ThresholdAndFallback) {
  EXPECT_TRUE(nav2::beam_explained(31, 100, 0.3));
  EXPECT_FALSE(nav2::beam_explained(30, 100, 0.3));  // strictly more than the fraction
  EXPECT_FALSE(nav2::beam_explained(0, 0, 0.3));
  EXPECT_TRUE(nav2::beam_skip_fallback(54, 60, 0.9));  // 54 >= 60 * 0.9
  EXPECT_FALSE(nav2::beam_skip_fallback(53, 60, 0.9));
}

// ---- through the filter -----------------------------------------------------

// A 4 m x 4 m free grid (0.1 m cells) with one occupied cell, centre (2.05, 2.05).
OccupancyGrid one_obstacle() {
  OccupancyGrid g(40, 40, 0.1, Pose2{0.0, 0.0, 0.0});
  for (auto& v : g.data()) v = OccupancyGrid::kFree;
  g.set(20, 20, OccupancyGrid::kOccupied);
  return g;
}

// Three beams at -pi/2, 0, +pi/2: 1 m, 1 m, and a max-range reading.
LaserScan three_beams() {
  LaserScan s;
  s.count = 3;
  s.angle_min_rad = -kPi / 2;
  s.angle_increment_rad = kPi / 2;
  s.range_min_m = 0.1;
  s.range_max_m = 30.0;
  s.ranges_m[0] = 1.0F;
  s.ranges_m[1] = 1.0F;
  s.ranges_m[2] = 30.0F;
  return s;
}

AmclParams two_particles(LaserModel model, Semantics sem) {
  AmclParams p;
  p.semantics = sem;
  p.laser_model_type = model;
  p.min_particles = 2;
  p.max_particles = 2;
  p.max_beams = 3;
  p.z_hit = 0.5;
  p.z_rand = 0.5;
  p.sigma_hit = 0.2;
  p.laser_likelihood_max_dist = 2.0;
  p.resample_interval = 2;  // keep the weights of the first update
  p.unconverged_effective_beams = 0.0;
  p.alpha1 = p.alpha2 = p.alpha3 = p.alpha4 = 0.0;
  return p;
}

/// Weight ratio of particle A (1.05, 2.05, 0) to B (1.05, 1.55, 0) after one update.
double weight_ratio(const AmclParams& p) {
  LaserParams l = test::test_laser(3);
  Amcl f(one_obstacle(), p, l);
  f.init_gaussian({1.0, 2.0, 0.0}, test::diag_cov(0.01, 0.01, 0.01));
  auto set = f.particles();
  EXPECT_EQ(set.size(), 2U);
  set[0] = {{1.05, 2.05, 0.0}, 0.5};
  set[1] = {{1.05, 1.55, 0.0}, 0.5};
  f.recompute_estimate();
  EXPECT_TRUE(f.update(test::odom_at({0.0, 0.0, 0.0}), three_beams(), true));
  const auto after = f.particles();
  return after[0].weight / after[1].weight;
}

// Endpoint distances to the obstacle centre (2.05, 2.05), by hand:
//   A: beam 0 -> (1.05, 1.05): sqrt 2;  beam 1 -> (2.05, 2.05): 0.
//   B: beam 0 -> (1.05, 0.55): sqrt(1 + 2.25);  beam 1 -> (2.05, 1.55): 0.5.
//   beam 2 (30 m = range_max) is skipped by both likelihood-field models.
double pz(double d) { return 0.5 * std::exp(-d * d / 0.08) + 0.5 / 30.0; }

TEST(Nav2Filter, LikelihoodFieldWeightIsOnePlusSumOfCubes) {
  const double pa = 1.0 + std::pow(pz(0.0), 3) + std::pow(pz(std::sqrt(2.0)), 3);
  const double pb = 1.0 + std::pow(pz(0.5), 3) + std::pow(pz(std::sqrt(3.25)), 3);
  EXPECT_NEAR(weight_ratio(two_particles(LaserModel::kLikelihoodField, Semantics::kNav2)), pa / pb, 1e-5 * pa / pb);
}

TEST(Nav2Filter, LikelihoodFieldProbWeightIsTheProduct) {
  const double pa = pz(0.0) * pz(std::sqrt(2.0));
  const double pb = pz(0.5) * pz(std::sqrt(3.25));
  EXPECT_NEAR(weight_ratio(two_particles(LaserModel::kLikelihoodFieldProb, Semantics::kNav2)), pa / pb,
              1e-4 * pa / pb);
}

TEST(Nav2Filter, BeamSkippingDropsBeamsFewParticlesExplain) {
  // beam_skip_distance 0.3: only A's beam 1 (d = 0) is within it; one particle
  // of two is 0.5 of the set, above the threshold 0.3, so beam 1 is integrated
  // and beam 0 (explained by nobody) is skipped; 1 of 2 skipped < 0.9 * 2.
  AmclParams p = two_particles(LaserModel::kLikelihoodFieldProb, Semantics::kNav2);
  p.do_beamskip = true;
  p.beam_skip_distance = 0.3;
  p.beam_skip_threshold = 0.3;
  p.beam_skip_error_threshold = 0.9;
  EXPECT_NEAR(weight_ratio(p), pz(0.0) / pz(0.5), 1e-4 * pz(0.0) / pz(0.5));
  // With the error threshold at 0.5 the one skipped beam of two triggers the fallback: every beam.
  p.beam_skip_error_threshold = 0.5;
  const double all = pz(0.0) * pz(std::sqrt(2.0)) / (pz(0.5) * pz(std::sqrt(3.25)));
  EXPECT_NEAR(weight_ratio(p), all, 1e-4 * all);
}

TEST(Nav2Filter, AgrilocSemanticsIsADifferentModel) {
  const double nav2 = weight_ratio(two_particles(LaserModel::kLikelihoodField, Semantics::kNav2));
  const double agriloc = weight_ratio(two_particles(LaserModel::kLikelihoodField, Semantics::kAgriloc));
  EXPECT_GT(std::abs(std::log(agriloc) - std::log(nav2)), 1.0);
}

TEST(Nav2Filter, TriggerAndBeamCountFollowNav2) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams l = test::test_laser(361);
  for (const Semantics sem : {Semantics::kNav2, Semantics::kAgriloc}) {
    AmclParams p;
    p.semantics = sem;
    p.min_particles = 100;
    p.max_particles = 200;
    p.max_beams = 60;
    p.update_min_d = 0.2;
    p.update_min_a = 0.5;
    Amcl f(g, p, l);
    f.init_gaussian({5.0, 5.0, 0.0}, test::diag_cov(0.05, 0.05, 0.02));
    ASSERT_TRUE(f.update(test::odom_at({0.0, 0.0, 0.0}), test::simulate_scan(g, {5.0, 5.0, 0.0}, l)));
    // nav2 steps over all 361 beams (step 6: 61 beams); agriloc takes 60 valid ones.
    EXPECT_EQ(f.estimate().beams_used, sem == Semantics::kNav2 ? 61 : 60);
    // 0.15 m along both odom axes: agriloc's norm (0.212) triggers, nav2's per-axis check does not.
    EXPECT_EQ(f.update_due(test::odom_at({0.15, 0.15, 0.0})), sem == Semantics::kAgriloc);
    EXPECT_TRUE(f.update_due(test::odom_at({0.21, 0.0, 0.0})));
  }
}

}  // namespace
}  // namespace agriloc::amcl
