#include "agriloc/runtime/state_file.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace agriloc::runtime {
namespace {

namespace fs = std::filesystem;

SavedPose sample_pose(double k = 1.0) {
  SavedPose p;
  p.stamp_ns = 1'700'000'000'123'456'789;
  p.good_wall_ns = 1'700'000'000'150'000'000;
  p.written_wall_ns = 1'700'000'000'200'000'000;
  p.map_hash = 0x0123456789abcdefULL;
  p.map_T_base = {12.5 * k, -3.25, 1.25};
  p.cov = {0.01, 0.001, 0.0, 0.001, 0.02, 0.0, 0.0, 0.0, 0.002};
  return p;
}

std::string formatted(const SavedPose& p) {
  char buf[1024];
  const std::size_t n = format_state(p, buf, sizeof(buf));
  return std::string(buf, n);
}

fs::path temp_dir(const char* name) {
  fs::path d = fs::temp_directory_path() / (std::string("agriloc_state_") + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(StateFile, RoundTripIsExact) {
  const SavedPose p = sample_pose();
  const auto r = parse_state(formatted(p), "mem");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->stamp_ns, p.stamp_ns);
  EXPECT_EQ(r->written_wall_ns, p.written_wall_ns);
  EXPECT_EQ(r->good_wall_ns, p.good_wall_ns);
  EXPECT_EQ(r->map_hash, p.map_hash);
  EXPECT_EQ(r->map_T_base.x, p.map_T_base.x);
  EXPECT_EQ(r->map_T_base.yaw, p.map_T_base.yaw);
  EXPECT_EQ(r->cov, p.cov);
}

TEST(StateFile, EveryTruncationIsRejected) {
  const std::string text = formatted(sample_pose());
  for (std::size_t n = 0; n < text.size(); ++n) {
    const auto r = parse_state(std::string_view(text).substr(0, n), "cut");
    EXPECT_FALSE(r) << "accepted a file cut at byte " << n;
  }
}

TEST(StateFile, EveryBitFlipInTheDataIsRejected) {
  const std::string text = formatted(sample_pose());
  const std::size_t checksum_at = text.find("checksum:");
  std::size_t accepted = 0;
  for (std::size_t i = text.find('\n') + 1; i < checksum_at; ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string t = text;
      t[i] = static_cast<char>(t[i] ^ (1 << bit));
      if (parse_state(t, "flip")) ++accepted;
    }
  }
  EXPECT_EQ(accepted, 0u);
}

TEST(StateFile, MessagesNameFileLineAndProblem) {
  std::string t = formatted(sample_pose());
  t.replace(t.find("x: "), 3, "q: ");
  const auto r = parse_state(t, "/var/lib/agriloc/pose.yaml");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/var/lib/agriloc/pose.yaml:7: unknown key 'q'"), std::string::npos)
      << r.error().message;
  const auto empty = parse_state("", "f");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("no checksum"), std::string::npos);
}

TEST(StateFile, AsymmetricCovarianceRejectedEvenWithValidChecksum) {
  SavedPose p = sample_pose();
  p.cov[1] = 0.5;  // cov[3] stays 0.001
  const auto r = parse_state(formatted(p), "f");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("symmetric"), std::string::npos);
}

TEST(StateFile, WriterReplacesAtomicallyAndLoads) {
  const fs::path d = temp_dir("writer");
  StateFileWriter w((d / "pose.yaml").string());
  ASSERT_EQ(w.write(sample_pose(1.0)), 0);
  ASSERT_EQ(w.write(sample_pose(2.0)), 0);
  const auto r = load_state_file(w.path());
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_DOUBLE_EQ(r->map_T_base.x, 25.0);
  EXPECT_FALSE(fs::exists(d / "pose.yaml.tmp"));
  const auto missing = load_state_file((d / "nope.yaml").string());
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, StateFileErrc::kMissing);
  StateFileWriter bad((d / "no_such_dir" / "pose.yaml").string());
  EXPECT_NE(bad.write(sample_pose()), 0);
  fs::remove_all(d);
}

TEST(StateFile, ResolveStartPose) {
  const fs::path d = temp_dir("resolve");
  RuntimeParams p;
  p.state_file = (d / "pose.yaml").string();
  p.initial_pose = {1.0, 2.0, 0.5};
  p.initial_pose_std = {0.1, 0.2, 0.3};
  const std::int64_t now = sample_pose().written_wall_ns + 10 * kNsPerSecond;

  StartPose s = resolve_start_pose(p, now);  // no file
  EXPECT_EQ(s.source, StartPoseSource::kConfigured);
  EXPECT_DOUBLE_EQ(s.map_T_base.y, 2.0);
  EXPECT_NEAR(s.cov[8], 0.09, 1e-12);

  StateFileWriter w(p.state_file);
  ASSERT_EQ(w.write(sample_pose()), 0);
  s = resolve_start_pose(p, now);
  EXPECT_EQ(s.source, StartPoseSource::kSaved) << s.reason;
  EXPECT_DOUBLE_EQ(s.map_T_base.x, 12.5);

  p.saved_pose_max_age_s = 5.0;  // 10 s old now
  s = resolve_start_pose(p, now);
  EXPECT_EQ(s.source, StartPoseSource::kConfigured);
  EXPECT_NE(s.reason.find("old"), std::string::npos) << s.reason;

  p.saved_pose_max_age_s = 3600.0;
  { std::ofstream(p.state_file, std::ios::trunc) << "version: 1\nx: 1\n"; }  // partial file
  p.global_localization = true;
  s = resolve_start_pose(p, now);
  EXPECT_EQ(s.source, StartPoseSource::kGlobal);
  EXPECT_NE(s.reason.find("rejected"), std::string::npos) << s.reason;
  fs::remove_all(d);
}

