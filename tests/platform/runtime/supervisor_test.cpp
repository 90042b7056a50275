#include "agriloc/runtime/supervisor.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::runtime {
namespace {

constexpr std::int64_t kMs = 1'000'000;

class FakeNotifySink final : public NotifySink {
 public:
  void notify(const char* state) noexcept override { messages.emplace_back(state); }
  [[nodiscard]] int count(const std::string& s) const {
    int n = 0;
    for (const auto& m : messages) n += m == s ? 1 : 0;
    return n;
  }
  std::vector<std::string> messages;
};

TEST(Supervisor, PingsOnlyWhileEveryThreadProgresses) {
  log_set_output_fd(-1);  // the stall message is expected; keep test output clean
  FakeNotifySink sink;
  Supervisor sup(sink, SupervisorConfig{100 * kMs, 1000 * kMs});
  Heartbeat a;
  Heartbeat b;
  std::int64_t now = 0;
  sup.watch("scip", a, now);
  sup.watch("estimator", b, now);
  for (int i = 0; i < 5; ++i) {  // both beat every 50 ms
    now += 50 * kMs;
    a.beat();
    b.beat();
    EXPECT_TRUE(sup.tick(now));
  }
  EXPECT_EQ(sink.count("WATCHDOG=1"), 5);
  // estimator stalls: pings continue until the stall timeout, then stop.
  int pings_during_stall = 0;
  for (int i = 0; i < 6; ++i) {
    now += 50 * kMs;
    a.beat();
    if (sup.tick(now)) ++pings_during_stall;
  }
  EXPECT_EQ(pings_during_stall, 2);  // at +50 and +100 ms; from +150 ms the ping is withheld
  EXPECT_STREQ(sup.stalled(), "estimator");
  // It recovers: pings resume.
  now += 50 * kMs;
  a.beat();
  b.beat();
  EXPECT_TRUE(sup.tick(now));
  EXPECT_EQ(sup.stalled(), nullptr);
  log_set_output_fd(2);
}

// With real threads: a worker that stops beating stops the pings.
TEST(Supervisor, StalledRealThreadStopsPings) {
  log_set_output_fd(-1);
  FakeNotifySink sink;
  Supervisor sup(sink, SupervisorConfig{80 * kMs, 1000 * kMs});
  Heartbeat hb;
  std::atomic<bool> stall{false};
  std::atomic<bool> quit{false};
  std::thread worker([&] {
    while (!quit.load()) {
      if (!stall.load()) hb.beat();
      sleep_ns(5 * kMs);
    }
  });
  sup.watch("estimator", hb, monotonic_ns());
  int before = 0;
  for (int i = 0; i < 10; ++i) {
    sleep_ns(20 * kMs);
    before += sup.tick(monotonic_ns()) ? 1 : 0;
  }
  stall.store(true);
  sleep_ns(200 * kMs);
  int after = 0;
  for (int i = 0; i < 10; ++i) {
    sleep_ns(20 * kMs);
    after += sup.tick(monotonic_ns()) ? 1 : 0;
  }
  quit.store(true);
  worker.join();
  EXPECT_EQ(before, 10);
  EXPECT_EQ(after, 0);
  log_set_output_fd(2);
}

TEST(Supervisor, FormatStatus) {
  StatusSummary s;
  s.state = LocalizationState::kTracking;
  s.scan_rate_hz = 40.0;
  s.odom_rate_hz = 50.0;
  s.std_xy_m = 0.031;
  s.std_yaw_rad = 0.0157;
  s.deadline_misses = 2;
  char buf[200];
  format_status(s, buf);
  EXPECT_STREQ(buf, "tracking | scan 40.0 Hz | odom 50.0 Hz | std 0.031 m 0.9 deg | misses 2 | drops 0");
  s.scan_lost = true;
  s.odom_stale = true;
  s.state = LocalizationState::kLost;
  s.degrade_level = 1;
  s.beam_stride = 2;
  format_status(s, buf);
  EXPECT_STREQ(buf, "LOST | scan LOST | odom STALE | std 0.031 m 0.9 deg | misses 2 | drops 0 | degraded 1: beams 1/2");
  s.degrade_level = 4;
  s.beam_stride = 4;
  s.particle_limit = 500;
  s.ndt_skipped = true;
  s.scan_lost = false;
  format_status(s, buf);
  EXPECT_STREQ(buf, "LOST | scan 40.0 Hz | odom STALE | std 0.031 m 0.9 deg | misses 2 | drops 0 | degraded 4: beams "
                    "1/4, particles 500, NDT off");
  char tiny[8];
  EXPECT_EQ(format_status(s, tiny), 7u);
}

// READY=1 / STATUS= / WATCHDOG=1 through the real sd_notify with a NOTIFY_SOCKET we own.
TEST(Supervisor, ReadyStatusOverNotifySocket) {
  const std::string path = "/tmp/agriloc_notify_" + std::to_string(::getpid());
  ::unlink(path.c_str());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  timeval tv{1, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);

  SdNotifySink sink;
  Supervisor sup(sink, SupervisorConfig{1000 * kMs, 100 * kMs});
  Heartbeat hb;
  sup.watch("scip", hb, 0);
  sup.ready("uninitialized | scan 0.0 Hz");
  hb.beat();
  sup.tick(10 * kMs);
  sup.status("tracking | scan 40.0 Hz", 500 * kMs);
  sup.status("tracking | scan 40.0 Hz", 510 * kMs);  // unchanged within the period: not sent
  sup.stopping();

  std::vector<std::string> got;
  char buf[512];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n <= 0) break;
    got.emplace_back(buf, static_cast<std::size_t>(n));
    if (got.back() == "STOPPING=1") break;
  }
  ::unsetenv("NOTIFY_SOCKET");
  ::close(fd);
  ::unlink(path.c_str());
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0], "READY=1\nSTATUS=uninitialized | scan 0.0 Hz");
  EXPECT_EQ(got[1], "WATCHDOG=1");
  EXPECT_EQ(got[2], "STATUS=tracking | scan 40.0 Hz");
  EXPECT_EQ(got[3], "STOPPING=1");
}

}  // namespace
}  // namespace agriloc::runtime
