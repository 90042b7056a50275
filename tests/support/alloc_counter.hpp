#pragma once
// Heap-allocation counting for tests.
//
// Linking agriloc_test_alloc replaces the global operator new/delete (all
// forms) with versions that count, per thread and process-wide, every
// allocation. A test proves a hot path allocation-free like this:
//
//   AllocCounter c;              // snapshot of this thread's counter
//   filter.update(...);          // code under test
//   EXPECT_EQ(c.thread_allocations(), 0u);
//
// Counting is always on; it costs one thread_local increment per allocation.
// malloc() called directly is not counted (agriloc code never does that).

#include <cstdint>

namespace agriloc::test {

/// Allocations made by the calling thread since process start.
std::uint64_t thread_allocation_count() noexcept;
/// Allocations made by all threads since process start.
std::uint64_t process_allocation_count() noexcept;

class AllocCounter {
 public:
  AllocCounter() noexcept
      : thread_start_(thread_allocation_count()), process_start_(process_allocation_count()) {}
  /// Allocations by this thread since construction.
  [[nodiscard]] std::uint64_t thread_allocations() const noexcept {
    return thread_allocation_count() - thread_start_;
  }
  /// Allocations by any thread since construction.
  [[nodiscard]] std::uint64_t process_allocations() const noexcept {
    return process_allocation_count() - process_start_;
  }

 private:
  std::uint64_t thread_start_;
  std::uint64_t process_start_;
};

}  // namespace agriloc::test
