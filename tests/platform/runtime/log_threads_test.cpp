#include <gtest/gtest.h>
#include <fcntl.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "alloc_counter.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/threads.hpp"

namespace agriloc::runtime {
namespace {

std::string read_all(int fd) {
  std::string s;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n <= 0) break;
    s.append(buf, static_cast<std::size_t>(n));
  }
  return s;
}

struct Pipe {
  Pipe() {
    EXPECT_EQ(::pipe2(fds, O_NONBLOCK | O_CLOEXEC), 0);
    log_set_output_fd(fds[1]);
  }
  ~Pipe() {
    log_set_output_fd(2);
    ::close(fds[0]);
    ::close(fds[1]);
  }
  int fds[2]{-1, -1};
};

TEST(Log, WorkerThreadsQueueSupervisorWrites) {
  log_init(16);
  Pipe p;
  std::thread t([] {
    RuntimeParams params;
    apply_thread_settings(thread_spec(ThreadId::kEstimator), params);
    log_attach(ThreadId::kEstimator);
    test::AllocCounter c;
    log(LogLevel::kWarning, "deadline missed by %.1f ms", 1.5);
    EXPECT_EQ(c.thread_allocations(), 0u);
    log_detach();
  });
  t.join();
  EXPECT_EQ(read_all(p.fds[0]), "");  // nothing written by the worker itself
  EXPECT_EQ(log_drain(), 1u);
  EXPECT_EQ(read_all(p.fds[0]), "<4>estimator: deadline missed by 1.5 ms\n");
  log(LogLevel::kErr, "direct from main");
  EXPECT_EQ(read_all(p.fds[0]), "<3>direct from main\n");
}

TEST(Log, FullQueueDropsNewestAndReportsCount) {
  log_init(8);
  Pipe p;
  std::thread t([] {
    log_attach(ThreadId::kScip);
    for (int i = 0; i < 20; ++i) log(LogLevel::kInfo, "line %d", i);
    log_detach();
  });
  t.join();
  EXPECT_EQ(log_drain(), 8u);
  const std::string out = read_all(p.fds[0]);
  EXPECT_NE(out.find("line 7\n"), std::string::npos);
  EXPECT_EQ(out.find("line 8\n"), std::string::npos);
  EXPECT_NE(out.find("<4>12 log lines dropped"), std::string::npos) << out;
}

TEST(Log, LevelFilter) {
  log_init(8);
  Pipe p;
  log_set_max_level(LogLevel::kWarning);
  log(LogLevel::kInfo, "hidden");
  log(LogLevel::kWarning, "shown");
  log_set_max_level(LogLevel::kInfo);
  EXPECT_EQ(read_all(p.fds[0]), "<4>shown\n");
}

TEST(RateLimit, OncePerIntervalWithSuppressedCount) {
  RateLimit rl(1'000'000'000);
  EXPECT_TRUE(rl.allow(0));
  EXPECT_FALSE(rl.allow(100));
  EXPECT_FALSE(rl.allow(999'999'999));
  EXPECT_TRUE(rl.allow(1'000'000'000));
  EXPECT_EQ(rl.take_suppressed(), 2u);
  EXPECT_EQ(rl.take_suppressed(), 0u);
}

TEST(Threads, TableAndNames) {
  EXPECT_STREQ(thread_spec(ThreadId::kScip).name, "scip");
  EXPECT_STREQ(thread_spec(ThreadId::kCan).name, "can");
  EXPECT_STREQ(thread_spec(ThreadId::kEstimator).name, "estimator");
  EXPECT_STREQ(thread_spec(ThreadId::kPublish).name, "publish");
  RuntimeParams p;
  p.driver_priority = 60;
  p.estimator_priority = 45;
  EXPECT_EQ(resolve_priority(thread_spec(ThreadId::kScip), p), 60);
  EXPECT_EQ(resolve_priority(thread_spec(ThreadId::kEstimator), p), 45);
  EXPECT_EQ(resolve_priority(thread_spec(ThreadId::kPublish), p), 44);
  char name[16];
  std::thread t([&] {
    const ApplyResult r = apply_thread_settings(thread_spec(ThreadId::kCan), RuntimeParams{});
    EXPECT_TRUE(r.ok) << r.message;
    current_thread_name(name);
  });
  t.join();
  EXPECT_STREQ(name, "can");
}

// realtime=true without CAP_SYS_NICE must warn, not fail; with it, it must apply.
TEST(Threads, RealtimeWithoutCapabilityIsAWarning) {
  RuntimeParams p;
  p.realtime = true;
  ApplyResult r;
  std::thread t([&] { r = apply_thread_settings(thread_spec(ThreadId::kEstimator), p); });
  t.join();
  if (!r.ok) {
    EXPECT_NE(std::string(r.message).find("SCHED_FIFO priority 40 not applied"), std::string::npos) << r.message;
  } else {
    EXPECT_EQ(r.message[0], '\0');
  }
}

}  // namespace
}  // namespace agriloc::runtime
