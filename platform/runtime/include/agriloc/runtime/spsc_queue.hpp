#pragma once
// Bounded lock-free single-producer / single-consumer queue.
//
// Thread contract (checked by review, not at run time):
//   * exactly ONE producer thread calls try_push() / push_drop_oldest();
//   * exactly ONE consumer thread calls try_pop();
//   * any thread may read size(), capacity() and the counters (approximate).
//   The producer acts as a second consumer inside push_drop_oldest() when it
//   discards the oldest element; the slot protocol below makes that safe.
//
// Memory: all `capacity` slots are allocated in the constructor (start-up).
// After that no operation allocates, blocks, or throws. T must be trivially
// copyable (messages are plain structs with fixed arrays).
//
// Slot protocol (a bounded ring with one sequence number per slot, after
// D. Vyukov's bounded queue): slot i holds `seq`. A slot at position p is
// free for the producer when seq == p, holds data for position p when
// seq == p + 1, and is released for the next lap with seq = p + capacity.
// A reader claims position p by CAS on head_ *before* copying, so two readers
// (consumer and a dropping producer) never copy or release the same slot and
// the producer never writes a slot that is still being read. All data
// accesses are ordered by acquire/release on `seq`: the design is data-race
// free (ThreadSanitizer-clean), not merely "works on x86".
//
// Overflow policies (the caller picks one per queue and documents it):
//   * try_push():          reject the newest element when full, counted in rejected().
//                          Used for odometry (the merger needs continuity, an
//                          overflow means the estimator stalled) and for logs.
//   * push_drop_oldest():  discard the oldest queued element and count it in
//                          dropped(), then enqueue. Used for scans: the estimator
//                          always wants the freshest scan. In the rare case the
//                          consumer is still copying the very slot the producer
//                          needs, the new element is rejected (counted) instead.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <type_traits>

namespace agriloc::runtime {

/// What push_drop_oldest() did.
enum class PushResult : std::uint8_t {
  kPushed = 0,         ///< enqueued, nothing lost
  kDroppedOldest = 1,  ///< enqueued after discarding the oldest element
  kRejected = 2,       ///< not enqueued (queue full / slot busy)
};

template <typename T>
class SpscQueue {
  static_assert(std::is_trivially_copyable_v<T>, "SpscQueue holds plain messages only");

 public:
  /// Allocates `capacity` slots. Start-up only; throws std::invalid_argument
  /// for capacity 0 and std::bad_alloc when memory is short.
  explicit SpscQueue(std::size_t capacity) : capacity_(capacity), n_slots_(capacity < 2 ? 2 : capacity) {
    if (capacity == 0) throw std::invalid_argument("SpscQueue: capacity must be > 0");
    slots_ = std::make_unique<Slot[]>(n_slots_);
    for (std::size_t i = 0; i < n_slots_; ++i) slots_[i].seq.store(i, std::memory_order_relaxed);
  }
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  /// Producer: enqueue a copy of `v`; false (and rejected() + 1) if full.
  bool try_push(const T& v) noexcept {
    if (push_impl(v)) return true;
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

  /// Producer: enqueue, discarding the oldest element when full.
  PushResult push_drop_oldest(const T& v) noexcept {
    if (push_impl(v)) return PushResult::kPushed;
    if (claim_oldest(nullptr)) dropped_.fetch_add(1, std::memory_order_relaxed);
    if (push_impl(v)) return PushResult::kDroppedOldest;
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return PushResult::kRejected;
  }

  /// Consumer: move the oldest element into `out`; false if empty.
  bool try_pop(T& out) noexcept { return claim_oldest(&out); }

  /// Approximate number of queued elements (exact when both sides are idle).
  [[nodiscard]] std::size_t size() const noexcept {
    const std::uint64_t t = tail_.load(std::memory_order_acquire);
    const std::uint64_t h = head_.load(std::memory_order_acquire);
    return t > h ? static_cast<std::size_t>(t - h) : 0U;
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// Elements discarded by push_drop_oldest() (overflow, oldest lost).
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  /// Elements refused by try_push() / push_drop_oldest() (newest lost).
  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }
  /// Elements successfully enqueued since construction.
  [[nodiscard]] std::uint64_t pushed() const noexcept { return tail_.load(std::memory_order_relaxed); }

 private:
  struct Slot {
    std::atomic<std::uint64_t> seq{0};
    T value{};
  };

  bool push_impl(const T& v) noexcept {
    const std::uint64_t pos = tail_.load(std::memory_order_relaxed);  // producer-owned
    // The slot protocol needs >= 2 slots; capacity 1 uses 2 and limits the count here.
    if (n_slots_ != capacity_ && pos - head_.load(std::memory_order_acquire) >= capacity_) return false;
    Slot& s = slots_[pos % n_slots_];
    if (s.seq.load(std::memory_order_acquire) != pos) return false;  // full or still being read
    s.value = v;
    s.seq.store(pos + 1, std::memory_order_release);
    tail_.store(pos + 1, std::memory_order_release);
    return true;
  }

  // Claims the oldest element (copying it to *out if out != nullptr).
  bool claim_oldest(T* out) noexcept {
    std::uint64_t pos = head_.load(std::memory_order_relaxed);
    for (;;) {
      Slot& s = slots_[pos % n_slots_];
      const std::uint64_t seq = s.seq.load(std::memory_order_acquire);
      if (seq == pos + 1) {
        if (head_.compare_exchange_weak(pos, pos + 1, std::memory_order_acq_rel,
                                        std::memory_order_relaxed)) {
          if (out != nullptr) *out = s.value;
          s.seq.store(pos + n_slots_, std::memory_order_release);
          return true;
        }
        // pos reloaded by the failed CAS: the other reader took it; retry.
      } else if (seq < pos + 1) {
        return false;  // empty
      } else {
        pos = head_.load(std::memory_order_relaxed);
      }
    }
  }

  std::size_t capacity_;
  std::size_t n_slots_;
  std::unique_ptr<Slot[]> slots_;
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> rejected_{0};
};

}  // namespace agriloc::runtime
