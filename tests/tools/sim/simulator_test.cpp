// Simulator runs: determinism, trajectory, odometry error statistics, laser
// noise, every scenario option, and the written files read back.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>
#include <unistd.h>
#include <string>

#include "agriloc/can/candump_log.hpp"
#include "agriloc/can/lynx_decoder.hpp"
#include "agriloc/can/wheel_odometry.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::sim {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("agriloc_sim_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

SimOptions short_options(double minutes = 0.5) {
  SimOptions o;
  o.minutes = minutes;
  return o;
}

/// The default 4-minute run, simulated once for the trajectory tests.
const SimRun& default_run() {
  static const SimRun run = simulate(SimOptions{});
  return run;
}

TEST(SimRun, SameSeedSameBytesDifferentSeedDifferentBytes) {
  SimOptions o = short_options(0.25);
  o.scenario.dynamic_objects = 2;
  o.scenario.slip_bursts = 1;
  o.scenario.kidnap_time_s = 8.0;
  o.scenario.clutter_fraction = 0.1;
  o.scenario.map_change_fraction = 0.05;
  o.scenario.drop_scan_fraction = 0.05;
  const fs::path a = temp_dir("a");
  const fs::path b = temp_dir("b");
  const fs::path c = temp_dir("c");
  write_run(simulate(o), a.string());
  write_run(simulate(o), b.string());
  o.seed = 2;
  write_run(simulate(o), c.string());
  for (const char* f : {"run.clf", "gt.tum", "can.log", "map.yaml", "map.pgm"}) {
    const std::string fa = slurp(a / f);
    ASSERT_FALSE(fa.empty()) << f;
    EXPECT_EQ(fa, slurp(b / f)) << f;
  }
  for (const char* f : {"run.clf", "gt.tum", "can.log", "map.pgm"}) EXPECT_NE(slurp(a / f), slurp(c / f)) << f;
  fs::remove_all(a);
  fs::remove_all(b);
  fs::remove_all(c);
}

TEST(SimRun, RatesAndStamps) {
  const SimRun run = simulate(short_options(0.5));
  // 30 s: odometry at 50 Hz including t0, scans at 40 Hz from t0 + 5 ms.
  EXPECT_EQ(run.odometry.size(), 1501U);
  EXPECT_EQ(run.scans.size(), 1200U);
  const StampNs t0 = seconds_to_ns(1700000000.0);
  EXPECT_EQ(run.odometry.front().stamp_ns, t0);
  EXPECT_EQ(run.odometry[1].stamp_ns - t0, 20'000'000);
  EXPECT_EQ(run.scans.front().stamp_ns - t0, 5'000'000);
  EXPECT_EQ(run.scans[1].stamp_ns - run.scans[0].stamp_ns, 25'000'000);
  EXPECT_EQ(run.ranges_m.size(), run.scans.size() * 1081U);
}

TEST(SimTrajectory, StaysInsideAndNeverTouchesATrunk) {
  const SimRun& run = default_run();
  const World& w = run.world;
  constexpr double kHuskyHalfWidthM = 0.35;
  double min_clearance = 1e9;
  double v_sum = 0.0;
  for (std::size_t i = 0; i < run.truth.size(); i += 4) {
    const Pose2& p = run.truth[i].map_T_base;
    ASSERT_GT(p.x, 1.0);
    ASSERT_LT(p.x, w.width_m - 1.0);
    ASSERT_GT(p.y, 1.0);
    ASSERT_LT(p.y, w.height_m - 1.0);
    for (const Trunk& t : w.trunks) {
      min_clearance = std::min(min_clearance, std::hypot(p.x - t.centre.x, p.y - t.centre.y) - t.radius_m);
    }
    v_sum += run.truth[i].v_mps;
  }
  EXPECT_GT(min_clearance, kHuskyHalfWidthM + 0.5);
  const double v_mean = v_sum / static_cast<double>((run.truth.size() + 3) / 4);
  EXPECT_GT(v_mean, 0.85);  // about 1 m/s, slower in turns
  EXPECT_LT(v_mean, 1.0);
  EXPECT_GE(run.route.loops, 1);
  // The truth drives a full loop: some 25 s window turns through almost 2 pi.
  std::vector<double> yaw_sum(run.truth.size() + 1, 0.0);
  for (std::size_t i = 0; i < run.truth.size(); ++i) yaw_sum[i + 1] = yaw_sum[i] + run.truth[i].w_radps * 0.005;
  double max_turn = 0.0;
  for (std::size_t i = 0; i + 5000 < yaw_sum.size(); i += 20) {
    max_turn = std::max(max_turn, std::abs(yaw_sum[i + 5000] - yaw_sum[i]));
  }
  EXPECT_GT(max_turn, 0.9 * 2.0 * std::numbers::pi);
  // Smooth: acceleration and yaw acceleration bounded by the controller limits.
  for (std::size_t i = 1; i < run.truth.size(); ++i) {
    ASSERT_LE(std::abs(run.truth[i].v_mps - run.truth[i - 1].v_mps), 1.0 * 0.005 + 1e-12);
    ASSERT_LE(std::abs(run.truth[i].w_radps - run.truth[i - 1].w_radps), 2.0 * 0.005 + 1e-12);
  }
  // Through several lanes: the y range spans more than one row pitch.
  double ymin = 1e9;
  double ymax = -1e9;
  for (const TrueState& s : run.truth) {
    ymin = std::min(ymin, s.map_T_base.y);
    ymax = std::max(ymax, s.map_T_base.y);
  }
  EXPECT_GT(ymax - ymin, 1.5 * w.row_pitch_m);
}

