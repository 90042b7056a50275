#include "agriloc/can/can_odometry.hpp"

#include <chrono>
#include <thread>

#include "agriloc/can/replay_source.hpp"
#include "agriloc/can/socketcan_source.hpp"

namespace agriloc::can {

tl::expected<std::unique_ptr<FrameSource>, std::string> make_frame_source(const CanParams& params) {
  if (params.source == SourceKind::kSocket) {
    auto s = SocketCanSource::open(params);
    if (!s) return tl::unexpected(s.error());
    return std::unique_ptr<FrameSource>(std::move(*s));
  }
  if (params.source == SourceKind::kReplay) {
    if (params.replay_file.empty()) return tl::unexpected(std::string("can.replay_file: required for source 'replay'"));
    ReplayOptions o;
    o.path = params.replay_file;
    o.realtime = params.replay_realtime;
    auto s = ReplaySource::open(o);
    if (!s) return tl::unexpected(s.error());
    return std::unique_ptr<FrameSource>(std::move(*s));
  }
  return tl::unexpected("can.source #" + std::to_string(static_cast<int>(params.source)) + ": expected 'socket' or 'replay'");
}

tl::expected<std::unique_ptr<CanOdometry>, std::string> CanOdometry::open(const CanParams& params) {
  auto src = make_frame_source(params);
  if (!src) return tl::unexpected(src.error());
  return std::make_unique<CanOdometry>(std::move(*src), params);
}

CanOdometry::CanOdometry(std::unique_ptr<FrameSource> source, const CanParams& params) noexcept
    : source_(std::move(source)), decoder_(params), odometry_(params), max_speed_radps_(params.max_wheel_speed_radps) {}

void CanOdometry::note_speed(StampNs t) noexcept {
  if (last_speed_ns_ != 0) {
    const StampNs gap = t - last_speed_ns_;
    if (gap > longest_silence_ns_) longest_silence_ns_ = gap;
    if (!silent_ && gap >= kCanSilenceReportNs) ++silences_;  // a gap seen only now (replay)
  }
  silent_ = false;
  last_speed_ns_ = t;
}

void CanOdometry::check_silence(StampNs now) noexcept {
  if (silent_ || last_speed_ns_ == 0 || now - last_speed_ns_ < kCanSilenceReportNs) return;
  silent_ = true;
  ++silences_;
}

bool CanOdometry::poll(OdometrySample& out, int timeout_ms) noexcept {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(timeout_ms < 0 ? 0 : timeout_ms);
  if (errors_in_row_ > 0 && Clock::now() < retry_at_) {
    std::this_thread::sleep_until(retry_at_ < deadline ? retry_at_ : deadline);
    if (Clock::now() < retry_at_) return false;
  }
  CanFrame frame;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    const int wait_ms = left > 0 ? static_cast<int>(left) : 0;
    const auto r = source_->read(frame, wait_ms);
    if (r) {
      errors_in_row_ = 0;
      backoff_ms_ = 0;
      const LynxMessage m = decoder_.feed(frame);
      if (m.is_velocity()) note_speed(m.stamp_ns);
      if (m.is_velocity() && odometry_.add_velocity(m.wheel, m.stamp_ns, m.velocity_radps, out)) {
        out.degraded = out.degraded || decoder_.any_faulted();
        return true;
      }
      continue;
    }
    const CanError e = r.error();
    if (e == CanError::kEndOfLog) {
      finished_ = true;
      return false;
    }
    if (e == CanError::kMalformedLine) return false;  // counted by the source; let the caller report it
    const StampNs now = source_->now_ns();
    (void)odometry_.update_time(now);
    check_silence(now);
    if (e != CanError::kTimeout) {
      had_error_ = true;
      last_error_ = e;
      ++errors_in_row_;
      backoff_ms_ = errors_in_row_ == 1 ? kCanErrorBackoffMinMs
                                        : (backoff_ms_ * 2 > kCanErrorBackoffMaxMs ? kCanErrorBackoffMaxMs : backoff_ms_ * 2);
      retry_at_ = Clock::now() + std::chrono::milliseconds(backoff_ms_);
    }
    switch (e) {
      case CanError::kLinkDown: ++link_down_reads_; return false;
      case CanError::kNoDevice: ++no_device_reads_; return false;
      case CanError::kTimeout: return false;
      default: ++io_error_reads_; return false;  // do not spin on a persistent error
    }
  }
}

CanHealth CanOdometry::health() const noexcept {
  CanHealth h;
  h.transport = source_->health();
  h.decoder = decoder_.counters();
  h.odometry = odometry_.counters();
  h.stale_mask = odometry_.stale_mask();
  h.degraded = odometry_.degraded() || decoder_.any_faulted();
  h.estopped = decoder_.any_estopped();
  h.faulted = decoder_.any_faulted();
  h.finished = finished_;
  h.link_down_reads = link_down_reads_;
  h.no_device_reads = no_device_reads_;
  h.io_error_reads = io_error_reads_;
  h.last_error = had_error_ ? static_cast<std::uint8_t>(last_error_) : 0;
  h.silences = silences_;
  h.silent = silent_;
  h.longest_silence_ns = longest_silence_ns_;
  h.backoff_ms = errors_in_row_ > 0 ? backoff_ms_ : 0;
  return h;
}

}  // namespace agriloc::can
