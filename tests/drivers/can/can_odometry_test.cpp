// CanOdometry end to end over the replay transport: candump log in, odometry out.

#include "agriloc/can/can_odometry.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "agriloc/can/lynx_candump_writer.hpp"
#include "agriloc/can/replay_source.hpp"
#include "agriloc/can/socketcan_source.hpp"
#include "alloc_counter.hpp"
#include "fake_can_socket_ops.hpp"

namespace agriloc::can {
namespace {

constexpr StampNs kT0 = 1'700'000'000 * kNsPerSecond;
constexpr StampNs kPeriod = 20'000'000;

std::vector<WheelSpeedSample> constant_twist(const CanParams& p, double v, double w, int cycles) {
  const double track = p.wheel_separation_m * p.wheel_separation_multiplier;
  std::vector<WheelSpeedSample> out(static_cast<std::size_t>(cycles));
  for (int k = 0; k < cycles; ++k) {
    auto& s = out[static_cast<std::size_t>(k)];
    s.stamp_ns = kT0 + k * kPeriod;
    const double l = (v - w * track / 2.0) / p.wheel_radius_m;
    const double r = (v + w * track / 2.0) / p.wheel_radius_m;
    s.wheel_radps[0] = s.wheel_radps[1] = l;
    s.wheel_radps[2] = s.wheel_radps[3] = r;
  }
  return out;
}

class TempLog {
 public:
  explicit TempLog(const std::string& text)
      : path_((std::filesystem::temp_directory_path() /
               ("agriloc_can_odo_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++) + ".log"))
                  .string()) {
    std::ofstream(path_) << text;
  }
  ~TempLog() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

std::unique_ptr<CanOdometry> replay(const std::string& path, const CanParams& p) {
  auto src = ReplaySource::open({path, "", false, 1.0});
  EXPECT_TRUE(src) << (src ? "" : src.error());
  return std::make_unique<CanOdometry>(std::move(*src), p);
}

TEST(CanOdometry, ReplayOfWriterLogMatchesArcAndSkipsRobotNoise) {
  const CanParams p;
  std::ostringstream log;
  // What a robot log also holds: a DLC-0 request, the PC's own frames, another
  // bus user, an error frame, a malformed line.
  log << "(1699999999.990000) vcan0 00380065#\n"
      << "(1699999999.991000) vcan0 003035E5#00005040\n"
      << "(1699999999.992000) vcan0 00600065#00\n"
      << "(1699999999.993000) vcan0 123#1122\n"
      << "(1699999999.994000) vcan0 20000004#0004000000000000\n"
      << "(1699999999.995000) vcan0 00380065#02zz\n";
  const auto samples = constant_twist(p, 1.0, 0.25, 251);
  write_lynx_candump(log, samples, p);
  const TempLog file(log.str());
  auto odo = replay(file.path(), p);
  std::vector<OdometrySample> out;
  OdometrySample s;
  while (!odo->finished()) {
    if (odo->poll(s, 0)) out.push_back(s);
  }
  ASSERT_EQ(out.size(), 250U);
  const double t = ns_to_seconds(250 * kPeriod);
  const Pose2 want = se2_exp(1.0 * t, 0.0, 0.25 * t);
  EXPECT_NEAR(out.back().odom_T_base.x, want.x, 1e-4);
  EXPECT_NEAR(out.back().odom_T_base.y, want.y, 1e-4);
  EXPECT_NEAR(angle_diff(out.back().odom_T_base.yaw, want.yaw), 0.0, 1e-5);
  EXPECT_FALSE(out.back().degraded);
  const CanHealth h = odo->health();
  EXPECT_EQ(h.decoder.count(FrameClass::kRequest), 1U);
  EXPECT_EQ(h.decoder.count(FrameClass::kCommand), 2U);
  EXPECT_EQ(h.decoder.count(FrameClass::kStandard), 1U);
  EXPECT_EQ(h.decoder.count(FrameClass::kErrorFrame), 1U);
  EXPECT_EQ(h.decoder.last_error_class, 0x4U);
  EXPECT_EQ(h.transport.malformed_lines, 1U);
  EXPECT_EQ(h.decoder.count(FrameClass::kFeedback), 251U * 12U);
  EXPECT_EQ(h.decoder.count(FrameClass::kStatus), 6U * 28U);  // once per second, 5.02 s
  EXPECT_EQ(odo->decoder().wheel(2).version, 0x01020300U);
  EXPECT_EQ(h.odometry.samples, 250U);
  EXPECT_EQ(h.stale_mask, 0);
  EXPECT_TRUE(h.finished);
  EXPECT_FALSE(h.degraded);
}

TEST(CanOdometry, SilentWheelInTheLogDegradesThenRecovers) {
  const CanParams p;
  auto samples = constant_twist(p, 0.5, 0.0, 150);
  std::ostringstream full;
  write_lynx_candump(full, samples, p);
  // Drop front-right (device 103) velocity frames between 1.0 s and 1.5 s.
  std::istringstream in(full.str());
  std::ostringstream cut;
  std::string line;
  while (std::getline(in, line)) {
    const bool fr_velocity = line.find("00380067#02") != std::string::npos;
    const std::string sec = line.substr(1, 17);
    const double t = std::stod(sec) - 1'700'000'000.0;
    if (fr_velocity && t > 1.0 && t < 1.5) continue;
    cut << line << '\n';
  }
  const TempLog file(cut.str());
  auto odo = replay(file.path(), p);
  OdometrySample s;
  bool saw_degraded = false;
  std::uint8_t stale_seen = 0;
  while (!odo->finished()) {
    if (odo->poll(s, 0)) {
      if (s.degraded) {
        saw_degraded = true;
        stale_seen = static_cast<std::uint8_t>(stale_seen | odo->health().stale_mask);
      }
    }
  }
  EXPECT_TRUE(saw_degraded);
  EXPECT_EQ(stale_seen, 0b0100);
  EXPECT_FALSE(s.degraded);  // recovered by the end
  EXPECT_EQ(odo->health().odometry.stale_events, 1U);
  EXPECT_EQ(odo->health().odometry.recoveries, 1U);
  // Straight line at 0.5 m/s: the rear-right wheel carried the right side.
  // (pose at the stamp of the cycle-completing frame; integration started at
  // the first cycle's last frame, 3 x 125 us after kT0)
  EXPECT_NEAR(s.odom_T_base.x, 0.5 * ns_to_seconds(s.stamp_ns - kT0 - 375'000), 1e-5);
  EXPECT_NEAR(s.odom_T_base.yaw, 0.0, 1e-6);
}

TEST(CanOdometry, EstopAndFaultFlagsAreReported) {
  const CanParams p;
  std::ostringstream log;
  write_lynx_candump(log, constant_twist(p, 0.2, 0.0, 5), p);
  log << "(1700000000.100000) vcan0 003800E6#0410000000\n";  // dev 102 FlagsStatus ESTOPPED
  log << "(1700000000.100100) vcan0 003800E7#0602000000\n";  // dev 103 FlagsError MOTOR_FAULT
  // More cycles, without the writer's own (healthy) STATUS frames, which would
  // otherwise report the flags cleared again.
  const auto later = constant_twist(p, 0.2, 0.0, 10);
  std::ostringstream more;
  write_lynx_candump(more, std::span(later).subspan(6), p);
  std::istringstream lines(more.str());
  for (std::string l; std::getline(lines, l);) {
    if (l.find(" 003800E") == std::string::npos) log << l << '\n';
  }
  const TempLog file(log.str());
  auto odo = replay(file.path(), p);
  OdometrySample s;
  while (!odo->finished()) (void)odo->poll(s, 0);
  EXPECT_TRUE(odo->health().estopped);
  EXPECT_TRUE(odo->health().faulted);
  EXPECT_TRUE(s.degraded);
  EXPECT_TRUE(odo->decoder().wheel(1).estopped());
}

TEST(CanOdometry, NoHeapAllocationPerFrameAfterStart) {
  const CanParams p;
  std::ostringstream log;
  log << "(1699999999.995000) vcan0 00380065#02zz\n"  // a malformed line: diagnostics must not allocate either
      << "(1699999999.996000) vcan0 00380065#\n";
  write_lynx_candump(log, constant_twist(p, 0.7, -0.3, 400), p);
  const TempLog file(log.str());
  auto odo = replay(file.path(), p);
  OdometrySample s;
  int produced = 0;
  const test::AllocCounter counter;
  while (!odo->finished()) {
    if (odo->poll(s, 0)) ++produced;
    (void)odo->health();
  }
  EXPECT_EQ(counter.thread_allocations(), 0U);
  EXPECT_EQ(produced, 399);
}

TEST(CanOdometry, OpenFromParamsSelectsTheSource) {
  CanParams p;
  p.source = SourceKind::kReplay;
  p.replay_file = "";
  auto o = CanOdometry::open(p);
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().find("can.replay_file"), std::string::npos);
  p.replay_file = "/nonexistent.log";
  o = CanOdometry::open(p);
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().find("/nonexistent.log"), std::string::npos);
  std::ostringstream log;
  write_lynx_candump(log, constant_twist(p, 0.1, 0.0, 3), p);
  const TempLog file(log.str());
  p.replay_file = file.path();
  p.replay_realtime = false;
  o = CanOdometry::open(p);
  ASSERT_TRUE(o) << o.error();
  OdometrySample s;
  int n = 0;
  while (!(*o)->finished()) n += (*o)->poll(s, 0) ? 1 : 0;
  EXPECT_EQ(n, 2);
}

// Live path over scripted system calls: the interface disappears (ENODEV) for
// 300 ms while the robot drives; odometry goes degraded, the socket is
// re-bound, and odometry resumes without integrating the gap.
TEST(CanOdometry, SocketInterfaceLossDegradesAndRecovers) {
  const CanParams p;
  fake::FakeOps ops;
  auto sock = SocketCanSource::open(p, ops);
  ASSERT_TRUE(sock) << sock.error();
  const double wheel_radps = 1.0 / p.wheel_radius_m;  // 1 m/s straight
  const auto cycle = [&](int k) {
    for (int w = 0; w < 4; ++w) {
      const float raw = static_cast<float>(wheel_radps * static_cast<double>(p.joint_directions[static_cast<std::size_t>(w)]));
      ops.events.push_back(fake::feedback_event(kT0 + k * kPeriod + w * 125'000, 0,
                                                static_cast<std::uint32_t>(p.device_ids[static_cast<std::size_t>(w)]), raw));
    }
  };
  for (int k = 0; k < 50; ++k) cycle(k);
  ops.events.push_back(fake::errno_event(ENODEV));
  CanOdometry odo(std::move(*sock), p);
  OdometrySample s;
  std::vector<OdometrySample> out;
  out.reserve(200);
  const test::AllocCounter counter;  // the live read path allocates nothing either
  while (!ops.events.empty()) {
    if (odo.poll(s, 10)) out.push_back(s);
  }
  EXPECT_EQ(counter.thread_allocations(), 0U);
  ASSERT_EQ(out.size(), 49U);
  EXPECT_FALSE(out.back().degraded);
  const double x_before = out.back().odom_T_base.x;

  // Gone: re-resolving fails for a while; the staleness clock (host time) runs on.
  ops.iface_present = false;
  ops.realtime_now_ns = kT0 + 50 * kPeriod + 300'000'000;
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(odo.poll(s, 100));
  CanHealth h = odo.health();
  EXPECT_EQ(h.stale_mask, 0x0F);
  EXPECT_TRUE(h.degraded);
  EXPECT_GE(h.no_device_reads, 3U);
  EXPECT_GE(h.transport.reopen_attempts, 1U);

  // Back with a new ifindex; feedback resumes 300 ms later.
  ops.iface_present = true;
  ops.ifindex = 21;
  for (int k = 65; k < 80; ++k) cycle(k);
  while (!ops.events.empty()) {
    if (odo.poll(s, 1000)) out.push_back(s);
  }
  h = odo.health();
  EXPECT_EQ(h.transport.reopens, 1U);
  EXPECT_EQ(h.stale_mask, 0);
  EXPECT_FALSE(out.back().degraded);
  EXPECT_EQ(h.odometry.stale_events, 4U);
  EXPECT_EQ(h.odometry.recoveries, 4U);
  // Only the 14 cycles after the restart were integrated, not the 300 ms gap.
  EXPECT_NEAR(out.back().odom_T_base.x - x_before, ns_to_seconds(13 * kPeriod), 1e-4);
}

}  // namespace
}  // namespace agriloc::can

namespace agriloc::can {
namespace {

TEST(CanOdometry, BusGapIsOneSilenceEpisodeAndOverspeedIsRejectedAndCounted) {
  CanParams p;
  p.max_wheel_speed_radps = 20.0;
  auto samples = constant_twist(p, 0.5, 0.0, 200);
  // A 1.2 s gap in the middle (cable half-pulled), and one frame claiming 30 rad/s.
  for (std::size_t k = 100; k < samples.size(); ++k) samples[k].stamp_ns += 1'200'000'000;
  samples[150].wheel_radps[1] = 30.0;
  std::ostringstream log;
  write_lynx_candump(log, samples, p);
  const TempLog file(log.str());
  auto odo = replay(file.path(), p);
  OdometrySample s;
  int n = 0;
  while (!odo->finished()) n += odo->poll(s, 0) ? 1 : 0;
  const CanHealth h = odo->health();
  EXPECT_EQ(h.silences, 1U);
  EXPECT_FALSE(h.silent);
  EXPECT_NEAR(ns_to_seconds(h.longest_silence_ns), 1.22, 1e-3);  // wheels are staggered in a cycle
  EXPECT_EQ(h.decoder.rejected_speeds, 1U);
  EXPECT_DOUBLE_EQ(h.decoder.max_rejected_speed_radps, 30.0);
  EXPECT_EQ(h.decoder.count(FrameClass::kRejectedValue), 1U);
  EXPECT_EQ(odo->decoder_limit_radps(), 20.0);
  EXPECT_GT(n, 190);
}

}  // namespace
}  // namespace agriloc::can
