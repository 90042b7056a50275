#include "agriloc/scip/driver.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <algorithm>
#include <ctime>
#include <limits>
#include <stdexcept>
#include <string>

namespace agriloc::scip {

namespace {

constexpr int kTimeoutsBeforeReconnect = 2;

void sleep_ns(StampNs ns) noexcept {
  if (ns <= 0) return;
  timespec ts{static_cast<time_t>(ns / kNsPerSecond), static_cast<long>(ns % kNsPerSecond)};
  while (::nanosleep(&ts, &ts) != 0) {
  }
}

}  // namespace

void to_laser_scan(const ScipScan& in, const SensorIdentity& id, StampNs step0_host_ns, LaserScan& out) noexcept {
  const double inc = id.angle_increment_rad();
  const double c = in.cluster == 0 ? 1.0 : static_cast<double>(in.cluster);
  const double step_time = id.step_time_s();
  out.stamp_ns = step0_host_ns + static_cast<StampNs>(std::llround(in.start_step * step_time * 1e9));
  // A cluster reports the minimum of its steps: its beam sits at the cluster centre.
  out.angle_min_rad = id.step_angle_rad(static_cast<double>(in.start_step) + (c - 1.0) / 2.0);
  out.angle_increment_rad = c * inc;
  out.time_increment_s = c * step_time;
  out.scan_time_s = id.scan_period_s() * (1.0 + in.skip);
  out.range_min_m = id.dmin_mm * 1e-3;
  out.range_max_m = id.dmax_mm * 1e-3;
  out.count = in.count;
  out.has_intensities = in.has_intensity;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < in.count; ++i) {
    switch (in.codes[i]) {
      case StepCode::kValid: out.ranges_m[i] = static_cast<float>(in.range_mm[i]) * 1e-3f; break;
      case StepCode::kTooNear:
      case StepCode::kBelowMin: out.ranges_m[i] = -kInf; break;
      default: out.ranges_m[i] = kInf; break;  // no return (codes 1, 3, 4, 5, > DMAX)
    }
    out.intensities[i] = in.has_intensity ? static_cast<float>(in.intensity[i]) : 0.0f;
  }
}

ScipDriver::ScipDriver(const ScipParams& params, LogSink* sink, DriverOptions options)
    : params_(params),
      opt_(std::move(options)),
      sink_(sink),
      scan_(std::make_unique<ScipScan>()),
      session_(*scan_, opt_.clock) {
  assert_params(params_, "scip");  // validated by the configuration loader
  stream_.start_step = static_cast<int>(params_.start_step);
  stream_.end_step = static_cast<int>(params_.end_step);
  stream_.cluster = static_cast<int>(params_.cluster);
  stream_.skip = static_cast<int>(params_.skip);
  stream_.intensity = params_.intensity;
  session_.set_reply_timeout_ms(static_cast<int>(std::lround(params_.timeout_s * 1000.0)));
  if (params_.transport == TransportKind::kUsb) {
    if (auto s = hotplug_.start(); !s) logf(LogLevel::kInfo, "scip: USB hotplug unavailable (%s)", to_string(s.error()));
  }
}

ScipDriver::~ScipDriver() { shutdown(); }

void ScipDriver::logf(LogLevel level, const char* fmt, ...) noexcept {
  if (sink_ == nullptr) return;
  char msg[256];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  sink_->log(level, msg);
}

ScipHealth ScipDriver::health() const noexcept {
  ScipHealth h = health_;
  const ParserStats& p = session_.parser_stats();
  h.checksum_errors = p.checksum_errors;
  h.garbage_lines = p.garbage_lines;
  h.overlong_lines = p.overlong_lines;
  h.truncated = p.truncated;
  h.malformed = p.malformed;
  h.drained_frames = session_.drained_frames();
  h.unexpected_replies = session_.unexpected_replies();
  h.clock_warps = clock_.warps();
  h.clock_wraps = clock_.wraps();
  h.clock_drift_ppm = clock_.drift_ppm();
  h.clock_latency_ns = clock_.latency_ns();
  h.connected = link_ != Link::kDown && link_ != Link::kOpening;
  h.silent = silent_;
  h.streaming = session_.state() == ScipSession::State::kStreaming;
  h.last_status = session_.last_status();
  return h;
}

