#include "agriloc/scip/fake.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "agriloc/scip/encoder.hpp"
#include "agriloc/scip/encoding.hpp"

namespace agriloc::scip {

namespace {

constexpr int kAres = 1440;
constexpr int kAmin = 0;
constexpr int kAmax = 1080;
constexpr StampNs kScanPeriodNs = 25'000'000;  // 2400 rpm
constexpr StampNs kRebootWindowNs = 1'000'000'000;
constexpr std::size_t kMaxFrameBytes = 8192;  // a full ME frame is ~6.7 kB

int digits(std::string_view s) noexcept {
  int v = 0;
  if (s.empty()) return -1;
  for (const char c : s) {
    if (c < '0' || c > '9') return -1;
    v = v * 10 + (c - '0');
  }
  return v;
}

bool valid_string_char(char c) noexcept {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == ' ' ||
         c == '.' || c == '_' || c == '+' || c == '@';
}

}  // namespace

// ---------------------------------------------------------------------------
// Scan providers and fault specs

std::uint32_t SyntheticScans::range_at(std::uint64_t k, int step) noexcept {
  if (step % 50 == 7) return 1;   // no object
  if (step % 173 == 3) return 2;  // too near
  const double a = 0.01 * step + 0.05 * static_cast<double>(k % 10000);
  return static_cast<std::uint32_t>(3000.0 + 1500.0 * std::sin(a) + static_cast<double>(step % 13) * 10.0);
}

std::uint32_t SyntheticScans::intensity_at(std::uint64_t k, int step) noexcept {
  return static_cast<std::uint32_t>(1000 + (step * 7 + static_cast<int>(k % 100)) % 3000);
}

bool SyntheticScans::next(FakeScan& out) noexcept {
  if (limit_ != 0 && k_ >= limit_) return false;
  for (int i = 0; i < kMaxSteps; ++i) {
    out.range_mm[static_cast<std::size_t>(i)] = range_at(k_, i);
    out.intensity[static_cast<std::size_t>(i)] = intensity_at(k_, i);
  }
  out.tag = static_cast<std::int64_t>(k_);
  ++k_;
  return true;
}

void laser_scan_to_fake(const LaserScan& in, FakeScan& out) noexcept {
  constexpr double kStepRad = 2.0 * 3.14159265358979323846 / kAres;
  const double inc = in.angle_increment_rad;
  for (int s = 0; s < kMaxSteps; ++s) {
    const auto si = static_cast<std::size_t>(s);
    out.range_mm[si] = 1;
    out.intensity[si] = 0;
    if (in.count <= 0 || !(std::fabs(inc) > 0.0)) continue;
    const double a = (s - 540) * kStepRad;
    const double jf = std::round((a - in.angle_min_rad) / inc);
    if (jf < 0.0 || jf >= in.count) continue;
    const auto j = static_cast<std::size_t>(jf);
    if (std::fabs(a - in.angle(static_cast<int>(j))) > std::fabs(inc) * 0.5 + 1e-9) continue;
    const float r = in.ranges_m[j];
    std::uint32_t v = 1;
    if (std::isnan(r)) {
      v = 3;
    } else if (std::isinf(r)) {
      v = r < 0 ? 2 : 1;
    } else if (r < 0.023f) {
      v = 2;
    } else if (r <= 60.0f) {
      v = static_cast<std::uint32_t>(std::lround(static_cast<double>(r) * 1000.0));
    }
    out.range_mm[si] = v;
    if (in.has_intensities && in.intensities[j] > 0.0f) {
      const double x = std::round(static_cast<double>(in.intensities[j]));
      out.intensity[si] = x > 262143.0 ? 262143u : static_cast<std::uint32_t>(x);
    }
  }
}

bool parse_fault_spec(std::string_view spec, FakeFaults& out, std::string& error) {
  struct Key {
    const char* name;
    int FakeFaults::*field;
  };
  static constexpr Key kKeys[] = {
      {"checksum", &FakeFaults::checksum_every},   {"garbage", &FakeFaults::garbage_every},
      {"truncate", &FakeFaults::truncate_every},   {"overlong", &FakeFaults::overlong_every},
      {"stall", &FakeFaults::stall_every},         {"stall_ms", &FakeFaults::stall_ms},
      {"disconnect", &FakeFaults::disconnect_every}, {"status", &FakeFaults::status_every},
      {"laser_off", &FakeFaults::laser_off_every}, {"bm_fail", &FakeFaults::bm_fail_count},
      {"burst", &FakeFaults::burst},
  };
  while (!spec.empty()) {
    const std::size_t comma = spec.find(',');
    const std::string_view item = spec.substr(0, comma);
    spec = comma == std::string_view::npos ? std::string_view{} : spec.substr(comma + 1);
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    const std::string_view key = item.substr(0, eq);
    const Key* k = nullptr;
    for (const auto& c : kKeys) {
      if (key == c.name) k = &c;
    }
    if (k == nullptr) {
      error = "--faults: unknown fault '" + std::string(key) +
              "' (allowed: checksum garbage truncate overlong stall stall_ms disconnect status laser_off bm_fail burst)";
      return false;
    }
    int v = -1;
    const std::string_view num = eq == std::string_view::npos ? std::string_view{} : item.substr(eq + 1);
    const auto r = std::from_chars(num.data(), num.data() + num.size(), v);
    if (num.empty() || r.ec != std::errc() || r.ptr != num.data() + num.size() || v < 0 || v > 1000000) {
      error = "--faults: '" + std::string(item) + "' needs a whole number 0..1000000 (e.g. " + k->name + "=10)";
      return false;
    }
    out.*(k->field) = v;
  }
  return true;
}

// ---------------------------------------------------------------------------
// FakeHokuyo

FakeHokuyo::FakeHokuyo(FakeConfig cfg, ScanProvider& provider, StampNs now_ns) noexcept
    : cfg_(std::move(cfg)),
      provider_(&provider),
      clock_base_ns_(now_ns),
      clock_base_ms_(cfg_.clock_start_ms),
      bm_failures_left_(cfg_.faults.bm_fail_count) {
  if (!(cfg_.speed > 0.0)) cfg_.speed = 1.0;
}

std::uint32_t FakeHokuyo::sensor_ms(StampNs now_ns) const noexcept {
  const double elapsed_ms = static_cast<double>(now_ns - clock_base_ns_) * 1e-6 * (1.0 + cfg_.clock_drift_ppm * 1e-6);
  const auto t = static_cast<std::uint64_t>(clock_base_ms_) + static_cast<std::uint64_t>(std::floor(elapsed_ms));
  return static_cast<std::uint32_t>(t & 0xFFFFFFu);
}

bool FakeHokuyo::reserve(std::size_t n) noexcept { return out_len_ + n <= out_.size(); }

void FakeHokuyo::raw(std::string_view s) noexcept {
  if (!reserve(s.size())) return;
  std::memcpy(out_.data() + out_len_, s.data(), s.size());
  out_len_ += s.size();
}

void FakeHokuyo::consume_output(std::size_t n) noexcept {
  if (n >= out_len_) {
    out_len_ = 0;
    return;
  }
  std::memmove(out_.data(), out_.data() + n, out_len_ - n);
  out_len_ -= n;
}

void FakeHokuyo::on_session_start() noexcept {
  ++stats_.sessions;
  in_len_ = 0;
  in_overflow_ = false;
  last_cr_ = false;
}

void FakeHokuyo::on_session_end() noexcept {
  streaming_ = false;
  out_len_ = 0;
  in_len_ = 0;
}

bool FakeHokuyo::take_disconnect_request() noexcept {
  const bool r = disconnect_request_;
  disconnect_request_ = false;
  return r;
}

void FakeHokuyo::on_input(const std::uint8_t* data, std::size_t size, StampNs now_ns) noexcept {
  const bool strip_cr = cfg_.mode != FakeMode::kUrgSim;
  for (std::size_t i = 0; i < size; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\n' && last_cr_) {  // the LF of a CRLF
      last_cr_ = false;
      continue;
    }
    last_cr_ = false;
    if (c == '\n' || (c == '\r' && strip_cr)) {
      last_cr_ = c == '\r';
      if (in_len_ != 0 || in_overflow_) handle({in_.data(), in_len_}, now_ns);
      in_len_ = 0;
      in_overflow_ = false;
      continue;
    }
    if (in_len_ < in_.size()) {
      in_[in_len_++] = c;
    } else {
      in_overflow_ = true;
    }
  }
}