TEST(StateFile, VersionOneFilesStillLoad) {
  std::string t =
      "# agriloc pose state (written atomically by agrilocd)\nversion: 1\nstamp_ns: 5\nwritten_wall_ns: 7\n"
      "x: 1.5\ny: -2\nyaw: 0.5\ncov: [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.002]\n";
  char sum[32];
  std::snprintf(sum, sizeof sum, "checksum: %08x\n", crc32(t));
  const auto r = parse_state(t + sum, "v1");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->good_wall_ns, 7);  // the only time a version 1 file knows
  EXPECT_EQ(r->map_hash, 0u);
  // A version 2 file must carry both new keys.
  std::string v2 = formatted(sample_pose());
  const std::size_t at = v2.find("map_hash");
  v2.erase(at, v2.find('\n', at) + 1 - at);
  const auto bad = parse_state(v2, "v2");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("missing key 'map_hash'"), std::string::npos) << bad.error().message;
  // Absurd coordinates are corrupt, not a pose.
  SavedPose huge = sample_pose();
  huge.map_T_base.x = 1e300;
  EXPECT_FALSE(parse_state(formatted(huge), "huge"));
}

/// 4 m x 3 m at 5 cm: free, a 0.4 m trunk at (2, 1.5), an unknown strip x > 3.5 m.
OccupancyGrid plantation_patch() {
  OccupancyGrid g(80, 60, 0.05, Pose2{0.0, 0.0, 0.0});
  for (int r = 0; r < 60; ++r) {
    for (int c = 0; c < 80; ++c) {
      const double x = (c + 0.5) * 0.05;
      const double y = (r + 0.5) * 0.05;
      std::int8_t v = OccupancyGrid::kFree;
      if (std::hypot(x - 2.0, y - 1.5) < 0.2) v = OccupancyGrid::kOccupied;
      if (x > 3.5) v = OccupancyGrid::kUnknown;
      g.data()[g.index(c, r)] = v;
    }
  }
  return g;
}

TEST(StateFile, PoseOnMapChecks) {
  const OccupancyGrid g = plantation_patch();
  EXPECT_EQ(check_pose_on_map(g, {1.0, 1.0, 0.0}), PoseOnMap::kOk);
  EXPECT_EQ(check_pose_on_map(g, {2.0, 1.5, 0.0}), PoseOnMap::kInObstacle);   // in the trunk
  EXPECT_EQ(check_pose_on_map(g, {2.3, 1.5, 0.0}), PoseOnMap::kInObstacle);   // 0.1 m from its bark
  EXPECT_EQ(check_pose_on_map(g, {2.4, 1.5, 0.0}), PoseOnMap::kOk);           // 0.2 m from it
  EXPECT_EQ(check_pose_on_map(g, {3.8, 1.0, 0.0}), PoseOnMap::kUnknown);
  EXPECT_EQ(check_pose_on_map(g, {-0.1, 1.0, 0.0}), PoseOnMap::kOffMap);
  EXPECT_EQ(check_pose_on_map(g, {1e300, 1.0, 0.0}), PoseOnMap::kOffMap);
  EXPECT_EQ(check_pose_on_map(g, {std::nan(""), 1.0, 0.0}), PoseOnMap::kNotFinite);
  EXPECT_EQ(check_pose_on_map(g, {1.0, 1.0, INFINITY}), PoseOnMap::kNotFinite);
  OccupancyGrid other = g;
  other.data()[0] = OccupancyGrid::kOccupied;
  EXPECT_NE(map_hash(g), map_hash(other));
  EXPECT_EQ(map_hash(g), map_hash(plantation_patch()));
}

