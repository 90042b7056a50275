#include "can_source.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include "agriloc/can/replay_source.hpp"

namespace agriloc::daemon {
namespace {
constexpr int kCanPollMs = 20;
}

CanSource::CanSource(const config::Config& cfg, OdomOutlet& out, Lockstep* lockstep, const RunControl& run)
    : out_(out), lockstep_(lockstep), run_(run) {
  const runtime::RuntimeParams& d = cfg.daemon;
  can::CanParams cp = cfg.can;
  if (d.odom_source == runtime::OdomSource::kCandump) {
    cp.source = can::SourceKind::kReplay;
    if (!d.candump_log.empty()) cp.replay_file = d.candump_log;
  }
  live_ = cp.source != can::SourceKind::kReplay;
  if (cp.source == can::SourceKind::kReplay) {
    can::ReplayOptions ro;
    ro.path = cp.replay_file;
    ro.realtime = cp.replay_realtime;
    ro.speed = d.replay_speed;
    auto src = can::ReplaySource::open(ro);
    if (!src) throw std::runtime_error("can: " + src.error());
    can_ = std::make_unique<can::CanOdometry>(std::move(*src), cp);
  } else {
    auto o = can::CanOdometry::open(cp);
    if (!o)
      throw std::runtime_error("can: " + o.error() +
                               " (no CAN bus here? On a ROS 2 robot whose base driver publishes odometry set "
                               "daemon.odom_source: dds_odom (nav_msgs/Odometry on rt/odom) or dds_tf (odom -> "
                               "base_link on rt/tf))");
    can_ = std::move(*o);
  }
}

CanSource::~CanSource() = default;

void CanSource::run(runtime::Heartbeat& h) noexcept {
  OdometrySample s;
  h.mark_started();
  while (!run_.stop.load(std::memory_order_relaxed)) {
    if (can_->poll(s, kCanPollMs)) {
      if (live_) {
        StampNs stamp = 0;
        const runtime::StampVerdict v = stamps_.check(s.stamp_ns, runtime::monotonic_ns(), stamp);
        if (v != runtime::StampVerdict::kOk) {
          log_stamp_verdict("can", v, stamps_);
          out_.clock_fault();
        }
        if (v == runtime::StampVerdict::kOutlier) {
          h.beat();
          continue;
        }
        s.stamp_ns = stamp;
      }
      // Unpaced replay: at most kLockstepLeadNs ahead of the scan source, and
      // wait for room instead of rejecting (nothing is lost).
      if (lockstep_ != nullptr) lockstep_->wait_odom(s.stamp_ns, out_.queue(), h, run_.stop);
      out_.push(s);
    } else if (can_->finished()) {
      finished_.store(true, std::memory_order_release);
      if (lockstep_ != nullptr) lockstep_->odom_ended();
      runtime::sleep_ns(kCanPollMs * kMs);  // keep beating; nothing more will come
    }
    h.beat();
  }
  h.mark_finished();
}

void CanSource::fill(DaemonReport& r) const {
  if (!can_) return;
  const can::CanHealth h = can_->health();
  char line[512];
  std::snprintf(line, sizeof line,
                "can skipped: %llu wheel speeds over the limit (largest %.1f rad/s), %llu other rejected values, "
                "%llu malformed frames, %llu malformed log lines; %llu silences (longest gap %.3f s); "
                "stamps: %llu dropped, %llu+%llu jumps\n",
                static_cast<unsigned long long>(h.decoder.rejected_speeds), h.decoder.max_rejected_speed_radps,
                static_cast<unsigned long long>(h.decoder.count(can::FrameClass::kRejectedValue) - h.decoder.rejected_speeds),
                static_cast<unsigned long long>(h.decoder.count(can::FrameClass::kMalformed)),
                static_cast<unsigned long long>(h.transport.malformed_lines),
                static_cast<unsigned long long>(h.silences), static_cast<double>(h.longest_silence_ns) * 1e-9,
                static_cast<unsigned long long>(stamps_.counters().outliers),
                static_cast<unsigned long long>(stamps_.counters().forward_jumps),
                static_cast<unsigned long long>(stamps_.counters().backward_jumps));
  r.input_skipped += line;
}

}  // namespace agriloc::daemon