void FakeHokuyo::reply_status(std::string_view echo, std::string_view code) noexcept {
  if (!reserve(echo.size() + 8)) return;
  std::array<char, 128> buf{};
  ReplyWriter w(buf);
  w.line(echo);
  w.status(code);
  w.line("");
  raw(w.view());
  if (code != "00" && code != "99") ++stats_.bad_commands;
}

void FakeHokuyo::handle(std::string_view line, StampNs now_ns) noexcept {
  ++stats_.commands;
  const std::string_view echo = line;
  if (in_overflow_) {
    reply_status(echo.substr(0, 64), "0D");
    return;
  }
  // Split "params;string".
  std::string_view params = line;
  std::string_view str;
  const std::size_t semi = line.find(';');
  if (semi != std::string_view::npos) {
    params = line.substr(0, semi);
    str = line.substr(semi + 1);
  }
  if (line.size() < 2) {
    reply_status(echo, "0C");
    return;
  }
  if (str.size() > 16) {
    reply_status(echo, "0G");
    return;
  }
  for (const char c : str) {
    if (!valid_string_char(c)) {
      reply_status(echo, "0H");
      return;
    }
  }
  const std::string_view cmd = params.substr(0, 2);
  const bool sim = cfg_.mode == FakeMode::kUrgSim;
  if (params == "SCIP2.0") {
    reply_status(echo, "0E");  // already SCIP 2.0
    return;
  }
  struct Spec {
    const char* name;
    std::size_t fixed;
  };
  static constexpr Spec kSpecs[] = {{"VV", 2},  {"PP", 2},  {"II", 2},  {"BM", 2},  {"QT", 2},  {"RS", 2},
                                    {"RT", 2},  {"RB", 2},  {"TM", 3},  {"SS", 8},  {"HS", 3},  {"CR", 4},
                                    {"GD", 12}, {"GS", 12}, {"GE", 12}, {"MD", 15}, {"MS", 15}, {"ME", 15}};
  const Spec* spec = nullptr;
  for (const auto& s : kSpecs) {
    if (cmd == s.name) spec = &s;
  }
  const bool unsupported = spec == nullptr || (sim && (cmd[0] == 'G' || cmd == "TM"));
  if (unsupported) {
    reply_status(echo, "0E");
    return;
  }
  if (params.size() < spec->fixed) {
    reply_status(echo, "0C");
    return;
  }
  if (params.size() > spec->fixed) {
    reply_status(echo, "0D");
    return;
  }
  if (time_adjust_ && cmd != "TM") {
    reply_status(echo, "0E");  // urg_c: QT -> 0E means "in time-adjust mode"
    return;
  }
  std::array<char, 1024> buf{};
  ReplyWriter w(buf);
  const bool semi_sum = cfg_.info_sum_with_semicolon;
  if (cmd == "VV") {
    w.line(echo);
    w.status("00");
    w.info("VEND", "Hokuyo Automatic Co.,Ltd.", semi_sum);
    w.info("PROD", "SOKUIKI Sensor TOP-URG UTM-30LX", semi_sum);
    w.info("FIRM", cfg_.firmware, semi_sum);
    w.info("PROT", "SCIP 2.0", semi_sum);
    w.info("SERI", cfg_.serial, semi_sum);
    w.line("");
    raw(w.view());
  } else if (cmd == "PP") {
    w.line(echo);
    w.status("00");
    w.info("MODL", cfg_.model, semi_sum);
    w.info("DMIN", "23", semi_sum);
    w.info("DMAX", "60000", semi_sum);
    w.info("ARES", "1440", semi_sum);
    w.info("AMIN", "0", semi_sum);
    w.info("AMAX", "1080", semi_sum);
    w.info("AFRT", "540", semi_sum);
    w.info("SCAN", "2400", semi_sum);
    w.line("");
    raw(w.view());
  } else if (cmd == "II") {
    char t[8];
    std::snprintf(t, sizeof t, "%06X", static_cast<unsigned>(sensor_ms(now_ns)));
    w.line(echo);
    w.status("00");
    w.info("MODL", cfg_.model, semi_sum);
    w.info("LASR", laser_on_ ? "ON" : "OFF", semi_sum);
    w.info("SCSP", "2400", semi_sum);
    w.info("MESM", streaming_ ? "004 Multi_scan" : "000 Idle", semi_sum);
    w.info("SBPS", cfg_.ethernet ? "Ethernet 100 [Mbps]" : "USB Full Speed", semi_sum);
    w.info("TIME", t, semi_sum);
    w.info("STAT", "Stable 000 no error.", semi_sum);
    w.line("");
    raw(w.view());
  } else if (cmd == "BM") {
    if (laser_on_) {
      reply_status(echo, "02");
    } else if (bm_failures_left_ > 0) {
      --bm_failures_left_;
      ++stats_.faults_injected;
      reply_status(echo, "01");
    } else {
      laser_on_ = true;
      reply_status(echo, "00");
    }
  } else if (cmd == "QT") {
    streaming_ = false;
    laser_on_ = false;
    reply_status(echo, "00");
  } else if (cmd == "RS" || cmd == "RT") {
    streaming_ = false;
    laser_on_ = false;
    high_sensitivity_ = false;
    clock_base_ns_ = now_ns;
    clock_base_ms_ = 0;
    reply_status(echo, "00");
  } else if (cmd == "RB") {
    if (rb_first_ns_ >= 0 && now_ns - rb_first_ns_ <= kRebootWindowNs) {
      reply_status(echo, "00");
      streaming_ = false;
      laser_on_ = false;
      clock_base_ns_ = now_ns;
      clock_base_ms_ = 0;
      rb_first_ns_ = -1;
    } else {
      rb_first_ns_ = now_ns;
      reply_status(echo, "01");
    }
  } else if (cmd == "TM") {
    const char c = params[2];
    if (c == '0') {
      if (time_adjust_) {
        reply_status(echo, "02");
      } else {
        time_adjust_ = true;
        streaming_ = false;
        laser_on_ = false;
        reply_status(echo, "00");
      }
    } else if (c == '1') {
      if (!time_adjust_) {
        reply_status(echo, "04");
      } else {
        w.line(echo);
        w.status("00");
        w.time(sensor_ms(now_ns));
        w.line("");
        raw(w.view());
      }
    } else if (c == '2') {
      if (!time_adjust_) {
        reply_status(echo, "03");
      } else {
        time_adjust_ = false;
        reply_status(echo, "00");
      }
    } else {
      reply_status(echo, "01");
    }
  } else if (cmd == "SS") {
    const int bps = digits(params.substr(2, 6));
    if (cfg_.ethernet) {
      reply_status(echo, "0F");
    } else if (bps < 0) {
      reply_status(echo, "01");
    } else if (bps != 19200 && bps != 38400 && bps != 57600 && bps != 115200 && bps != 250000 && bps != 500000 &&
               bps != 750000) {
      reply_status(echo, "02");
    } else {
      reply_status(echo, bps == 115200 ? "03" : "00");
    }
  } else if (cmd == "HS") {
    const char c = params[2];
    if (c != '0' && c != '1') {
      reply_status(echo, "01");
    } else if ((c == '1') == high_sensitivity_) {
      reply_status(echo, "02");
    } else {
      high_sensitivity_ = c == '1';
      reply_status(echo, "00");
    }
  } else if (cmd == "CR") {
    reply_status(echo, "04");  // not supported by the UTM-30LX (spec)
  } else {
    // GD/GS/GE/MD/MS/ME: parameter checks in the spec's order.
    const int s = digits(params.substr(2, 4));
    const int e = digits(params.substr(6, 4));
    const int c = digits(params.substr(10, 2));
    const bool multi = cmd[0] == 'M';
    const int skip = multi ? digits(params.substr(12, 1)) : 0;
    const int n = multi ? digits(params.substr(13, 2)) : 0;
    const char* err = nullptr;
    if (s < 0) {
      err = "01";
    } else if (e < 0) {
      err = "02";
    } else if (c < 0) {
      err = "03";
    } else if (e > kAmax || s > kAmax || s < kAmin) {
      err = "04";
    } else if (e < s) {
      err = "05";
    } else if (skip < 0) {
      err = "06";
    } else if (n < 0) {
      err = "07";
    } else if (!multi && !laser_on_) {
      err = "10";
    }
    if (err != nullptr) {
      reply_status(echo, err);
      return;
    }
    stream_start_ = s;
    stream_end_ = e;
    stream_cluster_ = c == 0 ? 1 : c;
    stream_width_ = cmd[1] == 'S' ? 2 : 3;
    stream_intensity_ = cmd[1] == 'E';
    if (!multi) {
      if (!have_scan_ && !fetch_scan()) {
        reply_status(echo, "50");
        return;
      }
      write_scan(echo, "00", sensor_ms(now_ns));
      ++stats_.frames;
      return;
    }
    reply_status(echo, "00");
    std::memcpy(stream_echo_.data(), params.data(), 13);
    stream_string_len_ = str.size();
    if (!str.empty()) std::memcpy(stream_string_.data(), str.data(), str.size());
    stream_skip_ = skip;
    stream_left_ = n == 0 ? -1 : n;
    streaming_ = true;
    laser_on_ = true;
    // Frames follow the scans of the already spinning mirror: start at the next period.
    const auto period = static_cast<StampNs>(static_cast<double>(kScanPeriodNs) / cfg_.speed);
    stream_t0_ns_ = now_ns + period;
    scan_index_ = 0;
  }
}