void ScipDriver::log_bursts(StampNs now) noexcept {
  const ScipHealth h = health();
  const struct {
    const char* name;
    std::uint64_t value;
  } counters[] = {{"timeouts", h.timeouts},
                  {"checksum errors", h.checksum_errors},
                  {"garbage lines", h.garbage_lines},
                  {"overlong lines", h.overlong_lines},
                  {"truncated replies", h.truncated},
                  {"malformed replies", h.malformed},
                  {"error statuses", h.status_errors},
                  {"laser off (status 10)", h.laser_off},
                  {"disconnects", h.disconnects},
                  {"connect failures", h.connect_failures},
                  {"port busy", h.port_busy},
                  {"clock warps", h.clock_warps}};
  static_assert(std::size(counters) == std::tuple_size_v<decltype(bursts_)>);
  for (std::size_t i = 0; i < std::size(counters); ++i) {
    Burst& b = bursts_[i];
    const std::uint64_t v = counters[i].value;
    if (v > b.seen) {
      if (!b.active) {
        b.active = true;
        b.at_start = b.seen;
        logf(LogLevel::kWarning, "scip %s: %s (total %llu, last status %.2s)", name_of(params_.transport).data(),
             counters[i].name, static_cast<unsigned long long>(v), h.last_status.data());
      }
      b.seen = v;
      b.last_ns = now;
    } else if (b.active && now - b.last_ns > opt_.burst_quiet_ns) {
      b.active = false;
      logf(LogLevel::kInfo, "scip: %s burst over: %llu in the burst (total %llu)", counters[i].name,
           static_cast<unsigned long long>(v - b.at_start), static_cast<unsigned long long>(v));
    }
  }
}

Result<std::unique_ptr<Transport>> ScipDriver::open_transport() noexcept {
  if (params_.transport == TransportKind::kTcp) return open_tcp(params_.host, static_cast<int>(params_.port));
  const bool by_serial = !params_.serial.empty();
  if (params_.transport == TransportKind::kTty && !by_serial) return open_tty(params_.device);
  // Probe candidates with VV until the serial matches.
  Error last = Error::kNotFound;
  auto probe = [&](Result<std::unique_ptr<Transport>> t) -> std::unique_ptr<Transport> {
    if (!t) {
      if (last == Error::kNotFound) last = t.error();
      return nullptr;
    }
    if (!by_serial) return std::move(*t);
    session_.attach(t->get());
    SensorIdentity id{};
    const bool match = session_.handshake(id) && id.serial.view() == params_.serial;
    session_.detach();
    return match ? std::move(*t) : nullptr;
  };
  if (params_.transport == TransportKind::kTty) {
    for (const auto& path : list_tty_candidates(opt_.tty_dir, opt_.tty_prefix)) {
      if (auto t = probe(open_tty(path))) return t;
    }
  } else {
    const int n = count_usb_sensors();
    for (int i = 0; i < n; ++i) {
      if (auto t = probe(open_usb(i))) return t;
    }
  }
  return tl::unexpected(last == Error::kBusy ? Error::kBusy : Error::kNotFound);
}

void ScipDriver::note_failure(const char* what, Error e) noexcept {
  if (e == Error::kBusy) {
    ++health_.port_busy;
  } else {
    ++health_.connect_failures;
  }
  if (health_.connect_failures + health_.port_busy <= 1 || backoff_ms_ >= static_cast<int>(params_.reconnect_max_s * 1000.0)) {
    const auto st = session_.last_status();
    logf(LogLevel::kDebug, "scip: %s failed: %s (last error status %.2s)", what, to_string(e), st.data());
  }
  drop_connection(false);
}

