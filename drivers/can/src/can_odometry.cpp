#include "agriloc/can/can_odometry.hpp"

#include <chrono>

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
    : source_(std::move(source)), decoder_(params), odometry_(params) {}

bool CanOdometry::poll(OdometrySample& out, int timeout_ms) noexcept {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(timeout_ms < 0 ? 0 : timeout_ms);
  CanFrame frame;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    const int wait_ms = left > 0 ? static_cast<int>(left) : 0;
    const auto r = source_->read(frame, wait_ms);
    if (r) {
      const LynxMessage m = decoder_.feed(frame);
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
    (void)odometry_.update_time(source_->now_ns());
    if (e != CanError::kTimeout) {
      had_error_ = true;
      last_error_ = e;
    }
    switch (e) {
      case CanError::kLinkDown: ++link_down_reads_; break;
      case CanError::kNoDevice: ++no_device_reads_; break;
      case CanError::kTimeout: return false;
      default: ++io_error_reads_; return false;  // do not spin on a persistent error
    }
    if (wait_ms == 0) return false;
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
  return h;
}

}  // namespace agriloc::can
