// ScipDriver end to end against the in-process fake: round trips over TCP
// loopback and a pty, the urg_sim imitation, every injected fault, port busy,
// unplug/replug, selection by serial, and no heap allocation per scan.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "agriloc/scip/driver.hpp"
#include "agriloc/scip/fake.hpp"
#include "alloc_counter.hpp"

namespace agriloc::scip {
namespace {

constexpr double kSpeed = 4.0;  // 160 Hz: fast tests, same code paths

/// A fake sensor serving SyntheticScans on its own thread.
struct Rig {
  SyntheticScans scans;
  std::unique_ptr<FakeHokuyo> fake;
  std::unique_ptr<FakeServer> server;
  StampNs clock_base_ns{0};  ///< monotonic time at which the fake's sensor clock read clock_start_ms

  explicit Rig(FakeConfig cfg = {}, FakeServerConfig scfg = {}) {
    if (cfg.speed == 1.0) cfg.speed = kSpeed;
    clock_base_ns = monotonic_now_ns();
    fake = std::make_unique<FakeHokuyo>(cfg, scans, clock_base_ns);
    server = std::make_unique<FakeServer>(*fake, scfg);
    std::string err;
    const auto ok = server->start(err);
    EXPECT_TRUE(ok) << err;
  }
  ~Rig() {
    if (server) server->stop();
  }
};

ScipParams tcp_params(const Rig& r) {
  ScipParams p;
  p.transport = TransportKind::kTcp;
  p.host = "127.0.0.1";
  p.port = r.server->port();
  p.timeout_s = 0.3;
  p.reconnect_min_s = 0.05;
  p.reconnect_max_s = 0.2;
  p.tm_samples = 3;
  return p;
}

std::string temp_dir() {
  char tmpl[] = "/tmp/scip_test_XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  EXPECT_NE(d, nullptr);
  return d == nullptr ? std::string("/tmp") : std::string(d);
}

struct Sink final : LogSink {
  std::vector<std::string> lines;
  void log(LogLevel, const char* m) noexcept override { lines.emplace_back(m); }
};

/// The synthetic scan index whose pattern `s` shows, or -1 if none does
/// (a corrupt scan would match no index).
long match_synthetic(const DriverScan& s, bool check_all = true) {
  for (long k = 0; k < 20000; ++k) {
    bool ok = true;
    for (int i = 0; i < s.scan.count && ok; ++i) {
      if (!check_all && i > 20) break;
      const std::uint32_t want = SyntheticScans::range_at(static_cast<std::uint64_t>(k), i);
      const float r = s.scan.ranges_m[static_cast<std::size_t>(i)];
      if (want == 1) {
        ok = std::isinf(r) && r > 0 && s.codes[static_cast<std::size_t>(i)] == StepCode::kNoObject;
      } else if (want == 2) {
        ok = std::isinf(r) && r < 0 && s.codes[static_cast<std::size_t>(i)] == StepCode::kTooNear;
      } else {
        ok = std::fabs(r - static_cast<float>(want) * 1e-3f) < 1e-6f;
      }
    }
    if (ok) return k;
  }
  return -1;
}

/// Poll until `n` scans arrived or `budget_s` passed; every scan must be intact.
int collect(ScipDriver& d, int n, double budget_s, std::vector<long>* indices = nullptr) {
  static DriverScan out;
  int got = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(budget_s);
  while (got < n && std::chrono::steady_clock::now() < end) {
    if (!d.poll(out, 50)) continue;
    ++got;
    EXPECT_EQ(out.scan.count, 1081);
    const long k = match_synthetic(out);
    EXPECT_GE(k, 0) << "corrupt scan delivered";
    if (indices != nullptr) indices->push_back(k);
  }
  return got;
}

TEST(ScipDriver, TcpRoundTripIdentityGeometryAndStamps) {
  Rig rig;
  Sink sink;
  ScipDriver d(tcp_params(rig), &sink);
  static DriverScan out;
  std::vector<DriverScan> kept;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (kept.size() < 20 && std::chrono::steady_clock::now() < end) {
    if (d.poll(out, 50)) kept.push_back(out);
  }
  ASSERT_EQ(kept.size(), 20u);
  const SensorIdentity& id = d.identity();
  EXPECT_EQ(id.serial.view(), "H0902680");
  EXPECT_EQ(id.vendor.view(), "Hokuyo Automatic Co.,Ltd.");
  EXPECT_EQ(id.firmware.view(), "1.20.02(16/Jul./2013)");
  EXPECT_EQ(id.model.view(), "UTM-30LX");
  EXPECT_EQ(id.sensor_state.view(), "Stable 000 no error.");
  EXPECT_EQ(id.dmin_mm, 23u);
  EXPECT_EQ(id.dmax_mm, 60000u);
  EXPECT_NEAR(id.step_time_s(), 60.0 / (2400.0 * 1440.0), 1e-12);
  const LaserScan& s = kept.back().scan;
  EXPECT_NEAR(s.angle_min_rad, -135.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(s.angle(1080), 135.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(s.angle_increment_rad, 0.25 * M_PI / 180.0, 1e-12);
  EXPECT_DOUBLE_EQ(s.range_max_m, 60.0);
  EXPECT_DOUBLE_EQ(s.range_min_m, 0.023);
  // Consecutive synthetic scans, consecutive sequence numbers.
  long k0 = match_synthetic(kept[0]);
  ASSERT_GE(k0, 0);
  for (std::size_t j = 1; j < kept.size(); ++j) {
    EXPECT_EQ(match_synthetic(kept[j]), k0 + static_cast<long>(j));
    EXPECT_EQ(kept[j].scan.sequence, kept[j - 1].scan.sequence + 1);
    // Stamps 25 ms / speed apart (the fake's sensor clock has 1 ms resolution).
    const double dt_ms = static_cast<double>(kept[j].scan.stamp_ns - kept[j - 1].scan.stamp_ns) / 1e6;
    EXPECT_NEAR(dt_ms, 25.0 / kSpeed, 1.6);
  }
  // The truth: the fake's sensor clock is monotonic time since clock_base_ns, so
  // the host (realtime) time of step 0 of each scan is known to 1 ms.
  const StampNs mono_to_real = realtime_now_ns() - monotonic_now_ns();
  for (std::size_t j = 5; j < kept.size(); ++j) {
    const StampNs truth = rig.clock_base_ns + static_cast<StampNs>(kept[j].sensor_time_ms) * 1'000'000 + mono_to_real;
    EXPECT_NEAR(static_cast<double>(kept[j].scan.stamp_ns - truth) / 1e6, 0.5, 2.5) << "scan " << j;
  }
  const ScipHealth h = d.health();
  EXPECT_EQ(h.connects, 1u);
  EXPECT_EQ(h.faults(), 0u);
  EXPECT_TRUE(h.streaming);
  EXPECT_FALSE(sink.lines.empty());  // "connected to ..."
  d.shutdown();
  EXPECT_FALSE(d.connected());
}

TEST(ScipDriver, SensorClockWrapKeepsStampsMonotonic) {
  FakeConfig cfg;
  cfg.clock_start_ms = 0xFFFFFF - 400;  // the 24-bit clock wraps ~0.4 s after start
  Rig rig(cfg);
  ScipDriver d(tcp_params(rig), nullptr);
  static DriverScan out;
  StampNs prev = 0;
  std::int64_t prev_unwrapped = 0;
  int got = 0;
  bool saw_wrap = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  // Within one session (a loaded machine may time out and reconnect, which
  // restarts the unwrapping): host stamps strictly increase and the unwrapped
  // sensor clock advances by whole scan periods (more than one when a frame
  // was missed), across the wrap.
  std::uint64_t session = 0;
  while (got < 150 && std::chrono::steady_clock::now() < end) {
    if (!d.poll(out, 50)) continue;
    const std::uint64_t connects = d.health().connects;
    if (got > 0 && connects == session) {
      EXPECT_GT(out.scan.stamp_ns, prev) << "scan " << got;
      const auto dsensor_ms = static_cast<double>(out.sensor_time_unwrapped_ms - prev_unwrapped);
      EXPECT_GT(dsensor_ms, 0.0) << "scan " << got;
      const double periods = dsensor_ms / (25.0 / kSpeed);
      EXPECT_NEAR(periods, std::max(1.0, std::round(periods)), 0.35) << "scan " << got;
      saw_wrap = saw_wrap || out.sensor_time_ms < 1000;
    }
    session = connects;
    prev = out.scan.stamp_ns;
    prev_unwrapped = out.sensor_time_unwrapped_ms;
    ++got;
  }
  EXPECT_EQ(got, 150);
  EXPECT_TRUE(saw_wrap);
  EXPECT_EQ(d.health().clock_wraps, 1u);
  EXPECT_EQ(d.health().clock_warps, 0u);
}

TEST(ScipDriver, PtyRoundTripWithIntensityAndClusters) {
  const std::string dir = temp_dir();
  FakeServerConfig scfg;
  scfg.transport = FakeTransport::kPty;
  scfg.pty_link = dir + "/hokuyo";
  Rig rig({}, scfg);
  ScipParams p;
  p.transport = TransportKind::kTty;
  p.device = scfg.pty_link;
  p.intensity = true;
  p.start_step = 100;
  p.end_step = 980;
  p.cluster = 4;
  p.timeout_s = 0.3;
  ScipDriver d(p, nullptr);
  static DriverScan out;
  int got = 0;
  for (int i = 0; i < 100 && got < 10; ++i) got += d.poll(out, 50) ? 1 : 0;
  ASSERT_EQ(got, 10);
  EXPECT_EQ(out.scan.count, (980 - 100 + 4) / 4);
  EXPECT_TRUE(out.scan.has_intensities);
  // The cluster centre angle and width.
  EXPECT_NEAR(out.scan.angle_min_rad, (100 + 1.5 - 540) * 0.25 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(out.scan.angle_increment_rad, 1.0 * M_PI / 180.0, 1e-12);
  EXPECT_GT(out.scan.intensities[0], 999.0f);
  EXPECT_EQ(d.health().faults(), 0u);
  d.shutdown();
  std::filesystem::remove_all(dir);
}

TEST(ScipDriver, WorksAgainstThirdPartySimulatorImitation) {
  FakeConfig cfg;
  cfg.mode = FakeMode::kUrgSim;  // 0E to SCIP2.0, no GD, no TM, CR not stripped
  Rig rig(cfg);
  ScipDriver d(tcp_params(rig), nullptr);
  EXPECT_EQ(collect(d, 10, 5.0), 10);
  EXPECT_EQ(d.health().faults(), 0u);
}

TEST(ScipDriver, InfoChecksumsIncludingSemicolonAccepted) {
  FakeConfig cfg;
  cfg.info_sum_with_semicolon = true;
  Rig rig(cfg);
  ScipDriver d(tcp_params(rig), nullptr);
  EXPECT_EQ(collect(d, 5, 5.0), 5);
  EXPECT_EQ(d.identity().dmax_mm, 60000u);
}

struct FaultCase {
  const char* name;
  const char* spec;
  std::uint64_t ScipHealth::*counter;
};

TEST(ScipDriver, EveryInjectedFaultIsCountedAndRecovered) {
  const FaultCase cases[] = {
      {"checksum", "checksum=5", &ScipHealth::checksum_errors},
      {"garbage", "garbage=5", &ScipHealth::garbage_lines},
      {"truncated", "truncate=5", &ScipHealth::checksum_errors},  // the cut frame merges into the next echo
      {"overlong", "overlong=5", &ScipHealth::overlong_lines},
      {"stall (timeout)", "stall=10,stall_ms=700", &ScipHealth::timeouts},
      {"disconnect", "disconnect=10", &ScipHealth::disconnects},
      {"error status", "status=10", &ScipHealth::status_errors},
      {"laser off", "laser_off=10", &ScipHealth::laser_off},
      {"BM malfunction", "bm_fail=2", &ScipHealth::connect_failures},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    FakeConfig cfg;
    std::string err;
    ASSERT_TRUE(parse_fault_spec(c.spec, cfg.faults, err)) << err;
    Rig rig(cfg);
    Sink sink;
    ScipDriver d(tcp_params(rig), &sink);
    EXPECT_EQ(collect(d, 30, 10.0), 30);  // and every one intact (checked in collect)
    const ScipHealth h = d.health();
    EXPECT_GT(h.*(c.counter), 0u);
    rig.server->stop();  // the fake's counters are read after stop() (its thread rules)
    EXPECT_GT(rig.fake->stats().faults_injected, 0u);
    EXPECT_FALSE(sink.lines.empty());
  }
}

TEST(ScipDriver, PortBusyIsDetectedAndRetried) {
  const std::string dir = temp_dir();
  FakeServerConfig scfg;
  scfg.transport = FakeTransport::kPty;
  scfg.pty_link = dir + "/hokuyo";
  Rig rig({}, scfg);
  ScipParams p;
  p.transport = TransportKind::kTty;
  p.device = scfg.pty_link;
  p.timeout_s = 0.3;
  p.reconnect_min_s = 0.05;
  p.reconnect_max_s = 0.1;
  auto a = std::make_unique<ScipDriver>(p, nullptr);
  EXPECT_EQ(collect(*a, 3, 5.0), 3);
  ScipDriver b(p, nullptr);
  static DriverScan out;
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(b.poll(out, 40));
  EXPECT_GT(b.health().port_busy, 0u);
  EXPECT_EQ(b.health().connects, 0u);
  a.reset();  // the first process goes away: the second one gets the port
  EXPECT_EQ(collect(b, 3, 5.0), 3);
  std::filesystem::remove_all(dir);
}

TEST(ScipDriver, PtyUnplugReplugReconnects) {
  const std::string dir = temp_dir();
  FakeConfig cfg;
  cfg.faults.disconnect_every = 15;  // the pty vanishes and a new one appears at the same link
  FakeServerConfig scfg;
  scfg.transport = FakeTransport::kPty;
  scfg.pty_link = dir + "/hokuyo";
  Rig rig(cfg, scfg);
  ScipParams p;
  p.transport = TransportKind::kTty;
  p.device = scfg.pty_link;
  p.timeout_s = 0.3;
  p.reconnect_min_s = 0.05;
  p.reconnect_max_s = 0.2;
  ScipDriver d(p, nullptr);
  EXPECT_EQ(collect(d, 40, 10.0), 40);
  EXPECT_GE(d.health().connects, 2u);
  EXPECT_GT(d.health().disconnects, 0u);
  std::filesystem::remove_all(dir);
}

TEST(ScipDriver, SelectsSensorBySerial) {
  const std::string dir = temp_dir();
  FakeConfig ca;
  ca.serial = "H0000001";
  FakeConfig cb;
  cb.serial = "H0000002";
  FakeServerConfig sa;
  sa.transport = FakeTransport::kPty;
  sa.pty_link = dir + "/ttyACM0";
  FakeServerConfig sb = sa;
  sb.pty_link = dir + "/ttyACM1";
  Rig a(ca, sa);
  Rig b(cb, sb);
  ScipParams p;
  p.transport = TransportKind::kTty;
  p.serial = "H0000002";
  p.timeout_s = 0.3;
  DriverOptions o;
  o.tty_dir = dir;
  {
    ScipDriver d(p, nullptr, o);
    EXPECT_EQ(collect(d, 3, 5.0), 3);
    EXPECT_EQ(d.identity().serial.view(), "H0000002");
  }
  p.serial = "H9999999";
  ScipDriver none(p, nullptr, o);
  static DriverScan out;
  EXPECT_FALSE(none.poll(out, 300));
  EXPECT_GT(none.health().connect_failures, 0u);
  std::filesystem::remove_all(dir);
}

TEST(ScipDriver, SequentialClientSessions) {
  Rig rig;
  for (int i = 0; i < 3; ++i) {
    ScipDriver d(tcp_params(rig), nullptr);
    EXPECT_EQ(collect(d, 3, 5.0), 3) << "session " << i;
  }
  rig.server->stop();  // the fake's counters are read after stop()
  EXPECT_GE(rig.fake->stats().sessions, 3u);
}

TEST(ScipTransport, ErrorsAreMappedAndReadsTimeOut) {
  EXPECT_EQ(error_from_errno(ENOENT), Error::kNotFound);
  EXPECT_EQ(error_from_errno(EBUSY), Error::kBusy);
  EXPECT_EQ(error_from_errno(EIO), Error::kDisconnected);
  EXPECT_EQ(error_from_errno(EACCES), Error::kPermission);
  EXPECT_EQ(error_from_errno(ENOSPC), Error::kIo);
  const auto tty = open_tty("/nonexistent/ttyACM0");
  ASSERT_FALSE(tty);
  EXPECT_EQ(tty.error(), Error::kNotFound);
  // A port nobody listens on: connection refused.
  int free_port = 0;
  {
    Rig probe;
    free_port = probe.server->port();
  }
  const auto refused = open_tcp("127.0.0.1", free_port);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error(), Error::kNotFound);
  // A silent sensor: read() returns kTimeout after its timeout, not before (the
  // upper bound only catches a read that ignores its timeout).
  Rig rig;
  auto t = open_tcp("127.0.0.1", rig.server->port());
  ASSERT_TRUE(t);
  std::array<std::uint8_t, 64> buf{};
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = (*t)->read(buf, 80);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), Error::kTimeout);
  EXPECT_GE(ms, 75.0);
  EXPECT_LT(ms, 30'000.0);
  // The sensor goes away: EOF is a disconnect.
  rig.server->stop();
  rig.server.reset();
  const auto eof = (*t)->read(buf, 500);
  ASSERT_FALSE(eof);
  EXPECT_EQ(eof.error(), Error::kDisconnected);
}

TEST(ScipDriverDeathTest, UnvalidatedParametersAbortNamingTheKey) {
  ScipParams p;
  p.start_step = 900;
  p.end_step = 100;
  // The loader rejects these (config_test); built in code they are a broken invariant.
  EXPECT_DEATH(ScipDriver(p, nullptr), "scip.start_step: start_step must not exceed end_step");
  p = ScipParams{};
  p.cluster = 0;
  EXPECT_DEATH(ScipDriver(p, nullptr), "scip.cluster");
}

TEST(ScipDriver, SensorGoneForGoodBacksOffWithoutCrashing) {
  auto rig = std::make_unique<Rig>();
  ScipParams p = tcp_params(*rig);
  ScipDriver d(p, nullptr);
  EXPECT_EQ(collect(d, 3, 5.0), 3);
  rig.reset();  // server closed: EOF, then connection refused on every retry
  static DriverScan out;
  const auto t0 = std::chrono::steady_clock::now();
  // Frames already in the socket when the server went away still come out
  // (how many depends on how far the driver lagged); then none, ever.
  int buffered = 0;
  while (buffered < 1000 && d.poll(out, 100)) ++buffered;
  int after_gone = 0;
  for (int i = 0; i < 10; ++i) after_gone += d.poll(out, 100) ? 1 : 0;
  EXPECT_EQ(after_gone, 0) << buffered << " buffered frames first";
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 60.0);  // each poll honours its timeout: 10 x 100 ms (the bound only catches a hang)
  const ScipHealth h = d.health();
  EXPECT_EQ(h.disconnects, 1u);
  EXPECT_GT(h.connect_failures, 2u);
  EXPECT_LT(h.connect_failures, 30u);  // backoff, not a busy loop
  EXPECT_FALSE(h.connected);
}

TEST(ScipSession, StopDrainsFramesInFlight) {
  Rig rig;
  auto t = open_tcp("127.0.0.1", rig.server->port());
  ASSERT_TRUE(t);
  static ScipScan scan;
  ScipSession s(scan);
  s.attach(t->get());
  s.set_reply_timeout_ms(500);
  SensorIdentity id;
  ASSERT_TRUE(s.handshake(id));
  ASSERT_TRUE(s.start_stream(StreamConfig{}));
  ASSERT_TRUE(s.read_scan(500));
  EXPECT_EQ(scan.count, 1081);
  ::usleep(60'000);  // several frames pile up unread
  ASSERT_TRUE(s.stop());
  EXPECT_GT(s.drained_frames(), 0u);
  EXPECT_EQ(s.state(), ScipSession::State::kIdle);
  // The line is clean again: the next command's reply is the next thing read.
  const auto vv = s.command("VV", 500);
  ASSERT_TRUE(vv);
  EXPECT_EQ((*vv)->field("SERI"), "H0902680");
  EXPECT_EQ(s.parser_stats().checksum_errors + s.parser_stats().malformed, 0u);
  // An unknown command is answered 0E, a bad range 04.
  const auto xx = s.command("XX", 500);
  ASSERT_TRUE(xx);
  EXPECT_EQ((*xx)->status_view(), "0E");
  StreamConfig bad;
  bad.end_step = 2000;
  EXPECT_EQ(s.start_stream(bad).error(), Error::kStatus);
  EXPECT_EQ(s.last_status()[1], '4');
}

TEST(ScipDriver, FaultBurstIsLoggedOnce) {
  FakeConfig cfg;
  cfg.faults.checksum_every = 2;  // one continuous burst
  Rig rig(cfg);
  Sink sink;
  ScipDriver d(tcp_params(rig), &sink);
  EXPECT_EQ(collect(d, 30, 10.0), 30);
  EXPECT_GE(d.health().checksum_errors, 20u);
  int lines = 0;
  for (const auto& l : sink.lines) lines += l.find("checksum errors") != std::string::npos ? 1 : 0;
  EXPECT_EQ(lines, 1);
}

TEST(ScipDriver, NoHeapAllocationPerScan) {
  Rig rig;
  ScipDriver d(tcp_params(rig), nullptr);
  ASSERT_EQ(collect(d, 5, 5.0), 5);
  static DriverScan out;
  test::AllocCounter counter;
  int got = 0;
  for (int i = 0; i < 200 && got < 40; ++i) got += d.poll(out, 50) ? 1 : 0;
  EXPECT_EQ(got, 40);
  EXPECT_EQ(counter.thread_allocations(), 0u);
}

}  // namespace
}  // namespace agriloc::scip
