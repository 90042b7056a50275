#pragma once
// The daemon's threads: one compile-time table (like PX4's work-queue table)
// naming every thread, its role and its default SCHED_FIFO priority, plus the
// helpers that apply name, priority and CPU affinity from inside the thread.
//
//   thread      role                                   default prio  queue in -> out
//   scip        Hokuyo driver: SCIP session, parse     50 (driver)   device -> scans
//   can         wheel odometry: SocketCAN / candump    50 (driver)   bus    -> odometry
//   estimator   merge by stamp, AMCL+NDT, deadline     40            scans+odometry -> poses
//   publish     DDS poses/tf/scan/cloud, /initialpose  20            poses  -> DDS; DDS -> re-init
//   main        supervisor: watchdog, STATUS, logs,    (normal)      heartbeats, log queues
//               state file
//   est-helper  AMCL sensor scoring beside the         38 (helper)   chunks of the estimator's job
//               estimator (chunk_helper.hpp; outside
//               this table: no heartbeat of its own)
//
// Priorities are only applied when RuntimeParams::realtime is true; the
// driver and estimator values come from the configuration (driver_priority,
// estimator_priority), publish always runs one class below the estimator.
// Drivers are above the estimator so a long estimator step never delays
// acquisition (their queues then overflow, counted, instead of the device).
//
// CPU affinity: the estimator goes to `cpu_affinity`, every other thread to
// `io_cpu_affinity` (the supervisor applies it to the main thread before the
// DDS participant is created, so Cyclone's own threads inherit it). On the
// 2-core target: estimator alone on CPU 1, drivers, DDS writes and logging on
// CPU 0, so a DDS write or a driver wake-up never preempts the estimator.
//
// Failures to apply a priority, affinity or mlockall (missing CAP_SYS_NICE /
// CAP_IPC_LOCK, RLIMIT_MEMLOCK) are warnings, never errors: the daemon runs
// with normal scheduling and says so once in the log.

#include <array>
#include <cstdint>
#include <string_view>

#include "agriloc/runtime/runtime_params.hpp"

namespace agriloc::runtime {

enum class ThreadId : std::uint8_t { kScip = 0, kCan = 1, kEstimator = 2, kPublish = 3 };
inline constexpr std::size_t kWorkerThreadCount = 4;

enum class PriorityClass : std::uint8_t { kDriver, kEstimator, kPublish, kHelper };

struct ThreadSpec {
  ThreadId id;
  const char* name;  ///< pthread name (<= 15 chars), what top -H / ps -L show
  PriorityClass priority_class;
  int default_priority;  ///< SCHED_FIFO 1..99 when realtime
  bool pinned;           ///< true: RuntimeParams::cpu_affinity (estimator), false: io_cpu_affinity
};

inline constexpr std::array<ThreadSpec, kWorkerThreadCount> kThreadTable{{
    {ThreadId::kScip, "scip", PriorityClass::kDriver, 50, false},
    {ThreadId::kCan, "can", PriorityClass::kDriver, 50, false},
    {ThreadId::kEstimator, "estimator", PriorityClass::kEstimator, 40, true},
    {ThreadId::kPublish, "publish", PriorityClass::kPublish, 20, false},
}};

[[nodiscard]] constexpr const ThreadSpec& thread_spec(ThreadId id) noexcept {
  return kThreadTable[static_cast<std::size_t>(id)];
}

/// The SCHED_FIFO priority a thread gets with these parameters.
[[nodiscard]] int resolve_priority(const ThreadSpec& spec, const RuntimeParams& p) noexcept;

/// Result of applying scheduling settings; `message` explains a failure.
struct ApplyResult {
  bool ok{true};
  char message[160]{};
};

/// Called first thing inside the new thread: sets its name, its CPU
/// affinity (cpu_affinity for pinned threads, io_cpu_affinity for the others,
/// when >= 0), and when p.realtime its SCHED_FIFO priority; then prefaults
/// kStackPrefaultBytes of its stack. Never throws; failures are returned as
/// warnings.
ApplyResult apply_thread_settings(const ThreadSpec& spec, const RuntimeParams& p) noexcept;

/// Pin the calling thread to one CPU (cpu < 0: leave it). Failure is a warning.
ApplyResult set_cpu_affinity(std::int64_t cpu, const char* who) noexcept;

/// Stack size of every agriloc worker thread and, in realtime mode, the
/// process-wide default for threads others create (Cyclone DDS, the replay
/// fakes). With mlockall(MCL_FUTURE) a thread's whole stack is resident, so
/// it is kept small: the deepest worker (estimator, global search included)
/// uses under 32 KiB (measured with -fstack-usage and the resident stack
/// pages of a realtime-off replay), Cyclone's threads under 24 KiB.
inline constexpr std::size_t kThreadStackBytes = 256u * 1024u;
/// Stack bytes touched by prefault_stack() (below the caller's frame).
inline constexpr std::size_t kStackPrefaultBytes = 64u * 1024u;

/// Make `bytes` the stack size of threads created later without an explicit
/// attribute (pthread_setattr_default_np; std::thread and Cyclone use it).
/// Failure is a warning.
ApplyResult set_default_thread_stack(std::size_t bytes) noexcept;
/// Write kStackPrefaultBytes of the calling thread's stack so those pages are
/// resident before the thread's loop starts (no page fault on a deep call).
void prefault_stack() noexcept;

/// When p.realtime: mallopt so free() never returns memory to the kernel (no
/// later page faults on re-use), then mlockall(MCL_CURRENT | MCL_FUTURE),
/// which faults in and locks every page mapped so far (map, particle buffers,
/// queues) and every page mapped later (thread stacks). Failure is a warning.
ApplyResult lock_memory(const RuntimeParams& p) noexcept;

/// The calling thread's scheduling policy and priority (tests, diagnostics).
struct SchedulingInfo {
  int policy{0};  ///< SCHED_OTHER, SCHED_FIFO, ...
  int priority{0};
  int cpu_count{0};  ///< CPUs in the affinity mask
  int first_cpu{-1}; ///< lowest CPU in the mask
};
[[nodiscard]] SchedulingInfo current_scheduling() noexcept;

/// The calling thread's name as set by pthread_setname_np (for tests / logs).
void current_thread_name(char (&out)[16]) noexcept;

}  // namespace agriloc::runtime
