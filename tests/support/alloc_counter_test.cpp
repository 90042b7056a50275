#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <thread>
#include <vector>

using agriloc::test::AllocCounter;

namespace {
void* volatile g_sink = nullptr;
}  // namespace

TEST(AllocCounter, CountsThisThreadsAllocations) {
  AllocCounter c;
  auto p = std::make_unique<int>(3);
  g_sink = p.get();
  std::vector<double> v(10);
  g_sink = v.data();
  EXPECT_EQ(c.thread_allocations(), 2u);
  EXPECT_EQ(*p, 3);
  EXPECT_EQ(v.size(), 10u);
}

TEST(AllocCounter, NoAllocationReadsZero) {
  int local[16] = {};
  AllocCounter c;
  for (int i = 0; i < 16; ++i) local[i] = i;
  EXPECT_EQ(c.thread_allocations(), 0u);
  EXPECT_EQ(local[15], 15);
}

TEST(AllocCounter, OtherThreadsAreSeparate) {
  AllocCounter c;
  std::uint64_t in_thread = 0;
  std::thread t([&] {
    AllocCounter inner;
    auto q = std::make_unique<long>(1);
    g_sink = q.get();  // keeps the allocation observable (new/delete pairs may be elided)
    in_thread = inner.thread_allocations();
  });
  t.join();
  EXPECT_EQ(in_thread, 1u);
  EXPECT_GE(c.process_allocations(), 1u);
}