TEST(SimOdometry, ErrorStatisticsMatchTheModel) {
  const SimRun& run = default_run();
  const TrueWheelGeometry& g = run.wheel_geometry;
  EXPECT_GE(std::abs(g.scale_error), 0.3 * 0.015);
  EXPECT_LE(std::abs(g.scale_error), 0.015);
  EXPECT_GE(std::abs(g.track_error), 0.3 * 0.08);
  // Distance: the odometry reads d_true * r_nominal / r_true.
  double d_true = 0.0;
  double d_odo = 0.0;
  double yaw_true = 0.0;
  double yaw_odo = 0.0;
  for (std::size_t k = 1; k < run.odometry.size(); ++k) {
    const TrueState& sa = run.truth[(k - 1) * 4];
    const Pose2& a = sa.map_T_base;
    const Pose2& b = run.truth[k * 4].map_T_base;
    d_true += std::hypot(b.x - a.x, b.y - a.y);
    const Pose2 rel = run.odometry[k - 1].odom_T_base.between(run.odometry[k].odom_T_base);
    d_odo += std::hypot(rel.x, rel.y);
    if (std::abs(sa.w_radps) > 0.15) {  // turning: signed, so wheel noise averages out
      const double sign = sa.w_radps > 0.0 ? 1.0 : -1.0;
      yaw_true += sign * angle_diff(b.yaw, a.yaw);
      yaw_odo += sign * rel.yaw;
    }
  }
  ASSERT_GT(yaw_true, 6.0);  // at least one loop and a U-turn
  EXPECT_NEAR(d_odo / d_true, 1.0 / (1.0 + g.scale_error), 0.004);
  // Yaw: the odometry turns (1 + track_error) times the truth (skid-steer),
  // scaled by the radius error; mild slip adds a little.
  EXPECT_NEAR(yaw_odo / yaw_true, (1.0 + g.track_error) / (1.0 + g.scale_error), 0.01);
  // End-point drift: realistic dead reckoning, metres over 230 m, not zero.
  const Pose2 odo_map = run.truth.front().map_T_base * run.odometry.back().odom_T_base;
  const Pose2& truth_end = run.truth.back().map_T_base;
  const double drift = std::hypot(odo_map.x - truth_end.x, odo_map.y - truth_end.y);
  EXPECT_GT(drift, 0.5);
  EXPECT_LT(drift, 0.25 * d_true);
}

TEST(SimLaser, RangeNoiseIsCentimetreLevel) {
  const SimRun run = simulate(short_options(0.25));
  const TrunkIndex index(run.world.trunks, 3.0);
  std::vector<float> ideal(1081);
  double sum = 0.0;
  double sum2 = 0.0;
  std::int64_t n = 0;
  for (std::size_t j = 0; j < run.scans.size(); j += 10) {
    cast_scan(run.world, index, run.options.laser, run.scans[j].map_T_base, 0.0, ideal.data(), nullptr);
    for (std::size_t i = 0; i < 1081; ++i) {
      const double m = run.ranges_m[j * 1081 + i];
      if (!std::isfinite(ideal[i]) || !std::isfinite(m) || std::abs(m - ideal[i]) > 0.2) continue;
      sum += m - ideal[i];
      sum2 += (m - ideal[i]) * (m - ideal[i]);
      ++n;
    }
  }
  ASSERT_GT(n, 10000);
  const double mean = sum / static_cast<double>(n);
  const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
  EXPECT_LT(std::abs(mean), 0.002);
  EXPECT_GT(sd, 0.009);
  EXPECT_LT(sd, 0.02);
}