bool FakeHokuyo::fetch_scan() noexcept {
  if (provider_->next(scan_)) {
    have_scan_ = true;
    return true;
  }
  if (cfg_.loop) {
    provider_->rewind();
    if (provider_->next(scan_)) {
      have_scan_ = true;
      return true;
    }
  }
  log_ended_ = true;
  return false;
}

void FakeHokuyo::write_scan(std::string_view echo, std::string_view status, std::uint32_t ts) noexcept {
  static_assert(kMaxFrameBytes < 65536);
  if (!reserve(kMaxFrameBytes)) {
    ++stats_.frames_dropped;
    return;
  }
  std::array<std::uint32_t, kMaxSteps> r{};
  std::array<std::uint32_t, kMaxSteps> in{};
  std::size_t count = 0;
  for (int first = stream_start_; first <= stream_end_; first += stream_cluster_) {
    // Cluster value: the minimum non-error range; all errors -> the first code.
    std::uint32_t best = 0;
    std::uint32_t best_in = 0;
    bool found = false;
    const int last = first + stream_cluster_ - 1 < stream_end_ ? first + stream_cluster_ - 1 : stream_end_;
    for (int k = first; k <= last; ++k) {
      const std::uint32_t v = scan_.range_mm[static_cast<std::size_t>(k)];
      if (v >= 23 && (!found || v < best)) {
        best = v;
        best_in = scan_.intensity[static_cast<std::size_t>(k)];
        found = true;
      }
    }
    if (!found) {
      best = scan_.range_mm[static_cast<std::size_t>(first)];
      best_in = scan_.intensity[static_cast<std::size_t>(first)];
    }
    if (stream_width_ == 2 && best > 4095) best = 4095;  // MS/GS: 12-bit ranges
    r[count] = best;
    in[count] = best_in;
    ++count;
  }
  ReplyWriter w({out_.data() + out_len_, kMaxFrameBytes});
  w.line(echo);
  w.status(status);
  w.time(ts);
  w.data({r.data(), count}, stream_intensity_ ? std::span<const std::uint32_t>(in.data(), count)
                                               : std::span<const std::uint32_t>(), stream_width_);
  w.line("");
  if (w.overflowed()) return;
  out_len_ += w.size();
  provider_->sent(scan_.tag, ts);
}

