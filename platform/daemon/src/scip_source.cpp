#include "scip_source.hpp"

#include <cstdio>
#include <algorithm>
#include <cmath>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;

constexpr int kScipPollMs = 50;                      ///< driver poll timeout
constexpr double kFirstConnectTimeoutS = 5.0;        ///< start-up wait for the first scan

LogLevel map_level(scip::LogLevel l) {
  switch (l) {
    case scip::LogLevel::kDebug: return LogLevel::kDebug;
    case scip::LogLevel::kInfo: return LogLevel::kInfo;
    case scip::LogLevel::kWarning: return LogLevel::kWarning;
    case scip::LogLevel::kError: return LogLevel::kErr;
  }
  return LogLevel::kInfo;
}

}  // namespace

class ScipSource::Log final : public scip::LogSink {
 public:
  void log(scip::LogLevel level, const char* message) noexcept override {
    runtime::log(map_level(level), "%s", message);
  }
};

ScipSource::ScipSource(const config::Config& cfg, ScanOutlet& out, runtime::SpscQueue<ServedScan>* served,
                       const RunControl& run)
    : d_(cfg.daemon), out_(out), served_q_(served), run_(run), log_(std::make_unique<Log>()) {
  if (!d_.replay_log.empty()) {
    replay_stamps_ = true;
    replay_log0_ = first_laser_stamp(d_.replay_log, cfg.log);
  }
  scip_ = std::make_unique<scip::ScipDriver>(cfg.scip, log_.get());
}

ScipSource::~ScipSource() = default;

bool ScipSource::ended(std::int64_t now_ns) const noexcept {
  return now_ns - out_.counters().last_scan_ns.load() > seconds_to_ns(d_.end_of_input_timeout_s);
}

void ScipSource::run(runtime::Heartbeat& h) noexcept {
  const std::int64_t connect_deadline = runtime::monotonic_ns() + seconds_to_ns(kFirstConnectTimeoutS);
  bool have_scan = false;
  while (!run_.stop.load(std::memory_order_relaxed) && runtime::monotonic_ns() < connect_deadline) {
    h.beat();
    if (scip_->poll(*driver_scan_, kScipPollMs)) {
      have_scan = true;
      break;
    }
  }
  if (!have_scan) runtime::log(LogLevel::kErr, "no scan from the laser within %.0f s of start-up", kFirstConnectTimeoutS);
  h.mark_started();
  while (!run_.stop.load(std::memory_order_relaxed)) {
    if (have_scan || scip_->poll(*driver_scan_, kScipPollMs)) {
      have_scan = false;
      ScanMsg& m = *msg_;
      m.scan = driver_scan_->scan;
      m.arrival_ns = runtime::monotonic_ns();
      // First byte on the monotonic clock (the driver stamps it on the wall clock).
      m.received_ns = m.arrival_ns - std::max<std::int64_t>(0, runtime::wall_ns() - driver_scan_->receive_ns);
      if (replay_stamps_) {
        restamp(m);
      } else {
        StampNs stamp = 0;
        const runtime::StampVerdict v = stamps_.check(m.scan.stamp_ns, m.arrival_ns, stamp);
        if (v != runtime::StampVerdict::kOk) {
          log_stamp_verdict("scip", v, stamps_);
          out_.clock_fault();
        }
        if (v == runtime::StampVerdict::kOutlier) {
          h.beat();
          continue;
        }
        m.scan.stamp_ns = stamp;
      }
      out_.push(m);
    }
    h.beat();
  }
  scip_->shutdown();
  if (restamp_misses_ > 0)
    runtime::log(LogLevel::kWarning, "replay: %llu scans had no matching served scan (stamp mapped by time)",
                 static_cast<unsigned long long>(restamp_misses_));
  h.mark_finished();
}

// Replay: the scan's stamp on the log's time base.
void ScipSource::restamp(ScanMsg& m) noexcept {
  if (served_q_ != nullptr) {
    // Exact: the log scan the fake sent in the frame with this SCIP time stamp.
    served_.take(*served_q_);
    StampNs log_stamp = 0;
    if (served_.match(driver_scan_->sensor_time_ms, log_stamp)) {
      m.scan.stamp_ns = log_stamp;
    } else {
      ++restamp_misses_;  // no match: keep the previous mapping
      if (!replay_anchored_) replay_host0_ = m.scan.stamp_ns;
      m.scan.stamp_ns = replay_log0_ + static_cast<StampNs>(std::llround(
          static_cast<double>(m.scan.stamp_ns - replay_host0_) * d_.replay_speed));
    }
    replay_log0_ = m.scan.stamp_ns;  // re-anchor the fallback on the last exact stamp
    replay_host0_ = driver_scan_->scan.stamp_ns;
    replay_anchored_ = true;
    return;
  }
  if (!replay_anchored_) {
    replay_host0_ = m.scan.stamp_ns;
    replay_anchored_ = true;
  }
  const double dt = static_cast<double>(m.scan.stamp_ns - replay_host0_) * d_.replay_speed;
  m.scan.stamp_ns = replay_log0_ + static_cast<StampNs>(std::llround(dt));
}

void ScipSource::fill(DaemonReport& r) const {
  if (!scip_) return;
  const scip::ScipHealth h = scip_->health();
  char line[512];
  std::snprintf(line, sizeof line,
                "scip skipped: %llu checksum errors, %llu garbage lines, %llu overlong, %llu truncated, %llu malformed, "
                "%llu error statuses (last %.2s); %llu timeouts, %llu silences; stamps: %llu dropped, %llu+%llu jumps\n",
                static_cast<unsigned long long>(h.checksum_errors), static_cast<unsigned long long>(h.garbage_lines),
                static_cast<unsigned long long>(h.overlong_lines), static_cast<unsigned long long>(h.truncated),
                static_cast<unsigned long long>(h.malformed), static_cast<unsigned long long>(h.status_errors),
                h.last_status.data(), static_cast<unsigned long long>(h.timeouts),
                static_cast<unsigned long long>(h.silences),
                static_cast<unsigned long long>(stamps_.counters().outliers),
                static_cast<unsigned long long>(stamps_.counters().forward_jumps),
                static_cast<unsigned long long>(stamps_.counters().backward_jumps));
  r.input_skipped += line;
}

}  // namespace agriloc::daemon
