// The realistic world: determinism per seed, 3D geometry (ground strikes,
// frond bases, lean), map styles as specified, the SLAM map, odometry timing
// and faults, the two-rows kidnap, the IMU records and gt_6dof.tum.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <string>
#include <unistd.h>

#include "agriloc/io/carmen.hpp"
#include "agriloc/sim/field.hpp"
#include "agriloc/sim/map_styles.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::sim {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("agriloc_realistic_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

/// A small realistic plantation (5 rows, 4 lanes) so that the SLAM drive is short.
SimOptions small_realistic(std::uint64_t seed, double minutes = 0.15, MapStyle style = MapStyle::kDisk) {
  SimOptions o = preset_options(WorldPreset::kRealistic, seed);
  o.map_style = style;
  o.minutes = minutes;
  o.plantation.width_m = 60.0;
  o.plantation.height_m = 40.0;
  o.field.slam_scan_rate_hz = 2.0;  // a lighter mapping drive
  return o;
}

/// A terrain grid holding the plane h = a x + b y + c exactly (bilinear is exact on planes).
Terrain plane_terrain(double a, double b, double c) {
  Terrain t;
  t.x0_m = -50.0;
  t.y0_m = -50.0;
  t.cell_m = 0.5;
  t.nx = 201;
  t.ny = 201;
  t.h.resize(static_cast<std::size_t>(t.nx * t.ny));
  t.h_min_m = 1e9;
  t.h_max_m = -1e9;
  for (int r = 0; r < t.ny; ++r) {
    for (int col = 0; col < t.nx; ++col) {
      const double z = a * (t.x0_m + col * t.cell_m) + b * (t.y0_m + r * t.cell_m) + c;
      t.h[static_cast<std::size_t>(r * t.nx + col)] = static_cast<float>(z);
      t.h_min_m = std::min(t.h_min_m, z);
      t.h_max_m = std::max(t.h_max_m, z);
    }
  }
  t.slope_max = std::abs(a) + std::abs(b);
  return t;
}

TEST(RealisticWorld, SameSeedSameBytesDifferentSeedDifferentBytes) {
  const fs::path a = temp_dir("a");
  const fs::path b = temp_dir("b");
  const fs::path c = temp_dir("c");
  SimOptions o = small_realistic(5, 0.15, MapStyle::kSlam);
  o.scenario.kidnap_time_s = 4.0;
  o.scenario.kidnap_two_rows = true;
  write_run(simulate(o), a.string());
  write_run(simulate(o), b.string());
  SimOptions o2 = o;
  o2.seed = 6;
  write_run(simulate(o2), c.string());
  for (const char* f : {"map.pgm", "map.yaml", "run.clf", "gt.tum", "gt_6dof.tum", "can.log"}) {
    const std::string x = slurp(a / f);
    ASSERT_FALSE(x.empty()) << f;
    EXPECT_EQ(x, slurp(b / f)) << f;
  }
  EXPECT_NE(slurp(a / "run.clf"), slurp(c / "run.clf"));
  EXPECT_NE(slurp(a / "map.pgm"), slurp(c / "map.pgm"));
  fs::remove_all(a);
  fs::remove_all(b);
  fs::remove_all(c);
}

TEST(RealisticWorld, EverySurveyStyleIsDeterministicPerSeed) {
  SimOptions o = small_realistic(9);
  const World w1 = build_world(o);
  const World w2 = build_world(o);
  for (MapStyle s : {MapStyle::kDisk, MapStyle::kThinRing, MapStyle::kThickRing, MapStyle::kOuterBand}) {
    EXPECT_EQ(make_map(o, w1, s, nullptr).data(), make_map(o, w2, s, nullptr).data()) << to_string(s);
  }
}

TEST(RealisticWorld, DefaultPresetIsTheIdealWorld) {
  const SimOptions d{};
  const SimOptions p = preset_options(WorldPreset::kIdeal, 1);
  EXPECT_EQ(p.world, WorldPreset::kIdeal);
  EXPECT_EQ(p.map_style, MapStyle::kDisk);
  EXPECT_EQ(p.laser.base_T_laser, d.laser.base_T_laser);
  EXPECT_FALSE(p.laser_noise.motion_skew);
  EXPECT_EQ(p.timing.latency_s, 0.0);
  EXPECT_FALSE(build_world(p).realistic);
}

