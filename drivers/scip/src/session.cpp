#include "agriloc/scip/session.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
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
  cmd_pending_ = false;
  phase_ = Phase::kNone;
  last_rx_mono_ns_ = 0;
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
    last_rx_mono_ns_ = monotonic_now_ns();
    rx_pos_ = 0;
    rx_len_ = *n;
  }
}

void ScipSession::note_status(const Reply& r) noexcept {
  if (r.legacy_status || r.ok() || (r.status[0] == '9' && r.status[1] == '9')) return;
  last_status_ = r.status;
}

Status ScipSession::begin_command(std::string_view cmd, int timeout_ms) noexcept {
  if (cmd.size() >= cmd_.size()) return tl::unexpected(Error::kInvalidArgument);
  for (std::size_t i = 0; i < cmd.size(); ++i) cmd_[i] = cmd[i];
  cmd_len_ = cmd.size();
  cmd_pending_ = false;
  if (auto s = send(cmd); !s) return s;
  cmd_pending_ = true;
  cmd_sent_host_ns_ = clock_();
  cmd_deadline_ns_ = monotonic_now_ns() + static_cast<StampNs>(timeout_ms) * 1'000'000;
  return {};
}

Result<const Reply*> ScipSession::await_reply(StampNs until_ns) noexcept {
  if (!cmd_pending_) return tl::unexpected(Error::kInvalidArgument);
  const std::string_view cmd(cmd_.data(), cmd_len_);
  const StampNs deadline = until_ns < cmd_deadline_ns_ ? until_ns : cmd_deadline_ns_;
  for (;;) {
    const auto ev = next_event(deadline);
    if (!ev) {
      if (ev.error() != Error::kTimeout) {
        cmd_pending_ = false;
        return tl::unexpected(ev.error());
      }
      if (monotonic_now_ns() < cmd_deadline_ns_) return tl::unexpected(Error::kPending);
      cmd_pending_ = false;
      parser_.abort_reply();
      return tl::unexpected(Error::kTimeout);
    }
    if (*ev == ParseEvent::kScan) {
      ++drained_;
      continue;
    }
    if (*ev != ParseEvent::kReply) continue;  // parser errors are counted in its stats
    const Reply& r = parser_.reply();
    if (r.echo_view() == cmd) {
      cmd_pending_ = false;
      return &r;
    }
    ++unexpected_;
  }
}

Result<const Reply*> ScipSession::command(std::string_view cmd, int timeout_ms) noexcept {
  if (auto s = begin_command(cmd, timeout_ms); !s) return tl::unexpected(s.error());
  const auto r = await_reply(std::numeric_limits<StampNs>::max());
  if (r) note_status(**r);
  return r;
}

ScipSession::Phase ScipSession::next_phase(Phase from) const noexcept {
  switch (from) {
    case Phase::kNone:
      if (plan_.stop) return Phase::kStopQt;
      [[fallthrough]];
    case Phase::kStopQt:
      if (plan_.handshake) return Phase::kQt;
      [[fallthrough]];
    case Phase::kQt:
    case Phase::kQtTm2:
    case Phase::kScip2:
    case Phase::kVv:
    case Phase::kPp:
    case Phase::kIi:
      if (plan_.tm_samples > 0) return Phase::kTm0;
      [[fallthrough]];
    case Phase::kTm0:
    case Phase::kTm1:
    case Phase::kTm2:
      if (plan_.stream) return Phase::kBm;
      return Phase::kNone;
    case Phase::kBm:
    case Phase::kMd:
      return Phase::kNone;
  }
  return Phase::kNone;
}

Status ScipSession::enter(Phase p) noexcept {
  phase_ = p;
  const int t = reply_timeout_ms_;
  switch (p) {
    case Phase::kNone: return {};
    case Phase::kStopQt: return begin_command("QT", t * kStopDrainFactor);
    case Phase::kQt: return begin_command("QT", t);
    case Phase::kQtTm2: return begin_command("TM2", t);
    case Phase::kScip2: return begin_command("SCIP2.0", t);
    case Phase::kVv: return begin_command("VV", t);
    case Phase::kPp: return begin_command("PP", t);
    case Phase::kIi: return begin_command("II", t);
    case Phase::kTm0: return begin_command("TM0", t);
    case Phase::kTm1: return begin_command("TM1", t);
    case Phase::kTm2: return begin_command("TM2", t);
    case Phase::kBm: return begin_command("BM", t);
    case Phase::kMd: {
      const StreamConfig& c = plan_.stream_cfg;
      char cmd[24];
      std::snprintf(cmd, sizeof cmd, "%s%04d%04d%02d%01d00", c.intensity ? "ME" : "MD", c.start_step, c.end_step,
                    c.cluster, c.skip);
      stream_cmd_len_ = 13;
      for (std::size_t i = 0; i < stream_cmd_len_; ++i) stream_cmd_[i] = cmd[i];
      return begin_command(cmd, t);
    }
  }
  return {};
}

