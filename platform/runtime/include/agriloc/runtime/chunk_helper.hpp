#pragma once
// ChunkHelper: the estimator's helper thread, a ParallelRunner (see
// agriloc/core/parallel.hpp) with one extra thread. The estimator calls run();
// the helper, woken by a doorbell, claims chunks beside it until none is left.
//
// Claiming: one 64-bit word holds (job number << 32 | next chunk); the caller
// publishes a job's function, context and chunk count, then the word with the
// next job number and chunk 0 (release). Both threads claim by advancing the
// word (the helper with a compare-exchange that also checks the job number,
// so a helper that read an older job's parameters never runs them). The
// caller returns once every chunk it did not run itself is reported done by
// the helper. A helper that is not there in time finds no chunk left: the
// caller never waits for a wake-up, only for a chunk in progress (~30 us for
// 256 particles x 100 beams): it spins 0.2 ms for it, then sleeps on a second
// doorbell, so the two can even share one CPU.
//
// Waking: run() never makes a system call (waking a sleeping thread costs a
// futex call that took up to 2.9 ms on this project's virtual machine). The
// owner instead tells the helper when the next job may come (expect(): the
// window around the next scan, once per scan, off the critical path); the
// helper sleeps on a timer until the window opens and spins through it, so
// run() finds it awake. Outside expected windows it sleeps, and run() works
// alone. Where the job's start is known and a delay there is harmless, wake()
// wakes the helper right away instead (the daemon does this when the pose of a
// scan is out before its filter update, so the helper never spins in advance).
//
#include <pthread.h>

#include <atomic>
#include <cstdint>
#include <string>

#include "agriloc/core/parallel.hpp"
#include "agriloc/runtime/doorbell.hpp"
#include "agriloc/runtime/heartbeat.hpp"
#include "agriloc/runtime/runtime_params.hpp"
#include "agriloc/runtime/threads.hpp"

namespace agriloc::runtime {

/// The helper's thread: named "est-helper", estimator priority, on the I/O CPU
/// (io_cpu_affinity), so it shares the CPU the drivers mostly leave idle.
/// Its SCHED_FIFO priority is below the publish thread's, so its spinning
/// never delays a pose on the way out.
inline constexpr ThreadSpec kEstimatorHelperSpec{ThreadId::kEstimator, "est-helper", PriorityClass::kHelper, 38,
                                                 false};

class ChunkHelper final : public ParallelRunner {
 public:
  ChunkHelper() = default;
  ChunkHelper(const ChunkHelper&) = delete;
  ChunkHelper& operator=(const ChunkHelper&) = delete;
  ~ChunkHelper() override { stop(); }

  /// Start the helper thread with `spec`'s name, priority and affinity (from
  /// `p`; failures to apply them are returned in `warning`, not errors).
  /// Returns false with `err` set when the thread cannot be created.
  [[nodiscard]] bool start(const ThreadSpec& spec, const RuntimeParams& p, std::string& err, std::string& warning);
  /// Stop and join the helper (idempotent). run() then works alone.
  void stop() noexcept;
  [[nodiscard]] bool running() const noexcept { return running_; }
  /// The helper sleeps with no window to plan for (run() would not wake it).
  [[nodiscard]] bool idle() const noexcept { return idle_.load(std::memory_order_acquire) && bell_.waiter_sleeping(); }

  void run(std::size_t chunks, ChunkFn fn, void* ctx) noexcept override;

  /// Owner: the next job may come within [start_ns, end_ns] (monotonic), and
  /// then about every period_ns (the helper rolls the window forward by at
  /// most kMaxRollPeriods periods if not told again). start_ns = end_ns = 0:
  /// none expected (the helper sleeps). Wakes the helper only when it sleeps
  /// with no window to plan for. noexcept, no allocation.
  void expect(std::int64_t start_ns, std::int64_t end_ns, std::int64_t period_ns) noexcept;
  static constexpr std::int64_t kMaxRollPeriods = 4;
  /// Owner: a job comes now. The helper spins until until_ns (monotonic) and
  /// takes chunks of the jobs run() publishes meanwhile; a sleeping helper is
  /// woken, which may be a system call, so call it where a delay costs nothing
  /// (the daemon: after the pose is queued, before the filter update). Replaces
  /// any window expect() announced. noexcept, no allocation.
  void wake(std::int64_t until_ns) noexcept;

  [[nodiscard]] std::uint64_t jobs() const noexcept { return jobs_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t chunks_total() const noexcept { return chunks_total_.load(std::memory_order_relaxed); }
  /// Chunks the helper ran (the rest ran on the caller).
  [[nodiscard]] std::uint64_t helper_chunks() const noexcept { return helper_chunks_.load(std::memory_order_relaxed); }
  [[nodiscard]] const Heartbeat& heartbeat() const noexcept { return hb_; }
  /// Longest time run() waited for chunks the helper had taken, and how many
  /// waits exceeded 0.1 ms (the helper preempted or descheduled mid-chunk).
  [[nodiscard]] std::int64_t max_wait_ns() const noexcept { return max_wait_ns_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t long_waits() const noexcept { return long_waits_.load(std::memory_order_relaxed); }

 private:
  static void* thread_main(void* self) noexcept;
  void loop() noexcept;
  bool help_once() noexcept;  ///< claim and run one chunk of the current job; false if none
  void set_window(std::int64_t start_ns, std::int64_t end_ns, std::int64_t period_ns) noexcept;

  static constexpr std::uint64_t kIndexMask = 0xffffffffULL;
  std::atomic<std::uint64_t> claim_{0};
  std::atomic<ChunkFn> fn_{nullptr};
  std::atomic<void*> ctx_{nullptr};
  std::atomic<std::uint64_t> chunks_{0};
  std::atomic<std::uint64_t> done_{0};  ///< chunks of the current job finished by the helper
  std::uint32_t job_{0};                ///< owner only
  Doorbell bell_;       ///< owner -> helper: a job is published
  Doorbell done_bell_;  ///< helper -> owner: a chunk is done
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> jobs_{0};
  std::atomic<std::uint64_t> chunks_total_{0};
  std::atomic<std::uint64_t> helper_chunks_{0};
  std::atomic<std::int64_t> max_wait_ns_{0};
  std::atomic<std::uint64_t> long_waits_{0};
  std::atomic<std::int64_t> win_start_{0};
  std::atomic<std::int64_t> win_end_{0};
  std::atomic<std::int64_t> win_period_{0};
  std::atomic<bool> idle_{false};  ///< helper sleeps with no window planned
  Heartbeat hb_;
  pthread_t thread_{};
  bool running_{false};
  ThreadSpec spec_{kEstimatorHelperSpec};
  RuntimeParams params_{};
  ApplyResult applied_{};
  std::atomic<bool> applied_ready_{false};
};

}  // namespace agriloc::runtime