TEST(GroundStrike, ArcLiesWherePlaneGeometrySays) {
  // The robot stands level; the ground ahead is the plane h = a x + b y + c.
  // A beam hits it at t = (a ox + b oy + c - oz) / (dz - a dx - b dy).
  Field f;
  const double a = 0.04, b = -0.015, c = -0.02;
  f.terrain = plane_terrain(a, b, c);
  const FieldIndex idx(f, 3.0);
  const Vec3 o{0.35, 0.0, 0.45};
  int hits = 0;
  for (int i = 0; i < 1081; ++i) {
    const double ang = -135.0 * kDeg + i * 0.25 * kDeg;
    const Vec3 d{std::cos(ang), std::sin(ang), 0.0};
    HitKind k = HitKind::kNone;
    const double r = idx.cast(o, d, 30.0, 0, &k);
    const double den = d.z - a * d.x - b * d.y;
    const double t = (a * o.x + b * o.y + c - o.z) / den;
    if (den < 0.0 && t <= 30.0) {
      ASSERT_EQ(k, HitKind::kGround) << i;
      EXPECT_NEAR(r, t, 1e-3) << "beam " << i;
      ++hits;
    } else {
      EXPECT_FALSE(std::isfinite(r)) << "beam " << i << " range " << r;
    }
  }
  EXPECT_GT(hits, 200);  // a long arc, not a few beams
}

TEST(GroundStrike, PitchedLaserHitsFlatGroundAtHeightOverSine) {
  // UTM-30LX 0.45 m above flat ground, pitched 1.5 deg nose down: straight
  // ahead it meets the ground at 0.45 / sin(1.5 deg) = 17.2 m, at 5.1 deg 5.1 m.
  Field f;  // flat (empty terrain grid)
  const FieldIndex idx(f, 3.0);
  for (double pitch_deg : {1.03, 1.5, 5.1}) {
    const Pose3 base = pose3_from_rpy(0.0, pitch_deg * kDeg, 0.3, {2.0, 1.0, 0.0});
    const Vec3 o = base.apply({0.0, 0.0, 0.45});
    const Vec3 d = base.rotate({1.0, 0.0, 0.0});
    const double r = idx.cast(o, d, 30.0, 0, nullptr);
    EXPECT_NEAR(r, o.z / std::sin(pitch_deg * kDeg), 1e-6) << pitch_deg;
    EXPECT_NEAR(r * std::cos(pitch_deg * kDeg), o.z / std::tan(pitch_deg * kDeg), 1e-6);
    EXPECT_NEAR(o.z, 0.45 * std::cos(pitch_deg * kDeg), 1e-12);  // the mount tilts with the base
  }
}

TEST(GroundStrike, ScanPlaneParallelToAUniformSlopeNeverStrikes) {
  // On a uniform slope the base's attitude follows the plane, so the scan
  // plane is parallel to the ground and no beam reaches it.
  Field f;
  f.terrain = plane_terrain(0.07, 0.03, 0.0);
  const FieldIndex idx(f, 3.0);
  for (double yaw : {0.0, 1.0, 2.5, -2.0}) {
    const Pose2 p{1.0, -2.0, yaw};
    const Attitude att = attitude_on(f.terrain, p, 0.512, 0.555);
    const Pose3 base = pose3_from_rpy(att.roll_rad, att.pitch_rad, yaw, {p.x, p.y, att.z_m});
    // The base z axis is the plane normal.
    const Vec3 n = base.rotate({0.0, 0.0, 1.0});
    const double norm = std::sqrt(0.07 * 0.07 + 0.03 * 0.03 + 1.0);
    EXPECT_NEAR(n.x, -0.07 / norm, 1e-6);  // heights are stored as float
    EXPECT_NEAR(n.y, -0.03 / norm, 1e-6);
    const Vec3 o = base.apply({0.35, 0.0, 0.45});
    for (int i = 0; i < 1081; i += 10) {
      const double ang = -135.0 * kDeg + i * 0.25 * kDeg;
      EXPECT_FALSE(std::isfinite(idx.cast(o, base.rotate({std::cos(ang), std::sin(ang), 0.0}), 30.0, 0, nullptr)));
    }
  }
}

