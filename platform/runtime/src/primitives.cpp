// Doorbell, clocks, heartbeats, thread settings.
#include <linux/futex.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/doorbell.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/threads.hpp"

namespace agriloc::runtime {

// ---- Doorbell -------------------------------------------------------------
void Doorbell::ring() noexcept {
  word_.fetch_add(1, std::memory_order_seq_cst);
  if (sleeping_.load(std::memory_order_seq_cst) == 0) return;
  wakes_.fetch_add(1, std::memory_order_relaxed);
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

void Doorbell::wait(std::uint32_t seen, std::int64_t timeout_ns, std::int64_t spin_ns) noexcept {
  if (word_.load(std::memory_order_acquire) != seen || timeout_ns <= 0) return;
  if (spin_ns > 0) {
    const std::int64_t t0 = monotonic_ns();
    const std::int64_t spin = spin_ns < timeout_ns ? spin_ns : timeout_ns;
    while (word_.load(std::memory_order_acquire) == seen) {
      for (int i = 0; i < 32; ++i) __builtin_ia32_pause();
      if (monotonic_ns() - t0 >= spin) break;
    }
    timeout_ns -= monotonic_ns() - t0;
    if (word_.load(std::memory_order_acquire) != seen || timeout_ns <= 0) return;
  }
  sleeping_.store(1, std::memory_order_seq_cst);
  if (word_.load(std::memory_order_seq_cst) == seen) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(timeout_ns / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(timeout_ns % 1'000'000'000);
    // Returns on wake, timeout, EAGAIN (value changed) or EINTR: all fine.
    syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word_), FUTEX_WAIT_PRIVATE, seen, &ts, nullptr, 0);
  }
  sleeping_.store(0, std::memory_order_relaxed);
}
static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));

// ---- clocks -----------------------------------------------------------------
void sleep_ns(std::int64_t ns) noexcept {
  if (ns <= 0) return;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, &ts) == EINTR) {
  }
}

// ---- heartbeats -------------------------------------------------------------
namespace {
std::atomic<AllocationProbe> g_probe{nullptr};
}

void set_allocation_probe(AllocationProbe probe) noexcept { g_probe.store(probe, std::memory_order_release); }
AllocationProbe allocation_probe() noexcept { return g_probe.load(std::memory_order_acquire); }

void Heartbeat::mark_started() noexcept {
  if (const AllocationProbe p = allocation_probe(); p != nullptr) {
    const std::uint64_t n = p();
    alloc_at_start_.store(n, std::memory_order_relaxed);
    alloc_now_.store(n, std::memory_order_relaxed);
  }
  beat();
  started_.store(true, std::memory_order_release);
}

void Heartbeat::beat() noexcept {
  if (const AllocationProbe p = allocation_probe(); p != nullptr) alloc_now_.store(p(), std::memory_order_relaxed);
  last_beat_ns_.store(monotonic_ns(), std::memory_order_relaxed);
  beats_.fetch_add(1, std::memory_order_relaxed);
}

std::uint64_t Heartbeat::allocations_after_start() const noexcept {
  return alloc_now_.load(std::memory_order_relaxed) - alloc_at_start_.load(std::memory_order_relaxed);
}

// ---- threads ------------------------------------------------------------------
int resolve_priority(const ThreadSpec& spec, const RuntimeParams& p) noexcept {
  switch (spec.priority_class) {
    case PriorityClass::kDriver: return static_cast<int>(p.driver_priority);
    case PriorityClass::kEstimator: return static_cast<int>(p.estimator_priority);
    case PriorityClass::kPublish: {  // above the estimator: a queued pose goes out before finish() runs
      const int e = static_cast<int>(p.estimator_priority);
      return e < 99 ? e + 1 : 99;
    }
    case PriorityClass::kHelper: {  // below the estimator and publish
      const int e = static_cast<int>(p.estimator_priority);
      return e > 2 ? e - 2 : 1;
    }
  }
  return spec.default_priority;
}

ApplyResult set_cpu_affinity(std::int64_t cpu, const char* who) noexcept {
  ApplyResult r;
  if (cpu < 0) return r;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(static_cast<int>(cpu), &set);
  if (const int e = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); e != 0) {
    r.ok = false;
    std::snprintf(r.message, sizeof(r.message), "thread %s: CPU affinity %lld not applied: %s", who,
                  static_cast<long long>(cpu), std::strerror(e));
  }
  return r;
}

void prefault_stack() noexcept {
  volatile unsigned char buf[kStackPrefaultBytes];
  for (std::size_t i = 0; i < sizeof(buf); i += 4096) buf[i] = 0;
  buf[sizeof(buf) - 1] = 0;
}

SchedulingInfo current_scheduling() noexcept {
  SchedulingInfo s;
  sched_param sp{};
  if (pthread_getschedparam(pthread_self(), &s.policy, &sp) == 0) s.priority = sp.sched_priority;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) == 0) {
    s.cpu_count = CPU_COUNT(&set);
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) {
        s.first_cpu = c;
        break;
      }
  }
  return s;
}

ApplyResult apply_thread_settings(const ThreadSpec& spec, const RuntimeParams& p) noexcept {
  pthread_setname_np(pthread_self(), spec.name);
  ApplyResult r = set_cpu_affinity(spec.pinned ? p.cpu_affinity : p.io_cpu_affinity, spec.name);
  if (p.realtime) {
    sched_param sp{};
    sp.sched_priority = resolve_priority(spec, p);
    if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); e != 0) {
      r.ok = false;
      std::snprintf(r.message, sizeof(r.message),
                    "thread %s: SCHED_FIFO priority %d not applied (%s; needs CAP_SYS_NICE or RLIMIT_RTPRIO), "
                    "running with normal scheduling",
                    spec.name, sp.sched_priority, std::strerror(e));
    }
  }
  prefault_stack();
  return r;
}

ApplyResult set_default_thread_stack(std::size_t bytes) noexcept {
  ApplyResult r;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  int e = pthread_attr_setstacksize(&attr, bytes);
  if (e == 0) e = pthread_setattr_default_np(&attr);
  pthread_attr_destroy(&attr);
  if (e != 0) {
    r.ok = false;
    std::snprintf(r.message, sizeof(r.message), "default thread stack size of %zu bytes not set (%s)", bytes,
                  std::strerror(e));
  }
  return r;
}

ApplyResult lock_memory(const RuntimeParams& p) noexcept {
  ApplyResult r;
  if (!p.realtime) return r;
  mallopt(M_TRIM_THRESHOLD, -1);  // never give heap pages back (re-use would fault)
  mallopt(M_MMAP_MAX, 0);         // no mmap-backed blocks that free() unmaps
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const int e = errno;
    r.ok = false;
    std::snprintf(r.message, sizeof(r.message),
                  "mlockall failed (%s; needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK): memory may be paged out",
                  std::strerror(e));
  }
  return r;
}

void current_thread_name(char (&out)[16]) noexcept {
  out[0] = '\0';
  pthread_getname_np(pthread_self(), out, sizeof(out));
}

}  // namespace agriloc::runtime
