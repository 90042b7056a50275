#pragma once
// Per-thread heartbeats and the per-thread allocation probe.
//
// Each worker thread owns one Heartbeat and calls beat() once per loop
// iteration, including idle iterations that timed out waiting for input: a
// heartbeat proves the loop runs, not that data flows (data loss is reported
// separately as sensor health). The supervisor (main thread) reads beats()
// to decide whether to ping the systemd watchdog.
//
// Allocation probe: when a test links agriloc_test_alloc it installs
// agriloc::test::thread_allocation_count with set_allocation_probe(); each
// beat() then records the calling thread's allocation count, so the test can
// read per-thread counts (scip, can, estimator) from outside. Without a probe
// allocations() stays 0 and beat() costs two relaxed stores.
//
// Thread contract: beat() / mark_started() by the owning thread only; every
// reader is lock-free and may run on any thread.

#include <atomic>
#include <cstdint>

namespace agriloc::runtime {

/// Returns the calling thread's heap allocation count (tests only).
using AllocationProbe = std::uint64_t (*)() noexcept;

/// Install the probe before the threads start; nullptr disables it.
void set_allocation_probe(AllocationProbe probe) noexcept;
[[nodiscard]] AllocationProbe allocation_probe() noexcept;

class Heartbeat {
 public:
  /// Called by the owning thread when its start-up is over (buffers ready):
  /// allocations counted after this point are "after start-up".
  void mark_started() noexcept;
  /// Called once per loop iteration by the owning thread.
  void beat() noexcept;

  [[nodiscard]] std::uint64_t beats() const noexcept { return beats_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::int64_t last_beat_ns() const noexcept {
    return last_beat_ns_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] bool started() const noexcept { return started_.load(std::memory_order_acquire); }
  /// Allocations by the owning thread since mark_started() (needs a probe).
  [[nodiscard]] std::uint64_t allocations_after_start() const noexcept;
  /// Set when the owning thread returned (a finished thread no longer beats).
  void mark_finished() noexcept { finished_.store(true, std::memory_order_release); }
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }

 private:
  std::atomic<std::uint64_t> beats_{0};
  std::atomic<std::int64_t> last_beat_ns_{0};
  std::atomic<std::uint64_t> alloc_at_start_{0};
  std::atomic<std::uint64_t> alloc_now_{0};
  std::atomic<bool> started_{false};
  std::atomic<bool> finished_{false};
};

}  // namespace agriloc::runtime
