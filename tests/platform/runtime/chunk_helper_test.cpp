// runtime::ChunkHelper: every chunk runs exactly once per job, the helper
// takes part, nothing allocates after start-up, a late or absent helper only
// means the caller works alone, and the two can share one CPU.
#include "agriloc/runtime/chunk_helper.hpp"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "alloc_counter.hpp"

namespace agriloc::runtime {
namespace {

constexpr std::size_t kMaxChunks = 64;

struct Job {
  std::array<std::atomic<int>, kMaxChunks> runs{};
  std::array<std::atomic<std::uint64_t>, kMaxChunks> by_thread{};
  std::int64_t work_ns{0};
};

void count_chunk(void* ctx, std::size_t c) noexcept {
  auto* j = static_cast<Job*>(ctx);
  j->runs[c].fetch_add(1, std::memory_order_relaxed);
  j->by_thread[c].store(static_cast<std::uint64_t>(pthread_self()), std::memory_order_relaxed);
  if (j->work_ns > 0) {
    const std::int64_t until = monotonic_ns() + j->work_ns;
    while (monotonic_ns() < until) {
    }
  }
}

// Generous bound for events the test waits for: it only catches a hang.
constexpr std::int64_t kHangNs = 30'000'000'000;

// Two chunks that each wait until both have started: only two threads at once
// can finish it before kHangNs, so it proves the helper took part (an event,
// not a timing: on a slow machine it only takes longer).
struct Rendezvous {
  std::atomic<int> started{0};
  std::atomic<bool> met{true};
};
void meet(void* ctx, std::size_t) noexcept {
  auto* r = static_cast<Rendezvous*>(ctx);
  r->started.fetch_add(1, std::memory_order_acq_rel);
  const std::int64_t until = monotonic_ns() + kHangNs;
  while (r->started.load(std::memory_order_acquire) < 2) {
    if (monotonic_ns() > until) {
      r->met.store(false);
      return;
    }
    sched_yield();
  }
}
// True when the helper ran one of the two chunks concurrently with the caller.
bool helper_takes_part(ChunkHelper& h) {
  Rendezvous r;
  const std::uint64_t before = h.helper_chunks();
  h.run(2, &meet, &r);
  return r.met.load() && h.helper_chunks() == before + 1;
}

// Started, with a job expected for the next 60 s (the helper stays awake).
ChunkHelper& started(ChunkHelper& h, const RuntimeParams& p = RuntimeParams{}) {
  std::string err;
  std::string warning;
  EXPECT_TRUE(h.start(kEstimatorHelperSpec, p, err, warning)) << err;
  EXPECT_TRUE(h.running());
  const std::int64_t now = monotonic_ns();
  h.expect(now, now + 60'000'000'000, 0);
  return h;
}

TEST(ChunkHelper, EveryChunkRunsExactlyOnceOverManyJobs) {
  ChunkHelper h;
  started(h);
  const auto me = static_cast<std::uint64_t>(pthread_self());
  std::uint64_t helper_ran = 0;
  for (int job = 0; job < 3000; ++job) {
    Job j;
    j.work_ns = job % 3 == 0 ? 20'000 : 0;  // some jobs long enough for the helper to wake
    const std::size_t chunks = 1 + static_cast<std::size_t>(job % static_cast<int>(kMaxChunks));
    h.run(chunks, &count_chunk, &j);
    for (std::size_t c = 0; c < kMaxChunks; ++c) {
      ASSERT_EQ(j.runs[c].load(), c < chunks ? 1 : 0) << "job " << job << " chunk " << c;
      if (c < chunks && j.by_thread[c].load() != me) ++helper_ran;
    }
  }
  EXPECT_EQ(helper_ran, h.helper_chunks());
  EXPECT_GT(h.jobs(), 0u);
  EXPECT_TRUE(helper_takes_part(h));
}

// run() never wakes a sleeping helper: with no window expected the caller
// runs every chunk; inside an expected window the helper takes part.
TEST(ChunkHelper, JoinsOnlyInsideExpectedWindows) {
  ChunkHelper h;
  std::string err;
  std::string warning;
  ASSERT_TRUE(h.start(kEstimatorHelperSpec, RuntimeParams{}, err, warning)) << err;
  auto wait_idle = [&h] {
    const std::int64_t until = monotonic_ns() + kHangNs;
    while (!h.idle() && monotonic_ns() < until) sched_yield();
    // idle() turns true just before the futex call: give it time to enter it.
    const std::int64_t settle = monotonic_ns() + 20'000'000;
    while (monotonic_ns() < settle) sched_yield();
    return h.idle();
  };
  auto one_job = [&h] {
    Job j;
    j.work_ns = 20'000;
    h.run(16, &count_chunk, &j);
    for (std::size_t c = 0; c < 16; ++c) EXPECT_EQ(j.runs[c].load(), 1);
  };
  ASSERT_TRUE(wait_idle());
  one_job();
  EXPECT_EQ(h.helper_chunks(), 0u) << "a helper with no expected job was woken";
  // A window that opens 20 ms from now: the helper sleeps until then on a
  // timer, then spins in it and takes part.
  const std::int64_t t0 = monotonic_ns();
  h.expect(t0 + 20'000'000, t0 + kHangNs, 0);
  while (monotonic_ns() < t0 + 20'000'000) sched_yield();
  EXPECT_TRUE(helper_takes_part(h));
  // Closed again: the spinning helper re-plans and sleeps; the caller works alone.
  h.expect(0, 0, 0);
  ASSERT_TRUE(wait_idle());
  const std::uint64_t before = h.helper_chunks();
  one_job();
  EXPECT_EQ(h.helper_chunks(), before);
}

// wake(): a sleeping helper (idle, or on a timer for a later window) is woken
// now and takes part in the jobs until the deadline it was given; then it
// sleeps again and the caller works alone.
TEST(ChunkHelper, WakeBringsASleepingHelperForTheNextJobs) {
  ChunkHelper h;
  std::string err;
  std::string warning;
  ASSERT_TRUE(h.start(kEstimatorHelperSpec, RuntimeParams{}, err, warning)) << err;
  auto wait_for = [&h](bool idle) {
    const std::int64_t until = monotonic_ns() + kHangNs;
    while (h.idle() != idle && monotonic_ns() < until) sched_yield();
    const std::int64_t settle = monotonic_ns() + 20'000'000;  // into the futex call
    while (monotonic_ns() < settle) sched_yield();
    return h.idle() == idle;
  };
  auto jobs = [&h](int n) {
    for (int k = 0; k < n; ++k) {
      Job j;
      j.work_ns = 20'000;
      h.run(16, &count_chunk, &j);
      for (std::size_t c = 0; c < 16; ++c) EXPECT_EQ(j.runs[c].load(), 1);
    }
  };
  for (const bool on_timer : {false, true}) {
    SCOPED_TRACE(on_timer ? "sleeping on a timer" : "idle");
    const std::uint64_t before = h.helper_chunks();
    if (on_timer) {
      const std::int64_t t = monotonic_ns();
      h.expect(t + 10'000'000'000, t + 11'000'000'000, 0);  // a window 10 s away
      const std::int64_t settle = monotonic_ns() + 20'000'000;
      while (monotonic_ns() < settle) sched_yield();
      jobs(1);
      EXPECT_EQ(h.helper_chunks(), before) << "the helper left its timer without wake()";
    } else {
      ASSERT_TRUE(wait_for(true));
    }
    const std::int64_t t0 = monotonic_ns();
    h.wake(t0 + kHangNs);
    EXPECT_TRUE(helper_takes_part(h)) << "the woken helper joins";
    EXPECT_GT(h.helper_chunks(), before);
    const std::int64_t deadline = monotonic_ns() + 50'000'000;
    h.wake(deadline);  // a short spin this time: it then sleeps again
    while (monotonic_ns() < deadline) sched_yield();
    ASSERT_TRUE(wait_for(true)) << "still spinning after the deadline";
    const std::uint64_t after = h.helper_chunks();
    jobs(1);
    EXPECT_EQ(h.helper_chunks(), after);
  }
}

TEST(ChunkHelper, NotStartedOrStoppedRunsOnTheCaller) {
  ChunkHelper h;
  Job j;
  h.run(10, &count_chunk, &j);
  for (std::size_t c = 0; c < 10; ++c) EXPECT_EQ(j.runs[c].load(), 1);
  started(h);
  h.stop();
  h.stop();  // idempotent
  EXPECT_FALSE(h.running());
  Job k;
  h.run(10, &count_chunk, &k);
  for (std::size_t c = 0; c < 10; ++c) EXPECT_EQ(k.runs[c].load(), 1);
  EXPECT_EQ(h.helper_chunks(), 0u);
}

TEST(ChunkHelper, NoAllocationAfterStartOnEitherThread) {
  ChunkHelper h;
  set_allocation_probe(&test::thread_allocation_count);
  started(h);
  test::AllocCounter a;
  for (int job = 0; job < 500; ++job) {
    Job j;
    j.work_ns = 10'000;
    h.run(16, &count_chunk, &j);
  }
  EXPECT_TRUE(helper_takes_part(h));
  EXPECT_EQ(a.thread_allocations(), 0u);
  // The helper beats after every batch of chunks it ran: its count is current.
  const std::int64_t until = monotonic_ns() + kHangNs;
  while (h.heartbeat().beats() < 2 && monotonic_ns() < until) sched_yield();
  EXPECT_EQ(h.heartbeat().allocations_after_start(), 0u);
  h.stop();
  set_allocation_probe(nullptr);
}

// Both threads on CPU 0: the caller must not spin forever on a chunk the
// helper took but cannot run while the caller holds the CPU.
TEST(ChunkHelper, CallerAndHelperShareOneCpu) {
  cpu_set_t old;
  ASSERT_EQ(pthread_getaffinity_np(pthread_self(), sizeof(old), &old), 0);
  RuntimeParams p;
  p.io_cpu_affinity = 0;  // the helper's CPU
  ChunkHelper h;
  started(h, p);
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(0, &one);
  ASSERT_EQ(pthread_setaffinity_np(pthread_self(), sizeof(one), &one), 0);
  // With SCHED_FIFO at the helper's priority (when permitted), the helper
  // never preempts the caller: the caller has to sleep for it.
  sched_param sp{};
  sp.sched_priority = static_cast<int>(p.estimator_priority);
  const bool fifo = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  const std::int64_t t0 = monotonic_ns();
  for (int job = 0; job < 200; ++job) {
    Job j;
    j.work_ns = 50'000;
    h.run(8, &count_chunk, &j);
    for (std::size_t c = 0; c < 8; ++c) ASSERT_EQ(j.runs[c].load(), 1);
  }
  const double s = static_cast<double>(monotonic_ns() - t0) / 1e9;
  sched_param normal{};
  if (fifo) pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
  pthread_setaffinity_np(pthread_self(), sizeof(old), &old);
  h.stop();
  // 200 x 8 x 50 us = 80 ms of work; the bound only catches a caller stuck
  // on a chunk (forever): sharing a busy CPU may take far longer than the work.
  EXPECT_LT(s, static_cast<double>(kHangNs) * 1e-9) << (fifo ? "SCHED_FIFO" : "SCHED_OTHER");
}

}  // namespace
}  // namespace agriloc::runtime
