// Two processes over loopback UDP (domain 19): agriloc's Publisher here, dds_test_peer as
// the ROS-side consumer. Checks that a stalled (SIGSTOPped) reliable tf subscriber never
// blocks the publishing thread, and that `agriloc echo`'s engine in another process prints
// the latched pose.

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "agriloc/dds/publisher.hpp"
#include "dds_test_util.hpp"

extern char** environ;

namespace agriloc::dds {
namespace {

constexpr std::int64_t kDomain = 19;
// "Does not block": a write to a subscriber that never acks returns (the
// writer's max_blocking_time is 2 ms); the bound only catches a write that hangs.
constexpr double kMaxWriteS = 10.0;
constexpr int kWrites = 3000;

/// A child process with its stdout on a pipe.
class Peer {
 public:
  explicit Peer(std::vector<std::string> args) {
    int fds[2];
    if (pipe(fds) != 0) return;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
    posix_spawn_file_actions_addclose(&fa, fds[0]);
    std::vector<char*> argv;
    args.insert(args.begin(), DDS_TEST_PEER);
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, DDS_TEST_PEER, &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
  }
  ~Peer() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      kill(pid_, SIGCONT);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ != nullptr) fclose(out_);
  }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;
  /// Next line of the child's stdout (blocking until it writes one or exits).
  std::string line() {
    char buf[1024];
    if (out_ == nullptr || std::fgets(buf, sizeof buf, out_) == nullptr) return {};
    std::string s(buf);
    if (!s.empty() && s.back() == '\n') s.pop_back();
    return s;
  }
  int wait_exit() {
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  pid_t pid_{-1};
  std::FILE* out_{nullptr};
};

TEST(DdsProcess, StalledReliableSubscriberDoesNotBlockThePublisher) {
  const std::string ns = test::unique_ns("stalled");
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  auto pub = Publisher::create(p, MapBounds{0, 0, 100, 100}, 10);
  ASSERT_TRUE(pub) << pub.error();
  Peer peer({"tf-reader", std::to_string(kDomain), ns});
  ASSERT_GT(peer.pid(), 0);
  ASSERT_EQ(peer.line(), "matched");
  ASSERT_EQ(kill(peer.pid(), SIGSTOP), 0);  // alive for discovery (lease 10 s) but never acks

  double worst_s = 0.0;
  for (int i = 0; i < kWrites; ++i) {
    PoseEstimate e;
    e.stamp_ns = (i + 1) * 25'000'000LL;
    e.map_T_base = {1.0, 2.0, 0.0};
    e.state = LocalizationState::kTracking;
    const auto t0 = std::chrono::steady_clock::now();
    (*pub)->publish_pose(e, Pose2{});
    worst_s = std::max(worst_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const PublisherStats s = (*pub)->stats();
  std::printf("[ dds_process ] %d pose+tf writes to a stopped subscriber: worst %.3f ms, %llu timeouts\n",
              kWrites, worst_s * 1e3, static_cast<unsigned long long>(s.write_timeouts));
  EXPECT_LT(worst_s, kMaxWriteS);
  EXPECT_EQ(s.amcl_pose_written + s.tf_written + s.write_timeouts, 2U * kWrites);
  EXPECT_EQ(s.write_errors, 0U);
}

TEST(DdsProcess, EchoInAnotherProcessPrintsTheLatchedPose) {
  const std::string ns = test::unique_ns("echo");
  DdsParams p;
  p.domain_id = kDomain;
  p.ros_namespace = ns;
  auto pub = Publisher::create(p, MapBounds{0, 0, 100, 100}, 10);
  ASSERT_TRUE(pub) << pub.error();
  PoseEstimate e;
  e.stamp_ns = 12 * kNsPerSecond + 500'000'000;
  e.map_T_base = {4.25, -3.5, 0.75};
  e.state = LocalizationState::kTracking;
  e.cov = {0.04, 0, 0, 0, 0.09, 0, 0, 0, 0.01};
  (*pub)->publish_pose(e, Pose2{});  // before the peer exists: it must get the latched sample
  Peer peer({"echo", "amcl_pose", std::to_string(kDomain), ns, "1", "8"});
  EXPECT_EQ(peer.line(),
            "amcl_pose t=12.500000000 frame=map x=4.250 y=-3.500 yaw=0.7500 std_x=0.200 std_y=0.300 std_yaw=0.1000");
  EXPECT_EQ(peer.wait_exit(), 0);
}

}  // namespace
}  // namespace agriloc::dds
