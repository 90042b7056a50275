// SCIP parser: spec byte examples, every split point, faults and resync.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "agriloc/scip/encoder.hpp"
#include "agriloc/scip/encoding.hpp"
#include "agriloc/scip/parser.hpp"

namespace agriloc::scip {
namespace {

// The byte-exact exchange of the spec (section 1.7), accepted by urg_c and hokuyolx.
const std::string kSpecStream =
    "BM\n00P\n\n"
    "GD0540054201\n00P\n00AN_\n0^l0^l0^l^\n\n"
    "GE0540054201\n00P\n00FmC\n0_00@@0_00@A0_00@B@\n\n"
    "MD0540054201002;ab\n00P\n\n"
    "MD0540054201001;ab\n99b\n00LNj\n0^k0^k0^k[\n\n"
    "MD0540054201000;ab\n99b\n00LgC\n0^l0^l0^l^\n\n"
    "TM1\n00P\n00KhC\n\n";

// One observed event, flattened for comparison across splits.
struct Seen {
  ParseEvent event;
  std::string echo;
  std::string status;
  std::vector<std::uint32_t> ranges;
  std::vector<std::uint32_t> intensity;
  std::uint32_t timestamp{0};
  ParseError error{ParseError::kNone};
  bool operator==(const Seen&) const = default;
};

std::vector<Seen> parse_chunks(const std::vector<std::string>& chunks, ParserStats* stats = nullptr) {
  static ScipScan scan;  // large: keep it off the test stack
  ScipParser parser(scan);
  std::vector<Seen> out;
  for (const auto& c : chunks) {
    const auto* d = reinterpret_cast<const std::uint8_t*>(c.data());
    std::size_t off = 0;
    while (off < c.size()) {
      const auto r = parser.feed(d + off, c.size() - off);
      off += r.consumed;
      if (r.event == ParseEvent::kNone) continue;
      Seen s{r.event, std::string(parser.reply().echo_view()), std::string(parser.reply().status_view()), {}, {}, 0,
             r.event == ParseEvent::kError ? parser.error() : ParseError::kNone};
      if (r.event == ParseEvent::kScan) {
        s.ranges.assign(scan.range_mm.begin(), scan.range_mm.begin() + scan.count);
        if (scan.has_intensity) s.intensity.assign(scan.intensity.begin(), scan.intensity.begin() + scan.count);
        s.timestamp = scan.timestamp_ms;
      }
      if (r.event == ParseEvent::kReply && parser.reply().has_time) s.timestamp = parser.reply().time_ms;
      if (r.event == ParseEvent::kError) s.echo.clear(), s.status.clear();
      out.push_back(std::move(s));
    }
  }
  if (stats != nullptr) *stats = parser.stats();
  return out;
}

std::vector<Seen> parse_all(const std::string& s, ParserStats* stats = nullptr) { return parse_chunks({s}, stats); }

// Whole, every two-way split, every three-way split at a stride, and byte by byte must agree.
void expect_split_invariant(const std::string& stream) {
  const auto whole = parse_all(stream);
  for (std::size_t k = 0; k <= stream.size(); ++k) {
    ASSERT_EQ(parse_chunks({stream.substr(0, k), stream.substr(k)}), whole) << "split at " << k;
  }
  // Three-way splits on a grid (about 100 x 100 points for long streams).
  const std::size_t sa = std::max<std::size_t>(7, stream.size() / 97);
  const std::size_t sb = std::max<std::size_t>(5, stream.size() / 101);
  for (std::size_t a = 0; a < stream.size(); a += sa) {
    for (std::size_t b = a; b <= stream.size(); b += sb) {
      ASSERT_EQ(parse_chunks({stream.substr(0, a), stream.substr(a, b - a), stream.substr(b)}), whole)
          << "split at " << a << "," << b;
    }
  }
  std::vector<std::string> bytes;
  for (const char c : stream) bytes.emplace_back(1, c);
  ASSERT_EQ(parse_chunks(bytes), whole);
}

TEST(ScipEncoding, SpecExamples) {
  char b[4];
  encode(1234, 2, b);
  EXPECT_EQ(std::string(b, 2), "CB");
  encode(5432, 3, b);
  EXPECT_EQ(std::string(b, 3), "1Dh");
  encode(16000000, 4, b);
  EXPECT_EQ(std::string(b, 4), "m2@0");
  EXPECT_EQ(decode("CB", 2), 1234);
  EXPECT_EQ(decode("1Dh", 3), 5432);
  EXPECT_EQ(decode("m2@0", 4), 16000000);
  EXPECT_EQ(decode("0p", 2), -1);
  EXPECT_EQ(decode("/0", 2), -1);
  // Spec status lines and the ';'-excluding info checksum.
  for (const char* s : {"00P", "99b", "01Q", "0Ee", "0Ff", "0Mm", "10Q"}) {
    EXPECT_EQ(checksum({s, 2}), s[2]) << s;
  }
  EXPECT_EQ(checksum("DMIN:23"), '7');
  EXPECT_EQ(checksum("DMAX:60000"), 'J');
  EXPECT_EQ(checksum("ARES:1440"), '^');
  EXPECT_EQ(checksum("AFRT:540"), '0');
  EXPECT_EQ(checksum("SCAN:2400"), 'U');
}

TEST(ScipParser, SpecStreamDecodes) {
  ParserStats st;
  const auto ev = parse_all(kSpecStream, &st);
  ASSERT_EQ(ev.size(), 7u);
  EXPECT_EQ(ev[0].event, ParseEvent::kReply);
  EXPECT_EQ(ev[0].echo, "BM");
  EXPECT_EQ(ev[0].status, "00");
  EXPECT_EQ(ev[1].event, ParseEvent::kScan);
  EXPECT_EQ(ev[1].ranges, (std::vector<std::uint32_t>{3004, 3004, 3004}));
  EXPECT_EQ(ev[1].timestamp, static_cast<std::uint32_t>(decode("00AN", 4)));
  EXPECT_EQ(ev[2].event, ParseEvent::kScan);
  EXPECT_EQ(ev[2].ranges, (std::vector<std::uint32_t>{3008, 3008, 3008}));
  EXPECT_EQ(ev[2].intensity, (std::vector<std::uint32_t>{1040, 1041, 1042}));
  EXPECT_EQ(ev[3].event, ParseEvent::kReply);  // MD ack 00
  EXPECT_EQ(ev[3].echo, "MD0540054201002;ab");
  EXPECT_EQ(ev[4].event, ParseEvent::kScan);
  EXPECT_EQ(ev[4].ranges, (std::vector<std::uint32_t>{3003, 3003, 3003}));
  EXPECT_EQ(ev[5].ranges, (std::vector<std::uint32_t>{3004, 3004, 3004}));
  EXPECT_EQ(ev[6].event, ParseEvent::kReply);
  EXPECT_EQ(ev[6].echo, "TM1");
  EXPECT_EQ(ev[6].timestamp, static_cast<std::uint32_t>(decode("00Kh", 4)));
  EXPECT_EQ(st.scans, 4u);
  EXPECT_EQ(st.checksum_errors + st.malformed + st.garbage_lines + st.truncated, 0u);
}

TEST(ScipParser, SpecStreamEverySplit) { expect_split_invariant(kSpecStream); }

TEST(ScipParser, ScanFieldsFromEcho) {
  ScipScan scan;
  ScipParser p(scan);
  const auto r = p.feed(std::string_view("MD0540054201001;ab\n99b\n00LNj\n0^k0^k0^k[\n\n"));
  ASSERT_EQ(r.event, ParseEvent::kScan);
  EXPECT_EQ(scan.start_step, 540);
  EXPECT_EQ(scan.end_step, 542);
  EXPECT_EQ(scan.cluster, 1);
  EXPECT_EQ(scan.remaining, 1);
  EXPECT_EQ(scan.count, 3);
  EXPECT_FALSE(scan.has_intensity);
  EXPECT_EQ(scan.codes[0], StepCode::kValid);
}

// A full UTM-30LX scan built with the encoder, with error codes, ME intensities,
// clusters and the 24-bit timestamp extremes.
std::string full_scan_stream(const char* cmd, int cluster, std::uint32_t ts, bool intensity) {
  std::vector<std::uint32_t> r;
  std::vector<std::uint32_t> in;
  const int n = (1080 + cluster) / cluster;
  for (int i = 0; i < n; ++i) {
    r.push_back(i % 97 == 0 ? static_cast<std::uint32_t>(1 + i % 5) : static_cast<std::uint32_t>(23 + (i * 911) % 59977));
    in.push_back(static_cast<std::uint32_t>((i * 37) % 262144));
  }
  std::vector<char> buf(20000);
  ReplyWriter w(buf);
  char echo[32];
  std::snprintf(echo, sizeof echo, "%s%04d%04d%02d000", cmd, 0, 1080, cluster);
  w.line(cmd[0] == 'M' ? echo : std::string(echo).substr(0, 12));
  w.status(cmd[0] == 'M' ? "99" : "00");
  w.time(ts);
  w.data(r, intensity ? std::span<const std::uint32_t>(in) : std::span<const std::uint32_t>(), 3);
  w.line("");
  EXPECT_FALSE(w.overflowed());
  return std::string(w.view());
}

TEST(ScipParser, FullMdScanRoundTrip) {
  const std::string s = full_scan_stream("MD", 1, 0xFFFFFF, false);
  // 1081*3 = 3243 chars = 50 full blocks + 43: 51 data lines.
  EXPECT_EQ(s.size(), std::string("MD0000108001000\n99b\nxxxxx\n").size() + 50 * 66 + 45 + 1);
  const auto ev = parse_all(s);
  ASSERT_EQ(ev.size(), 1u);
  ASSERT_EQ(ev[0].event, ParseEvent::kScan);
  ASSERT_EQ(ev[0].ranges.size(), 1081u);
  EXPECT_EQ(ev[0].ranges[0], 1u);
  EXPECT_EQ(ev[0].ranges[1], 23u + 911u);
  EXPECT_EQ(ev[0].timestamp, 0xFFFFFFu);
}

TEST(ScipParser, FullScansEverySplit) {
  expect_split_invariant(full_scan_stream("ME", 1, 12345, true));
  expect_split_invariant(full_scan_stream("MD", 3, 0, false) + kSpecStream);
}

TEST(ScipParser, ErrorCodesAreClassified) {
  ScipScan scan;
  ScipParser p(scan);
  std::vector<std::uint32_t> r{1, 2, 3, 4, 5, 0, 10, 22, 23, 60000, 60001};
  std::vector<char> buf(512);
  ReplyWriter w(buf);
  w.line("GD0000001001");
  w.status("00");
  w.time(7);
  w.data(r, {}, 3);
  w.line("");
  ASSERT_EQ(p.feed(w.view()).event, ParseEvent::kScan);
  const StepCode want[] = {StepCode::kNoObject, StepCode::kTooNear, StepCode::kMeasurementError,
                           StepCode::kOutOfRange, StepCode::kOther, StepCode::kOther, StepCode::kBelowMin,
                           StepCode::kBelowMin, StepCode::kValid, StepCode::kValid, StepCode::kAboveMax};
  ASSERT_EQ(scan.count, 11);
  for (int i = 0; i < 11; ++i) EXPECT_EQ(scan.codes[static_cast<std::size_t>(i)], want[i]) << i;
}

TEST(ScipParser, InfoLinesAcceptBothChecksumVariants) {
  std::vector<char> buf(1024);
  ReplyWriter w(buf);
  w.line("PP");
  w.status("00");
  w.info("MODL", "UTM-30LX");
  w.info("DMIN", "23", true);  // sum over "DMIN:23;"
  w.info("DMAX", "60000");
  w.line("");
  ScipScan scan;
  ScipParser p(scan);
  ASSERT_EQ(p.feed(w.view()).event, ParseEvent::kReply);
  EXPECT_EQ(p.reply().field("MODL"), "UTM-30LX");
  EXPECT_EQ(p.reply().field("DMIN"), "23");
  EXPECT_EQ(p.reply().field("DMAX"), "60000");
  EXPECT_EQ(p.reply().field("NOPE"), "");
  EXPECT_EQ(p.stats().info_checksum_with_semicolon, 1u);
  // The spec capture, byte for byte.
  ASSERT_EQ(p.feed(std::string_view("PP\n00P\nDMIN:23;7\nDMAX:60000;J\nARES:1440;^\n\n")).event, ParseEvent::kReply);
  EXPECT_EQ(p.reply().field("ARES"), "1440");
  // A wrong info checksum is an error.
  ASSERT_EQ(p.feed(std::string_view("PP\n00P\nDMIN:23;8\n\n")).event, ParseEvent::kError);
  EXPECT_EQ(p.error(), ParseError::kChecksum);
}

TEST(ScipParser, LegacyOneCharStatus) {
  ScipScan scan;
  ScipParser p(scan);
  ASSERT_EQ(p.feed(std::string_view("SCIP2.0\n0\n\n")).event, ParseEvent::kReply);
  EXPECT_TRUE(p.reply().legacy_status);
  EXPECT_EQ(p.reply().status_view(), "0");
  EXPECT_FALSE(p.reply().ok());
  ASSERT_EQ(p.feed(std::string_view("SCIP2.0\n0Ee\n\n")).event, ParseEvent::kReply);
  EXPECT_EQ(p.reply().status_view(), "0E");
}

// Each corruption is counted, the reply dropped, and the next reply parsed.
std::string with_sum(const std::string& body) { return body + checksum(body); }

struct FaultCase {
  const char* name;
  std::string bad;
  ParseError error;
};

TEST(ScipParser, FaultsResyncAtNextReply) {
  const std::string good = "MD0540054201000;ab\n99b\n00LgC\n0^l0^l0^l^\n\n";
  const std::vector<FaultCase> cases = {
      {"data checksum", "MD0540054201000;ab\n99b\n00LgC\n0^l0^l0^l_\n\n", ParseError::kChecksum},
      {"status checksum", "MD0540054201000;ab\n99c\n00LgC\n0^l0^l0^l^\n\n", ParseError::kChecksum},
      {"timestamp checksum", "MD0540054201000;ab\n99b\n00LgD\n0^l0^l0^l^\n\n", ParseError::kChecksum},
      {"garbage echo", "\x01\x02garbage\n\n", ParseError::kGarbage},
      {"lowercase echo", "xx\n00P\n\n", ParseError::kGarbage},
      {"overlong", std::string(300, 'A') + "\n\n", ParseError::kOverlong},
      {"too few values", "MD0540054301000;ab\n99b\n00LgC\n0^l0^l0^l^\n\n", ParseError::kTruncated},
      {"too many values", "MD0540054101000;ab\n99b\n00LgC\n0^l0^l0^l^\n\n", ParseError::kMalformed},
      {"no data at all", "MD0540054201000;ab\n99b\n\n", ParseError::kTruncated},
      {"bad status shape", "BM\n00\n\n", ParseError::kMalformed},
      {"echo params", "MD05400542A1000\n99b\n00LgC\n0^l0^l0^l^\n\n", ParseError::kMalformed},
      {"bad char in data", "GD0540054201\n00P\n00AN_\n" + with_sum("0^l0^l0^\x7f") + "\n\n", ParseError::kMalformed},
      {"data after short line", "GD0540054201\n00P\n00AN_\n" + with_sum("0^l") + "\n" + with_sum("0^l0^l") + "\n\n",
       ParseError::kMalformed},
      // A truncated scan whose tail merged into the next reply's echo line.
      {"truncated merge", "MD0540054201000;ab\n99b\n00LgC\n0^l0^", ParseError::kChecksum},
  };
  for (const auto& c : cases) {
    ParserStats st;
    const auto ev = parse_all(c.bad + good + good, &st);
    ASSERT_GE(ev.size(), 2u) << c.name;
    EXPECT_EQ(ev[0].event, ParseEvent::kError) << c.name;
    EXPECT_EQ(ev[0].error, c.error) << c.name;
    EXPECT_EQ(ev.back().event, ParseEvent::kScan) << c.name;
    EXPECT_EQ(ev.back().ranges, (std::vector<std::uint32_t>{3004, 3004, 3004})) << c.name;
    for (const auto& e : ev) {
      if (e.event == ParseEvent::kScan) {
        EXPECT_EQ(e.ranges.size(), 3u) << c.name;  // never a corrupt scan
      }
    }
    expect_split_invariant(c.bad + good);
  }
}

TEST(ScipParser, AbortReplyCountsTruncation) {
  ScipScan scan;
  ScipParser p(scan);
  EXPECT_EQ(p.feed(std::string_view("MD0540054201000;ab\n99b\n00L")).event, ParseEvent::kNone);
  EXPECT_TRUE(p.in_reply());
  p.abort_reply();
  EXPECT_FALSE(p.in_reply());
  EXPECT_EQ(p.stats().truncated, 1u);
  EXPECT_EQ(p.feed(std::string_view("BM\n00P\n\n")).event, ParseEvent::kReply);
  p.abort_reply();  // nothing in flight: not counted
  EXPECT_EQ(p.stats().truncated, 1u);
}

}  // namespace
}  // namespace agriloc::scip