Palm test_palm() {
  Palm p;
  p.base = {10.0, 20.0};
  p.ground_z_m = 0.3;
  p.core_radius_m = 0.4;
  p.trunk_height_m = 5.0;
  FrondBase fb;
  fb.azimuth_rad = 2.0 * kPi * 10.0 / PalmShape::kAngles;  // a table node (30 deg)
  fb.height_m = 2.0;
  fb.protrusion_m = 0.3;
  fb.half_width_rad = 0.3;
  fb.half_height_m = 0.15;
  p.fronds.push_back(fb);
  return p;
}

TEST(Palm, FrondBaseLengthensTheRadiusAtItsHeightsOnly) {
  const Palm p = test_palm();
  const double az = p.fronds[0].azimuth_rad;
  const double core = p.radius_at(az + kPi, 2.0);  // the other side: core only
  EXPECT_NEAR(p.radius_at(az, 2.0), core + 0.3, 1e-12);
  EXPECT_NEAR(p.radius_at(az, 2.075), p.radius_at(az + kPi, 2.075) + 0.15, 1e-12);  // half the half-height
  for (double z : {1.5, 1.84, 2.16, 3.0}) EXPECT_NEAR(p.radius_at(az, z), p.radius_at(az + kPi, z), 1e-12) << z;
  EXPECT_NEAR(p.radius_at(az + 0.31, 2.0), core, 1e-12);  // outside its azimuth extent
  EXPECT_EQ(p.radius_at(az, 5.5), 0.0);                    // above the trunk
}

TEST(Palm, CastSeesTheFrondBaseAtItsHeightAndTheCoreElsewhere) {
  Field f;
  f.palms.push_back(test_palm());
  f.shapes.push_back(PalmShape::tabulate(f.palms[0]));
  const FieldIndex idx(f, 3.0);
  const Palm& p = f.palms[0];
  const double az = p.fronds[0].azimuth_rad;
  const double dist = 5.0;
  for (double z : {1.5, 2.0, 3.0}) {  // table nodes
    const Vec3 o{p.base.x + dist * std::cos(az), p.base.y + dist * std::sin(az), p.ground_z_m + z};
    const Vec3 d{-std::cos(az), -std::sin(az), 0.0};
    EXPECT_NEAR(idx.cast_palm(0, o, d), dist - p.radius_at(az, z), 1e-4) << z;
  }
}

TEST(Palm, LeaningTrunkIsCutWhereTheAxisIsAtTheBeamHeight) {
  Field f;
  Palm p = test_palm();
  p.fronds.clear();
  p.lean_x = std::tan(5.0 * kDeg);
  f.palms.push_back(p);
  f.shapes.push_back(PalmShape::tabulate(p));
  const FieldIndex idx(f, 3.0);
  for (double z : {0.5, 1.0, 3.0}) {
    // Beam along -x towards the axis line from x = 20 at height z.
    const Vec3 o{p.base.x + 10.0, p.base.y, p.ground_z_m + z};
    const double expected = 10.0 - p.lean_x * z - p.radius_at(0.0, z);
    EXPECT_NEAR(idx.cast_palm(0, o, {-1.0, 0.0, 0.0}), expected, 1e-4) << z;
  }
}

