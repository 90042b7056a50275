// agriloc replay --bag end to end: a bag and the equivalent CARMEN log give
// byte-identical trajectories; MCAP and sqlite3 copies of the MIT run give the
// same trajectory; a wrong file is one error line and exit status 1.
//
// The equivalent log is written from the bag's own values: ROBOTLASER1 lines
// whose start angle and resolution are the float32 LaserScan angles widened to
// double, ranges the float32 readings (no return written as range_max), robot
// and laser pose the /odom pose (yaw from its quaternion), all in shortest
// round-trip notation so the CARMEN reader parses back the very same doubles.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "agriloc/bag/replay_source.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(AGRILOC_SHARED_DIR) + "/data/mit-csail";
const std::string kMcapBag = kData + "/rosbag2/mcap/mit-csail";
const std::string kSqliteBag = kData + "/rosbag2/sqlite3/mit-csail/mit-csail.db3";
const std::string kMap = kData + "/mit-csail_map.yaml";
constexpr int kScans = 400;
// The first reference pose (README): start there, at its stamp.
constexpr const char* kStart = "--initial-pose 0.154,0.068,0.563 --skip-until 1134864642.914";

bool have_mit() { return fs::exists(kMcapBag + "/metadata.yaml") && fs::exists(kMap); }

int run(const std::string& args, std::string* output) {
  const std::string cmd = std::string(AGRILOC_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  std::string out;
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = pclose(p);
  if (output != nullptr) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void put(std::string& s, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s += ' ';
  s.append(buf, r.ptr);
}

std::string stamp(agriloc::StampNs t) {
  char buf[48];
  std::snprintf(buf, sizeof buf, " %lld.%09lld", static_cast<long long>(t / 1000000000),
                static_cast<long long>(t % 1000000000));
  return buf;
}

/// The bag's scans and odometry as a ROBOTLASER1 CARMEN log.
void write_equivalent_log(const std::string& bag, const std::string& path) {
  agriloc::bag::BagReplaySource src(bag, {});
  std::ofstream f(path);
  auto scan = std::make_unique<agriloc::LaserScan>();
  agriloc::OdometrySample odom;
  std::string line;
  while (src.next(odom, *scan)) {
    line = "ROBOTLASER1 0";
    put(line, scan->angle_min_rad);
    put(line, static_cast<double>(scan->count - 1) * scan->angle_increment_rad);
    put(line, scan->angle_increment_rad);
    put(line, scan->range_max_m);
    line += " 0.01 0 " + std::to_string(scan->count);
    for (int i = 0; i < scan->count; ++i) {
      const float r = scan->ranges_m[static_cast<std::size_t>(i)];
      put(line, std::isinf(r) ? scan->range_max_m : static_cast<double>(r));
    }
    line += " 0";
    for (int k = 0; k < 2; ++k) {  // laser pose = robot pose (the mount is the identity)
      put(line, odom.odom_T_base.x);
      put(line, odom.odom_T_base.y);
      put(line, odom.odom_T_base.yaw);
    }
    line += " 0 0 0 0 0";
    line += stamp(scan->stamp_ns) + " bag" + stamp(scan->stamp_ns) + "\n";
    f << line;
  }
}

TEST(ReplayBag, BagAndEquivalentCarmenLogGiveIdenticalTrajectories) {
  if (!have_mit()) GTEST_SKIP() << "no " << kData;
  const fs::path tmp = fs::path(AGRILOC_TEST_TMP) / "equivalent";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const std::string log = (tmp / "equivalent.clf").string();
  write_equivalent_log(kMcapBag, log);
  const std::string common =
      " --map " + kMap + " " + kStart + " --max-scans " + std::to_string(kScans) + " --seed 7 --quiet";
  std::string out;
  ASSERT_EQ(run("replay --log " + log + " --out " + (tmp / "log.tum").string() + common, &out), 0) << out;
  ASSERT_EQ(run("replay --bag " + kMcapBag + " --out " + (tmp / "mcap.tum").string() + common, &out), 0) << out;
  ASSERT_EQ(run("replay --bag " + kSqliteBag + " --odom-topic /tf --out " + (tmp / "db3.tum").string() + common, &out),
            0)
      << out;
  const std::string a = slurp((tmp / "log.tum").string());
  const std::string b = slurp((tmp / "mcap.tum").string());
  const std::string c = slurp((tmp / "db3.tum").string());
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), kScans);
  EXPECT_EQ(a, b);
  EXPECT_EQ(b, c);
}

TEST(ReplayBag, WrongFilesAreOneErrorLine) {
  std::string out;
  const std::string tmp = std::string(AGRILOC_TEST_TMP);
  fs::create_directories(tmp);
  const std::string not_bag = tmp + "/lines.db3";
  {
    std::ofstream f(not_bag);
    for (int i = 0; i < 200; ++i) f << "FLASER 3 1 2 3 0 0 0 0 0 0 1.0 host 1.0\n";
  }
  for (const std::string& path : {not_bag, kData + "/mit-csail.clf", tmp + "/does-not-exist.mcap"}) {
    EXPECT_EQ(run("replay --map " + kMap + " --bag " + path + " --out " + tmp + "/x.tum --initial-pose 0,0,0", &out),
              1)
        << path;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_NE(out.find("error:"), std::string::npos) << out;
    EXPECT_EQ(run("bag info " + path, &out), 1) << path;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  }
  EXPECT_EQ(run("replay --map " + kMap + " --bag " + kMcapBag + " --out " + tmp + "/x.tum", &out), 2);
  EXPECT_NE(out.find("carries no reference pose"), std::string::npos) << out;
  EXPECT_EQ(run("replay --map " + kMap + " --bag " + kMcapBag + " --scan-topic /nope --initial-pose 0,0,0 --out " +
                    tmp + "/x.tum",
                &out),
            1);
  EXPECT_NE(out.find("no topic /nope"), std::string::npos) << out;
}

}  // namespace
