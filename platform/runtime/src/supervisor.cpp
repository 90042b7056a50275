#include "agriloc/runtime/supervisor.hpp"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "agriloc/runtime/log.hpp"

namespace agriloc::runtime {

void SdNotifySink::notify(const char* state) noexcept { sd_notify(0, state); }

std::int64_t SdNotifySink::watchdog_interval_ns() noexcept {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) <= 0) return 0;
  return static_cast<std::int64_t>(usec) * 1000;
}

const char* state_name(LocalizationState s) noexcept {
  switch (s) {
    case LocalizationState::kUninitialized: return "uninitialized";
    case LocalizationState::kGlobal: return "global";
    case LocalizationState::kTracking: return "tracking";
    case LocalizationState::kAmbiguous: return "ambiguous";
    case LocalizationState::kLost: return "LOST";
  }
  return "?";
}

std::size_t format_status(const StatusSummary& s, std::span<char> out) noexcept {
  if (out.empty()) return 0;
  char scan[32];
  char odom[32];
  if (s.scan_lost) std::snprintf(scan, sizeof(scan), "scan LOST");
  else std::snprintf(scan, sizeof(scan), "scan %.1f Hz", s.scan_rate_hz);
  if (s.odom_stale) std::snprintf(odom, sizeof(odom), "odom STALE");
  else std::snprintf(odom, sizeof(odom), "odom %.1f Hz", s.odom_rate_hz);
  const double deg = s.std_yaw_rad * 180.0 / 3.14159265358979323846;
  int n = std::snprintf(out.data(), out.size(), "%s | %s | %s | std %.3f m %.1f deg | misses %llu | drops %llu",
                        state_name(s.state), scan, odom, s.std_xy_m, deg,
                        static_cast<unsigned long long>(s.deadline_misses),
                        static_cast<unsigned long long>(s.scans_dropped));
  auto append = [&](const char* fmt, auto... args) {
    if (n > 0 && static_cast<std::size_t>(n) < out.size())
      n += std::snprintf(out.data() + n, out.size() - static_cast<std::size_t>(n), fmt, args...);
  };
  if (s.degrade_level > 0) {
    append(" | degraded %d: beams 1/%d", s.degrade_level, s.beam_stride);
    if (s.particle_limit > 0) append(", particles %lld", static_cast<long long>(s.particle_limit));
    if (s.ndt_skipped) append(", NDT off");
  }
  if (n < 0) return 0;
  return std::min(static_cast<std::size_t>(n), out.size() - 1);
}

void Supervisor::watch(const char* name, const Heartbeat& hb, std::int64_t now_ns) noexcept {
  if (n_watched_ == kMaxWatched) return;
  watched_[n_watched_++] = Watched{name, &hb, hb.beats(), now_ns, false};
}

void Supervisor::ready(const char* status_line) noexcept {
  char msg[300];
  std::snprintf(msg, sizeof(msg), "READY=1\nSTATUS=%s", status_line);
  sink_.notify(msg);
  std::snprintf(last_status_.data(), last_status_.size(), "%s", status_line);
}

bool Supervisor::tick(std::int64_t now_ns) noexcept {
  stalled_ = nullptr;
  for (std::size_t i = 0; i < n_watched_; ++i) {
    Watched& w = watched_[i];
    const std::uint64_t b = w.hb->beats();
    if (b != w.last_beats) {
      w.last_beats = b;
      w.last_change_ns = now_ns;
    }
    const bool stalled = now_ns - w.last_change_ns > cfg_.stall_timeout_ns;
    if (stalled && !w.stalled)
      log(LogLevel::kErr, "thread %s made no progress for %.1f s: withholding the watchdog ping", w.name,
          static_cast<double>(now_ns - w.last_change_ns) * 1e-9);
    if (!stalled && w.stalled) log(LogLevel::kNotice, "thread %s is making progress again", w.name);
    w.stalled = stalled;
    if (stalled && stalled_ == nullptr) stalled_ = w.name;
  }
  if (stalled_ != nullptr) return false;
  sink_.notify("WATCHDOG=1");
  ++pings_;
  return true;
}

void Supervisor::status(const char* line, std::int64_t now_ns) noexcept {
  const bool changed = std::strncmp(line, last_status_.data(), last_status_.size()) != 0;
  if (!changed && now_ns - last_status_ns_ < cfg_.status_period_ns) return;
  if (changed && now_ns - last_status_ns_ < cfg_.status_period_ns / 4) return;  // debounce
  char msg[300];
  std::snprintf(msg, sizeof(msg), "STATUS=%s", line);
  sink_.notify(msg);
  std::snprintf(last_status_.data(), last_status_.size(), "%s", line);
  last_status_ns_ = now_ns;
}

void Supervisor::stopping() noexcept { sink_.notify("STOPPING=1"); }

}  // namespace agriloc::runtime
