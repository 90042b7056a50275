// BagReader and BagReplaySource: the MIT CSAIL bags (MCAP zstd and sqlite3,
// written by rosbags, an independent rosbag2 implementation), hand-built bags
// in both storages, folders with and without metadata.yaml, faults.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "agriloc/bag/bag_reader.hpp"
#include "agriloc/bag/replay_source.hpp"
#include "bag_test_util.hpp"

namespace agriloc::bag {
namespace {

namespace fs = std::filesystem;
using test::Buf;

const std::string kMit = std::string(AGRILOC_SHARED_DIR) + "/data/mit-csail/rosbag2";
const std::string kMcapBag = kMit + "/mcap/mit-csail";
const std::string kSqliteBag = kMit + "/sqlite3/mit-csail";

bool have_mit() { return fs::exists(kMcapBag + "/metadata.yaml") && fs::exists(kSqliteBag + "/metadata.yaml"); }

fs::path tmp_dir(const std::string& name) {
  const fs::path d = fs::path(AGRILOC_TEST_TMP) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const Buf& b) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

BagError error_of(const std::string& path) {
  try {
    (void)summarize(path);
  } catch (const BagError& e) {
    return e;
  }
  ADD_FAILURE() << path << ": no BagError";
  return BagError(BagErrc::kOpen, "none");
}

TEST(MitBag, SummaryMatchesTheReadme) {
  if (!have_mit()) GTEST_SKIP() << "no " << kMit;
  for (const std::string& path : {kMcapBag, kSqliteBag, kMcapBag + "/mit-csail.mcap", kSqliteBag + "/mit-csail.db3"}) {
    const BagSummary s = summarize(path);
    EXPECT_FALSE(s.metadata_disagrees) << path;  // metadata.yaml says 5965 too
    EXPECT_EQ(s.messages, 5965u) << path;
    EXPECT_EQ(s.start_ns, 1134864629895182000LL);
    EXPECT_EQ(s.end_ns - s.start_ns, 423997024000LL);
    ASSERT_EQ(s.topics.size(), 4u);
    for (const auto& t : s.topics) {
      EXPECT_EQ(t.info.serialization_format, "cdr");
      if (t.info.name == "/tf_static") {
        EXPECT_EQ(t.count, 1u);
        EXPECT_EQ(t.info.type, "tf2_msgs/msg/TFMessage");
      } else {
        EXPECT_EQ(t.count, 1988u) << t.info.name;
      }
    }
    const std::string text = format_summary(s);
    EXPECT_NE(text.find("Topic: /scan | Type: sensor_msgs/msg/LaserScan | Count: 1988 | Serialization Format: cdr"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("Duration:          423.997024000s"), std::string::npos) << text;
  }
}

TEST(MitBag, McapAndSqliteHoldTheSameMessages) {
  if (!have_mit()) GTEST_SKIP() << "no " << kMit;
  BagReader a(kMcapBag);
  BagReader b(kSqliteBag);
  EXPECT_EQ(a.storage_id(), "mcap");
  EXPECT_EQ(b.storage_id(), "sqlite3");
  BagMessage ma;
  BagMessage mb;
  std::size_t n = 0;
  while (a.next(ma)) {
    ASSERT_TRUE(b.next(mb)) << n;
    ASSERT_EQ(a.topics()[ma.topic].name, b.topics()[mb.topic].name) << n;
    ASSERT_EQ(ma.log_time_ns, mb.log_time_ns) << n;
    ASSERT_TRUE(std::equal(ma.data.begin(), ma.data.end(), mb.data.begin(), mb.data.end())) << n;
    ++n;
  }
  EXPECT_FALSE(b.next(mb));
  EXPECT_EQ(n, 5965u);
}

TEST(MitBag, ReplayInputsFromOdomAndFromTfAreIdentical) {
  if (!have_mit()) GTEST_SKIP() << "no " << kMit;
  BagReplaySource odom(kMcapBag, {});
  BagReplayOptions o;
  o.odom_topic = "/tf";
  BagReplaySource tf(kSqliteBag, o);
  EXPECT_EQ(odom.scan_topic(), "/scan");
  EXPECT_EQ(odom.odom_topic(), "/odom");
  EXPECT_EQ(odom.base_frame(), "base_link");
  EXPECT_EQ(odom.laser_frame(), "laser");
  EXPECT_EQ(odom.scan_count(), 1988);
  EXPECT_EQ(odom.odometry_count(), 1988u);
  EXPECT_EQ(tf.odometry_count(), 1988u);
  ASSERT_TRUE(odom.base_T_laser());
  EXPECT_EQ(odom.base_T_laser()->x, 0.0);
  EXPECT_EQ(odom.base_T_laser()->yaw, 0.0);
  EXPECT_FALSE(odom.mirrored());
  auto sa = std::make_unique<LaserScan>();
  auto sb = std::make_unique<LaserScan>();
  OdometrySample oa;
  OdometrySample ob;
  int n = 0;
  while (odom.next(oa, *sa)) {
    ASSERT_TRUE(tf.next(ob, *sb));
    ASSERT_EQ(oa.stamp_ns, sa->stamp_ns);
    ASSERT_EQ(oa.odom_T_base.x, ob.odom_T_base.x);
    ASSERT_EQ(oa.odom_T_base.yaw, ob.odom_T_base.yaw);
    ASSERT_EQ(sa->count, 361);
    ASSERT_EQ(std::memcmp(sa->ranges_m.data(), sb->ranges_m.data(), 361 * sizeof(float)), 0);
    if (n == 0) {
      // README: angle_min -90.25 deg as float32, 0.5 deg steps, range_max 81.9.
      EXPECT_EQ(sa->angle_min_rad, static_cast<double>(static_cast<float>(-90.25 * std::numbers::pi / 180.0)));
      EXPECT_EQ(sa->angle_increment_rad, static_cast<double>(static_cast<float>(0.5 * std::numbers::pi / 180.0)));
      EXPECT_EQ(sa->range_max_m, static_cast<double>(81.9F));
      EXPECT_EQ(sa->stamp_ns, 1134864629895182000LL);
    }
    ++n;
  }
  EXPECT_EQ(n, 1988);
  EXPECT_EQ(odom.stats().skipped_no_odometry, 0);
  EXPECT_EQ(odom.stats().bad_scans, 0);
}

/// A small MCAP bag: laser upside down 0.3 m ahead of "base_footprint",
/// odometry only on /tf at 0, 100, 200 ms, scans at 0, 50, 150, 250 ms.
Buf hand_built_mcap(std::string_view compression) {
  Buf recs;
  auto add = [&](const Buf& b) { recs.insert(recs.end(), b.begin(), b.end()); };
  add(test::schema_rec(1, "tf2_msgs/msg/TFMessage"));
  add(test::schema_rec(2, "sensor_msgs/msg/LaserScan"));
  add(test::channel_rec(1, 1, "/tf_static"));
  add(test::channel_rec(2, 1, "/tf"));
  add(test::channel_rec(3, 2, "/scan"));
  // base_footprint -> mount (0.3 m ahead, yaw 90 deg) -> laser (rolled by pi).
  const double h = std::sqrt(0.5);
  add(test::message_rec(1, 0, 0,
                        test::tf_cdr(false, {{10, 0, "base_footprint", "mount", 0.3, 0.0, 0.2, {0.0, 0.0, h, h}},
                                             {10, 0, "mount", "laser", 0.0, 0.0, 0.0, {1.0, 0.0, 0.0, 0.0}}})));
  std::uint32_t seq = 1;
  for (int k = 0; k < 3; ++k) {
    const auto ns = static_cast<std::uint32_t>(k * 100'000'000);
    add(test::message_rec(2, seq++, 10'000'000'000ull + ns,
                          test::tf_cdr(true, {{10, ns, "odom", "base_footprint", 1.0 * k, 0.0, 0.0,
                                               test::yaw_quat(0.1 * k)}})));
    for (int j = 0; j < 2; ++j) {
      const auto sns = ns + static_cast<std::uint32_t>(j * 50'000'000);
      add(test::message_rec(3, seq++, 10'000'000'000ull + sns,
                            test::laser_scan_cdr(true, 10, sns, "laser", -0.5F, 0.25F, 20.0F, {1.0F, 2.0F, 3.0F, 4.0F, 5.0F})));
    }
  }
  return test::mcap_file({test::chunk_rec(compression, recs)});
}

TEST(HandBuiltBag, UpsideDownMountChainAndTfOdometry) {
  const fs::path d = tmp_dir("upside_down");
  write(d / "run.mcap", hand_built_mcap("lz4"));
  BagReplayOptions o;
  o.base_frame = "base_footprint";
  BagReplaySource src((d / "run.mcap").string(), o);
  EXPECT_EQ(src.odom_topic(), "/tf");
  EXPECT_EQ(src.odometry_count(), 3u);
  ASSERT_TRUE(src.base_T_laser());
  EXPECT_NEAR(src.base_T_laser()->x, 0.3, 1e-12);
  EXPECT_NEAR(src.base_T_laser()->y, 0.0, 1e-12);
  EXPECT_NEAR(src.base_T_laser()->yaw, std::numbers::pi / 2, 1e-12);
  EXPECT_TRUE(src.mirrored());
  auto scan = std::make_unique<LaserScan>();
  OdometrySample odom;
  std::vector<StampNs> stamps;
  while (src.next(odom, *scan)) {
    stamps.push_back(scan->stamp_ns);
    // Mirrored: reversed ranges, angle_min = -(angle_max).
    EXPECT_EQ(scan->ranges_m[0], 5.0F);
    EXPECT_EQ(scan->ranges_m[4], 1.0F);
    EXPECT_NEAR(scan->angle_min_rad, -(-0.5 + 4 * 0.25), 1e-7);
    const double t = ns_to_seconds(scan->stamp_ns - 10'000'000'000LL);
    EXPECT_NEAR(odom.odom_T_base.x, t * 10.0, 1e-9) << t;  // interpolated between the tf samples
    EXPECT_NEAR(odom.odom_T_base.yaw, t * 1.0, 1e-9) << t;
  }
  // The scan at 250 ms is after the last odometry (200 ms): skipped, counted.
  ASSERT_EQ(stamps.size(), 5u);
  EXPECT_EQ(src.stats().skipped_no_odometry, 1);
}

TEST(HandBuiltBag, NoOdometryIsOneError) {
  const fs::path d = tmp_dir("no_odom");
  write(d / "run.mcap", hand_built_mcap(""));
  try {
    BagReplaySource src((d / "run.mcap").string(), {});  // base_link: no odom -> base_link on /tf
    FAIL() << "accepted";
  } catch (const BagError& e) {
    EXPECT_NE(std::string(e.what()).find("no odom -> base_link transform"), std::string::npos) << e.what();
  }
  BagReplayOptions o;
  o.scan_topic = "/tf";
  try {
    BagReplaySource src((d / "run.mcap").string(), o);
    FAIL() << "accepted";
  } catch (const BagError& e) {
    EXPECT_NE(std::string(e.what()).find("/tf is tf2_msgs/msg/TFMessage"), std::string::npos) << e.what();
  }
}

/// sensor_msgs/Imu with only angular_velocity.z set.
Buf imu_cdr(std::int32_t sec, std::uint32_t nsec, double wz) {
  test::CdrWriter w(true);
  w.header(sec, nsec, "imu_link");
  w.quat({});
  for (int i = 0; i < 9; ++i) w.put(i == 0 ? -1.0 : 0.0);  // no orientation estimate
  w.vec3(0.0, 0.0, wz);
  for (int i = 0; i < 9; ++i) w.put(0.0);
  w.vec3(0.0, 0.0, 9.81);
  for (int i = 0; i < 9; ++i) w.put(0.0);
  return w.bytes();
}

/// Wheels report straight driving at 1 m/s with no turn (a slipping skid-steer); the gyro
/// says 0.5 rad/s. With --imu-topic the heading follows the gyro and the wheel steps are
/// laid along it.
TEST(HandBuiltBag, ImuHeadingReplacesWheelYaw) {
  Buf recs;
  auto add = [&](const Buf& b) { recs.insert(recs.end(), b.begin(), b.end()); };
  add(test::schema_rec(1, "nav_msgs/msg/Odometry"));
  add(test::schema_rec(2, "sensor_msgs/msg/Imu"));
  add(test::schema_rec(3, "sensor_msgs/msg/LaserScan"));
  add(test::channel_rec(1, 1, "/odom"));
  add(test::channel_rec(2, 2, "/imu/data"));
  add(test::channel_rec(3, 3, "/scan"));
  std::uint32_t seq = 0;
  for (int k = 0; k <= 20; ++k) {  // 2 s at 10 Hz
    const auto ns = static_cast<std::uint32_t>(k % 10) * 100'000'000u;
    const std::int32_t sec = 100 + k / 10;
    const std::uint64_t t = static_cast<std::uint64_t>(sec) * 1'000'000'000ull + ns;
    add(test::message_rec(1, seq++, t, test::odometry_cdr(true, sec, ns, "odom", "base_link", 0.1 * k, 0.0, 0.0)));
    add(test::message_rec(2, seq++, t, imu_cdr(sec, ns, 0.5)));
    add(test::message_rec(3, seq++, t, test::laser_scan_cdr(true, sec, ns, "base_link", -1.0F, 1.0F, 10.0F, {1.0F})));
  }
  const fs::path d = tmp_dir("imu");
  write(d / "run.mcap", test::mcap_file({test::chunk_rec("zstd", recs)}));
  BagReplayOptions o;
  o.imu_topic = "/imu/data";
  BagReplaySource src((d / "run.mcap").string(), o);
  BagReplaySource wheels((d / "run.mcap").string(), {});
  auto scan = std::make_unique<LaserScan>();
  OdometrySample odom;
  OdometrySample wheel;
  int n = 0;
  while (src.next(odom, *scan)) {
    ASSERT_TRUE(wheels.next(wheel, *scan));
    const double t = 0.1 * n;
    EXPECT_NEAR(odom.odom_T_base.yaw, normalize_angle(0.5 * t), 1e-9) << t;
    EXPECT_EQ(wheel.odom_T_base.yaw, 0.0);
    // Distance travelled is the wheels' (0.1 m a step), along the turning heading.
    // Each 0.1 m wheel step is laid along the heading at its start (pose composition).
    double x = 0.0;
    double y = 0.0;
    for (int k = 0; k < n; ++k) {
      x += 0.1 * std::cos(0.05 * k);
      y += 0.1 * std::sin(0.05 * k);
    }
    EXPECT_NEAR(odom.odom_T_base.x, x, 1e-9) << t;
    EXPECT_NEAR(odom.odom_T_base.y, y, 1e-9) << t;
    if (n == 20) {
      // Close to the 2 m-radius arc of 1 m/s at 0.5 rad/s (first-order steps).
      EXPECT_NEAR(odom.odom_T_base.x, 2.0 * std::sin(1.0), 0.03);
      EXPECT_NEAR(odom.odom_T_base.y, 2.0 * (1.0 - std::cos(1.0)), 0.05);
      EXPECT_NEAR(wheel.odom_T_base.x, 2.0, 1e-9);
    }
    ++n;
  }
  EXPECT_EQ(n, 21);
  BagReplayOptions bad;
  bad.imu_topic = "/odom";
  try {
    BagReplaySource s2((d / "run.mcap").string(), bad);
    FAIL() << "accepted";
  } catch (const BagError& e) {
    EXPECT_NE(std::string(e.what()).find("/odom is nav_msgs/msg/Odometry, not sensor_msgs/msg/Imu"), std::string::npos)
        << e.what();
  }
}

void exec(sqlite3* db, const char* sql) { ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sql; }

/// A Humble-style .db3 (no type_description_hash column), rows inserted out of
/// time order.
void make_db3(const fs::path& p) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(p.c_str(), &db), SQLITE_OK);
  exec(db, "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
           "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)");
  exec(db, "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, "
           "data BLOB NOT NULL)");
  exec(db, "INSERT INTO topics VALUES (1, '/scan', 'sensor_msgs/msg/LaserScan', 'cdr', ''), "
           "(2, '/odom', 'nav_msgs/msg/Odometry', 'cdr', '')");
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", -1, &s, nullptr),
            SQLITE_OK);
  auto put = [&](int topic, std::int64_t t, const Buf& data) {
    sqlite3_bind_int(s, 1, topic);
    sqlite3_bind_int64(s, 2, t);
    sqlite3_bind_blob(s, 3, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(s), SQLITE_DONE);
    sqlite3_reset(s);
  };
  put(2, 3'000'000'000, test::odometry_cdr(true, 3, 0, "odom", "base_link", 3.0, 0.0, 0.0, 1.0, 0.0));
  put(2, 1'000'000'000, test::odometry_cdr(false, 1, 0, "odom", "base_link", 1.0, 0.0, 0.0, 1.0, 0.0));
  put(1, 2'000'000'000, test::laser_scan_cdr(true, 2, 0, "base_link", -1.0F, 1.0F, 10.0F, {1.0F, 2.0F, 3.0F}));
  put(1, 2'500'000'000, Buf{0x00, 0x01, 0x00, 0x00, 0x01});  // broken payload: counted, skipped
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST(HandBuiltBag, SqliteInTimestampOrderAndBadPayloadCounted) {
  const fs::path d = tmp_dir("db3");
  make_db3(d / "run_0.db3");
  {
    BagReader bag((d / "run_0.db3").string());
    BagMessage m;
    std::vector<StampNs> t;
    while (bag.next(m)) t.push_back(m.log_time_ns);
    EXPECT_EQ(t, (std::vector<StampNs>{1'000'000'000, 2'000'000'000, 2'500'000'000, 3'000'000'000}));
  }
  BagReplaySource src(d.string(), {});  // a folder without metadata.yaml
  auto scan = std::make_unique<LaserScan>();
  OdometrySample odom;
  ASSERT_TRUE(src.next(odom, *scan));
  EXPECT_NEAR(odom.odom_T_base.x, 2.0, 1e-12);
  EXPECT_NEAR(odom.vx_mps, 1.0, 1e-12);
  EXPECT_EQ(scan->count, 3);
  EXPECT_FALSE(src.next(odom, *scan));
  EXPECT_EQ(src.stats().bad_scans, 1);
  EXPECT_NE(src.stats().first_fault.find("/scan at 2.500000 s"), std::string::npos) << src.stats().first_fault;
}

TEST(HandBuiltBag, MetadataFolderWithTwoFiles) {
  const fs::path d = tmp_dir("split");
  write(d / "part_0.mcap", hand_built_mcap("zstd"));
  write(d / "part_1.mcap", hand_built_mcap(""));
  std::ofstream(d / "metadata.yaml") << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
                                        "  relative_file_paths: [part_0.mcap, part_1.mcap]\n"
                                        "  compression_format: ''\n  compression_mode: ''\n";
  const BagSummary s = summarize(d.string());
  EXPECT_EQ(s.files.size(), 2u);
  EXPECT_EQ(s.messages, 2u * 10u);
  ASSERT_EQ(s.topics.size(), 3u);  // merged across the files
  for (const auto& t : s.topics) EXPECT_EQ(t.count, t.info.name == "/tf_static" ? 2u : t.info.name == "/tf" ? 6u : 12u);
  EXPECT_FALSE(s.metadata_disagrees);  // no message_count given
  EXPECT_EQ(format_summary(s).find("Note:"), std::string::npos);

  // A metadata.yaml whose count is not what the files hold (e.g. a recording cut
  // before the metadata was rewritten): counted from the files, and said once.
  std::ofstream(d / "metadata.yaml") << "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
                                        "  relative_file_paths: [part_0.mcap, part_1.mcap]\n  message_count: 25\n";
  const BagSummary wrong = summarize(d.string());
  ASSERT_TRUE(wrong.metadata_disagrees);
  EXPECT_EQ(*wrong.metadata_disagrees, 25u);
  EXPECT_NE(format_summary(wrong).find("Note: metadata.yaml lists 25 messages; the files hold 20"), std::string::npos)
      << format_summary(wrong);
}

TEST(BagFaults, OneClearErrorEach) {
  const fs::path d = tmp_dir("faults");
  write(d / "garbage.db3", Buf(4096, 0x5A));
  const BagError g = error_of((d / "garbage.db3").string());
  EXPECT_EQ(g.code(), BagErrc::kFormat);
  EXPECT_NE(std::string(g.what()).find("garbage.db3"), std::string::npos) << g.what();

  std::ofstream(d / "run.clf") << "FLASER 3 1 2 3 0 0 0 0 0 0 1.0 host 1.0\n";
  const BagError c = error_of((d / "run.clf").string());
  EXPECT_EQ(c.code(), BagErrc::kFormat);
  EXPECT_NE(std::string(c.what()).find("not a rosbag2 bag"), std::string::npos) << c.what();

  EXPECT_EQ(error_of((d / "missing").string()).code(), BagErrc::kOpen);

  fs::create_directories(d / "empty");
  EXPECT_EQ(error_of((d / "empty").string()).code(), BagErrc::kFormat);

  fs::create_directories(d / "listed");
  std::ofstream(d / "listed" / "metadata.yaml")
      << "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths: [gone.db3]\n";
  const BagError l = error_of((d / "listed").string());
  EXPECT_EQ(l.code(), BagErrc::kOpen);
  EXPECT_NE(std::string(l.what()).find("gone.db3"), std::string::npos) << l.what();

  fs::create_directories(d / "compressed");
  write(d / "compressed" / "a.mcap", hand_built_mcap(""));
  std::ofstream(d / "compressed" / "metadata.yaml")
      << "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: [a.mcap]\n"
         "  compression_format: zstd\n  compression_mode: MESSAGE\n";
  EXPECT_EQ(error_of((d / "compressed").string()).code(), BagErrc::kUnsupported);

  fs::create_directories(d / "yaml");
  std::ofstream(d / "yaml" / "metadata.yaml") << "rosbag2_bagfile_information: [unclosed\n";
  EXPECT_EQ(error_of((d / "yaml").string()).code(), BagErrc::kMetadata);

  Buf cut = hand_built_mcap("zstd");
  cut.resize(cut.size() / 2);
  write(d / "cut.mcap", cut);
  const BagError t = error_of((d / "cut.mcap").string());
  EXPECT_EQ(t.code(), BagErrc::kTruncated);
  EXPECT_NE(std::string(t.what()).find("cut.mcap"), std::string::npos) << t.what();
}

}  // namespace
}  // namespace agriloc::bag
