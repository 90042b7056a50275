// FakeHokuyo byte-exactness: the spec's reference exchange (accepted by urg_c
// and hokuyolx), status codes for malformed commands, the urg_sim imitation,
// and a recorded fake session re-split at every boundary through the parser.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "agriloc/scip/encoding.hpp"
#include "agriloc/scip/fake.hpp"
#include "agriloc/scip/parser.hpp"

namespace agriloc::scip {
namespace {

constexpr StampNs kMs = 1'000'000;

/// Scan k: every step reads base + k mm; intensity 1040 + (step - 540).
class RampScans final : public ScanProvider {
 public:
  explicit RampScans(std::uint32_t base) : base_(base) {}
  bool next(FakeScan& out) noexcept override {
    for (int i = 0; i < kMaxSteps; ++i) {
      out.range_mm[static_cast<std::size_t>(i)] = base_ + k_;
      out.intensity[static_cast<std::size_t>(i)] = static_cast<std::uint32_t>(1040 + i - 540);
    }
    ++k_;
    return true;
  }
  void rewind() noexcept override { k_ = 0; }

 private:
  std::uint32_t base_;
  std::uint32_t k_{0};
};

std::string send(FakeHokuyo& f, const std::string& bytes, StampNs now) {
  f.on_input(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), now);
  std::string out(f.output());
  f.consume_output(out.size());
  return out;
}

std::string run_until(FakeHokuyo& f, StampNs until, StampNs step = kMs) {
  std::string out;
  for (StampNs t = 0; t <= until; t += step) {
    f.tick(t);
    out += f.output();
    f.consume_output(f.output().size());
  }
  return out;
}

TEST(ScipFake, SpecMdSequenceByteExact) {
  RampScans scans(3003);
  FakeConfig cfg;
  cfg.clock_start_ms = static_cast<std::uint32_t>(decode("00LN", 4)) - 25;  // scan 0 starts 25 ms after MD
  FakeHokuyo f(cfg, scans, 0);
  EXPECT_EQ(send(f, "MD0540054201002;ab\n", 0), "MD0540054201002;ab\n00P\n\n");
  EXPECT_EQ(run_until(f, 200 * kMs),
            "MD0540054201001;ab\n99b\n00LNj\n0^k0^k0^k[\n\n"
            "MD0540054201000;ab\n99b\n00LgC\n0^l0^l0^l^\n\n");
  EXPECT_FALSE(f.streaming());  // nn = 02: exactly two frames
}

TEST(ScipFake, SpecGdGeTmByteExact) {
  {
    RampScans scans(3004);
    FakeConfig cfg;
    cfg.clock_start_ms = static_cast<std::uint32_t>(decode("00AN", 4));
    FakeHokuyo f(cfg, scans, 0);
    EXPECT_EQ(send(f, "GD0540054201\n", 0), "GD0540054201\n10Q\n\n");  // laser off
    EXPECT_EQ(send(f, "BM\n", 0), "BM\n00P\n\n");
    EXPECT_EQ(send(f, "GD0540054201\n", 0), "GD0540054201\n00P\n00AN_\n0^l0^l0^l^\n\n");
  }
  {
    RampScans scans(3008);
    FakeConfig cfg;
    cfg.clock_start_ms = static_cast<std::uint32_t>(decode("00Fm", 4));
    FakeHokuyo f(cfg, scans, 0);
    send(f, "BM\n", 0);
    EXPECT_EQ(send(f, "GE0540054201\n", 0), "GE0540054201\n00P\n00FmC\n0_00@@0_00@A0_00@B@\n\n");
  }
  {
    RampScans scans(1);
    FakeConfig cfg;
    cfg.clock_start_ms = static_cast<std::uint32_t>(decode("00Kh", 4));
    FakeHokuyo f(cfg, scans, 0);
    EXPECT_EQ(send(f, "TM1\n", 0), "TM1\n04T\n\n");  // not in adjust mode
    EXPECT_EQ(send(f, "TM0\n", 0), "TM0\n00P\n\n");
    EXPECT_EQ(send(f, "QT\n", 0), "QT\n0Ee\n\n");  // refused in adjust mode (urg_c's test)
    EXPECT_EQ(send(f, "TM1\n", 0), "TM1\n00P\n00KhC\n\n");
    EXPECT_EQ(send(f, "TM0\n", 0), "TM0\n02R\n\n");
    EXPECT_EQ(send(f, "TM2\n", 0), "TM2\n00P\n\n");
    EXPECT_EQ(send(f, "TM2\n", 0), "TM2\n03S\n\n");
    EXPECT_EQ(send(f, "TM3\n", 0), "TM3\n01Q\n\n");
  }
}

TEST(ScipFake, IdentityRepliesMatchRealSensor) {
  SyntheticScans scans;
  FakeHokuyo f(FakeConfig{}, scans, 0);
  EXPECT_EQ(send(f, "PP\n", 0),
            "PP\n00P\nMODL:UTM-30LX;" + std::string(1, checksum("MODL:UTM-30LX")) +
                "\nDMIN:23;7\nDMAX:60000;J\nARES:1440;^\nAMIN:0;?\nAMAX:1080;Z\nAFRT:540;0\nSCAN:2400;U\n\n");
  const std::string vv = send(f, "VV\n", 0);
  EXPECT_NE(vv.find("\nVEND:Hokuyo Automatic Co.,Ltd.;"), std::string::npos);
  EXPECT_NE(vv.find("\nPROD:SOKUIKI Sensor TOP-URG UTM-30LX;"), std::string::npos);
  EXPECT_NE(vv.find("\nPROT:SCIP 2.0;"), std::string::npos);
  EXPECT_NE(vv.find("\nSERI:H0902680;"), std::string::npos);
  const std::string ii = send(f, "II\n", 0);
  EXPECT_NE(ii.find("\nSTAT:Stable 000 no error.;"), std::string::npos);
  // Echo keeps the string; every terminator (LF, CR, CRLF) works.
  EXPECT_EQ(send(f, "BM;hello\r\n", 0), "BM;hello\n00P\n\n");
  EXPECT_EQ(send(f, "BM\r", 0), "BM\n02R\n\n");  // already on
  EXPECT_EQ(send(f, "QT\n", 0), "QT\n00P\n\n");
}

TEST(ScipFake, StatusCodesForBadCommands) {
  SyntheticScans scans;
  FakeHokuyo f(FakeConfig{}, scans, 0);
  // The raw probe of the spec (urg_sim and a reference responder agree).
  EXPECT_EQ(send(f, "SCIP2.0\n", 0), "SCIP2.0\n0Ee\n\n");
  EXPECT_EQ(send(f, "XX\n", 0), "XX\n0Ee\n\n");
  EXPECT_EQ(send(f, "VVx\n", 0), "VVx\n0Dd\n\n");
  EXPECT_EQ(send(f, "MD00001080010\n", 0), "MD00001080010\n0Cc\n\n");
  EXPECT_EQ(send(f, "MD0000200001001\n", 0), "MD0000200001001\n04T\n\n");
  EXPECT_EQ(send(f, "MD0100005001001\n", 0), "MD0100005001001\n05U\n\n");
  EXPECT_EQ(send(f, "MDA000108001000\n", 0), "MDA000108001000\n01Q\n\n");
  EXPECT_EQ(send(f, "MD0000A08001000\n", 0), "MD0000A08001000\n02R\n\n");
  EXPECT_EQ(send(f, "MD00001080A1000\n", 0), "MD00001080A1000\n03S\n\n");
  EXPECT_EQ(send(f, "MD0000108001A00\n", 0), "MD0000108001A00\n06V\n\n");
  EXPECT_EQ(send(f, "MD00001080010A0\n", 0), "MD00001080010A0\n07W\n\n");
  EXPECT_EQ(send(f, "BM;12345678901234567\n", 0), "BM;12345678901234567\n0Gg\n\n");
  EXPECT_EQ(send(f, "BM;a-b\n", 0), "BM;a-b\n0Hh\n\n");
  EXPECT_EQ(send(f, "CR00\n", 0), "CR00\n04T\n\n");
  EXPECT_EQ(send(f, "SS115200\n", 0), "SS115200\n03S\n\n");
  EXPECT_EQ(send(f, "SS123456\n", 0), "SS123456\n02R\n\n");
  EXPECT_EQ(send(f, "RB\n", 0), "RB\n01Q\n\n");
  EXPECT_EQ(send(f, "RB\n", 500 * kMs), "RB\n00P\n\n");
  EXPECT_GE(f.stats().bad_commands, 14u);
}

TEST(ScipFake, UrgSimModeImitatesThirdPartySimulator) {
  SyntheticScans scans;
  FakeConfig cfg;
  cfg.mode = FakeMode::kUrgSim;
  FakeHokuyo f(cfg, scans, 0);
  EXPECT_EQ(send(f, "SCIP2.0\n", 0), "SCIP2.0\n0Ee\n\n");
  EXPECT_EQ(send(f, "BM\r\n", 0), "BM\r\n0Dd\n\n");  // CR not stripped
  EXPECT_EQ(send(f, "BM\n", 0), "BM\n00P\n\n");
  EXPECT_EQ(send(f, "GD0000108001\n", 0), "GD0000108001\n0Ee\n\n");
  EXPECT_EQ(send(f, "TM0\n", 0), "TM0\n0Ee\n\n");
}

/// RampScans that tags scan k with 100 + k and records what the fake sent.
class TaggedRamp final : public ScanProvider {
 public:
  bool next(FakeScan& out) noexcept override {
    for (int i = 0; i < kMaxSteps; ++i) out.range_mm[static_cast<std::size_t>(i)] = 1000 + k_;
    out.tag = 100 + k_++;
    return true;
  }
  void rewind() noexcept override { k_ = 0; }
  void sent(std::int64_t tag, std::uint32_t sensor_ms) noexcept override { log.emplace_back(tag, sensor_ms); }
  std::vector<std::pair<std::int64_t, std::uint32_t>> log;

