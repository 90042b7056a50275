#pragma once
// The supervisor: runs on the main thread and is the only thread that talks
// to systemd.
//
//   * READY=1 (with a first STATUS=) once start-up is complete;
//   * WATCHDOG=1 on a tick ONLY if every watched thread's heartbeat advanced
//     within `stall_timeout_ns`; one stalled thread withholds the ping, so
//     systemd (WatchdogSec) kills and restarts a daemon that hangs, while a
//     daemon that merely lost a sensor keeps pinging and keeps running;
//   * STATUS=<one line> when the line changes, at most every status period;
//   * STOPPING=1 on shutdown.
//
// The sink is an interface so tests record the messages (FakeNotifySink in
// tests) while the daemon uses SdNotifySink (sd_notify(3): honours
// NOTIFY_SOCKET, a no-op when the variable is unset, e.g. run from a shell).
//
// Thread contract: every member except the sinks' constructors is called from
// the main thread. Heartbeats are read lock-free. noexcept after start-up,
// no allocation (messages are formatted into fixed buffers).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "agriloc/core/types.hpp"
#include "agriloc/runtime/heartbeat.hpp"

namespace agriloc::runtime {

class NotifySink {
 public:
  virtual ~NotifySink() = default;
  /// One sd_notify state string, e.g. "WATCHDOG=1" or "READY=1\nSTATUS=...".
  virtual void notify(const char* state) noexcept = 0;
};

/// The real sink: sd_notify(0, state).
class SdNotifySink final : public NotifySink {
 public:
  void notify(const char* state) noexcept override;
  /// WATCHDOG_USEC from the environment (0 when systemd does not watch us).
  [[nodiscard]] static std::int64_t watchdog_interval_ns() noexcept;
};

/// What STATUS= summarises (sampled by the daemon from its counters).
struct StatusSummary {
  LocalizationState state{LocalizationState::kUninitialized};
  double scan_rate_hz{0.0};
  double odom_rate_hz{0.0};
  double std_xy_m{0.0};    ///< sqrt of the larger of cov xx, yy
  double std_yaw_rad{0.0};
  std::uint64_t deadline_misses{0};
  std::uint64_t scans_dropped{0};
  bool scan_lost{false};
  bool odom_stale{false};
  int degrade_level{0};  ///< 0 = full quality
  // What the degradation level means (shown when degrade_level > 0).
  int beam_stride{1};              ///< every beam_stride-th beam fed to the estimator
  std::int64_t particle_limit{0};  ///< particle cap, 0 = none
  bool ndt_skipped{false};         ///< NDT registration skipped
};

/// "tracking | scan 40.0 Hz | odom 50.0 Hz | std 0.031 m 0.9 deg | misses 0 | drops 0", plus, when
/// degraded, " | degraded 2: beams 1/2, particles 1000" (", NDT off" when skipped).
/// Truncates to out.size() - 1 characters; returns the length written.
std::size_t format_status(const StatusSummary& s, std::span<char> out) noexcept;
[[nodiscard]] const char* state_name(LocalizationState s) noexcept;

struct SupervisorConfig {
  std::int64_t stall_timeout_ns{2'000'000'000};
  std::int64_t status_period_ns{1'000'000'000};
};

class Supervisor {
 public:
  static constexpr std::size_t kMaxWatched = 8;

  Supervisor(NotifySink& sink, SupervisorConfig cfg) noexcept : sink_(sink), cfg_(cfg) {}

  /// Start-up: watch a thread's heartbeat (name is a string literal).
  void watch(const char* name, const Heartbeat& hb, std::int64_t now_ns) noexcept;
  /// READY=1 plus STATUS=status_line.
  void ready(const char* status_line) noexcept;
  /// Checks every heartbeat; sends WATCHDOG=1 iff all progressed. Returns
  /// whether the ping was sent. A newly stalled / recovered thread is logged.
  bool tick(std::int64_t now_ns) noexcept;
  /// STATUS=line if changed (or the status period elapsed).
  void status(const char* line, std::int64_t now_ns) noexcept;
  void stopping() noexcept;

  /// Name of the first stalled thread at the last tick, nullptr if none.
  [[nodiscard]] const char* stalled() const noexcept { return stalled_; }
  [[nodiscard]] std::uint64_t pings() const noexcept { return pings_; }

 private:
  struct Watched {
    const char* name{nullptr};
    const Heartbeat* hb{nullptr};
    std::uint64_t last_beats{0};
    std::int64_t last_change_ns{0};
    bool stalled{false};
  };
  NotifySink& sink_;
  SupervisorConfig cfg_;
  std::array<Watched, kMaxWatched> watched_{};
  std::size_t n_watched_{0};
  const char* stalled_{nullptr};
  std::uint64_t pings_{0};
  std::array<char, 256> last_status_{};
  std::int64_t last_status_ns_{0};
};

}  // namespace agriloc::runtime