void ScipDriver::drop_connection(bool count_disconnect) noexcept {
  if (count_disconnect) ++health_.disconnects;
  session_.detach();
  if (transport_) transport_->close();
  transport_.reset();
  link_ = Link::kDown;
  const int min_ms = static_cast<int>(std::lround(params_.reconnect_min_s * 1000.0));
  const int max_ms = static_cast<int>(std::lround(params_.reconnect_max_s * 1000.0));
  backoff_ms_ = backoff_ms_ == 0 ? min_ms : (backoff_ms_ * 2 > max_ms ? max_ms : backoff_ms_ * 2);
  health_.backoff_ms = backoff_ms_;
  next_connect_ns_ = monotonic_now_ns() + static_cast<StampNs>(backoff_ms_) * 1'000'000;
}

Status ScipDriver::start_plan(bool stop, bool handshake, int tm_samples, bool stream) noexcept {
  SessionPlan p;
  p.stop = stop;
  p.handshake = handshake;
  p.tm_samples = tm_samples;
  p.stream = stream;
  p.stream_cfg = stream_;
  return session_.begin(p, &identity_);
}

void ScipDriver::on_handshake_done() noexcept {
  if (!params_.serial.empty() && identity_.serial.view() != params_.serial) {
    logf(LogLevel::kError, "scip: %s is sensor %s, not the configured serial %s", transport_->name(),
         identity_.serial.c_str(), params_.serial.c_str());
    note_failure("serial check", Error::kNotFound);
    return;
  }
  if (stream_.start_step < static_cast<int>(identity_.amin)) stream_.start_step = static_cast<int>(identity_.amin);
  if (stream_.end_step > static_cast<int>(identity_.amax)) stream_.end_step = static_cast<int>(identity_.amax);
  clock_.reset();
  // Without TM: a frame starts to arrive about when its last step is measured.
  clock_.set_default_latency(static_cast<StampNs>((stream_.end_step + 1) * identity_.step_time_s() * 1e9));
  clock_.reset();
  laser_off_retried_ = false;
  if (auto s = start_plan(false, false, static_cast<int>(params_.tm_samples), true); !s) {
    note_failure("stream start", s.error());
    return;
  }
  link_ = Link::kStarting;
}

void ScipDriver::on_started(StampNs now) noexcept {
  if (const ClockSample* c = session_.clock_sample(); c != nullptr && params_.tm_samples > 0) {
    clock_.seed_from_tm(c->sensor_ms, c->host_mid_ns);
  }
  ++health_.connects;
  backoff_ms_ = 0;
  timeouts_in_row_ = 0;
  last_scan_ns_ = now;
  link_ = Link::kStreaming;
  logf(LogLevel::kInfo, "scip: connected to %s on %s: serial %s, firmware %s, %s%s", identity_.product.c_str(),
       transport_->name(), identity_.serial.c_str(), identity_.firmware.c_str(),
       stream_.intensity ? "ME" : "MD", clock_.has_tm() ? ", TM clock sync" : ", no TM");
}

void ScipDriver::schedule_restart(const char* why, StampNs now) noexcept {
  ++errors_in_row_;
  const int min_ms = static_cast<int>(std::lround(params_.reconnect_min_s * 1000.0));
  const int max_ms = static_cast<int>(std::lround(params_.reconnect_max_s * 1000.0));
  if (errors_in_row_ <= 1) {
    restart_backoff_ms_ = 0;  // one fault: restart at once
  } else {
    restart_backoff_ms_ = restart_backoff_ms_ == 0 ? min_ms : std::min(restart_backoff_ms_ * 2, max_ms);
    const auto st = session_.last_status();
    logf(LogLevel::kWarning, "scip %s: %s, %d in a row without a good scan (last error status %.2s): next stream restart in %.2f s",
         name_of(params_.transport).data(), why, errors_in_row_, st.data(), restart_backoff_ms_ * 1e-3);
  }
  health_.backoff_ms = restart_backoff_ms_;
  restart_due_ns_ = now + static_cast<StampNs>(restart_backoff_ms_) * 1'000'000;
  link_ = Link::kWaitRestart;
}

