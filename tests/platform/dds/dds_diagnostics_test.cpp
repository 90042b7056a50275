// The diagnostics message's search candidates: set_candidates (clamp, skip, renormalise,
// allocation-free), the XCDR1 layout a ROS 2 decoder of the shipped .msg expects, and that
// the shipped .msg declares the IDL's fields in order. No network.

#include "agriloc/dds/diagnostics.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <numeric>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "agriloc/dds/wire.hpp"
#include "alloc_counter.hpp"
#include "dds/ddsi/ddsi_cdrstream.h"

namespace agriloc::dds {
namespace {

constexpr std::uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1 (Cyclone 0.10)
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

float weight_sum(const LocalizationDiagnostics& d) {
  return std::accumulate(d.candidate_weight.begin(), d.candidate_weight.begin() + d.candidate_count, 0.0F);
}

TEST(DdsDiagnostics, ThreeCandidatesAreCopiedInOrder) {
  const std::array<Pose2, 3> poses{{{1.0, 2.0, 0.5}, {-3.0, 4.0, -1.0}, {10.0, 0.25, 3.0}}};
  const std::array<double, 3> weights{0.7, 0.2, 0.1};
  LocalizationDiagnostics d;
  set_candidates(d, poses, weights, true, 4.5);
  ASSERT_EQ(d.candidate_count, 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_FLOAT_EQ(d.candidate_x_m[i], static_cast<float>(poses[i].x)) << i;
    EXPECT_FLOAT_EQ(d.candidate_y_m[i], static_cast<float>(poses[i].y)) << i;
    EXPECT_FLOAT_EQ(d.candidate_yaw_rad[i], static_cast<float>(poses[i].yaw)) << i;
    EXPECT_FLOAT_EQ(d.candidate_weight[i], static_cast<float>(weights[i])) << i;
  }
  for (std::size_t i = 3; i < kMaxDiagnosticsCandidates; ++i) {
    EXPECT_EQ(d.candidate_x_m[i], 0.0F);
    EXPECT_EQ(d.candidate_weight[i], 0.0F);
  }
  EXPECT_TRUE(d.search_active);
  EXPECT_FLOAT_EQ(d.search_lead_nats, 4.5F);
}

TEST(DdsDiagnostics, ClampsToEightAndRenormalisesTheListedOnes) {
  // 16 candidates (the estimator's maximum) with weights 16, 15, ..., 1 (sum 136): only the
  // first 8 (sum 100) are listed, and their weights then sum to 1.
  std::array<Pose2, 16> poses{};
  std::array<double, 16> weights{};
  for (std::size_t i = 0; i < 16; ++i) {
    poses[i] = {static_cast<double>(i), -static_cast<double>(i), 0.1 * static_cast<double>(i)};
    weights[i] = static_cast<double>(16 - i) / 136.0;
  }
  LocalizationDiagnostics d;
  set_candidates(d, poses, weights, true, 1.0);
  ASSERT_EQ(d.candidate_count, kMaxDiagnosticsCandidates);
  for (std::size_t i = 0; i < kMaxDiagnosticsCandidates; ++i) {
    EXPECT_FLOAT_EQ(d.candidate_x_m[i], static_cast<float>(i));
    EXPECT_FLOAT_EQ(d.candidate_weight[i], static_cast<float>(static_cast<double>(16 - i) / 100.0));
  }
  EXPECT_NEAR(weight_sum(d), 1.0F, 1e-6F);
}

TEST(DdsDiagnostics, SkipsNonFiniteAndNegativeEntries) {
  const std::array<Pose2, 6> poses{{{kNan, 0.0, 0.0},
                                    {1.0, 1.0, 0.0},
                                    {2.0, kInf, 0.0},
                                    {3.0, 3.0, kNan},
                                    {4.0, 4.0, 0.0},
                                    {5.0, 5.0, 0.0}}};
  const std::array<double, 6> weights{0.3, 0.2, 0.1, 0.1, kNan, -0.1};
  LocalizationDiagnostics d;
  set_candidates(d, poses, weights, true, 2.0);
  ASSERT_EQ(d.candidate_count, 1U);  // only {1, 1, 0} has a finite pose and a usable weight
  EXPECT_FLOAT_EQ(d.candidate_x_m[0], 1.0F);
  EXPECT_FLOAT_EQ(d.candidate_weight[0], 1.0F);
  for (std::size_t i = 1; i < kMaxDiagnosticsCandidates; ++i) EXPECT_EQ(d.candidate_x_m[i], 0.0F);

  // NaN entries do not use up the 8 slots: 10 NaN poses before 9 good ones still list 8.
  std::vector<Pose2> many(19, Pose2{kNan, 0.0, 0.0});
  for (std::size_t i = 10; i < 19; ++i) many[i] = {static_cast<double>(i), 0.0, 0.0};
  const std::vector<double> w(19, 1.0);
  set_candidates(d, many, w, true, 0.5);
  ASSERT_EQ(d.candidate_count, 8U);
  EXPECT_FLOAT_EQ(d.candidate_x_m[0], 10.0F);
  EXPECT_FLOAT_EQ(d.candidate_x_m[7], 17.0F);
  EXPECT_FLOAT_EQ(d.candidate_weight[3], 0.125F);
}

TEST(DdsDiagnostics, EdgeCases) {
  LocalizationDiagnostics d;
  // Mismatched lengths: pairs beyond the shorter span are ignored.
  const std::array<Pose2, 3> poses{{{1.0, 0.0, 0.0}, {2.0, 0.0, 0.0}, {3.0, 0.0, 0.0}}};
  const std::array<double, 2> two{0.5, 0.5};
  set_candidates(d, poses, two, true, 0.0);
  EXPECT_EQ(d.candidate_count, 2U);
  // All-zero weights: equal weights instead of 0/0.
  const std::array<double, 3> zeros{0.0, 0.0, 0.0};
  set_candidates(d, poses, zeros, true, 0.0);
  ASSERT_EQ(d.candidate_count, 3U);
  EXPECT_FLOAT_EQ(d.candidate_weight[2], 1.0F / 3.0F);
  // Huge weights do not overflow the normalisation (their sum would be inf).
  const std::array<double, 3> huge{1e308, 1e308, 5e307};
  set_candidates(d, poses, huge, true, 0.0);
  EXPECT_FLOAT_EQ(d.candidate_weight[0], 0.4F);
  EXPECT_FLOAT_EQ(d.candidate_weight[2], 0.2F);
  // Yaw normalised to (-pi, pi]; a single candidate's +inf lead is kept, a NaN lead becomes 0.
  const std::array<Pose2, 1> wrapped{{{0.0, 0.0, 2.0 * std::numbers::pi + 0.25}}};
  const std::array<double, 1> one{1.0};
  set_candidates(d, wrapped, one, true, kInf);
  EXPECT_NEAR(d.candidate_yaw_rad[0], 0.25F, 1e-6F);
  EXPECT_TRUE(std::isinf(d.search_lead_nats) && d.search_lead_nats > 0.0F);
  set_candidates(d, wrapped, one, true, kNan);
  EXPECT_EQ(d.search_lead_nats, 0.0F);
  // Tracking again: empty input clears every slot left from the last call.
  set_candidates(d, poses, zeros, true, 3.0);
  set_candidates(d, std::span<const Pose2>{}, std::span<const double>{}, false, 0.0);
  EXPECT_EQ(d.candidate_count, 0U);
  EXPECT_FALSE(d.search_active);
  EXPECT_EQ(d.search_lead_nats, 0.0F);
  for (std::size_t i = 0; i < kMaxDiagnosticsCandidates; ++i) {
    EXPECT_EQ(d.candidate_x_m[i], 0.0F);
    EXPECT_EQ(d.candidate_weight[i], 0.0F);
  }
}

// Shaped like the estimator's localizer::PoseCandidate (dds does not link the estimator).
struct FakeCandidate {
  Pose2 map_T_base{};
  double weight{0.0};
};

TEST(DdsDiagnostics, CandidateStructOverloadMatchesTheParallelArrays) {
  std::array<FakeCandidate, 16> c{};  // the estimator's fixed array, 5 alive
  for (std::size_t i = 0; i < 5; ++i) c[i] = {{1.0 + static_cast<double>(i), 2.0, -0.5}, 0.2};
  c[1].weight = kNan;
  LocalizationDiagnostics a;
  set_candidates(a, std::span(c.data(), 5), true, 7.0);  // non-const span deduces too
  std::array<Pose2, 5> poses{};
  std::array<double, 5> weights{};
  for (std::size_t i = 0; i < 5; ++i) {
    poses[i] = c[i].map_T_base;
    weights[i] = c[i].weight;
  }
  LocalizationDiagnostics b;
  set_candidates(b, poses, weights, true, 7.0);
  EXPECT_EQ(a.candidate_count, 4U);
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
  const std::span<const FakeCandidate> const_view(c.data(), 5);
  LocalizationDiagnostics e;
  set_candidates(e, const_view, true, 7.0);
  EXPECT_EQ(std::memcmp(&a, &e, sizeof a), 0);
}

TEST(DdsDiagnostics, SetCandidatesAllocatesNothing) {
  std::array<Pose2, 16> poses{};
  std::array<double, 16> weights{};
  std::array<FakeCandidate, 16> c{};
  for (std::size_t i = 0; i < 16; ++i) {
    poses[i] = {static_cast<double>(i), 1.0, 0.0};
    weights[i] = i % 5 == 3 ? kNan : 1.0 / 16.0;
    c[i] = {poses[i], weights[i]};
  }
  LocalizationDiagnostics d;
  const test::AllocCounter counter;
  for (int k = 0; k < 1000; ++k) {
    set_candidates(d, poses, weights, true, 1.0);
    set_candidates(d, std::span(c), true, 1.0);
    set_candidates(d, std::span<const Pose2>{}, std::span<const double>{}, false, 0.0);
  }
  EXPECT_EQ(counter.thread_allocations(), 0U);
  set_candidates(d, poses, weights, true, 1.0);
  EXPECT_EQ(d.candidate_count, 8U);  // the loop did real work
}

// The XCDR1 body a ROS 2 node decoding the shipped LocalizationDiagnostics.msg reads: the old
// fields end at 80 (with frame_id "map"), then uint8 candidate_count at 80, 3 pad bytes, four
// float32[8] arrays at 84, 116, 148, 180, bool search_active at 212, 3 pad bytes, float32
// search_lead_nats at 216; 220 bytes in all (+ 4-byte encapsulation header on the wire).
TEST(DdsDiagnostics, Xcdr1LayoutOfTheCandidateFields) {
  agriloc_msgs_msg_dds__LocalizationDiagnostics_ m{};
  m.header.frame_id = const_cast<char*>("map");
  m.initial_pose_rejected = 0xA1B2C3D4U;
  m.candidate_count = 3;
  for (int i = 0; i < 8; ++i) {
    m.candidate_x_m[i] = 1.0F + static_cast<float>(i);
    m.candidate_y_m[i] = 10.0F + static_cast<float>(i);
    m.candidate_yaw_rad[i] = -0.5F * static_cast<float>(i);
    m.candidate_weight[i] = 0.125F;
  }
  m.search_active = true;
  m.search_lead_nats = 6.25F;
  m.integrity = 1;
  m.degraded_inputs = 5;
  m.integrity_age_s = 1.5F;
  dds_ostream_t os;
  dds_ostream_init(&os, 0, kXcdr1);
  dds_stream_write(&os, reinterpret_cast<const char*>(&m), agriloc_msgs_msg_dds__LocalizationDiagnostics__desc.m_ops);
  ASSERT_EQ(os.m_index, 228U);  // + uint8 integrity, uint8 degraded_inputs, 2 pad, float32 integrity_age_s
  const auto f32 = [&](std::size_t off) {
    float v = 0.0F;
    std::memcpy(&v, os.m_buffer + off, sizeof v);
    return v;
  };
  std::uint32_t rejected = 0;
  std::memcpy(&rejected, os.m_buffer + 76, sizeof rejected);
  EXPECT_EQ(rejected, 0xA1B2C3D4U);  // the last old field, unmoved
  EXPECT_EQ(os.m_buffer[80], 3U);
  for (int pad = 81; pad < 84; ++pad) EXPECT_EQ(os.m_buffer[pad], 0U) << pad;
  EXPECT_EQ(f32(84), 1.0F);
  EXPECT_EQ(f32(84 + 7 * 4), 8.0F);
  EXPECT_EQ(f32(116), 10.0F);
  EXPECT_EQ(f32(148 + 4), -0.5F);
  EXPECT_EQ(f32(180 + 7 * 4), 0.125F);
  EXPECT_EQ(os.m_buffer[212], 1U);
  EXPECT_EQ(f32(216), 6.25F);
  EXPECT_EQ(os.m_buffer[220], 1U);  // integrity
  EXPECT_EQ(os.m_buffer[221], 5U);  // degraded_inputs
  EXPECT_EQ(f32(224), 1.5F);        // integrity_age_s

  // And back through Cyclone's reader ops: every field survives.
  dds_istream_t is;
  dds_istream_init(&is, os.m_index, os.m_buffer, kXcdr1);
  agriloc_msgs_msg_dds__LocalizationDiagnostics_ back{};
  dds_stream_read(&is, reinterpret_cast<char*>(&back), agriloc_msgs_msg_dds__LocalizationDiagnostics__desc.m_ops);
  EXPECT_STREQ(back.header.frame_id, "map");
  EXPECT_EQ(back.candidate_count, 3U);
  EXPECT_EQ(std::memcmp(back.candidate_yaw_rad, m.candidate_yaw_rad, sizeof m.candidate_yaw_rad), 0);
  EXPECT_TRUE(back.search_active);
  EXPECT_EQ(back.search_lead_nats, 6.25F);
  EXPECT_EQ(back.integrity, 1U);
  EXPECT_EQ(back.integrity_age_s, 1.5F);
  dds_free(back.header.frame_id);
  dds_istream_fini(&is);
  dds_ostream_fini(&os);
}

// ---- the shipped .msg against the IDL ----------------------------------------------------

struct Field {
  std::string type;  // in .msg spelling: "float32", "float32[8]", "std_msgs/Header", ...
  std::string name;
  bool operator==(const Field&) const = default;
};

std::string slurp(const char* path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Members of `struct LocalizationDiagnostics_ { ... };`, IDL types mapped the way rosidl maps
// .msg types to IDL (float32 <-> float, bool <-> boolean, T[N] name <-> T name[N]).
std::vector<Field> idl_fields(const std::string& idl) {
  std::vector<Field> out;
  const std::size_t open = idl.find('{', idl.find("struct LocalizationDiagnostics_"));
  const std::size_t close = idl.find("};", open);
  std::istringstream body(idl.substr(open + 1, close - open - 1));
  const std::regex member(R"(^\s*([A-Za-z_:0-9]+)\s+([A-Za-z_0-9]+)(\[([0-9]+)\])?\s*;)");
  std::string line;
  while (std::getline(body, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, member)) continue;
    std::string t = m[1];
    if (t == "float") t = "float32";
    if (t == "double") t = "float64";
    if (t == "boolean") t = "bool";
    if (t == "std_msgs::msg::dds_::Header_") t = "std_msgs/Header";
    if (m[3].matched) t += "[" + m[4].str() + "]";
    out.push_back({t, m[2]});
  }
  return out;
}

// The fields of platform/dds/msg/LocalizationDiagnostics.msg (comments stripped).
std::vector<Field> msg_file_fields(const std::string& text) {
  std::vector<Field> out;
  std::istringstream block(text);
  std::string line;
  while (std::getline(block, line)) {
    line = line.substr(0, line.find('#'));
    std::istringstream ls(line);
    Field f;
    if (ls >> f.type >> f.name) out.push_back(f);
  }
  return out;
}

TEST(DdsDiagnostics, MsgFileDeclaresTheIdlFieldsInOrder) {
  const std::vector<Field> idl = idl_fields(slurp(AGRILOC_DIAG_IDL));
  const std::vector<Field> msg = msg_file_fields(slurp(AGRILOC_DIAG_MSG));
  ASSERT_EQ(idl.size(), 27U);  // 17 fields before the search, 7 for it, 3 for integrity
  EXPECT_EQ(idl[23], (Field{"float32", "search_lead_nats"}));
  EXPECT_EQ(idl.back(), (Field{"float32", "integrity_age_s"}));
  EXPECT_EQ(idl[17], (Field{"uint8", "candidate_count"}));
  EXPECT_EQ(idl[18], (Field{"float32[8]", "candidate_x_m"}));
  ASSERT_EQ(msg.size(), idl.size());
  for (std::size_t i = 0; i < idl.size(); ++i) {
    EXPECT_EQ(msg[i].type, idl[i].type) << i << " " << idl[i].name;
    EXPECT_EQ(msg[i].name, idl[i].name) << i;
  }
}

}  // namespace
}  // namespace agriloc::dds