TEST(Terrain, SlopeStatisticsAsConfigured) {
  FieldOptions fo;
  const Terrain t = make_terrain(fo, 126.75, 100.7, 3);
  double acc = 0.0, peak = 0.0;
  int n = 0;
  for (double x = 0.0; x < 126.0; x += 0.5) {
    for (double y = 0.0; y < 100.0; y += 0.5) {
      const double gx = (t.height(x + 0.25, y) - t.height(x - 0.25, y)) / 0.5;
      const double gy = (t.height(x, y + 0.25) - t.height(x, y - 0.25)) / 0.5;
      const double s = std::atan(std::hypot(gx, gy)) / kDeg;
      acc += s * s;
      peak = std::max(peak, s);
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(acc / n), 2.5, 0.3);
  EXPECT_GT(peak, 5.0);
  EXPECT_LT(peak, 10.0);
}

int count(const OccupancyGrid& g, std::int8_t v) {
  return static_cast<int>(std::count(g.data().begin(), g.data().end(), v));
}

TEST(MapStyles, EachStyleDrawsTheSurveyCircleAsSpecified) {
  const std::vector<Trunk> trunks{{{5.02, 5.03}, 0.5}};
  const double res = 0.05;
  for (MapStyle s : {MapStyle::kDisk, MapStyle::kThinRing, MapStyle::kThickRing, MapStyle::kOuterBand}) {
    const OccupancyGrid g = draw_survey_map(trunks, 10.0, 10.0, res, s);
    for (int r = 0; r < g.height(); ++r) {
      for (int c = 0; c < g.width(); ++c) {
        const double d = std::hypot((c + 0.5) * res - 5.02, (r + 0.5) * res - 5.03);
        std::int8_t want = OccupancyGrid::kFree;
        switch (s) {
          case MapStyle::kDisk: want = d <= 0.5 ? OccupancyGrid::kOccupied : OccupancyGrid::kFree; break;
          case MapStyle::kThinRing: want = std::abs(d - 0.5) <= res / 2 ? OccupancyGrid::kOccupied : OccupancyGrid::kFree; break;
          case MapStyle::kThickRing:
            want = d > 0.5 ? OccupancyGrid::kFree : (d >= 0.38 ? OccupancyGrid::kOccupied : OccupancyGrid::kUnknown);
            break;
          default:
            want = d > 0.56 ? OccupancyGrid::kFree : (d >= 0.5 ? OccupancyGrid::kOccupied : OccupancyGrid::kUnknown);
            break;
        }
        ASSERT_EQ(g.at(c, r), want) << to_string(s) << " cell " << c << "," << r << " d=" << d;
      }
    }
  }
}

TEST(MapStyles, StylesDifferByTheirBands) {
  const std::vector<Trunk> trunks{{{5.0, 5.0}, 0.6}, {{2.0, 7.5}, 0.45}};
  const OccupancyGrid disk = draw_survey_map(trunks, 10.0, 10.0, 0.05, MapStyle::kDisk);
  const OccupancyGrid thick = draw_survey_map(trunks, 10.0, 10.0, 0.05, MapStyle::kThickRing);
  const OccupancyGrid outer = draw_survey_map(trunks, 10.0, 10.0, 0.05, MapStyle::kOuterBand);
  const OccupancyGrid thin = draw_survey_map(trunks, 10.0, 10.0, 0.05, MapStyle::kThinRing);
  // Thick ring: the disk split into a 12 cm occupied band and an unknown core.
  EXPECT_EQ(count(thick, OccupancyGrid::kOccupied) + count(thick, OccupancyGrid::kUnknown),
            count(disk, OccupancyGrid::kOccupied));
  // Outer band: occupied outside the disk, the disk itself unknown.
  EXPECT_EQ(count(outer, OccupancyGrid::kUnknown), count(disk, OccupancyGrid::kOccupied));
  EXPECT_GT(count(outer, OccupancyGrid::kOccupied), count(thick, OccupancyGrid::kOccupied) / 3);
  // Thin ring: nothing unknown, fewer occupied cells than the thick ring.
  EXPECT_EQ(count(thin, OccupancyGrid::kUnknown), 0);
  EXPECT_LT(count(thin, OccupancyGrid::kOccupied), count(thick, OccupancyGrid::kOccupied));
  for (std::size_t i = 0; i < disk.data().size(); ++i) {
    if (outer.data()[i] == OccupancyGrid::kOccupied) {
      ASSERT_EQ(disk.data()[i], OccupancyGrid::kFree);
    }
    if (thick.data()[i] == OccupancyGrid::kOccupied) {
      ASSERT_EQ(disk.data()[i], OccupancyGrid::kOccupied);
    }
  }
}

TEST(SlamMap, ThresholdsLikeMapServer) {
  EXPECT_EQ(threshold_log_odds(0.0F, false), OccupancyGrid::kUnknown);
  EXPECT_EQ(threshold_log_odds(static_cast<float>(kSlamLogOddsHit), true), OccupancyGrid::kOccupied);  // p = 0.7
  EXPECT_EQ(threshold_log_odds(static_cast<float>(kSlamLogOddsHit + kSlamLogOddsMiss), true),
            OccupancyGrid::kUnknown);                                                                   // p = 0.61
  EXPECT_EQ(threshold_log_odds(static_cast<float>(3 * kSlamLogOddsMiss), true), OccupancyGrid::kUnknown);  // p = 0.23
  EXPECT_EQ(threshold_log_odds(static_cast<float>(4 * kSlamLogOddsMiss), true), OccupancyGrid::kFree);     // p = 0.165
  // The exact thresholds: p = 0.65 occupied, p = 0.196 free.
  EXPECT_EQ(threshold_log_odds(static_cast<float>(std::log(0.6501 / 0.3499)), true), OccupancyGrid::kOccupied);
  EXPECT_EQ(threshold_log_odds(static_cast<float>(std::log(0.6499 / 0.3501)), true), OccupancyGrid::kUnknown);
  EXPECT_EQ(threshold_log_odds(static_cast<float>(std::log(0.1959 / 0.8041)), true), OccupancyGrid::kFree);
  EXPECT_EQ(threshold_log_odds(static_cast<float>(std::log(0.1961 / 0.8039)), true), OccupancyGrid::kUnknown);
}

TEST(SlamMap, IdealWorldWithoutSlamErrorPutsOccupiedCellsOnTrunkSurfaces) {
  SimOptions o;
  o.plantation.width_m = 60.0;
  o.plantation.height_m = 40.0;
  o.field.slam_xy_sd_m = 0.0;
  o.field.slam_yaw_sd_deg = 0.0;
  o.field.slam_scan_rate_hz = 2.0;
  const World w = build_world(o);
  SlamMapStats st;
  const OccupancyGrid g = build_slam_map(o, w, &st);
  EXPECT_GT(st.scans, 100);
  EXPECT_EQ(st.xy_error_rms_m, 0.0);
  int occupied = 0;
  for (int r = 0; r < g.height(); ++r) {
    for (int c = 0; c < g.width(); ++c) {
      if (g.at(c, r) != OccupancyGrid::kOccupied) continue;
      ++occupied;
      double nearest = 1e9;
      for (const Trunk& t : w.mapped_trunks) {
        nearest = std::min(nearest, std::abs(std::hypot((c + 0.5) * 0.05 - t.centre.x, (r + 0.5) * 0.05 - t.centre.y) - t.radius_m));
      }
      ASSERT_LT(nearest, 0.1) << "cell " << c << "," << r;
    }
  }
  EXPECT_GT(occupied, 20 * static_cast<int>(w.mapped_trunks.size()));
  EXPECT_GT(count(g, OccupancyGrid::kFree), g.width() * g.height() / 3);
}

TEST(SlamMap, PoseErrorMovesTheMap) {
  SimOptions o = small_realistic(4);
  const World w = build_world(o);
  SlamMapStats st;
  const OccupancyGrid with_error = build_slam_map(o, w, &st);
  EXPECT_GT(st.xy_error_rms_m, 0.5 * o.field.slam_xy_sd_m * std::sqrt(2.0));
  EXPECT_LT(st.xy_error_rms_m, 2.0 * o.field.slam_xy_sd_m * std::sqrt(2.0));
  o.field.slam_xy_sd_m = 0.0;
  o.field.slam_yaw_sd_deg = 0.0;
  EXPECT_NE(with_error.data(), build_slam_map(o, w, nullptr).data());
}

TEST(RealisticRun, TiltGroundStrikesAndLowObstaclesAreSeen) {
  const SimRun run = simulate(small_realistic(2, 0.3));
  double acc = 0.0;
  for (const ScanRecord& s : run.scans) acc += s.roll_rad * s.roll_rad + s.pitch_rad * s.pitch_rad;
  const double rms_deg = std::sqrt(acc / (2.0 * static_cast<double>(run.scans.size()))) / kDeg;
  EXPECT_GT(rms_deg, 0.8);
  EXPECT_LT(rms_deg, 4.0);
  const double nb = static_cast<double>(run.beam_stats.beams);
  EXPECT_GT(static_cast<double>(run.beam_stats.ground) / nb, 0.01);
  EXPECT_GT(run.beam_stats.low, 0);
  EXPECT_GT(run.beam_stats.mixed, 0);
  EXPECT_FALSE(run.world.field.low.empty());
  // Low obstacles keep the wheel tracks clear.
  for (const LowObstacle& l : run.world.field.low) {
    for (double y : run.world.lane_y_m) {
      if (l.kind == LowObstacle::Kind::kBush) {
        EXPECT_GE(std::abs(l.centre.y - y), 1.3 + l.radius_m - 1e-6);
      }
    }
  }
}

TEST(RealisticRun, OdometryIsLateByTheLatencyPlusJitter) {
  const SimOptions o = small_realistic(3);
  const SimRun run = simulate(o);
  const StampNs t0 = run.truth.front().stamp_ns;
  for (std::size_t k = 0; k < run.odometry.size(); ++k) {
    const double late = ns_to_seconds(run.odometry[k].stamp_ns - (t0 + static_cast<StampNs>(k) * 20'000'000));
    ASSERT_GE(late, o.timing.latency_s - 1e-9) << k;
    ASSERT_LE(late, o.timing.latency_s + 5.0 * o.timing.jitter_s) << k;
    if (k > 0) {
      ASSERT_GT(run.odometry[k].stamp_ns, run.odometry[k - 1].stamp_ns);
    }
    ASSERT_EQ(run.wheels[k].stamp_ns, run.odometry[k].stamp_ns);
  }
}

TEST(RealisticRun, OdometryFaultReadsForwardWhileTheRobotReverses) {
  SimOptions o = small_realistic(3, 0.5);
  o.timing.fault_start_s = 8.0;
  const SimRun run = simulate(o);
  ASSERT_TRUE(run.odometry_fault);
  EXPECT_GE(run.fault_start_s, 8.0);
  EXPECT_NEAR(run.fault_end_s - run.fault_start_s, 5.0, 1e-9);
  // Over the last 3 s of the window the truth moves back, the odometry forward.
  const ScanRecord* a = nullptr;
  const ScanRecord* b = nullptr;
  const StampNs t0 = run.truth.front().stamp_ns;
  for (const ScanRecord& s : run.scans) {
    const double t = ns_to_seconds(s.stamp_ns - t0);
    if (a == nullptr && t >= run.fault_end_s - 3.0) a = &s;
    if (t <= run.fault_end_s - 0.05) b = &s;
  }
  ASSERT_TRUE(a != nullptr && b != nullptr);
  const Pose2 truth = a->map_T_base.between(b->map_T_base);
  const Pose2 odom = a->odom_T_base.between(b->odom_T_base);
  EXPECT_NEAR(truth.x, -1.5, 0.1);  // 0.5 m/s back for ~3 s
  EXPECT_NEAR(odom.x, 1.5, 0.15);   // read as forward
}

TEST(RealisticRun, KidnapTwoRowsOverKeepsXAndHeading) {
  SimOptions o = small_realistic(7, 0.6);
  o.scenario.kidnap_time_s = 10.0;
  o.scenario.kidnap_two_rows = true;
  const SimRun run = simulate(o);
  ASSERT_TRUE(run.kidnapped);
  EXPECT_EQ(run.kidnap_to.x, run.kidnap_from.x);
  EXPECT_EQ(run.kidnap_to.yaw, run.kidnap_from.yaw);
  EXPECT_NEAR(std::abs(run.kidnap_to.y - run.kidnap_from.y), 2.0 * run.world.row_pitch_m, 1e-9);
}

TEST(RealisticRun, WrittenLogCarriesTheMountImuAndTrueAttitude) {
  const SimOptions o = small_realistic(8);
  const SimRun run = simulate(o);
  const fs::path d = temp_dir("log");
  write_run(run, d.string());
  io::CarmenReader reader((d / "run.clf").string(), io::LogParams{});
  io::CarmenRecord rec;
  std::size_t imu = 0;
  std::size_t lasers = 0;
  while (reader.next(rec)) {
    if (rec.kind == io::CarmenKind::kImu) {
      const ImuSample& s = run.imu[imu++];
      EXPECT_NEAR(rec.imu_q_wxyz[0], s.q_wxyz[0], 1e-6);
      EXPECT_NEAR(rec.imu_accel_mps2[2], s.accel_mps2[2], 1e-6);
      EXPECT_NEAR(rec.imu_gyro_radps[1], s.gyro_radps[1], 1e-6);
    }
    if (rec.kind == io::CarmenKind::kRobotLaser1) {
      const Pose2 m = rec.odom_pose.between(rec.laser_pose);
      EXPECT_NEAR(m.x, 0.35, 1e-5);
      EXPECT_NEAR(m.y, 0.0, 1e-5);
      ++lasers;
    }
  }
  EXPECT_EQ(imu, run.imu.size());
  EXPECT_EQ(lasers, run.scans.size());
  EXPECT_TRUE(reader.diagnostics().empty());
  EXPECT_EQ(reader.stats().unknown, 0);
  // The IMU's roll/pitch follow the truth within its noise (0.1 deg).
  for (std::size_t i = 0; i < run.imu.size(); i += 50) {
    const auto& q = run.imu[i].q_wxyz;
    const double roll = std::atan2(2.0 * (q[0] * q[1] + q[2] * q[3]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]));
    const Attitude att = attitude_on(run.world.field.terrain, run.truth[2 * i].map_T_base, o.field.wheelbase_m,
                                     o.field.track_m);
    EXPECT_NEAR(roll, att.roll_rad, 0.5 * kDeg) << i;
  }
  // gt_6dof.tum: one line per scan, z and the roll of the truth.
  std::ifstream in(d / "gt_6dof.tum");
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(line[0], '#');
  std::size_t n = 0;
  double t, x, y, z, qx, qy, qz, qw;
  while (in >> t >> x >> y >> z >> qx >> qy >> qz >> qw) {
    const ScanRecord& s = run.scans[n++];
    EXPECT_NEAR(z, s.z_m, 1e-6);
    EXPECT_NEAR(std::atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy)), s.roll_rad, 1e-6);
  }
  EXPECT_EQ(n, run.scans.size());
  fs::remove_all(d);
}