void ScipDriver::step_link(StampNs now, StampNs until) noexcept {
  switch (link_) {
    case Link::kDown: {
      hotplug_.poll();
      if (hotplug_.take_arrival()) next_connect_ns_ = now;
      if (now < next_connect_ns_) {
        sleep_ns((next_connect_ns_ < until ? next_connect_ns_ : until) - now);
        return;
      }
      auto t = open_transport();
      if (!t) {
        note_failure("open", t.error());
        return;
      }
      transport_ = std::move(*t);
      session_.attach(transport_.get());
      link_ = Link::kOpening;
      connect_deadline_ns_ = now + static_cast<StampNs>(kConnectTimeoutMs) * 1'000'000;
      return;
    }
    case Link::kOpening: {
      const StampNs wait_until = connect_deadline_ns_ < until ? connect_deadline_ns_ : until;
      const auto c = transport_->finish_connect(static_cast<int>((wait_until - now + 999'999) / 1'000'000));
      if (!c) {
        if (c.error() == Error::kTimeout && monotonic_now_ns() < connect_deadline_ns_) return;
        note_failure("connect", c.error());
        return;
      }
      if (auto s = start_plan(false, true, 0, false); !s) {
        note_failure("handshake", s.error());
        return;
      }
      link_ = Link::kHandshake;
      return;
    }
    case Link::kHandshake:
    case Link::kStarting:
    case Link::kRestarting: {
      const auto s = session_.step(until);
      now = monotonic_now_ns();
      if (!s) {
        const Error e = s.error();
        if (e == Error::kPending) return;
        if (e == Error::kLaserOff) ++health_.laser_off;
        if (e == Error::kStatus) ++health_.status_errors;
        if (e == Error::kLaserOff && link_ != Link::kHandshake && !laser_off_retried_) {
          laser_off_retried_ = true;  // BM turns the laser on: one more try
          if (auto b = start_plan(false, false, 0, true); b) return;
        }
        if (link_ == Link::kRestarting) {
          drop_connection(e == Error::kDisconnected);
          return;
        }
        char what[32];
        std::snprintf(what, sizeof what, "%s %s", link_ == Link::kHandshake ? "handshake" : "stream start",
                      session_.failed_command());
        note_failure(what, e);
        return;
      }
      if (link_ == Link::kHandshake) {
        on_handshake_done();
      } else if (link_ == Link::kStarting) {
        on_started(now);
      } else {
        link_ = Link::kStreaming;
        last_scan_ns_ = now;
      }
      return;
    }
    case Link::kWaitRestart: {
      if (now < restart_due_ns_) {
        sleep_ns((restart_due_ns_ < until ? restart_due_ns_ : until) - now);
        return;
      }
      ++health_.stream_restarts;
      laser_off_retried_ = false;
      if (heard_ns_ < now) heard_ns_ = now;  // the wait was ours, not the sensor's silence
      if (auto s = start_plan(true, false, 0, true); !s) {
        drop_connection(s.error() == Error::kDisconnected);
        return;
      }
      link_ = Link::kRestarting;
      return;
    }
    case Link::kStreaming: return;
  }
}

bool ScipDriver::read_stream(DriverScan& out, StampNs now, StampNs until) noexcept {
  const auto no_scan_ns = static_cast<StampNs>(params_.timeout_s * 1e9);
  const StampNs no_scan_deadline = last_scan_ns_ + no_scan_ns;
  const StampNs wait_until = no_scan_deadline < until ? no_scan_deadline : until;
  const int wait_ms = static_cast<int>((wait_until - now + 999'999) / 1'000'000);
  const auto r = session_.read_scan(wait_ms < 1 ? 1 : wait_ms);
  if (r) {
    const ScipScan& s = *scan_;
    const StampNs rx = session_.last_frame_host_ns();
    const StampNs step0 = clock_.update(s.timestamp_ms, rx);
    to_laser_scan(s, identity_, step0, out.scan);
    out.scan.sequence = sequence_++;
    for (std::size_t i = 0; i < s.count; ++i) out.codes[i] = s.codes[i];
    out.sensor_time_ms = s.timestamp_ms;
    out.sensor_time_unwrapped_ms = clock_.unwrapped_ms();
    out.receive_ns = rx;
    ++health_.scans;
    timeouts_in_row_ = 0;
    errors_in_row_ = 0;
    restart_backoff_ms_ = 0;
    health_.backoff_ms = 0;
    last_scan_ns_ = monotonic_now_ns();
    return true;
  }
  now = monotonic_now_ns();
  switch (r.error()) {
    case Error::kTimeout:
      if (now < no_scan_deadline) return false;  // only the caller's slice ended
      ++health_.timeouts;
      session_.abort_reply();
      if (++timeouts_in_row_ >= kTimeoutsBeforeReconnect) {
        timeouts_in_row_ = 0;
        drop_connection(false);
      } else {
        schedule_restart("no scan within timeout_s", now);
      }
      break;
    case Error::kLaserOff:
      ++health_.laser_off;
      schedule_restart("laser off (status 10)", now);
      break;
    case Error::kStatus:
      ++health_.status_errors;
      schedule_restart("error status on the stream", now);
      break;
    default:
      drop_connection(true);
      break;
  }
  return false;
}

const char* ScipDriver::link_name() const noexcept {
  switch (link_) {
    case Link::kDown: return "down";
    case Link::kOpening: return "TCP connect";
    case Link::kHandshake: return "handshake";
    case Link::kStarting: return "stream start";
    case Link::kStreaming: return "stream";
    case Link::kWaitRestart: return "restart wait";
    case Link::kRestarting: return "stream restart";
  }
  return "?";
}

StampNs ScipDriver::check_silence(StampNs now) noexcept {
  // Silence is measured from the last byte heard from the sensor (across
  // reconnects: a sensor that fails every handshake is still silent), or from
  // the first attempt / the end of a deliberate restart wait.
  const StampNs rx = session_.last_rx_mono_ns();
  if (rx > heard_ns_) heard_ns_ = rx;
  if (heard_ns_ == 0) heard_ns_ = now;
  if (silent_ && heard_ns_ > silent_mark_ns_) {
    silent_ = false;
    logf(LogLevel::kInfo, "scip %s: sensor answering again after %.2f s of silence", name_of(params_.transport).data(),
         static_cast<double>(heard_ns_ - silent_since_ns_) * 1e-9);
  }
  const bool waiting = link_ != Link::kDown && link_ != Link::kWaitRestart;
  if (!waiting || silent_) return std::numeric_limits<StampNs>::max();
  if (now - heard_ns_ < kSilenceReportNs) return heard_ns_ + kSilenceReportNs;
  silent_ = true;
  silent_since_ns_ = heard_ns_;
  silent_mark_ns_ = now;
  ++health_.silences;
  const auto st = session_.last_status();
  const bool has_status = !(st[0] == '0' && st[1] == '0');
  logf(LogLevel::kWarning, "scip %s: sensor silent for %.2f s during %s (%s)%s%.2s", name_of(params_.transport).data(),
       static_cast<double>(now - heard_ns_) * 1e-9, link_name(), transport_ != nullptr ? transport_->name() : "-",
       has_status ? ", last error status " : "", has_status ? st.data() : "");
  return std::numeric_limits<StampNs>::max();
}

bool ScipDriver::poll(DriverScan& out, int timeout_ms) noexcept {
  const StampNs deadline = monotonic_now_ns() + static_cast<StampNs>(timeout_ms) * 1'000'000;
  bool got = false;
  for (;;) {
    const StampNs now = monotonic_now_ns();
    const StampNs silence_due = check_silence(now);
    if (now >= deadline) break;
    const StampNs until = silence_due < deadline ? silence_due : deadline;
    if (link_ == Link::kStreaming) {
      if (read_stream(out, now, until)) {
        got = true;
        break;
      }
      continue;
    }
    step_link(now, until);
  }
  health_.silent = silent_;
  log_bursts(monotonic_now_ns());
  if (got) out.health = health();
  return got;
}

void ScipDriver::shutdown() noexcept {
  if (transport_) {
    if (session_.state() == ScipSession::State::kStreaming || link_ == Link::kRestarting) {
      if (start_plan(true, false, 0, false)) (void)session_.step(monotonic_now_ns() + kShutdownBudgetNs);
    }
    session_.detach();
    transport_->close();
    transport_.reset();
  }
  link_ = Link::kDown;
}

}  // namespace agriloc::scip