 private:
  std::uint32_t k_{0};
};

// A late fake (burst=4) sends four frames at once. Each frame is reported as
// sent with the SCIP time stamp it carries and the tag of the scan whose
// ranges it holds, in order, so a client can match a frame to its scan by the
// time stamp whatever the arrival times; stalled scans are fetched but never
// reported.
TEST(ScipFake, SentFramesAreReportedWithTheirTimeStampInBursts) {
  TaggedRamp scans;
  FakeConfig cfg;
  cfg.faults.burst = 4;
  cfg.faults.stall_every = 10;
  cfg.faults.stall_ms = 200;
  FakeHokuyo f(cfg, scans, 0);
  ASSERT_EQ(send(f, "MD0000108000000\n", 0), "MD0000108000000\n00P\n\n");
  static ScipScan scan;
  ScipParser parser(scan);
  std::vector<std::pair<std::int64_t, std::uint32_t>> frames;  // (tag from the ranges, time stamp)
  std::vector<std::size_t> per_tick;
  for (StampNs t = 0; t <= 1000 * kMs; t += kMs) {
    f.tick(t);
    const std::string out(f.output());
    f.consume_output(out.size());
    std::size_t n = 0;
    for (std::size_t off = 0; off < out.size();) {
      const auto r = parser.feed(reinterpret_cast<const std::uint8_t*>(out.data()) + off, out.size() - off);
      off += r.consumed;
      if (r.event != ParseEvent::kScan) continue;
      frames.emplace_back(100 + (scan.range_mm[0] - 1000), scan.timestamp_ms);
      ++n;
    }
    if (n > 0) per_tick.push_back(n);
  }
  ASSERT_GE(frames.size(), 20u);
  EXPECT_EQ(scans.log, frames);
  // Bursts: the frames of one tick share no time stamp, and most ticks carry 4.
  EXPECT_GE(std::count(per_tick.begin(), per_tick.end(), 4u), 5);
  for (std::size_t i = 1; i < frames.size(); ++i) EXPECT_GT(frames[i].second, frames[i - 1].second);
  // The stall after frame 10 skipped scans: they were fetched, not reported.
  EXPECT_GT(frames.back().first - frames.front().first + 1, static_cast<std::int64_t>(frames.size()));
}

TEST(ScipFake, FaultSpecParsing) {
  FakeFaults f;
  std::string err;
  ASSERT_TRUE(parse_fault_spec("checksum=10,garbage=7,stall=50,stall_ms=2000,disconnect=100,bm_fail=2,burst=3", f, err)) << err;
  EXPECT_EQ(f.burst, 3);
  EXPECT_EQ(f.checksum_every, 10);
  EXPECT_EQ(f.garbage_every, 7);
  EXPECT_EQ(f.stall_every, 50);
  EXPECT_EQ(f.stall_ms, 2000);
  EXPECT_EQ(f.disconnect_every, 100);
  EXPECT_EQ(f.bm_fail_count, 2);
  EXPECT_FALSE(parse_fault_spec("chksum=1", f, err));
  EXPECT_NE(err.find("chksum"), std::string::npos);
  EXPECT_FALSE(parse_fault_spec("checksum=x", f, err));
  EXPECT_FALSE(parse_fault_spec("checksum", f, err));
}

// A recorded session of the fake (handshake, TM, ME frames with intensity,
// clusters, QT while streaming) parsed whole and split at every boundary.
TEST(ScipFake, RecordedSessionParsesAtEverySplit) {
  SyntheticScans scans;
  FakeConfig cfg;
  cfg.clock_start_ms = 0xFFFFFF - 30;  // the 24-bit timestamp wraps inside the recording
  FakeHokuyo f(cfg, scans, 0);
  std::string rec;
  for (const char* c : {"QT\n", "SCIP2.0\n", "VV\n", "PP\n", "II\n", "TM0\n", "TM1\n", "TM2\n", "BM\n"}) {
    rec += send(f, c, 0);
  }
  rec += send(f, "ME0000108003000\n", 0);
  rec += run_until(f, 80 * kMs);
  rec += send(f, "QT\n", 81 * kMs);
  rec += send(f, "MS0100020002102\n", 82 * kMs);
  for (StampNs t = 82 * kMs; t < 200 * kMs; t += kMs) {
    f.tick(t);
    rec += f.output();
    f.consume_output(f.output().size());
  }
  static ScipScan scan;
  ScipParser whole(scan);
  std::vector<std::string> seen;
  std::vector<std::uint32_t> stamps;
  for (std::size_t off = 0; off < rec.size();) {
    const auto r = whole.feed(reinterpret_cast<const std::uint8_t*>(rec.data()) + off, rec.size() - off);
    off += r.consumed;
    if (r.event == ParseEvent::kScan) stamps.push_back(scan.timestamp_ms);
    if (r.event != ParseEvent::kNone) seen.emplace_back(whole.reply().echo_view());
  }
  EXPECT_EQ(whole.stats().checksum_errors + whole.stats().malformed + whole.stats().garbage_lines, 0u);
  EXPECT_EQ(whole.stats().scans, 4u);  // 2 ME frames (at 43.8 and 68.8 ms) + the 2 MS frames asked for
  ASSERT_GE(stamps.size(), 2u);
  EXPECT_LT(stamps[1], stamps[0]);  // wrapped
  // Every split point gives the same events.
  for (std::size_t k = 0; k <= rec.size(); k += 3) {
    ScipParser p(scan);
    std::vector<std::string> got;
    for (const auto& part : {rec.substr(0, k), rec.substr(k)}) {
      for (std::size_t off = 0; off < part.size();) {
        const auto r = p.feed(reinterpret_cast<const std::uint8_t*>(part.data()) + off, part.size() - off);
        off += r.consumed;
        if (r.event != ParseEvent::kNone) got.emplace_back(p.reply().echo_view());
      }
    }
    ASSERT_EQ(got, seen) << "split at " << k;
  }
}

// What urg_c's scip_response() enforces, applied to every reply of a session:
// the echo starts with the command sent, the status line is exactly 3 chars
// with a valid checksum, and every further line's last char is its checksum
// (over the line without it; info lines without their ';' or with it).
void expect_strict_client_accepts(const std::string& cmd, const std::string& reply) {
  SCOPED_TRACE(cmd);
  std::vector<std::string> lines;
  std::size_t start = 0;
  for (std::size_t i = 0; i < reply.size(); ++i) {
    if (reply[i] == '\n') {
      lines.push_back(reply.substr(start, i - start));
      start = i + 1;
    }
  }
  ASSERT_EQ(start, reply.size()) << "reply does not end in LF";
  ASSERT_GE(lines.size(), 3u);
  EXPECT_EQ(lines[0].compare(0, cmd.size(), cmd), 0) << "echo";
  ASSERT_EQ(lines[1].size(), 3u) << "status";
  EXPECT_EQ(checksum(lines[1].substr(0, 2)), lines[1][2]);
  for (std::size_t i = 2; i + 1 < lines.size(); ++i) {
    const std::string& l = lines[i];
    ASSERT_GE(l.size(), 2u);
    const char sum = l.back();
    const bool ok = checksum(l.substr(0, l.size() - 1)) == sum ||
                    (l[l.size() - 2] == ';' && checksum(l.substr(0, l.size() - 2)) == sum);
    EXPECT_TRUE(ok) << "line " << i << ": " << l;
    EXPECT_LE(l.size(), 100u) << "hokuyo_node reads lines of at most 100 bytes";
  }
  EXPECT_TRUE(lines.back().empty()) << "reply must end in LF LF";
}

TEST(ScipFake, StrictClientAcceptsEveryReply) {
  SyntheticScans scans;
  FakeHokuyo f(FakeConfig{}, scans, 0);
  for (const char* c : {"QT", "SCIP2.0", "VV", "PP", "II", "BM", "GD0000108001", "GS0000108001", "GE0000108001",
                        "TM0", "TM1", "TM2", "RS", "XX"}) {
    expect_strict_client_accepts(c, send(f, std::string(c) + "\n", 0));
  }
  send(f, "BM\n", 0);
  expect_strict_client_accepts("ME0000108001000", send(f, "ME0000108001000\n", 0));
  const std::string frame = run_until(f, 50 * kMs);  // exactly one frame (at 43.8 ms)
  EXPECT_EQ(frame.find("\n\n"), frame.size() - 2);
  expect_strict_client_accepts("ME0000108001", frame);
}

TEST(ScipFake, ClusterReportsMinimumValidRange) {
  SyntheticScans scans;
  FakeHokuyo f(FakeConfig{}, scans, 0);
  send(f, "BM\n", 0);
  const std::string r = send(f, "GD0000000505\n", 0);  // steps 0..5, cluster 5: 2 values
  static ScipScan scan;
  ScipParser p(scan);
  ASSERT_EQ(p.feed(r).event, ParseEvent::kScan);
  ASSERT_EQ(scan.count, 2);
  std::uint32_t want = 0xFFFFFFFF;
  for (int i = 0; i < 5; ++i) {
    const auto v = SyntheticScans::range_at(0, i);
    if (v >= 23 && v < want) want = v;
  }
  EXPECT_EQ(scan.range_mm[0], want);
  EXPECT_EQ(scan.range_mm[1], SyntheticScans::range_at(0, 5));
}

}  // namespace
}  // namespace agriloc::scip

