#include "scan_log_source.hpp"

#include <cstdio>
#include <algorithm>
#include <fstream>
#include <string>

#include "agriloc/can/candump_log.hpp"
#include "agriloc/daemon/carmen_provider.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::daemon {
namespace {

constexpr std::int64_t kPollNs = 50 * kMs;  ///< longest sleep between heartbeats

/// Stamp of the first frame of a candump -l log, 0 if it has none (start-up).
StampNs first_candump_stamp(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const can::LogLine l = can::parse_candump_line(line);
    if (l.kind == can::LogLineKind::kFrame) return l.frame.stamp_ns;
  }
  return 0;
}

}  // namespace

ScanLogSource::ScanLogSource(const config::Config& cfg, ScanOutlet& out, Lockstep* lockstep, const RunControl& run)
    : d_(cfg.daemon), out_(out), lockstep_(lockstep), run_(run) {
  (void)first_laser_stamp(d_.replay_log, cfg.log);  // readable, has laser records
  log_ = std::make_unique<io::CarmenReader>(d_.replay_log, cfg.log);
  const std::string odom_log =
      d_.odom_source == runtime::OdomSource::kCandump && !d_.candump_log.empty() ? d_.candump_log : cfg.can.replay_file;
  if (lockstep_ == nullptr && !odom_log.empty()) pace_origin_ = first_candump_stamp(odom_log);
}

bool ScanLogSource::next_laser() noexcept {
  try {
    while (log_->next(*record_)) {
      const io::CarmenKind k = record_->kind;
      if (k == io::CarmenKind::kFlaser || k == io::CarmenKind::kRawLaser || k == io::CarmenKind::kRobotLaser1)
        return true;
    }
  } catch (...) {
    ++read_errors_;  // a read error ends the log, like its end
  }
  return false;
}

// Paced by the log's stamps at replay_speed, anchored at the first scan.
// False when stopping.
bool ScanLogSource::wait_until_due(StampNs stamp, runtime::Heartbeat& h) noexcept {
  if (!anchored_) {
    anchored_ = true;
    mono0_ = runtime::monotonic_ns();
    log0_ = pace_origin_ != 0 && pace_origin_ <= stamp ? pace_origin_ : stamp;
  }
  const std::int64_t due = mono0_ + static_cast<std::int64_t>(static_cast<double>(stamp - log0_) / d_.replay_speed);
  for (std::int64_t now = runtime::monotonic_ns(); now < due && !run_.stop.load(std::memory_order_relaxed);
       now = runtime::monotonic_ns()) {
    runtime::sleep_ns(std::min<std::int64_t>(due - now, kPollNs));
    h.beat();
  }
  return !run_.stop.load(std::memory_order_relaxed);
}

void ScanLogSource::run(runtime::Heartbeat& h) noexcept {
  std::uint32_t sequence = 0;
  bool got = next_laser();
  h.mark_started();
  while (got && !run_.stop.load(std::memory_order_relaxed)) {
    const StampNs stamp = record_->stamp_ns;
    const bool go = lockstep_ != nullptr ? lockstep_->wait_scan(stamp, out_.queue(), h, run_.stop)
                                         : wait_until_due(stamp, h);
    if (!go) break;
    ScanMsg& m = *msg_;
    m.scan = record_->scan;
    m.scan.stamp_ns = stamp;
    m.scan.sequence = sequence++;
    m.arrival_ns = runtime::monotonic_ns();
    m.received_ns = m.arrival_ns;
    out_.push(m);
    h.beat();
    got = next_laser();
  }
  finished_.store(true, std::memory_order_release);
  if (lockstep_ != nullptr) lockstep_->scans_ended();
  if (read_errors_ > 0)
    runtime::log(runtime::LogLevel::kErr, "scan log %s: read error, treated as its end", d_.replay_log.c_str());
  runtime::log(runtime::LogLevel::kNotice, "scan log %s ended after %u scans", d_.replay_log.c_str(), sequence);
  // Keep beating until stopped: a finished replay source is not a hung thread.
  while (!run_.stop.load(std::memory_order_relaxed)) {
    h.beat();
    runtime::sleep_ns(kPollNs);
  }
  h.mark_finished();
}

void ScanLogSource::fill(DaemonReport& r) const {
  if (!log_) return;
  r.input_skipped += "carmen skipped: " + log_->stats().summary() + "\n";
}

}  // namespace agriloc::daemon