StampNs FakeHokuyo::next_due_ns() const noexcept {
  if (!streaming_) return INT64_MAX;
  const double period = static_cast<double>(kScanPeriodNs) / cfg_.speed;
  // A frame leaves once its last step has been measured; in bursts of N, once
  // the last scan of its burst has.
  const double last_step = static_cast<double>(stream_end_ + 1) / kAres;
  std::int64_t index = scan_index_;
  if (cfg_.faults.burst > 1) index = (index / cfg_.faults.burst + 1) * cfg_.faults.burst - 1;
  return stream_t0_ns_ + static_cast<StampNs>((static_cast<double>(index) + last_step) * period);
}

void FakeHokuyo::tick(StampNs now_ns) noexcept {
  const double period = static_cast<double>(kScanPeriodNs) / cfg_.speed;
  while (streaming_ && now_ns >= next_due_ns()) {
    const StampNs scan_start = stream_t0_ns_ + static_cast<StampNs>(static_cast<double>(scan_index_) * period);
    const std::int64_t index = scan_index_++;
    if (!fetch_scan()) {
      streaming_ = false;  // end of the log: the sensor falls silent
      break;
    }
    if (index % (stream_skip_ + 1) != 0) continue;
    if (now_ns < stall_until_ns_) {
      ++stats_.frames_dropped;
      continue;
    }
    emit_frame(scan_start);
  }
}