Status ScipSession::begin(const SessionPlan& plan, SensorIdentity* id) noexcept {
  phase_ = Phase::kNone;
  failed_ = "";
  if (transport_ == nullptr) return tl::unexpected(Error::kDisconnected);
  const StreamConfig& c = plan.stream_cfg;
  if (plan.stream && (c.start_step < 0 || c.end_step < c.start_step || c.end_step > 9999 || c.cluster < 0 ||
                      c.cluster > 99 || c.skip < 0 || c.skip > 9)) {
    return tl::unexpected(Error::kInvalidArgument);
  }
  if (plan.handshake && id == nullptr) return tl::unexpected(Error::kInvalidArgument);
  plan_ = plan;
  id_ = id != nullptr ? id : &scratch_id_;
  qt_attempts_ = 0;
  if (plan.tm_samples > 0) have_tm_ = false;
  tm_left_ = plan.tm_samples;
  const Phase first = next_phase(Phase::kNone);
  if (first == Phase::kQt) {
    transport_->discard_input();
    parser_.reset();
    rx_pos_ = rx_len_ = 0;
  }
  if (auto s = enter(first); !s) {
    failed_ = "write";
    phase_ = Phase::kNone;
    return s;
  }
  return {};
}

Status ScipSession::on_reply(const Reply& r) noexcept {
  SensorIdentity& id = *id_;  // begin() points it at scratch_id_ when the caller gave none
  const bool tm_only = !plan_.stream;
  switch (phase_) {
    case Phase::kNone: return {};
    case Phase::kStopQt:
      state_ = State::kIdle;
      return enter(next_phase(phase_));
    case Phase::kQt:
      ++qt_attempts_;
      if (!r.ok() && qt_attempts_ == 1) return enter(Phase::kQtTm2);  // left in time-adjust mode?
      state_ = State::kIdle;
      return enter(Phase::kScip2);
    case Phase::kQtTm2: return enter(Phase::kQt);
    case Phase::kScip2:
      id.scip2_native = !r.legacy_status;
      return enter(Phase::kVv);
    case Phase::kVv:
      if (!r.ok()) {
        note_status(r);
        return tl::unexpected(Error::kStatus);
      }
      id.vendor.assign(r.field("VEND"));
      id.product.assign(r.field("PROD"));
      id.firmware.assign(r.field("FIRM"));
      id.protocol.assign(r.field("PROT"));
      id.serial.assign(r.field("SERI"));
      return enter(Phase::kPp);
    case Phase::kPp: {
      if (!r.ok()) {
        note_status(r);
        return tl::unexpected(Error::kStatus);
      }
      id.model.assign(r.field("MODL"));
      const bool ok = parse_u32(r.field("DMIN"), id.dmin_mm) && parse_u32(r.field("DMAX"), id.dmax_mm) &&
                      parse_u32(r.field("ARES"), id.ares) && parse_u32(r.field("AMIN"), id.amin) &&
                      parse_u32(r.field("AMAX"), id.amax) && parse_u32(r.field("AFRT"), id.afrt) &&
                      parse_u32(r.field("SCAN"), id.scan_rpm);
      if (!ok || id.ares == 0 || id.scan_rpm == 0 || id.amin > id.amax || id.dmin_mm >= id.dmax_mm ||
          id.amax - id.amin + 1 > static_cast<std::uint32_t>(kMaxSteps)) {
        return tl::unexpected(Error::kMalformed);
      }
      parser_.set_range_limits(id.dmin_mm, id.dmax_mm);
      return enter(Phase::kIi);
    }
    case Phase::kIi:
      if (r.ok()) {
        id.laser_state.assign(r.field("LASR"));
        id.sensor_state.assign(r.field("STAT"));
      }
      return enter(next_phase(phase_));
    case Phase::kTm0:
      if (!r.ok() && !status_is(r, "02")) {
        if (tm_only) return tl::unexpected(Error::kUnsupported);
        return enter(next_phase(Phase::kTm2));
      }
      state_ = State::kTimeAdjust;
      return enter(tm_left_ > 0 ? Phase::kTm1 : Phase::kTm2);
    case Phase::kTm1: {
      const StampNs t1 = clock_();
      const StampNs t0 = cmd_sent_host_ns_;
      if (r.ok() && r.has_time && (!have_tm_ || t1 - t0 < tm_best_.round_trip_ns)) {
        tm_best_ = {r.time_ms, t0 + (t1 - t0) / 2, t1 - t0};
        have_tm_ = true;
      }
      return enter(--tm_left_ > 0 ? Phase::kTm1 : Phase::kTm2);
    }
    case Phase::kTm2:
      state_ = State::kIdle;
      if (tm_only && !have_tm_) return tl::unexpected(Error::kTimeout);
      return enter(next_phase(phase_));
    case Phase::kBm:
      if (!r.ok() && !status_is(r, "02")) {
        note_status(r);
        return tl::unexpected(Error::kStatus);
      }
      return enter(Phase::kMd);
    case Phase::kMd:
      if (!r.ok()) {
        note_status(r);
        return tl::unexpected(status_is(r, "10") ? Error::kLaserOff : Error::kStatus);
      }
      state_ = State::kStreaming;
      return enter(Phase::kNone);
  }
  return {};
}

