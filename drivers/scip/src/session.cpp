#include "agriloc/scip/session.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>

namespace agriloc::scip {

namespace {

constexpr int kQtAttempts = 3;  // urg_c retries QT up to 3 times while scans are in flight
constexpr int kStopDrainFactor = 3;

StampNs clock_ns(clockid_t id) noexcept {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

bool parse_u32(std::string_view s, std::uint32_t& out) noexcept {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool status_is(const Reply& r, const char* code) noexcept {
  return !r.legacy_status && r.status[0] == code[0] && r.status[1] == code[1];
}

}  // namespace

StampNs realtime_now_ns() noexcept { return clock_ns(CLOCK_REALTIME); }
StampNs monotonic_now_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }

double SensorIdentity::angle_increment_rad() const noexcept {
  return 2.0 * std::numbers::pi / static_cast<double>(ares);
}

double SensorIdentity::step_angle_rad(double step) const noexcept {
  return (step - static_cast<double>(afrt)) * angle_increment_rad();
}

void ScipSession::attach(Transport* t) noexcept {
  transport_ = t;
  parser_.reset();
  rx_pos_ = rx_len_ = 0;
  state_ = t != nullptr ? State::kIdle : State::kDetached;
}

void ScipSession::detach() noexcept { attach(nullptr); }

Status ScipSession::send(std::string_view cmd) noexcept {
  if (transport_ == nullptr) return tl::unexpected(Error::kDisconnected);
  std::array<std::uint8_t, 64> line{};
  if (cmd.size() + 1 > line.size()) return tl::unexpected(Error::kInvalidArgument);
  for (std::size_t i = 0; i < cmd.size(); ++i) line[i] = static_cast<std::uint8_t>(cmd[i]);
  line[cmd.size()] = '\n';
  return transport_->write({line.data(), cmd.size() + 1});
}

Result<ParseEvent> ScipSession::next_event(StampNs deadline_ns) noexcept {
  if (transport_ == nullptr) return tl::unexpected(Error::kDisconnected);
  for (;;) {
    while (rx_pos_ < rx_len_) {
      if (!parser_.in_reply()) reply_host_ns_ = rx_host_ns_;
      const auto r = parser_.feed(rx_.data() + rx_pos_, rx_len_ - rx_pos_);
      rx_pos_ += r.consumed;
      if (r.event != ParseEvent::kNone) return r.event;
    }
    const StampNs left_ns = deadline_ns - monotonic_now_ns();
    if (left_ns <= 0) return tl::unexpected(Error::kTimeout);
    const auto n = transport_->read(rx_, static_cast<int>((left_ns + 999'999) / 1'000'000));
    if (!n) return tl::unexpected(n.error());
    rx_host_ns_ = clock_();
    rx_pos_ = 0;
    rx_len_ = *n;
  }
}

Result<const Reply*> ScipSession::command(std::string_view cmd, int timeout_ms) noexcept {
  if (auto s = send(cmd); !s) return tl::unexpected(s.error());
  const StampNs deadline = monotonic_now_ns() + static_cast<StampNs>(timeout_ms) * 1'000'000;
  for (;;) {
    const auto ev = next_event(deadline);
    if (!ev) return tl::unexpected(ev.error());
    if (*ev == ParseEvent::kScan) {
      ++drained_;
      continue;
    }
    if (*ev != ParseEvent::kReply) continue;  // parser errors are counted in its stats
    const Reply& r = parser_.reply();
    if (r.echo_view() == cmd) {
      last_status_ = r.status;
      return &r;
    }
    ++unexpected_;
  }
}

Status ScipSession::handshake(SensorIdentity& id) noexcept {
  if (transport_ == nullptr) return tl::unexpected(Error::kDisconnected);
  transport_->discard_input();
  parser_.reset();
  rx_pos_ = rx_len_ = 0;
  Result<const Reply*> qt = tl::unexpected(Error::kTimeout);
  for (int i = 0; i < kQtAttempts && !qt; ++i) {
    qt = command("QT", reply_timeout_ms_);
    if (!qt && qt.error() != Error::kTimeout) return tl::unexpected(qt.error());
    if (qt && !(*qt)->ok()) {
      // Refused: probably left in time-adjust mode by a previous client.
      (void)command("TM2", reply_timeout_ms_);
      qt = command("QT", reply_timeout_ms_);
    }
  }
  if (!qt) return tl::unexpected(qt.error());
  state_ = State::kIdle;
  const auto scip = command("SCIP2.0", reply_timeout_ms_);
  if (!scip) return tl::unexpected(scip.error());
  id.scip2_native = !(*scip)->legacy_status;

  const auto vv = command("VV", reply_timeout_ms_);
  if (!vv) return tl::unexpected(vv.error());
  if (!(*vv)->ok()) return tl::unexpected(Error::kStatus);
  id.vendor.assign((*vv)->field("VEND"));
  id.product.assign((*vv)->field("PROD"));
  id.firmware.assign((*vv)->field("FIRM"));
  id.protocol.assign((*vv)->field("PROT"));
  id.serial.assign((*vv)->field("SERI"));

  const auto pp = command("PP", reply_timeout_ms_);
  if (!pp) return tl::unexpected(pp.error());
  if (!(*pp)->ok()) return tl::unexpected(Error::kStatus);
  const Reply& p = **pp;
  id.model.assign(p.field("MODL"));
  const bool ok = parse_u32(p.field("DMIN"), id.dmin_mm) && parse_u32(p.field("DMAX"), id.dmax_mm) &&
                  parse_u32(p.field("ARES"), id.ares) && parse_u32(p.field("AMIN"), id.amin) &&
                  parse_u32(p.field("AMAX"), id.amax) && parse_u32(p.field("AFRT"), id.afrt) &&
                  parse_u32(p.field("SCAN"), id.scan_rpm);
  if (!ok || id.ares == 0 || id.scan_rpm == 0 || id.amin > id.amax || id.dmin_mm >= id.dmax_mm ||
      id.amax - id.amin + 1 > static_cast<std::uint32_t>(kMaxSteps)) {
    return tl::unexpected(Error::kMalformed);
  }
  parser_.set_range_limits(id.dmin_mm, id.dmax_mm);

  const auto ii = command("II", reply_timeout_ms_);
  if (ii && (*ii)->ok()) {
    id.laser_state.assign((*ii)->field("LASR"));
    id.sensor_state.assign((*ii)->field("STAT"));
  } else if (!ii && ii.error() == Error::kDisconnected) {
    return tl::unexpected(Error::kDisconnected);
  }
  return {};
}

Result<ClockSample> ScipSession::measure_clock(int samples) noexcept {
  const auto tm0 = command("TM0", reply_timeout_ms_);
  if (!tm0) return tl::unexpected(tm0.error());
  if (!(*tm0)->ok() && !status_is(**tm0, "02")) return tl::unexpected(Error::kUnsupported);
  state_ = State::kTimeAdjust;
  ClockSample best{};
  best.round_trip_ns = -1;
  for (int i = 0; i < samples; ++i) {
    const StampNs t0 = clock_();
    const auto tm1 = command("TM1", reply_timeout_ms_);
    const StampNs t1 = clock_();
    if (!tm1) {
      if (tm1.error() == Error::kDisconnected) return tl::unexpected(tm1.error());
      continue;
    }
    if (!(*tm1)->ok() || !(*tm1)->has_time) continue;
    if (best.round_trip_ns < 0 || t1 - t0 < best.round_trip_ns) {
      best = {(*tm1)->time_ms, t0 + (t1 - t0) / 2, t1 - t0};
    }
  }
  const auto tm2 = command("TM2", reply_timeout_ms_);
  if (!tm2) return tl::unexpected(tm2.error());
  state_ = State::kIdle;
  if (best.round_trip_ns < 0) return tl::unexpected(Error::kTimeout);
  return best;
}

Status ScipSession::start_stream(const StreamConfig& cfg) noexcept {
  if (cfg.start_step < 0 || cfg.end_step < cfg.start_step || cfg.end_step > 9999 || cfg.cluster < 0 ||
      cfg.cluster > 99 || cfg.skip < 0 || cfg.skip > 9) {
    return tl::unexpected(Error::kInvalidArgument);
  }
  const auto bm = command("BM", reply_timeout_ms_);
  if (!bm) return tl::unexpected(bm.error());
  if (!(*bm)->ok() && !status_is(**bm, "02")) return tl::unexpected(Error::kStatus);
  char cmd[24];
  std::snprintf(cmd, sizeof cmd, "%s%04d%04d%02d%01d00", cfg.intensity ? "ME" : "MD", cfg.start_step,
                cfg.end_step, cfg.cluster, cfg.skip);
  stream_cmd_len_ = 13;
  for (std::size_t i = 0; i < stream_cmd_len_; ++i) stream_cmd_[i] = cmd[i];
  const auto md = command(cmd, reply_timeout_ms_);
  if (!md) return tl::unexpected(md.error());
  if (status_is(**md, "10")) return tl::unexpected(Error::kLaserOff);
  if (!(*md)->ok()) return tl::unexpected(Error::kStatus);
  state_ = State::kStreaming;
  return {};
}

Status ScipSession::read_scan(int timeout_ms) noexcept {
  if (state_ != State::kStreaming) return tl::unexpected(Error::kInvalidArgument);
  const StampNs deadline = monotonic_now_ns() + static_cast<StampNs>(timeout_ms) * 1'000'000;
  for (;;) {
    const auto ev = next_event(deadline);
    if (!ev) return tl::unexpected(ev.error());
    const Reply& r = parser_.reply();
    const bool ours = r.echo_len >= stream_cmd_len_ &&
                      r.echo_view().substr(0, stream_cmd_len_) == std::string_view(stream_cmd_.data(), stream_cmd_len_);
    if (*ev == ParseEvent::kScan) {
      if (!ours) {
        ++unexpected_;
        continue;
      }
      frame_host_ns_ = reply_host_ns_;
      return {};
    }
    if (*ev != ParseEvent::kReply) continue;
    if (!ours) {
      ++unexpected_;
      continue;
    }
    last_status_ = r.status;
    if (r.ok()) continue;  // a late 00 ack
    state_ = State::kIdle;
    return tl::unexpected(status_is(r, "10") ? Error::kLaserOff : Error::kStatus);
  }
}

Status ScipSession::stop() noexcept {
  const auto qt = command("QT", reply_timeout_ms_ * kStopDrainFactor);
  state_ = State::kIdle;
  if (!qt) return tl::unexpected(qt.error());
  return {};
}

}  // namespace agriloc::scip