namespace agriloc::scip {
namespace {

TEST(ScipFake, LaserScanResampledOntoUtmSteps) {
  // A SICK-style FLASER scan: 361 beams, -90..90 deg at 0.5 deg.
  static LaserScan in;
  in.count = 361;
  in.angle_min_rad = -M_PI / 2;
  in.angle_increment_rad = M_PI / 360;
  for (int i = 0; i < 361; ++i) in.ranges_m[static_cast<std::size_t>(i)] = 1.0f + 0.01f * static_cast<float>(i);
  in.ranges_m[10] = std::numeric_limits<float>::infinity();
  in.ranges_m[11] = -std::numeric_limits<float>::infinity();
  in.ranges_m[12] = std::numeric_limits<float>::quiet_NaN();
  in.ranges_m[13] = 0.01f;
  static FakeScan out;
  laser_scan_to_fake(in, out);
  // Step 540 (0 deg) is beam 180; step 180 (-90 deg) beam 0; step 900 (+90 deg) beam 360.
  EXPECT_EQ(out.range_mm[540], 2800u);
  EXPECT_EQ(out.range_mm[180], 1000u);
  EXPECT_EQ(out.range_mm[900], 4600u);
  EXPECT_EQ(out.range_mm[179], 1000u);  // half a beam spacing off: still beam 0
  EXPECT_EQ(out.range_mm[178], 1u);     // outside the fan: no object
  EXPECT_EQ(out.range_mm[902], 1u);
  EXPECT_EQ(out.range_mm[0], 1u);
  EXPECT_EQ(out.range_mm[180 + 20], 1u);  // +inf
  EXPECT_EQ(out.range_mm[180 + 22], 2u);  // -inf
  EXPECT_EQ(out.range_mm[180 + 24], 3u);  // NaN
  EXPECT_EQ(out.range_mm[180 + 26], 2u);  // 1 cm: too near
  EXPECT_EQ(out.intensity[540], 0u);
}

}  // namespace
}  // namespace agriloc::scip
