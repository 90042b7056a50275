#include "agriloc/io/carmen.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "test_util.hpp"

namespace agriloc::io {
namespace {

using test::io_error_of;
using test::TempDir;

constexpr double kDeg = std::numbers::pi / 180.0;

struct Parsed {
  LineResult result{LineResult::kSkip};
  CarmenRecord rec;
  std::string reason;
};

Parsed parse(std::string_view line, const LogParams& p = {}) {
  Parsed out;
  std::vector<std::string_view> tok;
  out.result = parse_carmen_line(line, p, out.rec, tok, out.reason);
  return out;
}

TEST(CarmenParse, Odom) {
  const Parsed p = parse("ODOM 1.5 -2 0.25 0.3 -0.1 0.01 1134864629.895182 b21 0.086295");
  ASSERT_EQ(p.result, LineResult::kRecord) << p.reason;
  EXPECT_EQ(p.rec.kind, CarmenKind::kOdom);
  EXPECT_DOUBLE_EQ(p.rec.odom_pose.x, 1.5);
  EXPECT_DOUBLE_EQ(p.rec.odom_pose.yaw, 0.25);
  EXPECT_DOUBLE_EQ(p.rec.tv_mps, 0.3);
  EXPECT_DOUBLE_EQ(p.rec.rv_radps, -0.1);
  EXPECT_DOUBLE_EQ(p.rec.accel_mps2, 0.01);
  EXPECT_EQ(p.rec.stamp_ns, 1'134'864'629'895'182'000);
  EXPECT_EQ(p.rec.host, "b21");
  EXPECT_DOUBLE_EQ(p.rec.logger_stamp_s, 0.086295);
  const OdometrySample s = to_odometry(p.rec);
  EXPECT_EQ(s.stamp_ns, p.rec.stamp_ns);
  EXPECT_DOUBLE_EQ(s.vx_mps, 0.3);
}

TEST(CarmenParse, FlaserGmappingAndCarmenAngles) {
  std::string line = "FLASER 361";
  for (int i = 0; i < 361; ++i) line += i == 0 ? " 81.91" : " 1.50";
  line += " 1 2 0.5 3 4 0.25 100.5 host 0.5";
  const Parsed g = parse(line);
  ASSERT_EQ(g.result, LineResult::kRecord) << g.reason;
  EXPECT_EQ(g.rec.kind, CarmenKind::kFlaser);
  EXPECT_EQ(g.rec.scan.count, 361);
  EXPECT_DOUBLE_EQ(g.rec.scan.angle_increment_rad, 0.5 * kDeg);
  EXPECT_DOUBLE_EQ(g.rec.scan.angle_min_rad, -0.5 * 0.5 * kDeg * 361);  // -90.25 deg
  EXPECT_TRUE(std::isinf(g.rec.scan.ranges_m[0]));                    // 81.91 >= 80 m: no return
  EXPECT_FLOAT_EQ(g.rec.scan.ranges_m[360], 1.5f);
  EXPECT_DOUBLE_EQ(g.rec.laser_pose.x, 1.0);
  EXPECT_DOUBLE_EQ(g.rec.odom_pose.yaw, 0.25);
  EXPECT_EQ(g.rec.scan.stamp_ns, 100'500'000'000);

  LogParams carmen;
  carmen.flaser_angles = FlaserAngles::kCarmen;
  const Parsed c = parse(line, carmen);
  ASSERT_EQ(c.result, LineResult::kRecord);
  EXPECT_DOUBLE_EQ(c.rec.scan.angle_min_rad, -90.0 * kDeg);
  EXPECT_NEAR(c.rec.scan.angle(360), 90.0 * kDeg, 1e-12);

  std::string l180 = "FLASER 180";
  for (int i = 0; i < 180; ++i) l180 += " 2.0";
  l180 += " 0 0 0 0 0 0 1 h 1";
  const Parsed g180 = parse(l180);
  ASSERT_EQ(g180.result, LineResult::kRecord);
  EXPECT_DOUBLE_EQ(g180.rec.scan.angle_increment_rad, kDeg);
  EXPECT_DOUBLE_EQ(g180.rec.scan.angle_min_rad, -90.0 * kDeg);
  std::string l100 = "FLASER 100";
  for (int i = 0; i < 100; ++i) l100 += " 2.0";
  l100 += " 0 0 0 0 0 0 1 h 1";
  EXPECT_DOUBLE_EQ(parse(l100).rec.scan.angle_increment_rad, std::numbers::pi / 100.0);
}

TEST(CarmenParse, RobotLaser1WithRemissions) {
  const Parsed p = parse(
      "ROBOTLASER1 0 -2.356194 4.712389 0.004363323 30 0.01 1 3 1.0 30.0 -1.0 3 10 20 30 "
      "1 2 0.1 4 5 0.2 0.5 0.05 0.3 0.2 1000000 42.000000001 hx 0.1");
  ASSERT_EQ(p.result, LineResult::kRecord) << p.reason;
  EXPECT_EQ(p.rec.kind, CarmenKind::kRobotLaser1);
  EXPECT_EQ(p.rec.scan.count, 3);
  EXPECT_DOUBLE_EQ(p.rec.scan.angle_min_rad, -2.356194);
  EXPECT_DOUBLE_EQ(p.rec.scan.angle_increment_rad, 0.004363323);
  EXPECT_DOUBLE_EQ(p.rec.scan.range_max_m, 30.0);
  EXPECT_FLOAT_EQ(p.rec.scan.ranges_m[0], 1.0f);
  EXPECT_TRUE(std::isinf(p.rec.scan.ranges_m[1]) && p.rec.scan.ranges_m[1] > 0);
  EXPECT_TRUE(std::isnan(p.rec.scan.ranges_m[2]));
  EXPECT_TRUE(p.rec.scan.has_intensities);
  EXPECT_FLOAT_EQ(p.rec.scan.intensities[2], 30.0f);
  EXPECT_DOUBLE_EQ(p.rec.laser_pose.y, 2.0);
  EXPECT_DOUBLE_EQ(p.rec.odom_pose.x, 4.0);
  EXPECT_DOUBLE_EQ(p.rec.tv_mps, 0.5);
  EXPECT_DOUBLE_EQ(p.rec.rv_radps, 0.05);
  EXPECT_DOUBLE_EQ(p.rec.forward_safety_m, 0.3);
  EXPECT_DOUBLE_EQ(p.rec.turn_axis_m, 1e6);
  EXPECT_EQ(p.rec.remission_mode, 1);
  EXPECT_EQ(p.rec.stamp_ns, 42'000'000'001);
}

TEST(CarmenParse, RawLaserTruePosParam) {
  const Parsed r = parse("RAWLASER3 1 -1.5708 3.1416 0.0174533 8.0 0.01 0 2 1.0 2.0 0 5 h 6");
  ASSERT_EQ(r.result, LineResult::kRecord) << r.reason;
  EXPECT_EQ(r.rec.kind, CarmenKind::kRawLaser);
  EXPECT_EQ(r.rec.laser_id, 3);
  EXPECT_EQ(r.rec.laser_type, 1);
  EXPECT_FALSE(r.rec.scan.has_intensities);
  EXPECT_EQ(r.rec.scan.count, 2);

  const Parsed t = parse("TRUEPOS 1 2 3 4 5 6 7.5 h 0");
  ASSERT_EQ(t.result, LineResult::kRecord) << t.reason;
  EXPECT_DOUBLE_EQ(t.rec.true_pose.y, 2.0);
  EXPECT_DOUBLE_EQ(t.rec.odom_pose.x, 4.0);
  EXPECT_NEAR(t.rec.odom_pose.yaw, 6.0 - 2.0 * std::numbers::pi, 1e-12);  // normalised

  const Parsed a = parse("PARAM robot_front_laser_max 50.0");
  ASSERT_EQ(a.result, LineResult::kRecord);
  EXPECT_EQ(a.rec.param_name, "robot_front_laser_max");
  EXPECT_EQ(a.rec.param_value, "50.0");
  EXPECT_EQ(a.rec.stamp_ns, 0);
  const Parsed b = parse("PARAM laser_x 0.1 12.5 h 0");
  ASSERT_EQ(b.result, LineResult::kRecord);
  EXPECT_EQ(b.rec.stamp_ns, 12'500'000'000);
}

TEST(CarmenParse, CommentsBlankAndUnknown) {
  EXPECT_EQ(parse("# message formats").result, LineResult::kSkip);
  EXPECT_EQ(parse("   ").result, LineResult::kSkip);
  EXPECT_EQ(parse("").result, LineResult::kSkip);
  const Parsed u = parse("SYNC 1 2 3");
  EXPECT_EQ(u.result, LineResult::kUnknown);
  EXPECT_EQ(u.reason, "SYNC");
}

TEST(CarmenParse, MalformedLinesGiveReasons) {
  const auto reason = [](std::string_view l) {
    const Parsed p = parse(l);
    EXPECT_EQ(p.result, LineResult::kMalformed) << l;
    return p.reason;
  };
  EXPECT_EQ(reason("ODOM 1 2 3 0 0 0 5 h"), "ODOM: expected 10 fields, got 9");
  EXPECT_EQ(reason("ODOM 1 x 3 0 0 0 5 h 1"), "ODOM: x y theta: 'x' is not a finite number");
  EXPECT_EQ(reason("ODOM 1 2 3 0 0 0 nope h 1"), "ODOM: ipc_timestamp: 'nope' is not a valid time");
  EXPECT_EQ(reason("ODOM 1 2 3 inf 0 0 5 h 1"), "ODOM: tv: 'inf' is not a finite number");
  EXPECT_EQ(reason("FLASER 2000 1 2"), "FLASER: num_readings 2000 out of range [1, 1081]");
  EXPECT_EQ(reason("FLASER 3 1 2 3 0 0 0 0 0 0 1 h"), "FLASER: expected 14 fields for num_readings 3, got 13");
  EXPECT_EQ(reason("FLASER 2.5 1 2"), "FLASER: num_readings: '2.5' is not an integer");
  EXPECT_EQ(reason("FLASER"), "FLASER: line ends early: missing num_readings (1 fields)");
  EXPECT_EQ(reason("ROBOTLASER1 0 0 3 0.1 30 0.01 0 3 1 2"),
            "ROBOTLASER1: line ends early: missing num_remissions (11 fields)");
  EXPECT_EQ(reason("RAWLASER1 0 0 3 0.1 -1 0.01 0 1 1 0 1 h 1"), "RAWLASER1: max_range must be > 0");
  EXPECT_EQ(reason("RAWLASER1 0 0 3 0.1 30 0.01 0 1 1 0 1 h"),
            "RAWLASER1: expected 14 fields (header, readings, remissions, ts host ts), got 13");
  EXPECT_EQ(reason("PARAM a"), "PARAM: expected 'PARAM name value' optionally followed by 'ts host ts', got 2 fields");
  EXPECT_EQ(reason("12.5 ODOM"), "not a CARMEN message: line starts with '12.5'");
  std::string many = "ODOM";
  for (int i = 0; i < 3000; ++i) many += " 1";
  EXPECT_EQ(reason(many), "too many fields (more than 2226)");
}

TEST(CarmenReader, MissingFile) {
  EXPECT_EQ(io_error_of([] { CarmenReader r("/nonexistent/run.clf", LogParams{}); }),
            "/nonexistent/run.clf: cannot open: No such file or directory");
  EXPECT_EQ(io_error_of([] { CarmenReader r("/tmp", LogParams{}); }), "/tmp: cannot open: is a directory");
}

TEST(CarmenReader, SkipsBadLinesWithFileAndLineAndKeepsGoing) {
  TempDir dir;
  const std::string path = dir.write("bad.clf",
                                     "# header\n"
                                     "ODOM 1 2 3 0 0 0 5 h 1\r\n"
                                     "ODOM 1 2 3 0 0 0 5 h\n"
                                     "\n"
                                     "SYNC whatever\n"
                                     "garbage\x01\xff\n"
                                     "TRUEPOS 1 2 3 4 5 6 7 h 1");  // no final newline
  CarmenReader r(path, LogParams{});
  CarmenRecord rec;
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.kind, CarmenKind::kOdom);
  EXPECT_EQ(rec.line, 2);
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.kind, CarmenKind::kTruePos);
  EXPECT_EQ(rec.line, 7);
  EXPECT_FALSE(r.next(rec));
  EXPECT_FALSE(r.next(rec));
  ASSERT_EQ(r.diagnostics().size(), 2u);
  EXPECT_EQ(r.format(r.diagnostics()[0]), path + ":3: ODOM: expected 10 fields, got 9");
  EXPECT_EQ(r.format(r.diagnostics()[1]), path + ":6: not a CARMEN message: line starts with 'garbage?" "?'");
  EXPECT_EQ(r.diagnostics()[1].line, 6);
  EXPECT_EQ(r.stats().lines, 7);
  EXPECT_EQ(r.stats().records, 2);
  EXPECT_EQ(r.stats().comments, 2);
  EXPECT_EQ(r.stats().malformed, 2);
  EXPECT_EQ(r.stats().unknown, 1);
  ASSERT_EQ(r.unknown_types().size(), 1u);
  EXPECT_EQ(r.unknown_types()[0], "SYNC");
  EXPECT_EQ(r.stats().skipped_by(CarmenSkip::kFieldCount), 1);
  EXPECT_EQ(r.stats().skipped_by(CarmenSkip::kNotCarmen), 1);
  EXPECT_EQ(r.stats().malformed_odom, 1);
  EXPECT_EQ(r.stats().malformed_lasers, 0);
  EXPECT_EQ(r.stats().summary(), "2 malformed (field count 1, not CARMEN 1; 0 laser, 1 ODOM), 1 unknown type");
}

// Lines torn at every byte (a log cut by a crash, a truncated copy) are each
// counted with their cause; the intact lines around them still come through.
TEST(CarmenReader, TruncatedLaserLinesAreCountedByCause) {
  TempDir dir;
  const std::string good = "FLASER 3 1 2 3 0.5 0.25 0.1 0.5 0.25 0.1 1.5 h 1";
  std::string text;
  int torn = 0;
  for (std::size_t cut = 1; cut < good.size(); ++cut) {
    if (good[cut - 1] == ' ' || good[cut] != ' ') continue;  // cut right after a whole field
    text += good.substr(0, cut) + "\n" + good + "\n";
    ++torn;
  }
  text += "FLASER 3 1 2 x 0 0 0 0 0 0 1.5 h 1\n";  // a bad value
  const std::string path = dir.write("torn.clf", text);
  CarmenReader r(path, LogParams{});
  CarmenRecord rec;
  int lasers = 0;
  while (r.next(rec)) lasers += rec.is_laser() ? 1 : 0;
  ASSERT_GT(torn, 8);
  EXPECT_EQ(lasers, torn);
  EXPECT_EQ(r.stats().malformed, torn + 1);
  EXPECT_EQ(r.stats().malformed_lasers, torn + 1);
  EXPECT_EQ(r.stats().skipped_by(CarmenSkip::kBadValue), 1);
  // A cut after "FLASER" alone or after the count reads as a field-count error
  // or as a value out of range (the count no longer matches): every line is one or the other.
  EXPECT_EQ(r.stats().skipped_by(CarmenSkip::kFieldCount) + r.stats().skipped_by(CarmenSkip::kBadValue), torn + 1);
  EXPECT_GE(r.stats().skipped_by(CarmenSkip::kFieldCount), torn - 1);
}

// Lines straddling reads at every possible offset give the same records and
// diagnostics as one big read.
TEST(CarmenReader, ReadSizeDoesNotChangeTheResult) {
  TempDir dir;
  const std::string path = dir.write("split.clf",
                                     "# c\nODOM 1 2 3 0 0 0 5 h 1\r\nFLASER 3 1 2 3 0 0 0 0 0 0 1.5 h 1\n"
                                     "ODOM 1 2\n\nTRUEPOS 1 2 3 4 5 6 7 h 1\nPARAM a b");
  const auto summary = [&](std::size_t chunk) {
    CarmenReader r(path, LogParams{}, chunk);
    static CarmenRecord rec;
    std::string out;
    while (r.next(rec)) {
      out += std::string(to_string(rec.kind)) + "@" + std::to_string(rec.line) + ":" + std::to_string(rec.stamp_ns) +
             ":" + std::to_string(rec.scan.count) + ":" + rec.param_value + ";";
    }
    for (const auto& d : r.diagnostics()) out += r.format(d) + ";";
    return out + std::to_string(r.stats().lines);
  };
  const std::string ref = summary(1 << 16);
  EXPECT_EQ(ref, "ODOM@2:5000000000:0:;FLASER@3:1500000000:3:;TRUEPOS@6:7000000000:0:;PARAM@7:0:0:b;" + path +
                     ":4: ODOM: expected 10 fields, got 3;7");
  for (std::size_t chunk = 1; chunk <= 48; ++chunk) EXPECT_EQ(summary(chunk), ref) << "read size " << chunk;
}

TEST(CarmenReader, OverlongLineIsReportedAndSkipped) {
  TempDir dir;
  std::string big(CarmenReader::kMaxLineBytes + 10, '1');
  const std::string path = dir.write("long.clf", "ODOM " + big + "\nODOM 1 2 3 0 0 0 5 h 1\n");
  CarmenReader r(path, LogParams{});
  CarmenRecord rec;
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.line, 2);
  ASSERT_EQ(r.diagnostics().size(), 1u);
  EXPECT_EQ(r.format(r.diagnostics()[0]), path + ":1: line longer than 1048576 bytes");
}

LaserScan utm_scan(StampNs stamp, int seed) {
  LaserScan s;
  s.stamp_ns = stamp;
  s.angle_min_rad = -135.0 * kDeg;
  s.angle_increment_rad = 0.25 * kDeg;
  s.range_max_m = 30.0;
  s.count = kMaxBeams;
  for (int i = 0; i < kMaxBeams; ++i) {
    s.ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(0.1 + 0.001 * ((i * 37 + seed * 11) % 29000));
  }
  s.ranges_m[5] = std::numeric_limits<float>::infinity();
  return s;
}

TEST(CarmenWriter, RoundTripThroughTheReader) {
  TempDir dir;
  const std::string path = dir.file("run.clf");
  constexpr int kScans = 40;  // ~9 kB per line: many lines straddle the reader's 64 kB buffer
  {
    CarmenWriter w(path, "sim");
    w.write_comment("agriloc simulator\nseed 1");
    w.write_param("robot_laser_max", "30.0", 1'000'000'000);
    for (int k = 0; k < kScans; ++k) {
      const StampNs t = 1'000'000'000 + StampNs{k} * 25'000'000;
      w.write_odom(t, Pose2{0.01 * k, -0.02 * k, 0.001 * k}, 0.5, -0.05);
      LaserScan s = utm_scan(t, k);
      s.has_intensities = k % 2 == 0;
      for (int i = 0; i < kMaxBeams; ++i) s.intensities[static_cast<std::size_t>(i)] = static_cast<float>(i % 7);
      w.write_robotlaser1(s, Pose2{0.2 + 0.01 * k, 0.0, 0.1}, Pose2{0.01 * k, -0.02 * k, 0.001 * k}, 0.5, -0.05);
      w.write_truepos(t, Pose2{1.0 * k, 2.0, -3.0}, Pose2{0.01 * k, -0.02 * k, 0.001 * k});
    }
    w.close();
    EXPECT_EQ(w.lines_written(), 2u + 3u * kScans);
  }
  CarmenReader r(path, LogParams{});
  CarmenRecord rec;
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.kind, CarmenKind::kParam);
  EXPECT_EQ(rec.param_value, "30.0");
  for (int k = 0; k < kScans; ++k) {
    const StampNs t = 1'000'000'000 + StampNs{k} * 25'000'000;
    ASSERT_TRUE(r.next(rec));
    ASSERT_EQ(rec.kind, CarmenKind::kOdom);
    EXPECT_EQ(rec.stamp_ns, t);
    EXPECT_NEAR(rec.odom_pose.y, -0.02 * k, 1e-6);
    EXPECT_EQ(rec.host, "sim");
    EXPECT_NEAR(rec.logger_stamp_s, 0.025 * k, 1e-6);
    ASSERT_TRUE(r.next(rec));
    ASSERT_EQ(rec.kind, CarmenKind::kRobotLaser1);
    const LaserScan ref = utm_scan(t, k);
    EXPECT_EQ(rec.scan.stamp_ns, t);
    EXPECT_EQ(rec.scan.count, kMaxBeams);
    EXPECT_EQ(rec.scan.sequence, static_cast<std::uint32_t>(k));
    EXPECT_DOUBLE_EQ(rec.scan.angle_min_rad, ref.angle_min_rad);        // header is written exactly
    EXPECT_DOUBLE_EQ(rec.scan.angle_increment_rad, ref.angle_increment_rad);
    EXPECT_DOUBLE_EQ(rec.scan.range_max_m, 30.0);
    EXPECT_TRUE(std::isinf(rec.scan.ranges_m[5]));
    for (int i = 0; i < kMaxBeams; i += 97) {
      if (i == 5) continue;
      EXPECT_NEAR(rec.scan.ranges_m[static_cast<std::size_t>(i)], ref.ranges_m[static_cast<std::size_t>(i)], 5e-4);
    }
    EXPECT_EQ(rec.scan.has_intensities, k % 2 == 0);
    if (k % 2 == 0) {
      EXPECT_FLOAT_EQ(rec.scan.intensities[13], 6.0f);
    }
    EXPECT_NEAR(rec.laser_pose.x, 0.2 + 0.01 * k, 1e-6);
    EXPECT_NEAR(rec.tv_mps, 0.5, 1e-9);
    ASSERT_TRUE(r.next(rec));
    ASSERT_EQ(rec.kind, CarmenKind::kTruePos);
    EXPECT_NEAR(rec.true_pose.x, 1.0 * k, 1e-9);
    EXPECT_NEAR(rec.true_pose.yaw, -3.0, 1e-6);
  }
  EXPECT_FALSE(r.next(rec));
  EXPECT_TRUE(r.diagnostics().empty());
  EXPECT_EQ(r.stats().comments, 1);
  EXPECT_EQ(r.stats().robotlaser1, kScans);
}

TEST(CarmenWriter, RejectsMultiWordParamsAndHosts) {
  TempDir dir;
  EXPECT_EQ(io_error_of([&] { CarmenWriter w(dir.file("a.clf"), "two words"); }),
            dir.file("a.clf") + ": host name 'two words' must be one word");
  CarmenWriter w(dir.file("b.clf"));
  EXPECT_EQ(io_error_of([&] { w.write_param("a b", "c", 0); }),
            dir.file("b.clf") + ": PARAM name and value must be single words");
}

TEST(CarmenReader, ReadsTheMitCsailLogCleanly) {
  const std::string path = AGRILOC_SHARED_DIR "/data/mit-csail/mit-csail.clf";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  CarmenReader r(path, LogParams{});
  CarmenRecord rec;
  StampNs first = 0;
  StampNs last = 0;
  while (r.next(rec)) {
    ASSERT_EQ(rec.kind, CarmenKind::kFlaser);
    ASSERT_EQ(rec.scan.count, 361);
    if (first == 0) first = rec.stamp_ns;
    ASSERT_GE(rec.stamp_ns, last);
    last = rec.stamp_ns;
  }
  for (const auto& d : r.diagnostics()) ADD_FAILURE() << r.format(d);
  EXPECT_EQ(r.stats().flaser, 1988);
  EXPECT_EQ(r.stats().comments, 3);
  EXPECT_EQ(r.stats().malformed, 0);
  EXPECT_EQ(r.stats().unknown, 0);
  EXPECT_EQ(first, 1'134'864'629'895'182'000);
}

}  // namespace
}  // namespace agriloc::io
