#pragma once
// Data-parallel helpers for the estimator's heavy loops, without owning any
// thread: the estimator modules stay free of platform code, the daemon plugs
// in a runner backed by its helper thread (runtime::ChunkHelper).
//
// Contract of run(chunks, fn, ctx): fn(ctx, c) is called exactly once for
// every c in [0, chunks), possibly on several threads at once, and run()
// returns when all calls have returned. The caller's thread works through the
// chunks too, so a helper that starts late (a sleeping CPU) only means the
// caller does more of them: run() never waits for a helper to wake, only for
// a chunk a helper already took. Work split by chunk must give results that
// do not depend on which thread ran which chunk (the callers write disjoint
// per-item outputs), so a parallel run is bit-identical to a serial one.
// noexcept, no allocation.

#include <cstddef>

namespace agriloc {

class ParallelRunner {
 public:
  using ChunkFn = void (*)(void* ctx, std::size_t chunk) noexcept;
  virtual ~ParallelRunner() = default;
  virtual void run(std::size_t chunks, ChunkFn fn, void* ctx) noexcept = 0;
};

/// Runs every chunk on the calling thread, in order.
class SerialRunner final : public ParallelRunner {
 public:
  void run(std::size_t chunks, ChunkFn fn, void* ctx) noexcept override {
    for (std::size_t c = 0; c < chunks; ++c) fn(ctx, c);
  }
};

}  // namespace agriloc
