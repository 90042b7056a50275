// ScipDriver never blocks its thread: a sensor that goes silent (at connect,
// during the handshake, mid-stream, over TCP or a pty) is reported long before
// any reply timeout, every poll() returns by its own timeout, shutdown() is
// bounded in every state, and a persistent error status backs off and is
// logged with its real code. Times are only hang bounds (>= 10x the promise);
// the "reported in time" checks are orderings of events (the silence is
// reported while no reply timeout has yet passed).
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "agriloc/scip/driver.hpp"
#include "agriloc/scip/fake.hpp"

namespace agriloc::scip {
namespace {

constexpr double kHangBoundS = 3.0;  // >= 10x every bound promised below

double since_s(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Sink final : LogSink {
  std::vector<std::string> lines;
  void log(LogLevel, const char* m) noexcept override { lines.emplace_back(m); }
  [[nodiscard]] int count(const std::string& what) const {
    int n = 0;
    for (const auto& l : lines) n += l.find(what) != std::string::npos ? 1 : 0;
    return n;
  }
  [[nodiscard]] std::string first(const std::string& what) const {
    for (const auto& l : lines) {
      if (l.find(what) != std::string::npos) return l;
    }
    return {};
  }
};

/// A TCP listener that lets clients connect (kernel backlog) and never answers.
struct SilentTcp {
  int fd{-1};
  int port{0};
  SilentTcp() {
    fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(fd, 4), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
  }
  ~SilentTcp() { ::close(fd); }
};

/// A pty whose master side never writes (a hung USB sensor).
struct SilentPty {
  int master{-1};
  std::string slave;
  SilentPty() {
    master = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    EXPECT_GE(master, 0);
    EXPECT_EQ(::grantpt(master), 0);
    EXPECT_EQ(::unlockpt(master), 0);
    slave = ::ptsname(master);
  }
  ~SilentPty() { ::close(master); }
};

ScipParams silent_params(double timeout_s) {
  ScipParams p;
  p.transport = TransportKind::kTcp;
  p.host = "127.0.0.1";
  p.timeout_s = timeout_s;
  p.reconnect_min_s = 0.05;
  p.reconnect_max_s = 0.2;
  p.tm_samples = 2;
  return p;
}

/// Poll in 50 ms slices until `done` or the hang bound; every slice must
/// return long before a reply timeout would have passed.
template <class Done>
bool poll_until(ScipDriver& d, Done done, double max_slice_s) {
  static DriverScan out;
  const auto t0 = std::chrono::steady_clock::now();
  while (since_s(t0) < kHangBoundS * 3) {
    const auto s0 = std::chrono::steady_clock::now();
    (void)d.poll(out, 50);
    EXPECT_LT(since_s(s0), max_slice_s) << "poll() outlived its timeout";
    if (done()) return true;
  }
  return false;
}

TEST(ScipDeadlines, SilentTcpSensorIsReportedBeforeAnyReplyTimeout) {
  SilentTcp srv;
  ScipParams p = silent_params(20.0);  // a reply timeout far beyond the test
  p.port = srv.port;
  Sink sink;
  ScipDriver d(p, &sink);
  ASSERT_TRUE(poll_until(d, [&] { return d.health().silences > 0; }, 1.0));
  const ScipHealth h = d.health();
  EXPECT_EQ(h.timeouts + h.connect_failures, 0u);  // reported first, not after the QT timeout
  EXPECT_TRUE(h.silent);
  EXPECT_EQ(h.connects, 0u);
  const std::string line = sink.first("sensor silent");
  EXPECT_NE(line.find("during handshake"), std::string::npos) << line;
  EXPECT_NE(line.find("127.0.0.1"), std::string::npos) << line;
  // Once per episode, not once per poll.
  for (int i = 0; i < 10; ++i) (void)poll_until(d, [] { return true; }, 1.0);
  EXPECT_EQ(d.health().silences, 1u);
  const auto t0 = std::chrono::steady_clock::now();
  d.shutdown();
  EXPECT_LT(since_s(t0), kHangBoundS);
}

TEST(ScipDeadlines, SilentPtyIsReportedAndEveryPollReturnsOnTime) {
  SilentPty pty;
  ScipParams p = silent_params(20.0);
  p.transport = TransportKind::kTty;
  p.device = pty.slave;
  Sink sink;
  ScipDriver d(p, &sink);
  ASSERT_TRUE(poll_until(d, [&] { return d.health().silences > 0; }, 1.0));
  EXPECT_EQ(d.health().connect_failures, 0u);
  EXPECT_EQ(sink.count("sensor silent"), 1);
  const auto t0 = std::chrono::steady_clock::now();
  d.shutdown();
  EXPECT_LT(since_s(t0), kHangBoundS);
}

TEST(ScipDeadlines, SilentHandshakeFailsAfterTheReplyTimeoutsAndRetries) {
  SilentTcp srv;
  ScipParams p = silent_params(0.1);
  p.port = srv.port;
  Sink sink;
  ScipDriver d(p, &sink);
  ASSERT_TRUE(poll_until(d, [&] { return d.health().connect_failures >= 3 && d.health().silences > 0; }, 1.0));
  EXPECT_EQ(d.health().connects, 0u);
  EXPECT_EQ(d.health().silences, 1u);  // one episode across the retries
  EXPECT_NE(sink.first("sensor silent").find("127.0.0.1"), std::string::npos);
}

TEST(ScipDeadlines, SensorGoingSilentMidStreamIsReportedAndRecovers) {
  SyntheticScans scans;
  FakeConfig cfg;
  cfg.speed = 4.0;
  cfg.faults.stall_every = 20;
  cfg.faults.stall_ms = 1500;
  FakeHokuyo fake(cfg, scans, monotonic_now_ns());
  FakeServer server(fake, {});
  std::string err;
  ASSERT_TRUE(server.start(err)) << err;
  ScipParams p = silent_params(5.0);  // no-scan timeout beyond the stall: only the silence report fires
  p.port = server.port();
  Sink sink;
  ScipDriver d(p, &sink);
  ASSERT_TRUE(poll_until(d, [&] { return d.health().silences > 0; }, 1.0));
  EXPECT_EQ(d.health().timeouts, 0u);
  EXPECT_NE(sink.first("sensor silent").find("during stream"), std::string::npos);
  // The stall ends: scans resume on the same connection and the episode is closed.
  const std::uint64_t before = d.health().scans;
  ASSERT_TRUE(poll_until(d, [&] { return d.health().scans > before + 3; }, 1.0));
  EXPECT_FALSE(d.health().silent);
  EXPECT_EQ(sink.count("answering again"), 1);
  EXPECT_EQ(d.health().connects, 1u);
  const auto t0 = std::chrono::steady_clock::now();
  d.shutdown();
  EXPECT_LT(since_s(t0), kHangBoundS);
  server.stop();
}

TEST(ScipDeadlines, ShutdownIsBoundedInEveryState) {
  // Streaming from a live fake, streaming from a fake that stalled, waiting
  // for a reconnect, and in the middle of a silent handshake.
  for (int state = 0; state < 4; ++state) {
    SCOPED_TRACE(state);
    SyntheticScans scans;
    FakeConfig cfg;
    cfg.speed = 4.0;
    if (state == 1) {
      cfg.faults.stall_every = 3;
      cfg.faults.stall_ms = 10'000;
    }
    FakeHokuyo fake(cfg, scans, monotonic_now_ns());
    auto server = std::make_unique<FakeServer>(fake, FakeServerConfig{});
    std::string err;
    ASSERT_TRUE(server->start(err)) << err;
    SilentTcp silent;
    ScipParams p = silent_params(20.0);
    p.port = state == 3 ? silent.port : server->port();
    ScipDriver d(p, nullptr);
    static DriverScan out;
    if (state <= 2) {
      ASSERT_TRUE(poll_until(d, [&] { return d.health().scans >= 3; }, 1.0));
    }
    if (state == 1 || state == 3) {
      ASSERT_TRUE(poll_until(d, [&] { return d.health().silent; }, 1.0));
    }
    if (state == 2) {
      server.reset();
      ASSERT_TRUE(poll_until(d, [&] { return !d.health().connected; }, 1.0));
    }
    const auto t0 = std::chrono::steady_clock::now();
    d.shutdown();
    EXPECT_LT(since_s(t0), kHangBoundS);
    EXPECT_FALSE(d.health().connected);
  }
}

TEST(ScipDeadlines, PersistentErrorStatusBacksOffAndLogsTheRealCode) {
  SyntheticScans scans;
  FakeConfig cfg;
  cfg.speed = 4.0;
  cfg.faults.status_every = 1;  // every frame is replaced by status 50
  FakeHokuyo fake(cfg, scans, monotonic_now_ns());
  FakeServer server(fake, {});
  std::string err;
  ASSERT_TRUE(server.start(err)) << err;
  ScipParams p = silent_params(1.0);
  p.port = server.port();
  p.reconnect_min_s = 0.01;
  p.reconnect_max_s = 0.08;
  Sink sink;
  ScipDriver d(p, &sink);
  std::vector<std::int64_t> backoffs;
  ASSERT_TRUE(poll_until(
      d,
      [&] {
        const std::int64_t b = d.health().backoff_ms;
        if (backoffs.empty() || backoffs.back() != b) backoffs.push_back(b);
        return d.health().status_errors >= 8;
      },
      1.0));
  // The delay doubles from reconnect_min_s and stops at reconnect_max_s (polls
  // sample it, so a loaded host may skip a step: only doublings are seen).
  std::int64_t top = 0;
  for (std::size_t i = 0; i < backoffs.size(); ++i) {
    const std::int64_t b = backoffs[i];
    EXPECT_TRUE(b == 0 || b == 10 || b == 20 || b == 40 || b == 80) << b;
    if (i > 0 && b != 0) {
      EXPECT_GE(b, backoffs[i - 1]) << "the backoff shrank without a good scan";
    }
    top = std::max(top, b);
  }
  EXPECT_EQ(top, 80);
  EXPECT_EQ(d.health().scans, 0u);
  EXPECT_EQ(d.health().last_status[0], '5');
  EXPECT_EQ(d.health().last_status[1], '0');
  const std::string line = sink.first("in a row");
  EXPECT_NE(line.find("last error status 50"), std::string::npos) << line;
  EXPECT_NE(sink.first("error statuses").find("last status 50"), std::string::npos);
  EXPECT_GE(sink.count("next stream restart in 0.08 s"), 1);
  server.stop();
}

}  // namespace
}  // namespace agriloc::scip