Status ScipSession::step(StampNs until_ns) noexcept {
  while (phase_ != Phase::kNone) {
    const auto r = await_reply(until_ns);
    Status s{};
    if (r) {
      s = on_reply(**r);
    } else if (r.error() == Error::kPending) {
      return tl::unexpected(Error::kPending);
    } else if (r.error() == Error::kDisconnected) {
      s = tl::unexpected(r.error());
    } else {
      // A reply deadline passed (or another read error): some commands may fail.
      const bool tm_only = !plan_.stream;
      switch (phase_) {
        case Phase::kStopQt:
          state_ = State::kIdle;
          s = (plan_.handshake || plan_.stream) ? enter(next_phase(phase_)) : Status(tl::unexpected(r.error()));
          break;
        case Phase::kQt:
          s = ++qt_attempts_ < kQtAttempts ? enter(Phase::kQt) : Status(tl::unexpected(r.error()));
          break;
        case Phase::kIi: s = enter(next_phase(phase_)); break;
        case Phase::kTm0:
          s = tm_only ? Status(tl::unexpected(r.error())) : enter(next_phase(Phase::kTm2));
          break;
        case Phase::kTm1: s = enter(--tm_left_ > 0 ? Phase::kTm1 : Phase::kTm2); break;
        case Phase::kTm2:
          state_ = State::kIdle;
          s = tm_only ? Status(tl::unexpected(r.error())) : enter(next_phase(phase_));
          break;
        default: s = tl::unexpected(r.error()); break;
      }
    }
    if (!s) {
      static constexpr const char* kNames[] = {"",   "QT",  "QT",  "TM2", "SCIP2.0", "VV", "PP",
                                               "II", "TM0", "TM1", "TM2", "BM",      "MD"};
      failed_ = kNames[static_cast<std::size_t>(phase_)];
      phase_ = Phase::kNone;
      return s;
    }
  }
  return {};
}

Status ScipSession::run_to_end() noexcept { return step(std::numeric_limits<StampNs>::max()); }

Status ScipSession::handshake(SensorIdentity& id) noexcept {
  SessionPlan p;
  p.handshake = true;
  if (auto s = begin(p, &id); !s) return s;
  return run_to_end();
}

Result<ClockSample> ScipSession::measure_clock(int samples) noexcept {
  SessionPlan p;
  p.tm_samples = samples < 1 ? 1 : samples;
  if (auto s = begin(p, nullptr); !s) return tl::unexpected(s.error());
  if (auto s = run_to_end(); !s) return tl::unexpected(s.error());
  if (!have_tm_) return tl::unexpected(Error::kTimeout);
  return tm_best_;
}

Status ScipSession::start_stream(const StreamConfig& cfg) noexcept {
  SessionPlan p;
  p.stream = true;
  p.stream_cfg = cfg;
  if (auto s = begin(p, nullptr); !s) return s;
  return run_to_end();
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
    if (r.ok()) continue;  // a late 00 ack
    note_status(r);
    state_ = State::kIdle;
    return tl::unexpected(status_is(r, "10") ? Error::kLaserOff : Error::kStatus);
  }
}

Status ScipSession::stop() noexcept {
  SessionPlan p;
  p.stop = true;
  if (auto s = begin(p, nullptr); !s) return s;
  const auto s = run_to_end();
  state_ = State::kIdle;
  return s;
}

}  // namespace agriloc::scip
