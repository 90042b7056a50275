#include "supervision.hpp"

#include <algorithm>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;

constexpr std::int64_t kDefaultPingPeriodNs = 250 * kMs;  ///< without WATCHDOG_USEC
constexpr std::int64_t kDrainTimeoutNs = 10 * kNsPerSecond;  ///< end of input: longest drain without progress

}  // namespace

Supervision::Supervision(const runtime::RuntimeParams& d, runtime::NotifySink& sink, PoseRecordQueue& records,
                         const InputCounters& inputs, const EstimatorStatus& status,
                         const EstimatorInbox& estimator, const std::vector<std::unique_ptr<Source>>& sources,
                         const std::atomic<bool>* signal_stop)
    : d_(d),
      sup_(sink, runtime::SupervisorConfig{seconds_to_ns(d.thread_stall_timeout_s), seconds_to_ns(1.0 / d.status_rate_hz)}),
      records_(records), inputs_(inputs), status_(status), estimator_(estimator), sources_(sources),
      signal_stop_(signal_stop), recorder_(d) {
  const std::int64_t wd = runtime::SdNotifySink::watchdog_interval_ns();
  ping_period_ns_ = wd > 0 ? wd / 4 : kDefaultPingPeriodNs;
}

void Supervision::watch(const char* name, const runtime::Heartbeat& hb, std::int64_t now_ns) noexcept {
  sup_.watch(name, hb, now_ns);
}

void Supervision::ready(std::int64_t now_ns) noexcept {
  sup_.ready("starting | scan 0.0 Hz | odom 0.0 Hz");
  recorder_.start(now_ns);
  rate_t0_ns_ = now_ns;
}

void Supervision::step(std::int64_t now_ns) noexcept {
  recorder_.drain(records_);
  recorder_.save_if_due(now_ns);
  if (save_request_ != nullptr && save_request_->exchange(false)) {
    recorder_.save_now();
    runtime::log(LogLevel::kNotice, "SIGHUP/SIGUSR1: state file written (nothing reloaded; the daemon keeps running)");
  }
  update_health(now_ns);
  update_rates(now_ns);
  update_status(now_ns);
  if (now_ns >= next_ping_ns_) {
    sup_.tick(now_ns);
    next_ping_ns_ = now_ns + ping_period_ns_;
  }
  runtime::log_drain();
}

void Supervision::update_health(std::int64_t now_ns) noexcept {
  const bool sl = now_ns - inputs_.last_scan_ns.load() > seconds_to_ns(d_.scan_timeout_s);
  const bool os = now_ns - inputs_.last_odom_ns.load() > seconds_to_ns(d_.odom_timeout_s) ||
                  inputs_.last_odom_degraded.load();
  if (sl != scan_lost_) {
    if (sl) {
      ++scan_lost_events_;
      runtime::log(LogLevel::kErr, "laser scans lost: none for %.1f s (driver keeps reconnecting)", d_.scan_timeout_s);
    } else {
      ++scan_recovered_events_;
      runtime::log(LogLevel::kNotice, "laser scans are back");
    }
    scan_lost_ = sl;
  }
  if (os != odom_stale_) {
    if (os) {
      ++odom_stale_events_;
      runtime::log(LogLevel::kWarning, "wheel odometry stale or degraded");
    } else {
      runtime::log(LogLevel::kNotice, "wheel odometry is back");
    }
    odom_stale_ = os;
  }
  const auto st = static_cast<LocalizationState>(status_.state.load());
  if (st != last_state_) {
    runtime::log(st == LocalizationState::kLost ? LogLevel::kErr : LogLevel::kNotice, "localisation: %s -> %s",
                 runtime::state_name(last_state_), runtime::state_name(st));
    last_state_ = st;
  }
}

void Supervision::update_rates(std::int64_t now_ns) noexcept {
  if (now_ns - rate_t0_ns_ < kNsPerSecond) return;
  const std::uint64_t sc = inputs_.scans_received.load();
  const std::uint64_t od = inputs_.odom_received.load();
  const double dt = static_cast<double>(now_ns - rate_t0_ns_) * 1e-9;
  scan_hz_ = static_cast<double>(sc - rate_scans0_) / dt;
  odom_hz_ = static_cast<double>(od - rate_odom0_) / dt;
  rate_t0_ns_ = now_ns;
  rate_scans0_ = sc;
  rate_odom0_ = od;
}

void Supervision::update_status(std::int64_t now_ns) noexcept {
  const PoseMsg& last = recorder_.last_pose();
  runtime::StatusSummary ss;
  ss.state = last_state_;
  ss.scan_rate_hz = scan_hz_;
  ss.odom_rate_hz = odom_hz_;
  ss.std_xy_m = std::max(last.std_dev[0], last.std_dev[1]);
  ss.std_yaw_rad = last.std_dev[2];
  ss.deadline_misses = status_.deadline_misses.load();
  ss.scans_dropped = estimator_.scans.dropped() + estimator_.scans.rejected();
  ss.scan_lost = scan_lost_;
  ss.odom_stale = odom_stale_;
  ss.degrade_level = status_.degrade_level.load();
  ss.beam_stride = status_.beam_stride.load();
  ss.particle_limit = status_.particle_cap.load();
  ss.ndt_skipped = status_.ndt_skipped.load();
  char line[256];
  runtime::format_status(ss, line);
  sup_.status(line, now_ns);
}

bool Supervision::done(std::int64_t now_ns, RunControl& run, EstimatorInbox& estimator) noexcept {
  if (run.stop.load() || (signal_stop_ != nullptr && signal_stop_->load())) return true;
  if (d_.exit_at_end_of_input && !run.input_ended.load()) {
    bool over = true;
    for (const auto& src : sources_) over = over && src->ended(now_ns);
    if (over) {
      runtime::log(LogLevel::kNotice, "end of replayed input");
      run.input_ended.store(true);
      estimator.bell.ring();
    }
  }
  if (run.input_ended.load()) {
    const std::uint64_t processed = status_.scans_processed.load();
    if (ended_since_ns_ == 0 || processed != drain_processed_) {  // the hang guard restarts on progress
      ended_since_ns_ = now_ns;
      drain_processed_ = processed;
    }
    if ((status_.drained.load() && records_.empty()) || now_ns - ended_since_ns_ > kDrainTimeoutNs) return true;
  }
  return false;
}

void Supervision::fill(DaemonReport& r) const noexcept {
  r.scan_lost_events = scan_lost_events_;
  r.scan_recovered_events = scan_recovered_events_;
  r.odom_stale_events = odom_stale_events_;
  r.watchdog_pings = sup_.pings();
  recorder_.fill(r);
}

}  // namespace agriloc::daemon