TEST(ImuRecord, ParsesTheXsensLayoutAndRejectsShortLines) {
  io::CarmenRecord rec;
  std::vector<std::string_view> tokens;
  std::string reason;
  const io::LogParams lp{};
  ASSERT_EQ(io::parse_carmen_line("IMU 0.1 -0.2 9.8 0.999 0.01 -0.02 0.03 5 6 7 0.001 0.002 -0.003 12.5 host 0.5", lp,
                                  rec, tokens, reason),
            io::LineResult::kRecord)
      << reason;
  EXPECT_EQ(rec.kind, io::CarmenKind::kImu);
  EXPECT_EQ(rec.stamp_ns, 12'500'000'000);
  EXPECT_DOUBLE_EQ(rec.imu_accel_mps2[1], -0.2);
  EXPECT_DOUBLE_EQ(rec.imu_q_wxyz[0], 0.999);
  EXPECT_DOUBLE_EQ(rec.imu_q_wxyz[3], 0.03);
  EXPECT_DOUBLE_EQ(rec.imu_gyro_radps[2], -0.003);
  EXPECT_EQ(io::parse_carmen_line("IMU 0.1 -0.2 9.8 1 0 0 0 0 0 0 0 0 12.5 host 0.5", lp, rec, tokens, reason),
            io::LineResult::kMalformed);
  EXPECT_NE(reason.find("IMU"), std::string::npos) << reason;
  EXPECT_EQ(io::parse_carmen_line("IMU 0.1 x 9.8 1 0 0 0 0 0 0 0 0 0 12.5 host 0.5", lp, rec, tokens, reason),
            io::LineResult::kMalformed);
}

TEST(RealisticRun, ValidationNamesTheField) {
  SimOptions o = small_realistic(1);
  o.field.slope_rms_deg = 20.0;
  try {
    o.validate();
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("field.slope_rms_deg"), std::string::npos);
  }
  MapStyle s{};
  EXPECT_FALSE(parse_map_style("filled", s));
  EXPECT_TRUE(parse_map_style("thick-ring", s));
  EXPECT_EQ(s, MapStyle::kThickRing);
}

}  // namespace
}  // namespace agriloc::sim