TEST(SimLaser, MotionSkewCastsEachBeamFromItsOwnTime) {
  SimOptions o;
  const World w = build_world(o);
  const TrunkIndex index(w.trunks, 3.0);
  const Pose2 start{60.0, w.lane_y_m[5], 0.2};
  SweepMotion m;
  m.v_mps = 1.0;
  m.w_radps = 0.5;
  m.beam_dt_s = 1.0 / (40.0 * 1440.0);
  std::vector<float> skewed(1081);
  std::vector<float> still(1081);
  std::vector<float> at_beam(1081);
  cast_scan(w, index, o.laser, start, 0.0, skewed.data(), nullptr, &m);
  cast_scan(w, index, o.laser, start, 0.0, still.data(), nullptr);
  EXPECT_EQ(skewed[0], still[0]);  // the first beam is at the stamp
  // Beam i equals a still scan from the pose reached after i * dt.
  int differ = 0;
  for (const int i : {300, 700, 1080}) {
    const double dt = i * m.beam_dt_s;
    cast_scan(w, index, o.laser, start * se2_exp(m.v_mps * dt, 0.0, m.w_radps * dt), 0.0, at_beam.data(), nullptr);
    EXPECT_EQ(skewed[static_cast<std::size_t>(i)], at_beam[static_cast<std::size_t>(i)]) << i;
  }
  for (std::size_t i = 0; i < 1081; ++i) differ += skewed[i] != still[i] ? 1 : 0;
  EXPECT_GT(differ, 200);
}

/// Fraction of beams that return clearly short of the ideal range.
double short_fraction(const SimRun& run) {
  const TrunkIndex index(run.world.trunks, 3.0);
  std::vector<float> ideal(1081);
  std::int64_t shorter = 0;
  std::int64_t total = 0;
  for (std::size_t j = 0; j < run.scans.size(); j += 5) {
    const double t_s = ns_to_seconds(run.scans[j].stamp_ns - run.truth.front().stamp_ns);
    cast_scan(run.world, index, run.options.laser, run.scans[j].map_T_base, t_s, ideal.data(), nullptr);
    for (std::size_t i = 0; i < 1081; ++i) {
      const double m = run.ranges_m[j * 1081 + i];
      ++total;
      if (std::isfinite(m) && m < ideal[i] - 0.1) ++shorter;  // ideal +inf counts as longer
    }
  }
  return static_cast<double>(shorter) / static_cast<double>(total);
}

TEST(SimScenario, ClutterFractionIsWhatWasAskedFor) {
  for (const double f : {0.0, 0.02, 0.15}) {
    SimOptions o = short_options(0.25);
    o.scenario.clutter_fraction = f;
    const SimRun run = simulate(o);
    const double counted = static_cast<double>(run.beam_stats.clutter) / static_cast<double>(run.beam_stats.beams);
    EXPECT_NEAR(counted, f, 0.1 * f + 0.002) << f;
    EXPECT_NEAR(short_fraction(run), f, 0.1 * f + 0.003) << f;
  }
}

TEST(SimScenario, ClutterDoesNotChangeWorldOrTrajectory) {
  SimOptions o = short_options(0.1);
  const SimRun a = simulate(o);
  o.scenario.clutter_fraction = 0.2;
  const SimRun b = simulate(o);
  ASSERT_EQ(a.truth.size(), b.truth.size());
  EXPECT_EQ(a.truth.back().map_T_base.x, b.truth.back().map_T_base.x);
  EXPECT_EQ(a.odometry.back().odom_T_base.x, b.odometry.back().odom_T_base.x);
  EXPECT_EQ(a.map.data(), b.map.data());
}

TEST(SimScenario, DynamicObjectsAreSeenButNotMapped) {
  SimOptions o = short_options(0.5);
  const SimRun base = simulate(o);
  o.scenario.dynamic_objects = 8;
  const SimRun run = simulate(o);
  EXPECT_EQ(base.beam_stats.dynamic, 0);
  EXPECT_EQ(run.world.movers.size(), 8U);
  EXPECT_GT(run.beam_stats.dynamic, 1000);
  EXPECT_EQ(base.map.data(), run.map.data());
  // Movers move: the same mover is somewhere else 10 s later.
  const Pose2 p0 = run.world.movers[0].pose_at(0.0);
  const Pose2 p1 = run.world.movers[0].pose_at(10.0);
  EXPECT_GT(std::hypot(p1.x - p0.x, p1.y - p0.y), 5.0);
}

