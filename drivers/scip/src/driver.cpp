#include "agriloc/scip/driver.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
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
  h.connected = transport_ != nullptr;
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
    logf(LogLevel::kDebug, "scip: %s failed: %s", what, to_string(e));
  }
  drop_connection(false);
}

void ScipDriver::drop_connection(bool count_disconnect) noexcept {
  if (count_disconnect) ++health_.disconnects;
  session_.detach();
  if (transport_) transport_->close();
  transport_.reset();
  const int min_ms = static_cast<int>(std::lround(params_.reconnect_min_s * 1000.0));
  const int max_ms = static_cast<int>(std::lround(params_.reconnect_max_s * 1000.0));
  backoff_ms_ = backoff_ms_ == 0 ? min_ms : (backoff_ms_ * 2 > max_ms ? max_ms : backoff_ms_ * 2);
  next_connect_ns_ = monotonic_now_ns() + static_cast<StampNs>(backoff_ms_) * 1'000'000;
}

bool ScipDriver::connect() noexcept {
  auto t = open_transport();
  if (!t) {
    note_failure("open", t.error());
    return false;
  }
  transport_ = std::move(*t);
  session_.attach(transport_.get());
  if (auto h = session_.handshake(identity_); !h) {
    note_failure("handshake", h.error());
    return false;
  }
  if (!params_.serial.empty() && identity_.serial.view() != params_.serial) {
    logf(LogLevel::kError, "scip: %s is sensor %s, not the configured serial %s", transport_->name(),
         identity_.serial.c_str(), params_.serial.c_str());
    note_failure("serial check", Error::kNotFound);
    return false;
  }
  if (stream_.start_step < static_cast<int>(identity_.amin)) stream_.start_step = static_cast<int>(identity_.amin);
  if (stream_.end_step > static_cast<int>(identity_.amax)) stream_.end_step = static_cast<int>(identity_.amax);
  clock_.reset();
  // Without TM: a frame starts to arrive about when its last step is measured.
  clock_.set_default_latency(static_cast<StampNs>((stream_.end_step + 1) * identity_.step_time_s() * 1e9));
  clock_.reset();
  if (params_.tm_samples > 0) {
    const auto c = session_.measure_clock(static_cast<int>(params_.tm_samples));
    if (c) {
      clock_.seed_from_tm(c->sensor_ms, c->host_mid_ns);
    } else if (c.error() == Error::kDisconnected) {
      note_failure("TM", c.error());
      return false;
    }
  }
  auto s = session_.start_stream(stream_);
  if (!s && s.error() == Error::kLaserOff) {
    ++health_.laser_off;
    s = session_.start_stream(stream_);
  }
  if (!s) {
    if (s.error() == Error::kStatus) ++health_.status_errors;
    note_failure("stream start", s.error());
    return false;
  }
  ++health_.connects;
  backoff_ms_ = 0;
  timeouts_in_row_ = 0;
  last_scan_ns_ = monotonic_now_ns();
  logf(LogLevel::kInfo, "scip: connected to %s on %s: serial %s, firmware %s, %s%s", identity_.product.c_str(),
       transport_->name(), identity_.serial.c_str(), identity_.firmware.c_str(),
       stream_.intensity ? "ME" : "MD", clock_.has_tm() ? ", TM clock sync" : ", no TM");
  return true;
}

bool ScipDriver::restart_stream() noexcept {
  ++health_.stream_restarts;
  if (auto q = session_.stop(); !q && q.error() == Error::kDisconnected) {
    drop_connection(true);
    return false;
  }
  auto s = session_.start_stream(stream_);
  if (!s && s.error() == Error::kLaserOff) {
    ++health_.laser_off;
    s = session_.start_stream(stream_);
  }
  if (!s) {
    if (s.error() == Error::kStatus) ++health_.status_errors;
    drop_connection(s.error() == Error::kDisconnected);
    return false;
  }
  last_scan_ns_ = monotonic_now_ns();
  return true;
}

bool ScipDriver::poll(DriverScan& out, int timeout_ms) noexcept {
  const StampNs deadline = monotonic_now_ns() + static_cast<StampNs>(timeout_ms) * 1'000'000;
  const auto no_scan_ns = static_cast<StampNs>(params_.timeout_s * 1e9);
  bool got = false;
  for (;;) {
    StampNs now = monotonic_now_ns();
    if (now >= deadline) break;
    if (!transport_) {
      hotplug_.poll();
      if (hotplug_.take_arrival()) next_connect_ns_ = now;
      if (now < next_connect_ns_) {
        sleep_ns((next_connect_ns_ < deadline ? next_connect_ns_ : deadline) - now);
        continue;
      }
      (void)connect();
      continue;
    }
    const StampNs no_scan_deadline = last_scan_ns_ + no_scan_ns;
    const StampNs wait_until = no_scan_deadline < deadline ? no_scan_deadline : deadline;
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
      last_scan_ns_ = monotonic_now_ns();
      got = true;
      break;
    }
    now = monotonic_now_ns();
    switch (r.error()) {
      case Error::kTimeout:
        if (now < no_scan_deadline) continue;  // only our own deadline passed
        ++health_.timeouts;
        session_.abort_reply();
        if (++timeouts_in_row_ >= kTimeoutsBeforeReconnect) {
          timeouts_in_row_ = 0;
          drop_connection(false);
        } else {
          (void)restart_stream();
        }
        break;
      case Error::kLaserOff:
        ++health_.laser_off;
        (void)restart_stream();
        break;
      case Error::kStatus:
        ++health_.status_errors;
        (void)restart_stream();
        break;
      default:
        drop_connection(true);
        break;
    }
  }
  log_bursts(monotonic_now_ns());
  if (got) out.health = health();
  return got;
}

void ScipDriver::shutdown() noexcept {
  if (transport_) {
    if (session_.state() == ScipSession::State::kStreaming) (void)session_.stop();
    session_.detach();
    transport_->close();
    transport_.reset();
  }
}

}  // namespace agriloc::scip
