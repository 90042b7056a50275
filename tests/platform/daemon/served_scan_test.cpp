// ServedScanMatcher: a received frame gets the log stamp of the scan the fake
// sent with the frame's SCIP time stamp, whatever the arrival times.
#include <gtest/gtest.h>

#include "agriloc/daemon/carmen_provider.hpp"

namespace agriloc::daemon {
namespace {

TEST(ServedScanMatcher, MatchesByTimeStampAndSkipsFramesThatNeverArrived) {
  ServedScanQueue q(64);
  ServedScanMatcher m;
  // Four frames sent in one burst (the fake ran late), then one more.
  for (std::uint32_t i = 0; i < 4; ++i) ASSERT_TRUE(q.try_push(ServedScan{1000 + 25 * i, 5'000'000'000 + 25'000'000 * i}));
  m.take(q);
  EXPECT_EQ(m.pending(), 4u);
  StampNs t = 0;
  ASSERT_TRUE(m.match(1000, t));
  EXPECT_EQ(t, 5'000'000'000);
  // The frame stamped 1025 was lost (truncated): 1050 still finds its own scan.
  ASSERT_TRUE(m.match(1050, t));
  EXPECT_EQ(t, 5'050'000'000);
  EXPECT_EQ(m.pending(), 1u);
  EXPECT_FALSE(m.match(1025, t)) << "an entry is consumed once, and skipped entries are gone";
  EXPECT_EQ(m.pending(), 1u) << "a miss consumes nothing";
  ASSERT_TRUE(q.try_push(ServedScan{1100, 5'100'000'000}));
  m.take(q);
  ASSERT_TRUE(m.match(1075, t));
  EXPECT_EQ(t, 5'075'000'000);
  ASSERT_TRUE(m.match(1100, t));
  EXPECT_EQ(t, 5'100'000'000);
  EXPECT_EQ(m.pending(), 0u);
}

TEST(ServedScanMatcher, FramesSharingAMillisecondTakeTheirScansInOrder) {
  ServedScanQueue q(8);
  ServedScanMatcher m;
  ASSERT_TRUE(q.try_push(ServedScan{7, 1}));
  ASSERT_TRUE(q.try_push(ServedScan{7, 2}));
  ASSERT_TRUE(q.try_push(ServedScan{0xFFFFFF, 3}));  // the 24-bit clock wraps
  ASSERT_TRUE(q.try_push(ServedScan{0, 4}));
  m.take(q);
  StampNs t = 0;
  ASSERT_TRUE(m.match(7, t));
  EXPECT_EQ(t, 1);
  ASSERT_TRUE(m.match(7, t));
  EXPECT_EQ(t, 2);
  ASSERT_TRUE(m.match(0xFFFFFF, t));
  EXPECT_EQ(t, 3);
  ASSERT_TRUE(m.match(0, t));
  EXPECT_EQ(t, 4);
}

TEST(ServedScanMatcher, KeepsTheNewestEntriesWhenNoneMatchesForLong) {
  ServedScanQueue q(ServedScanMatcher::kCapacity + 8);
  ServedScanMatcher m;
  for (std::uint32_t i = 0; i < ServedScanMatcher::kCapacity + 8; ++i) ASSERT_TRUE(q.try_push(ServedScan{i, i}));
  m.take(q);
  EXPECT_EQ(m.pending(), ServedScanMatcher::kCapacity);
  StampNs t = 0;
  EXPECT_FALSE(m.match(3, t));  // forgotten
  ASSERT_TRUE(m.match(ServedScanMatcher::kCapacity + 7, t));
  EXPECT_EQ(t, static_cast<StampNs>(ServedScanMatcher::kCapacity + 7));
}

}  // namespace
}  // namespace agriloc::daemon