void FakeHokuyo::emit_frame(StampNs scan_start_ns) noexcept {
  const auto n = static_cast<std::int64_t>(stats_.frames + 1);
  const FakeFaults& f = cfg_.faults;
  auto due = [n](int every) { return every > 0 && n % every == 0; };
  char echo[40];
  const int left = stream_left_ < 0 ? 0 : stream_left_ - 1;
  int len = std::snprintf(echo, sizeof echo, "%.13s%02d", stream_echo_.data(), left);
  if (stream_string_len_ > 0) {
    len += std::snprintf(echo + len, sizeof echo - static_cast<std::size_t>(len), ";%.*s",
                         static_cast<int>(stream_string_len_), stream_string_.data());
  }
  const std::string_view e(echo, static_cast<std::size_t>(len));
  if (due(f.status_every) || due(f.laser_off_every)) {
    ++stats_.frames;
    ++stats_.faults_injected;
    const bool laser = due(f.laser_off_every);
    reply_status(e, laser ? "10" : "50");
    streaming_ = false;
    if (laser) laser_on_ = false;
    return;
  }
  if (due(f.garbage_every)) {
    raw("\x15\x7f#%garbage\x01\x02\n");
    ++stats_.faults_injected;
  }
  if (due(f.overlong_every)) {
    static constexpr std::array<char, 300> kLong = [] {
      std::array<char, 300> a{};
      for (auto& c : a) c = 'A';
      return a;
    }();
    raw({kLong.data(), kLong.size()});
    raw("\n\n");
    ++stats_.faults_injected;
  }
  const std::size_t before = out_len_;
  write_scan(e, "99", sensor_ms(scan_start_ns));
  if (out_len_ == before) return;  // dropped
  ++stats_.frames;
  if (due(f.checksum_every)) {
    // Flip a data character in the middle of the first data block.
    const std::size_t pos = before + e.size() + 1 + 4 + 6 + 10;
    if (pos < out_len_) out_[pos] = out_[pos] == '0' ? '1' : '0';
    ++stats_.faults_injected;
  }
  if (due(f.truncate_every)) {
    out_len_ = before + (out_len_ - before) / 2;
    ++stats_.faults_injected;
  }
  if (stream_left_ > 0 && --stream_left_ == 0) {
    streaming_ = false;
    laser_on_ = false;
  }
  if (due(f.stall_every)) {
    stall_until_ns_ = scan_start_ns + static_cast<StampNs>(f.stall_ms) * 1'000'000;
    ++stats_.faults_injected;
  }
  if (due(f.disconnect_every)) {
    disconnect_request_ = true;
    ++stats_.faults_injected;
  }
}

}  // namespace agriloc::scip
