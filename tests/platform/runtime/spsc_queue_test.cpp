#include "agriloc/runtime/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include "alloc_counter.hpp"
#include "agriloc/core/types.hpp"

namespace agriloc::runtime {
namespace {

struct Msg {
  std::uint64_t seq{0};
  std::uint64_t check{0};  // seq * constant: a torn copy would break it
  std::array<std::uint64_t, 30> pad{};
};
constexpr std::uint64_t kMul = 0x9E3779B97F4A7C15ULL;

TEST(SpscQueue, FifoOrderAndCapacity) {
  SpscQueue<int> q(3);
  EXPECT_TRUE(q.empty());
  EXPECT_TRUE(q.try_push(1));
  EXPECT_TRUE(q.try_push(2));
  EXPECT_TRUE(q.try_push(3));
  EXPECT_FALSE(q.try_push(4));
  EXPECT_EQ(q.rejected(), 1u);
  EXPECT_EQ(q.size(), 3u);
  int v = 0;
  ASSERT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(q.try_push(5));
  for (int want : {2, 3, 5}) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(q.try_pop(v));
}

TEST(SpscQueue, DropOldestKeepsNewest) {
  SpscQueue<int> q(2);
  EXPECT_EQ(q.push_drop_oldest(1), PushResult::kPushed);
  EXPECT_EQ(q.push_drop_oldest(2), PushResult::kPushed);
  EXPECT_EQ(q.push_drop_oldest(3), PushResult::kDroppedOldest);
  EXPECT_EQ(q.push_drop_oldest(4), PushResult::kDroppedOldest);
  EXPECT_EQ(q.dropped(), 2u);
  int v = 0;
  ASSERT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 3);
  ASSERT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 4);
  EXPECT_FALSE(q.try_pop(v));
}

TEST(SpscQueue, CapacityOneDropOldest) {
  SpscQueue<int> q(1);
  for (int i = 0; i < 10; ++i) q.push_drop_oldest(i);
  int v = -1;
  ASSERT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 9);
  EXPECT_EQ(q.dropped(), 9u);
}

TEST(SpscQueue, ZeroCapacityRejected) { EXPECT_THROW(SpscQueue<int>(0), std::invalid_argument); }

TEST(SpscQueue, NoAllocationAfterConstruction) {
  SpscQueue<LaserScan> q(4);
  LaserScan s;
  test::AllocCounter c;
  for (int i = 0; i < 100; ++i) {
    s.sequence = static_cast<std::uint32_t>(i);
    q.push_drop_oldest(s);
    q.try_push(s);
    if (i % 3 == 0) q.try_pop(s);
  }
  EXPECT_EQ(c.thread_allocations(), 0u);
}

// Two threads hammer a small queue; the consumer checks that every element is
// intact (no torn copy) and strictly increasing (FIFO, nothing duplicated), and
// the books balance: pushed = popped + dropped + rejected-at-push.
void stress(bool drop_oldest) {
  constexpr std::uint64_t kCount = 100'000;
  SpscQueue<Msg> q(8);
  std::atomic<bool> done{false};
  std::uint64_t rejected_at_push = 0;
  std::thread producer([&] {
    Msg m;
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      m.seq = i;
      m.check = i * kMul;
      m.pad.fill(i);
      if (drop_oldest) {
        if (q.push_drop_oldest(m) == PushResult::kRejected) ++rejected_at_push;
      } else {
        while (!q.try_push(m)) std::this_thread::yield();
      }
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t popped = 0;
  std::uint64_t last = 0;
  bool intact = true;
  bool ordered = true;
  Msg m;
  for (;;) {
    if (q.try_pop(m)) {
      ++popped;
      intact = intact && m.check == m.seq * kMul && m.pad[0] == m.seq && m.pad[29] == m.seq;
      ordered = ordered && m.seq > last;
      last = m.seq;
    } else if (done.load(std::memory_order_acquire) && q.empty()) {
      break;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_TRUE(intact);
  EXPECT_TRUE(ordered);
  if (drop_oldest) {
    EXPECT_EQ(popped + q.dropped() + rejected_at_push, kCount);
    if (q.rejected() == 0) {
      EXPECT_EQ(last, kCount);  // the newest survives unless rejected
    }
  } else {
    EXPECT_EQ(popped, kCount);
    EXPECT_EQ(q.dropped(), 0u);
  }
}

TEST(SpscQueueStress, RejectNewestTwoThreads) { stress(false); }
TEST(SpscQueueStress, DropOldestTwoThreads) { stress(true); }

}  // namespace
}  // namespace agriloc::runtime