TEST(SimScenario, MapChangeMakesTheWorldDifferFromTheMap) {
  SimOptions o = short_options(0.1);
  const SimRun base = simulate(o);
  o.scenario.map_change_fraction = 0.1;
  const SimRun run = simulate(o);
  EXPECT_EQ(base.map.data(), run.map.data());  // the map is the old survey
  EXPECT_LT(run.world.trunks.size(), base.world.trunks.size());
  EXPECT_GT(run.world.felled, 5);
}

TEST(SimScenario, PerfectGridHasNoIrregularity) {
  SimOptions o = short_options(0.1);
  o.scenario.perfect_grid = true;
  const SimRun run = simulate(o);
  EXPECT_EQ(run.world.trunks.size(), 144U);
  for (const Trunk& t : run.world.trunks) {
    const double row = (t.centre.y - run.world.row_y_m[0]) / run.world.row_pitch_m;
    EXPECT_NEAR(row, std::round(row), 1e-9);
  }
}

TEST(SimScenario, KidnapJumpsTheTruthNotTheOdometry) {
  SimOptions o = short_options(0.5);
  o.scenario.kidnap_time_s = 12.0;
  const SimRun run = simulate(o);
  ASSERT_TRUE(run.kidnapped);
  EXPECT_NEAR(run.kidnap_time_s, 12.0, 0.005);
  double max_true_jump = 0.0;
  double max_odo_step = 0.0;
  for (std::size_t j = 1; j < run.scans.size(); ++j) {
    const Pose2& a = run.scans[j - 1].map_T_base;
    const Pose2& b = run.scans[j].map_T_base;
    max_true_jump = std::max(max_true_jump, std::hypot(b.x - a.x, b.y - a.y));
    const Pose2& c = run.scans[j - 1].odom_T_base;
    const Pose2& d = run.scans[j].odom_T_base;
    max_odo_step = std::max(max_odo_step, std::hypot(d.x - c.x, d.y - c.y));
  }
  EXPECT_GT(max_true_jump, 10.0);
  EXPECT_LT(max_odo_step, 0.05);  // 25 ms at <= 1.1 m/s
  EXPECT_GT(std::hypot(run.kidnap_to.x - run.kidnap_from.x, run.kidnap_to.y - run.kidnap_from.y), 10.0);
}

