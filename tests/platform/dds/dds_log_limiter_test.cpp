// LogLimiter with a clock the test drives: a flood of rejections gives at most
// burst + elapsed/period lines, and the next line names how many were held back.
#include "agriloc/dds/log_limiter.hpp"

#include <gtest/gtest.h>

namespace agriloc::dds {
namespace {

constexpr StampNs kS = 1'000'000'000;

TEST(LogLimiter, FloodIsBoundedAndSuppressedLinesAreCounted) {
  LogLimiter lim(5, 10 * kS);
  int passed = 0;
  // 1000 messages a second for 60 s.
  for (StampNs t = 0; t < 60 * kS; t += kS / 1000) passed += lim.allow(100 * kS + t) ? 1 : 0;
  EXPECT_EQ(passed, 5 + 5);  // the burst, then one per 10 s (at 10, 20, ..., 50 s)
  EXPECT_EQ(lim.suppressed_total(), 60'000u - 10u);
  // The next line that passes says how many were held back since the previous one.
  ASSERT_TRUE(lim.allow(100 * kS + 70 * kS));
  EXPECT_EQ(lim.suppressed(), 9999u);  // from just after the line at 50 s to the end of the flood
}

TEST(LogLimiter, QuietSourceIsNeverLimited) {
  LogLimiter lim(5, 10 * kS);
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(lim.allow(i * 10 * kS)) << i;
    EXPECT_EQ(lim.suppressed(), 0u);
  }
  // A burst of five after a quiet hour passes whole; the sixth does not.
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(lim.allow(5000 * kS + i));
  EXPECT_FALSE(lim.allow(5000 * kS + 5));
  EXPECT_EQ(lim.suppressed_total(), 1u);
}

}  // namespace
}  // namespace agriloc::dds
