#include "agriloc/runtime/state_file.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace agriloc::runtime {
namespace {

namespace fs = std::filesystem;

SavedPose sample_pose(double k = 1.0) {
  SavedPose p;
  p.stamp_ns = 1'700'000'000'123'456'789;
  p.written_wall_ns = 1'700'000'000'200'000'000;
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
  EXPECT_NE(r.error().message.find("/var/lib/agriloc/pose.yaml:5: unknown key 'q'"), std::string::npos)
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