TEST(SimScenario, SlipBurstsSpinTheWheels) {
  SimOptions o = short_options(1.0);
  o.odometry.slip_rate_per_min = 0.0;  // only the bursts
  o.odometry.wheel_noise_radps = 0.0;
  o.scenario.slip_bursts = 3;
  const SimRun run = simulate(o);
  ASSERT_EQ(run.slips.size(), 3U);
  const TrueWheelGeometry& g = run.wheel_geometry;
  const double track = 0.562 * 1.75 * (1.0 + g.track_error);
  const double r_left = 0.1625 * (1.0 + g.scale_error) * (1.0 - g.side_asymmetry / 2.0);
  int checked = 0;
  for (const SlipEvent& e : run.slips) {
    EXPECT_TRUE(e.burst);
    EXPECT_GE(e.ratio, 0.15);
    const auto k = static_cast<std::size_t>(std::llround((e.start_s + e.duration_s / 2.0) * 50.0));
    const TrueState& s = run.truth[k * 4];
    const double ground = (s.v_mps - s.w_radps * track / 2.0) / r_left;
    if (std::abs(ground) < 1.0) continue;
    const double expected = e.side <= 0 ? 1.0 + e.ratio : 1.0;
    EXPECT_NEAR(run.wheels[k].wheel_radps[0] / ground, expected, 1e-5);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST(SimScenario, DroppedScansComeInBursts) {
  SimOptions o = short_options(1.0);
  o.scenario.drop_scan_fraction = 0.2;
  const SimRun run = simulate(o);
  const double total = static_cast<double>(run.scans.size() + static_cast<std::size_t>(run.dropped_scans));
  EXPECT_NEAR(static_cast<double>(run.dropped_scans) / total, 0.2, 0.05);
  int gaps = 0;
  for (std::size_t j = 1; j < run.scans.size(); ++j) gaps += run.scans[j].sequence != run.scans[j - 1].sequence + 1;
  ASSERT_GT(gaps, 0);
  EXPECT_GT(static_cast<double>(run.dropped_scans) / gaps, 2.5);  // mean burst length ~4
}

TEST(SimOptionsTest, RejectsOutOfRangeWithTheFieldName) {
  SimOptions o;
  o.scenario.clutter_fraction = 0.3;
  try {
    o.validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("clutter"), std::string::npos) << e.what();
  }
  o = SimOptions{};
  o.scenario.kidnap_time_s = 1e6;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = SimOptions{};
  o.laser.scan_rate_hz = 33.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(SimFiles, ReadBackCleanlyAndAgree) {
  SimOptions o = short_options(0.25);
  o.scenario.kidnap_time_s = 5.0;
  const SimRun run = simulate(o);
  const fs::path d = temp_dir("files");
  write_run(run, d.string());

  // CARMEN log: counts, no malformed lines, the kidnap PARAM, truth = gt.tum.
  io::CarmenReader reader((d / "run.clf").string(), io::LogParams{});
  io::CarmenRecord rec;
  std::size_t odom = 0;
  std::size_t lasers = 0;
  std::size_t truepos = 0;
  bool kidnap_param = false;
  while (reader.next(rec)) {
    if (rec.kind == io::CarmenKind::kOdom) ++odom;
    if (rec.kind == io::CarmenKind::kRobotLaser1) {
      EXPECT_EQ(rec.scan.count, 1081);
      EXPECT_EQ(rec.stamp_ns, run.scans[lasers].stamp_ns);
      ++lasers;
    }
    if (rec.kind == io::CarmenKind::kTruePos) ++truepos;
    if (rec.kind == io::CarmenKind::kParam && rec.param_name == "agriloc_sim_kidnap_time_s") {
      kidnap_param = rec.param_value == "5";
    }
  }
  EXPECT_EQ(reader.stats().malformed, 0);
  EXPECT_EQ(odom, run.odometry.size());
  EXPECT_EQ(lasers, run.scans.size());
  EXPECT_EQ(truepos, run.scans.size());
  EXPECT_TRUE(kidnap_param);

  const auto gt = io::read_tum((d / "gt.tum").string());
  ASSERT_EQ(gt.size(), run.scans.size());
  EXPECT_EQ(gt.back().stamp_ns, run.scans.back().stamp_ns);
  EXPECT_NEAR(gt.back().x, run.scans.back().map_T_base.x, 1e-8);

  const OccupancyGrid map = io::load_map((d / "map.yaml").string(), 100'000'000);
  EXPECT_EQ(map.width(), 2535);
  EXPECT_EQ(map.data(), run.map.data());

  // can.log decoded by the Lynx decoder + wheel odometry gives the ODOM poses.
  std::ifstream can_in(d / "can.log");
  std::string line;
  can::LynxDecoder dec(o.can);
  can::WheelOdometry wo(o.can);
  OdometrySample out;
  std::size_t compared = 0;
  double max_ds_err = 0.0;
  double max_dyaw_err = 0.0;
  double sum_ds = 0.0;
  Pose2 prev{};
  bool have_prev = false;
  const StampNs t0 = run.odometry.front().stamp_ns;
  while (std::getline(can_in, line)) {
    const can::LogLine l = can::parse_candump_line(line);
    ASSERT_EQ(l.kind, can::LogLineKind::kFrame) << line;
    const can::LynxMessage m = dec.feed(l.frame);
    if (!m.is_velocity() || !wo.add_velocity(m.wheel, m.stamp_ns, m.velocity_radps, out)) continue;
    // Each decoded cycle k (stamped by its last frame, within 1 ms of the
    // cycle) must move exactly as the ODOM sample k did.
    const auto k = static_cast<std::size_t>((out.stamp_ns - t0) / 20'000'000);
    if (have_prev && k >= 1 && k < run.odometry.size()) {
      const Pose2 theirs = prev.between(out.odom_T_base);
      const Pose2 mine = run.odometry[k - 1].odom_T_base.between(run.odometry[k].odom_T_base);
      max_ds_err = std::max(max_ds_err, std::hypot(theirs.x - mine.x, theirs.y - mine.y));
      sum_ds += std::hypot(mine.x, mine.y);
      max_dyaw_err = std::max(max_dyaw_err, std::abs(theirs.yaw - mine.yaw));
      ++compared;
    }
    prev = out.odom_T_base;
    have_prev = true;
  }
  EXPECT_GT(compared + 10, run.odometry.size());
  // The decoder extrapolates each wheel to the cycle's last frame (<= 0.4 ms
  // later), so single cycles differ by at most v * 0.4 ms (worst at the kidnap
  // stop); the totals telescope.
  EXPECT_LT(max_ds_err, 5e-4);
  EXPECT_LT(max_dyaw_err, 5e-4);
  EXPECT_NEAR(wo.distance_m(), sum_ds, 1e-4 * sum_ds);
  fs::remove_all(d);
}

}  // namespace
}  // namespace agriloc::sim
