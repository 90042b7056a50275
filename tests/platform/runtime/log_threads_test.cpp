#include <gtest/gtest.h>
#include <fcntl.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <string>
#include <thread>

#include "alloc_counter.hpp"
#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/doorbell.hpp"
#include "agriloc/runtime/log.hpp"
#include "agriloc/runtime/threads.hpp"

namespace agriloc::runtime {
namespace {

// ASan and TSan intercept mlockall() as a no-op that succeeds, so a sanitizer
// build cannot see it fail.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kMlockStubbed = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kMlockStubbed = true;
#else
constexpr bool kMlockStubbed = false;
#endif
#else
constexpr bool kMlockStubbed = false;
#endif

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
  EXPECT_EQ(resolve_priority(thread_spec(ThreadId::kPublish), p), 46);  // above the estimator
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

// With the privilege (root here, CAP_SYS_NICE on the robot) SCHED_FIFO, the
// priority and the CPU affinity really apply; a process without it (a child
// that drops to nobody with RLIMIT_RTPRIO / RLIMIT_MEMLOCK at 0) gets warnings
// naming the missing capability, and keeps running.
TEST(Threads, RealtimeAppliesWhenPermittedAndWarnsOtherwise) {
  RuntimeParams p;
  p.realtime = true;
  p.estimator_priority = 41;
  p.cpu_affinity = 0;
  p.io_cpu_affinity = 0;
  if (::geteuid() == 0) {
    ApplyResult r;
    SchedulingInfo est;
    SchedulingInfo io;
    std::thread t([&] {
      r = apply_thread_settings(thread_spec(ThreadId::kEstimator), p);
      est = current_scheduling();
    });
    t.join();
    std::thread u([&] {
      (void)apply_thread_settings(thread_spec(ThreadId::kPublish), p);
      io = current_scheduling();
    });
    u.join();
    EXPECT_TRUE(r.ok) << r.message;
    EXPECT_EQ(est.policy, SCHED_FIFO);
    EXPECT_EQ(est.priority, 41);
    EXPECT_EQ(est.cpu_count, 1);
    EXPECT_EQ(est.first_cpu, 0);
    EXPECT_EQ(io.policy, SCHED_FIFO);
    EXPECT_EQ(io.priority, 42);  // publish: one above the estimator
    EXPECT_EQ(io.first_cpu, 0);
  }
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(pipefd[0]);
    const rlimit zero{0, 0};
    ::setrlimit(RLIMIT_RTPRIO, &zero);
    const rlimit small{64 * 1024, 64 * 1024};
    ::setrlimit(RLIMIT_MEMLOCK, &small);
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(3);
    RuntimeParams q;
    q.realtime = true;
    const ApplyResult a = apply_thread_settings(thread_spec(ThreadId::kEstimator), q);
    const ApplyResult m = lock_memory(q);
    const SchedulingInfo si = current_scheduling();
    const std::string msg = std::string(a.message) + "\n" + m.message + "\n";
    (void)!::write(pipefd[1], msg.data(), msg.size());
    ::_exit(a.ok ? 4 : (m.ok && !kMlockStubbed) ? 5 : si.policy == SCHED_FIFO ? 6 : 0);
  }
  ::close(pipefd[1]);
  const std::string out = read_all(pipefd[0]);
  ::close(pipefd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << out;
  EXPECT_NE(out.find("SCHED_FIFO priority 40 not applied"), std::string::npos) << out;
  EXPECT_NE(out.find("needs CAP_SYS_NICE"), std::string::npos) << out;
  if (!kMlockStubbed) {
    EXPECT_NE(out.find("mlockall failed"), std::string::npos) << out;
    EXPECT_NE(out.find("CAP_IPC_LOCK"), std::string::npos) << out;
  }
}

// Waits in the Doorbell tests are long (kLongNs) so that "woken by the ring,
// not the timeout" needs no timing: an elapsed time under kHangNs can only be
// the ring. The bound only catches a hang.
constexpr std::int64_t kLongNs = 120'000'000'000;
constexpr std::int64_t kHangNs = 60'000'000'000;

// Doorbell: no lost wake-up, the wait ends on a ring (not the timeout), and a
// ring while nobody sleeps makes no futex system call.
TEST(Doorbell, WakesWaiterAndSkipsTheSyscallWhenNobodySleeps) {
  Doorbell bell;
  const std::uint32_t seen = bell.value();
  bell.ring();
  const std::int64_t t0 = monotonic_ns();
  bell.wait(seen, kLongNs);  // rung after value(): returns at once
  EXPECT_LT(monotonic_ns() - t0, kHangNs);
  EXPECT_EQ(bell.wake_calls(), 0u);  // nobody was asleep

  std::atomic<bool> woke{false};
  std::atomic<std::int64_t> waited_ns{0};
  std::atomic<bool> waiting{false};
  std::thread waiter([&] {
    const std::uint32_t v = bell.value();
    waiting.store(true);
    const std::int64_t a = monotonic_ns();
    bell.wait(v, kLongNs, 0);
    waited_ns.store(monotonic_ns() - a);
    woke.store(true);
  });
  while (!waiting.load()) std::this_thread::yield();
  while (!bell.waiter_sleeping()) std::this_thread::yield();
  bell.ring();
  waiter.join();
  EXPECT_TRUE(woke.load());
  EXPECT_LT(waited_ns.load(), kHangNs);  // woken by the ring, not the timeout
  EXPECT_EQ(bell.wake_calls(), 1u);      // it was (about to be) asleep: one FUTEX_WAKE

  // Spinning waiter: a ring within the spin window needs no wake-up call.
  std::atomic<bool> spinning{false};
  std::thread spinner([&] {
    const std::uint32_t v = bell.value();
    spinning.store(true);
    bell.wait(v, kLongNs, kLongNs);
  });
  while (!spinning.load()) std::this_thread::yield();
  bell.ring();
  spinner.join();
  EXPECT_EQ(bell.wake_calls(), 1u);
}

// poke(): a spinning waiter sees it at once; a sleeping one is not woken, and
// no futex call is ever made.
TEST(Doorbell, PokeNeverWakesASleeper) {
  Doorbell bell;
  std::atomic<bool> spinning{false};
  std::atomic<std::int64_t> spun_ns{0};
  std::thread spinner([&] {
    const std::uint32_t v = bell.value();
    spinning.store(true);
    const std::int64_t a = monotonic_ns();
    bell.wait(v, kLongNs, kLongNs);
    spun_ns.store(monotonic_ns() - a);
  });
  while (!spinning.load()) std::this_thread::yield();
  bell.poke();
  spinner.join();
  EXPECT_LT(spun_ns.load(), kHangNs);  // the poke, not the timeout

  // A sleeper with a short timeout returns at its timeout (the poke made no
  // FUTEX_WAKE; whether the poke lands before or after it enters the kernel
  // is up to the scheduler, so only the system calls are asserted).
  std::atomic<bool> waiting{false};
  std::thread sleeper([&] {
    const std::uint32_t v = bell.value();
    waiting.store(true);
    bell.wait(v, 200'000'000, 0);
  });
  while (!waiting.load()) std::this_thread::yield();
  while (!bell.waiter_sleeping()) std::this_thread::yield();
  bell.poke();
  sleeper.join();
  EXPECT_EQ(bell.wake_calls(), 0u);
}

}  // namespace
}  // namespace agriloc::runtime
