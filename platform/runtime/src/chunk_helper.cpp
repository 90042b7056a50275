#include "agriloc/runtime/chunk_helper.hpp"

#include <sched.h>

#include <cstring>

#include "agriloc/runtime/clock.hpp"

namespace agriloc::runtime {

namespace {
constexpr std::int64_t kIdleWaitNs = 1'000'000'000;  ///< idle sleep (stop() and expect() wake it)
constexpr std::int64_t kDoneSpinNs = 200'000;      ///< owner spins this long for the helper's chunks
constexpr std::int64_t kDoneWaitNs = 1'000'000;    ///< then sleeps in steps of this
constexpr std::int64_t kLongWaitNs = 100'000;      ///< a wait for the helper longer than this is counted
}

bool ChunkHelper::start(const ThreadSpec& spec, const RuntimeParams& p, std::string& err, std::string& warning) {
  if (running_) return true;
  spec_ = spec;
  params_ = p;
  stop_.store(false, std::memory_order_relaxed);
  applied_ready_.store(false, std::memory_order_relaxed);
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, kThreadStackBytes);
  const int e = pthread_create(&thread_, &attr, &ChunkHelper::thread_main, this);
  pthread_attr_destroy(&attr);
  if (e != 0) {
    err = std::string("cannot start thread ") + spec.name + ": " + std::strerror(e);
    return false;
  }
  running_ = true;
  while (!applied_ready_.load(std::memory_order_acquire)) sched_yield();  // start-up only
  if (!applied_.ok) warning = applied_.message;
  return true;
}

void ChunkHelper::stop() noexcept {
  if (!running_) return;
  stop_.store(true, std::memory_order_release);
  win_end_.store(0, std::memory_order_relaxed);
  bell_.ring();
  pthread_join(thread_, nullptr);
  running_ = false;
}

void* ChunkHelper::thread_main(void* self) noexcept {
  auto* h = static_cast<ChunkHelper*>(self);
  h->applied_ = apply_thread_settings(h->spec_, h->params_);
  h->applied_ready_.store(true, std::memory_order_release);
  h->hb_.mark_started();
  h->loop();
  h->hb_.mark_finished();
  return nullptr;
}

void ChunkHelper::loop() noexcept {
  while (!stop_.load(std::memory_order_acquire)) {
    const std::uint32_t seen = bell_.value();
    while (help_once()) {
    }
    hb_.beat();
    const std::int64_t now = monotonic_ns();
    const std::int64_t told_end = win_end_.load(std::memory_order_acquire);
    std::int64_t ws = win_start_.load(std::memory_order_acquire);
    std::int64_t we = told_end;
    const std::int64_t period = win_period_.load(std::memory_order_acquire);
    if (we > 0 && we <= now && period > 0) {  // not told again yet: the next period's window
      const std::int64_t k = (now - we) / period + 1;
      if (k <= kMaxRollPeriods) {
        ws += k * period;
        we += k * period;
      }
    }
    if (we <= now) {
      idle_.store(true, std::memory_order_seq_cst);
      if (win_end_.load(std::memory_order_seq_cst) == told_end) bell_.wait(seen, kIdleWaitNs);  // else: re-plan
      idle_.store(false, std::memory_order_relaxed);
    } else if (ws > now) {
      bell_.wait(seen, ws - now);  // a timer wake at the window's start
    } else {
      bell_.wait(seen, we - now, we - now);  // spin through the window
    }
  }
}

void ChunkHelper::set_window(std::int64_t start_ns, std::int64_t end_ns, std::int64_t period_ns) noexcept {
  win_start_.store(start_ns, std::memory_order_relaxed);
  win_period_.store(period_ns, std::memory_order_relaxed);
  win_end_.store(end_ns, std::memory_order_seq_cst);  // last: the helper re-plans on it
}

void ChunkHelper::expect(std::int64_t start_ns, std::int64_t end_ns, std::int64_t period_ns) noexcept {
  set_window(start_ns, end_ns, period_ns);
  if (end_ns > 0 && idle_.load(std::memory_order_seq_cst)) {
    bell_.ring();  // wake it to plan for the window (may be a system call)
  } else {
    bell_.poke();  // a spinning or timer-sleeping helper re-plans when it looks
  }
}

void ChunkHelper::wake(std::int64_t until_ns) noexcept {
  set_window(0, until_ns, 0);
  bell_.ring();  // a system call only if the helper sleeps
}

bool ChunkHelper::help_once() noexcept {
  const std::uint64_t w0 = claim_.load(std::memory_order_acquire);
  // Parameters of the job named in w0, or (if the owner has moved on) of a
  // later one, which the compare-exchange then refuses.
  const ChunkFn fn = fn_.load(std::memory_order_relaxed);
  void* const ctx = ctx_.load(std::memory_order_relaxed);
  const std::uint64_t chunks = chunks_.load(std::memory_order_relaxed);
  std::uint64_t w = w0;
  for (;;) {
    if ((w & ~kIndexMask) != (w0 & ~kIndexMask)) return true;  // a new job: reload its parameters
    if (fn == nullptr || (w & kIndexMask) >= chunks) return false;
    if (claim_.compare_exchange_weak(w, w + 1, std::memory_order_acq_rel, std::memory_order_acquire)) break;
  }
  fn(ctx, w & kIndexMask);
  helper_chunks_.fetch_add(1, std::memory_order_relaxed);
  done_.fetch_add(1, std::memory_order_release);
  done_bell_.ring();  // an atomic add unless the owner sleeps on it
  return true;
}

void ChunkHelper::run(std::size_t chunks, ChunkFn fn, void* ctx) noexcept {
  if (!running_ || chunks < 2) {
    for (std::size_t c = 0; c < chunks; ++c) fn(ctx, c);
    return;
  }
  jobs_.fetch_add(1, std::memory_order_relaxed);
  chunks_total_.fetch_add(chunks, std::memory_order_relaxed);
  const std::uint64_t job = static_cast<std::uint64_t>(++job_) << 32;
  done_.store(0, std::memory_order_relaxed);
  fn_.store(fn, std::memory_order_relaxed);
  ctx_.store(ctx, std::memory_order_relaxed);
  chunks_.store(chunks, std::memory_order_relaxed);
  claim_.store(job, std::memory_order_release);
  bell_.poke();  // a spinning helper starts at once; a sleeping one is not woken (no system call)
  std::uint64_t mine = 0;
  for (;;) {
    const std::uint64_t idx = claim_.fetch_add(1, std::memory_order_acq_rel) & kIndexMask;
    if (idx >= chunks) break;
    fn(ctx, idx);
    ++mine;
  }
  // Chunks the helper took: wait until it reports them done. Spin briefly (a
  // chunk takes tens of microseconds), then sleep on the done bell, so a
  // helper sharing this CPU (same priority, or a lower one) gets to finish.
  if (done_.load(std::memory_order_acquire) + mine >= chunks) return;
  const std::int64_t t0 = monotonic_ns();
  for (;;) {
    const std::uint32_t seen = done_bell_.value();
    if (done_.load(std::memory_order_acquire) + mine >= chunks) break;
    if (monotonic_ns() - t0 < kDoneSpinNs) {
      __builtin_ia32_pause();
    } else {
      done_bell_.wait(seen, kDoneWaitNs);
    }
  }
  const std::int64_t waited = monotonic_ns() - t0;
  if (waited > max_wait_ns_.load(std::memory_order_relaxed)) max_wait_ns_.store(waited, std::memory_order_relaxed);
  if (waited > kLongWaitNs) long_waits_.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace agriloc::runtime
