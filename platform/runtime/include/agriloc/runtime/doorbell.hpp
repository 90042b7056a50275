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

#include <atomic>
#include <cstdint>

namespace agriloc::runtime {

class Doorbell {
 public:
  /// Current ring count (read it before checking the queues).
  [[nodiscard]] std::uint32_t value() const noexcept { return word_.load(std::memory_order_acquire); }
  /// Wake the waiter. Costs one futex syscall.
  void ring() noexcept;
  /// Sleep while value() == seen, at most timeout_ns.
  void wait(std::uint32_t seen, std::int64_t timeout_ns) noexcept;

 private:
  std::atomic<std::uint32_t> word_{0};
};

}  // namespace agriloc::runtime