TEST(StateFile, ResumeIsCheckedAgainstTheMapAndTheAgeOfTheGoodPose) {
  const fs::path d = temp_dir("resume_map");
  const OccupancyGrid g = plantation_patch();
  RuntimeParams p;
  p.state_file = (d / "pose.yaml").string();
  p.initial_pose = {1.0, 1.0, 0.0};
  p.saved_pose_max_age_s = 600.0;
  StateFileWriter w(p.state_file);
  SavedPose good = sample_pose();
  good.map_T_base = {0.5, 2.5, 0.25};
  good.map_hash = map_hash(g);
  const std::int64_t now = good.good_wall_ns + 30 * kNsPerSecond;
  const auto resume = [&](const SavedPose& sp) {
    EXPECT_EQ(w.write(sp), 0);
    return resolve_start_pose(p, now, g);
  };
  StartPose s = resume(good);
  EXPECT_EQ(s.source, StartPoseSource::kSaved) << s.reason;
  EXPECT_NE(s.reason.find("good 30 s ago"), std::string::npos) << s.reason;

  SavedPose v = good;
  v.map_T_base = {2.0, 1.5, 0.0};  // inside the trunk
  s = resume(v);
  EXPECT_EQ(s.source, StartPoseSource::kConfigured);
  EXPECT_NE(s.reason.find("inside an obstacle"), std::string::npos) << s.reason;
  v.map_T_base = {-40.0, 1.5, 0.0};
  EXPECT_NE(resume(v).reason.find("off the map"), std::string::npos);
  v.map_T_base = {3.8, 1.5, 0.0};
  EXPECT_NE(resume(v).reason.find("unknown cell"), std::string::npos);

  v = good;
  v.map_hash ^= 1;
  s = resume(v);
  EXPECT_EQ(s.source, StartPoseSource::kConfigured);
  EXPECT_NE(s.reason.find("another map"), std::string::npos) << s.reason;

  v = good;
  v.map_hash = 0;  // a version 1 file: no hash, still checked on the map
  EXPECT_EQ(resume(v).source, StartPoseSource::kSaved);

  // Written a second ago, but good 20 minutes ago (lost since): too old.
  v = good;
  v.good_wall_ns = now - 1200 * kNsPerSecond;
  v.written_wall_ns = now - kNsPerSecond;
  s = resume(v);
  EXPECT_EQ(s.source, StartPoseSource::kConfigured);
  EXPECT_NE(s.reason.find("1200 s old"), std::string::npos) << s.reason;
  // From the future (a clock stepped back by an hour).
  v.good_wall_ns = now + 3600 * kNsPerSecond;
  EXPECT_EQ(resume(v).source, StartPoseSource::kConfigured);
  fs::remove_all(d);
}

TEST(StateFile, ConfiguredInitialPoseOffTheMapIsAStartUpError) {
  const OccupancyGrid g = plantation_patch();
  RuntimeParams p;  // no state file
  p.initialize_at_saved_pose = false;
  const auto error_for = [&](std::array<double, 3> pose) -> std::string {
    p.initial_pose = pose;
    try {
      (void)resolve_start_pose(p, 0, g);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_for({1.0, 1.0, 0.0}), "");
  EXPECT_EQ(error_for({3.8, 1.0, 0.0}), "");  // unknown cell: allowed, said in the reason
  for (const auto& [pose, what] : std::vector<std::pair<std::array<double, 3>, std::string>>{
           {{2.0, 1.5, 0.0}, "inside an obstacle"},
           {{50.0, 1.5, 0.0}, "off the map"},
           {{1e300, 0.0, 0.0}, "off the map"},
           {{std::nan(""), 0.0, 0.0}, "not finite"}}) {
    const std::string e = error_for(pose);
    EXPECT_NE(e.find("daemon.initial_pose"), std::string::npos) << e;
    EXPECT_NE(e.find(what), std::string::npos) << e;
    EXPECT_NE(e.find("80 x 60 cells"), std::string::npos) << e;
  }
  p.global_localization = true;  // the configured pose is not used
  EXPECT_EQ(error_for({50.0, 1.5, 0.0}), "");
}

// A child rewrites the state file in a tight loop; the parent SIGKILLs it at
// seeded random moments. After every kill the file must parse to a valid pose
// (one of the poses the child wrote), never be corrupt or partial.
TEST(StateFile, SurvivesSigkillAtRandomMoments) {
  const fs::path d = temp_dir("kill");
  const std::string path = (d / "pose.yaml").string();
  {
    StateFileWriter w(path);
    ASSERT_EQ(w.write(sample_pose(0.0)), 0);  // a valid file exists before the first kill
  }
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> delay_us(0, 30'000);
  constexpr int kKills = 40;
  for (int k = 0; k < kKills; ++k) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      StateFileWriter w(path);
      for (std::uint64_t i = 1;; ++i) {
        SavedPose p = sample_pose(static_cast<double>(i));
        p.stamp_ns += static_cast<StampNs>(i);
        if (w.write(p) != 0) ::_exit(3);
      }
    }
    ::usleep(static_cast<useconds_t>(delay_us(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "writer failed on its own, status " << status;
    const auto r = load_state_file(path);
    ASSERT_TRUE(r) << "after kill " << k << ": " << r.error().message;
    const double i = r->map_T_base.x / 12.5;
    EXPECT_NEAR(i, std::round(i), 1e-9);  // exactly one of the written poses
  }
  fs::remove_all(d);
}

}  // namespace
}  // namespace agriloc::runtime
