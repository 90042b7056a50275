#include "agriloc/can/replay_source.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

namespace agriloc::can {
namespace {

std::string write_log(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("agriloc_can_" + name + "_" + std::to_string(::getpid()) + ".log");
  std::ofstream(path) << text;
  return path.string();
}

TEST(ReplaySource, DeliversEveryLineFormAndReportsMalformedWithFileLine) {
  const std::string path = write_log("forms",
                                     "# header comment\n"
                                     "(1699999999.133456) vcan0 00380065#0200005040\n"
                                     "(1699999999.133556)  can0 123#DEADBEEF\n"
                                     "(1699999999.133656) vcan0 12345678#R\n"
                                     "(1699999999.133756) vcan0 123##1112233\n"
                                     "(1699999999.133856) vcan0 20000040#0000000000000000\n"
                                     "(1699999999.133956123) vcan0 7FF#\n"
                                     "(1699999999.134056) vcan0 123#11223344 T\n"
                                     "(1699999999.1341) vcan0 123#00\n"
                                     "\n"
                                     "(1699999999.134156) vcan0 123#ABC\n"
                                     "(1699999999.134256) vcan0 00380066#0200005040");  // no final newline
  auto src = ReplaySource::open({path, "", false, 1.0});
  ASSERT_TRUE(src) << src.error();
  std::vector<CanFrame> frames;
  std::vector<std::string> problems;
  CanFrame f;
  for (;;) {
    const auto r = (*src)->read(f, 0);
    if (r) {
      frames.push_back(f);
    } else if (r.error() == CanError::kMalformedLine) {
      problems.emplace_back((*src)->last_diagnostic());
    } else {
      break;
    }
  }
  ASSERT_EQ(problems.size(), 2U);
  EXPECT_EQ(problems[0].rfind(path + ":9: malformed timestamp", 0), 0U) << problems[0];
  EXPECT_EQ(problems[1].rfind(path + ":11: bad frame data", 0), 0U) << problems[1];
  ASSERT_EQ(frames.size(), 8U);
  EXPECT_EQ(frames[0].id(), 0x00380065U);
  EXPECT_EQ(frames[1].id(), 0x123U);
  EXPECT_TRUE(frames[2].remote());
  EXPECT_TRUE(frames[3].fd);
  EXPECT_TRUE(frames[4].error());
  EXPECT_EQ(frames[5].stamp_ns, 1699999999'133956123LL);
  EXPECT_EQ(frames[7].id(), 0x00380066U);
  const auto h = (*src)->health();
  EXPECT_EQ(h.malformed_lines, 2U);
  EXPECT_EQ(h.frames, 8U);
  EXPECT_FALSE(h.link_up);
  EXPECT_EQ(std::string((*src)->last_diagnostic()).rfind(path + ":11: bad frame data", 0), 0U)
      << (*src)->last_diagnostic();
  const auto r = (*src)->read(f, 0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), CanError::kEndOfLog);
  EXPECT_EQ((*src)->now_ns(), 1699999999'134256000LL);
  std::filesystem::remove(path);
}

TEST(ReplaySource, InterfaceFilterAndLongLines) {
  std::string text = "(1.000000) can0 123#00\n(1.000001) vcan0 124#00\n(1.000002) vcan0 ";
  text += std::string(600, 'A');
  text += "\n(1.000003) vcan0 125#00\n";
  const std::string path = write_log("filter", text);
  auto src = ReplaySource::open({path, "vcan0", false, 1.0});
  ASSERT_TRUE(src);
  CanFrame f;
  ASSERT_TRUE((*src)->read(f, 0));
  EXPECT_EQ(f.id(), 0x124U);
  const auto r = (*src)->read(f, 0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), CanError::kMalformedLine);
  ASSERT_TRUE((*src)->read(f, 0));
  EXPECT_EQ(f.id(), 0x125U);
  EXPECT_EQ((*src)->health().skipped_lines, 1U);
  EXPECT_EQ((*src)->health().malformed_lines, 1U);
  EXPECT_NE(std::strstr((*src)->last_diagnostic(), ":3: line too long"), nullptr) << (*src)->last_diagnostic();
  std::filesystem::remove(path);
}

// A clock the test steps: sleep_ns() advances it, nothing really waits.
class StepClock final : public PacingClock {
 public:
  [[nodiscard]] StampNs now_ns() const noexcept override { return t_; }
  void sleep_ns(StampNs ns) noexcept override {
    if (ns > 0) t_ += ns;
    ++sleeps;
  }
  int sleeps{0};

 private:
  StampNs t_{1'000'000'000};
};

TEST(ReplaySource, RealtimePacingFollowsTheLogStamps) {
  // Three frames 60 ms apart, replayed at 2x: due 0, 30 and 60 ms after the first read.
  const std::string path = write_log("pace",
                                     "(100.000000) vcan0 123#00\n"
                                     "(100.060000) vcan0 123#01\n"
                                     "(100.120000) vcan0 123#02\n");
  StepClock clock;
  auto src = ReplaySource::open({path, "", true, 2.0, &clock});
  ASSERT_TRUE(src);
  CanFrame f;
  const StampNs t0 = clock.now_ns();
  ASSERT_TRUE((*src)->read(f, 0));  // the first frame is due at once
  EXPECT_EQ(clock.now_ns(), t0);
  auto r = (*src)->read(f, 0);      // the second is not due yet
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), CanError::kTimeout);
  EXPECT_EQ((*src)->now_ns(), 100 * kNsPerSecond);  // log time: no time passed
  // 5 ms reads: five time out (5, 10, ..., 25 ms), the sixth sleeps the last 5 ms and delivers.
  int timeouts = 0;
  while (!(r = (*src)->read(f, 5))) ++timeouts;
  EXPECT_EQ(f.data[0], 1);
  EXPECT_EQ(timeouts, 5);
  EXPECT_EQ(clock.now_ns() - t0, 30'000'000);
  EXPECT_EQ((*src)->now_ns(), 100 * kNsPerSecond + 60'000'000);  // log time at 2x
  // A read with a long timeout sleeps exactly until the frame is due.
  ASSERT_TRUE((*src)->read(f, 1000));
  EXPECT_EQ(f.data[0], 2);
  EXPECT_EQ(clock.now_ns() - t0, 60'000'000);
  EXPECT_EQ(f.stamp_ns, 100 * kNsPerSecond + 120'000'000);  // recorded stamps are kept
  std::filesystem::remove(path);
}

TEST(ReplaySource, MissingFileFailsAtOpenWithPath) {
  auto src = ReplaySource::open({"/nonexistent/dir/run.log", "", false, 1.0});
  ASSERT_FALSE(src);
  EXPECT_NE(src.error().find("/nonexistent/dir/run.log: cannot open candump log"), std::string::npos) << src.error();
}

}  // namespace
}  // namespace agriloc::can
