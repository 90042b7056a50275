#pragma once
// Doorbell: lets a consumer thread sleep until a producer has pushed
// something, without locks. A futex on one 32-bit counter.
//
//   producer:  queue.try_push(x); bell.ring();
//   consumer:  const auto seen = bell.value();
//              if (all queues empty) bell.wait(seen, timeout_ns);
//
// wait() returns at once if ring() happened after value() was read (no lost
// wake-up), otherwise after a ring() or the timeout. Spurious returns are
// allowed; callers re-check their queues. Any number of threads may ring();
// one thread waits. noexcept, no allocation, no error states.
//
// Latency: wait() may first spin for `spin_ns` (reading the counter, with a
// CPU pause hint) before sleeping in the kernel, so a hand-off that follows
// within the spin window costs no futex wake-up. ring() makes the FUTEX_WAKE
// system call only when the waiter is (about to be) asleep: a producer whose
// consumer is spinning or busy pays one atomic add. The waiter flag and the
// counter are both sequentially consistent, so either the waiter sees the new
// count or the producer sees the flag (no lost wake-up).

#include <atomic>
#include <cstdint>

namespace agriloc::runtime {

class Doorbell {
 public:
  /// Current ring count (read it before checking the queues).
  [[nodiscard]] std::uint32_t value() const noexcept { return word_.load(std::memory_order_acquire); }
  /// Wake the waiter (a futex syscall only if it sleeps).
  void ring() noexcept;
  /// Ring without waking a sleeping waiter: a spinning waiter sees it at once,
  /// a sleeping one at its timeout. Never a system call.
  void poke() noexcept { word_.fetch_add(1, std::memory_order_seq_cst); }
  /// True while the waiter is (about to be) asleep in the kernel.
  [[nodiscard]] bool waiter_sleeping() const noexcept { return sleeping_.load(std::memory_order_seq_cst) != 0; }
  /// Spin at most spin_ns, then sleep while value() == seen; at most
  /// timeout_ns in total.
  void wait(std::uint32_t seen, std::int64_t timeout_ns, std::int64_t spin_ns = 0) noexcept;
  /// FUTEX_WAKE calls made by ring() (tests: proves the syscall is skipped).
  [[nodiscard]] std::uint64_t wake_calls() const noexcept { return wakes_.load(std::memory_order_relaxed); }

 private:
  std::atomic<std::uint32_t> word_{0};
  std::atomic<std::uint32_t> sleeping_{0};
  std::atomic<std::uint64_t> wakes_{0};
};

}  // namespace agriloc::runtime
