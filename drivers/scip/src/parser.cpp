#include "agriloc/scip/parser.hpp"

#include <cerrno>
#include <cstring>

#include "agriloc/scip/encoding.hpp"

namespace agriloc::scip {

namespace {

/// Decimal digits p[0..n) -> value, or -1 if any is not a digit.
int digits(const char* p, int n) noexcept {
  int v = 0;
  for (int i = 0; i < n; ++i) {
    if (p[i] < '0' || p[i] > '9') return -1;
    v = v * 10 + (p[i] - '0');
  }
  return v;
}

bool is_upper(char c) noexcept { return c >= 'A' && c <= 'Z'; }

}  // namespace

const char* to_string(ParseError e) noexcept {
  switch (e) {
    case ParseError::kNone: return "none";
    case ParseError::kChecksum: return "checksum error";
    case ParseError::kOverlong: return "overlong line";
    case ParseError::kGarbage: return "garbage";
    case ParseError::kMalformed: return "malformed reply";
    case ParseError::kTruncated: return "truncated reply";
  }
  return "?";
}

const char* to_string(Error e) noexcept {
  switch (e) {
    case Error::kTimeout: return "timeout";
    case Error::kDisconnected: return "disconnected";
    case Error::kBusy: return "port busy (another process has it)";
    case Error::kNotFound: return "not found";
    case Error::kPermission: return "permission denied";
    case Error::kIo: return "I/O error";
    case Error::kChecksum: return "checksum error";
    case Error::kMalformed: return "malformed reply";
    case Error::kStatus: return "sensor error status";
    case Error::kLaserOff: return "laser off";
    case Error::kUnexpectedReply: return "unexpected reply";
    case Error::kUnsupported: return "command not supported";
    case Error::kInvalidArgument: return "invalid argument";
    case Error::kPending: return "in progress";
  }
  return "?";
}

Error error_from_errno(int err) noexcept {
  switch (err) {
    case ETIMEDOUT:
    case EAGAIN: return Error::kTimeout;
    case EIO:
    case ENODEV:
    case ENXIO:
    case EPIPE:
    case ECONNRESET:
    case ECONNABORTED:
    case ENOTCONN:
    case ESHUTDOWN:
    case EBADF: return Error::kDisconnected;
    case EBUSY: return Error::kBusy;
    case ENOENT:
    case ECONNREFUSED:
    case EHOSTUNREACH:
    case ENETUNREACH: return Error::kNotFound;
    case EACCES:
    case EPERM: return Error::kPermission;
    case EINVAL: return Error::kInvalidArgument;
    default: return Error::kIo;
  }
}

std::string_view Reply::field(std::string_view key) const noexcept {
  for (std::size_t i = 0; i < field_count; ++i) {
    if (fields[i].key_view() == key) return fields[i].value_view();
  }
  return {};
}

ScipParser::FeedResult ScipParser::feed(const std::uint8_t* data, std::size_t size) noexcept {
  std::size_t i = 0;
  while (i < size) {
    if (stage_ == Stage::kSkip) {
      while (i < size) {
        const bool lf = data[i++] == '\n';
        if (lf && skip_prev_lf_) {
          stage_ = Stage::kEcho;
          skip_prev_lf_ = false;
          break;
        }
        skip_prev_lf_ = lf;
      }
      continue;
    }
    const auto* lf = static_cast<const std::uint8_t*>(std::memchr(data + i, '\n', size - i));
    const std::size_t end = lf != nullptr ? static_cast<std::size_t>(lf - data) : size;
    const std::size_t chunk = end - i;
    if (line_len_ + chunk > kMaxLine) {
      line_len_ = 0;
      const auto ev = fail(ParseError::kOverlong, false);
      skip_prev_lf_ = lf != nullptr;
      return {lf != nullptr ? end + 1 : size, ev};
    }
    if (lf == nullptr) {
      std::memcpy(line_.data() + line_len_, data + i, chunk);
      line_len_ += chunk;
      return {size, ParseEvent::kNone};
    }
    const char* p = reinterpret_cast<const char*>(data + i);
    std::size_t n = chunk;
    if (line_len_ != 0) {
      std::memcpy(line_.data() + line_len_, data + i, chunk);
      p = line_.data();
      n = line_len_ + chunk;
      line_len_ = 0;
    }
    i = end + 1;
    const ParseEvent ev = on_line(p, n);
    if (ev != ParseEvent::kNone) return {i, ev};
  }
  return {size, ParseEvent::kNone};
}

void ScipParser::abort_reply() noexcept {
  if (in_reply() && stage_ != Stage::kSkip) {
    ++stats_.truncated;
    error_ = ParseError::kTruncated;
  }
  reset();
}

void ScipParser::reset() noexcept {
  stage_ = Stage::kEcho;
  line_len_ = 0;
  skip_prev_lf_ = false;
}

ParseEvent ScipParser::fail(ParseError e, bool line_was_empty) noexcept {
  error_ = e;
  switch (e) {
    case ParseError::kChecksum: ++stats_.checksum_errors; break;
    case ParseError::kOverlong: ++stats_.overlong_lines; break;
    case ParseError::kGarbage: ++stats_.garbage_lines; break;
    case ParseError::kMalformed: ++stats_.malformed; break;
    case ParseError::kTruncated: ++stats_.truncated; break;
    case ParseError::kNone: break;
  }
  if (line_was_empty) {
    stage_ = Stage::kEcho;
  } else {
    stage_ = Stage::kSkip;
    skip_prev_lf_ = true;
  }
  return ParseEvent::kError;
}

ParseEvent ScipParser::on_line(const char* p, std::size_t n) noexcept {
  switch (stage_) {
    case Stage::kEcho: return on_echo(p, n);
    case Stage::kStatus: return on_status(p, n);
    case Stage::kInfo: return on_info(p, n);
    case Stage::kTimestamp:
    case Stage::kData: return on_data(p, n);
    case Stage::kSkip: break;  // handled in feed()
  }
  return ParseEvent::kNone;
}

ParseEvent ScipParser::on_echo(const char* p, std::size_t n) noexcept {
  if (n == 0) return ParseEvent::kNone;  // a stray LF between replies is harmless
  if (n < 2 || n > kMaxEcho || !is_upper(p[0]) || !is_upper(p[1])) {
    return fail(ParseError::kGarbage, false);
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (p[k] < 0x20 || p[k] > 0x7E) return fail(ParseError::kGarbage, false);
  }
  std::memcpy(reply_.echo.data(), p, n);
  reply_.echo_len = static_cast<std::uint8_t>(n);
  reply_.field_count = 0;
  reply_.has_time = false;
  reply_.legacy_status = false;
  stage_ = Stage::kStatus;
  return ParseEvent::kNone;
}

ParseEvent ScipParser::on_status(const char* p, std::size_t n) noexcept {
  if (n == 1 && p[0] >= '0' && p[0] <= '9') {
    reply_.status = {p[0], '\0'};
    reply_.legacy_status = true;
  } else if (n == 3) {
    if (checksum({p, 2}) != p[2]) return fail(ParseError::kChecksum, false);
    reply_.status = {p[0], p[1]};
  } else {
    return fail(ParseError::kMalformed, n == 0);
  }
  kind_ = Kind::kPlain;
  stage_ = Stage::kInfo;
  const char* e = reply_.echo.data();
  const char c0 = e[0];
  const char c1 = e[1];
  const int w = range_chars(c0, c1);
  const bool frame = !reply_.legacy_status &&
                     ((c0 == 'M' && reply_.status[0] == '9' && reply_.status[1] == '9') ||
                      (c0 == 'G' && reply_.ok()));
  if (w != 0 && frame) {
    const std::size_t fixed = c0 == 'M' ? 15 : 12;
    if (reply_.echo_len < fixed) return fail(ParseError::kMalformed, false);
    const int s = digits(e + 2, 4);
    const int last = digits(e + 6, 4);
    int c = digits(e + 10, 2);
    int skip = 0;
    int remaining = 0;
    if (c0 == 'M') {
      skip = digits(e + 12, 1);
      remaining = digits(e + 13, 2);
    }
    if (s < 0 || last < s || c < 0 || skip < 0 || remaining < 0) return fail(ParseError::kMalformed, false);
    if (c == 0) c = 1;
    const int count = (last - s + c) / c;
    if (count > kMaxSteps) return fail(ParseError::kMalformed, false);
    ScipScan& out = *scan_;
    out.command = {c0, c1};
    out.start_step = static_cast<std::uint16_t>(s);
    out.end_step = static_cast<std::uint16_t>(last);
    out.cluster = static_cast<std::uint16_t>(c);
    out.skip = static_cast<std::uint8_t>(skip);
    out.remaining = static_cast<std::uint8_t>(remaining);
    out.count = 0;
    out.has_intensity = has_intensity(c0, c1);
    width_ = w;
    expected_ = static_cast<std::uint16_t>(count);
    acc_ = 0;
    acc_n_ = 0;
    intensity_field_ = false;
    short_line_seen_ = false;
    kind_ = Kind::kScan;
    stage_ = Stage::kTimestamp;
  } else if (c0 == 'T' && c1 == 'M' && reply_.echo_len >= 3 && e[2] == '1' && reply_.ok()) {
    kind_ = Kind::kTime;
  }
  return ParseEvent::kNone;
}

ParseEvent ScipParser::on_info(const char* p, std::size_t n) noexcept {
  if (n == 0) {
    ++stats_.replies;
    stage_ = Stage::kEcho;
    return ParseEvent::kReply;
  }
  if (n < 2) return fail(ParseError::kMalformed, false);
  const char sum = p[n - 1];
  std::size_t body = n - 1;
  if (n >= 3 && p[n - 2] == ';') {
    body = n - 2;
    if (checksum({p, body}) != sum) {
      if (checksum({p, n - 1}) != sum) return fail(ParseError::kChecksum, false);
      ++stats_.info_checksum_with_semicolon;
    }
  } else if (checksum({p, body}) != sum) {
    return fail(ParseError::kChecksum, false);
  }
  if (kind_ == Kind::kTime && body == 4) {
    const std::int32_t t = decode(p, 4);
    if (t < 0) return fail(ParseError::kMalformed, false);
    reply_.time_ms = static_cast<std::uint32_t>(t);
    reply_.has_time = true;
    return ParseEvent::kNone;
  }
  const void* colon = std::memchr(p, ':', body < 5 ? body : 5);
  if (colon != nullptr && reply_.field_count < kMaxFields) {
    InfoField& f = reply_.fields[reply_.field_count++];
    const auto klen = static_cast<std::size_t>(static_cast<const char*>(colon) - p);
    f.key = {};
    std::memcpy(f.key.data(), p, klen);
    std::size_t vlen = body - klen - 1;
    if (vlen > kMaxValue) vlen = kMaxValue;
    std::memcpy(f.value.data(), p + klen + 1, vlen);
    f.value_len = static_cast<std::uint8_t>(vlen);
  }
  return ParseEvent::kNone;
}

void ScipParser::store(std::uint32_t v) noexcept {
  ScipScan& out = *scan_;
  if (intensity_field_) {
    out.intensity[out.count++] = v;
    intensity_field_ = false;
    return;
  }
  out.range_mm[out.count] = v;
  out.codes[out.count] = classify_range(v, dmin_mm_, dmax_mm_);
  if (out.has_intensity) {
    intensity_field_ = true;
  } else {
    ++out.count;
  }
}

ParseEvent ScipParser::on_data(const char* p, std::size_t n) noexcept {
  ScipScan& out = *scan_;
  if (stage_ == Stage::kTimestamp) {
    if (n == 0) return fail(ParseError::kTruncated, true);
    if (n != 5) return fail(ParseError::kMalformed, false);
    if (checksum({p, 4}) != p[4]) return fail(ParseError::kChecksum, false);
    const std::int32_t t = decode(p, 4);
    if (t < 0) return fail(ParseError::kMalformed, false);
    out.timestamp_ms = static_cast<std::uint32_t>(t);
    stage_ = Stage::kData;
    return ParseEvent::kNone;
  }
  if (n == 0) {
    if (acc_n_ != 0 || intensity_field_ || out.count != expected_) {
      return fail(ParseError::kTruncated, true);
    }
    ++stats_.replies;
    ++stats_.scans;
    stage_ = Stage::kEcho;
    return ParseEvent::kScan;
  }
  if (short_line_seen_ || n < 2 || n > 65) return fail(ParseError::kMalformed, false);
  if (checksum({p, n - 1}) != p[n - 1]) return fail(ParseError::kChecksum, false);
  if (n < 65) short_line_seen_ = true;
  // Values must not overflow what the echo asked for (2 values per step with intensity).
  const std::size_t values_left =
      (static_cast<std::size_t>(expected_) - out.count) * (out.has_intensity ? 2u : 1u) -
      (intensity_field_ ? 1u : 0u);
  const std::size_t chars = n - 1;
  if (static_cast<std::size_t>(acc_n_) + chars > values_left * static_cast<std::size_t>(width_)) {
    return fail(ParseError::kMalformed, false);
  }
  unsigned bad = 0;
  const char* q = p;
  const char* e = p + chars;
  while (acc_n_ != 0 && q < e) {
    const unsigned c = static_cast<unsigned char>(*q++) - 0x30u;
    bad |= c;
    acc_ = (acc_ << 6) | (c & 0x3Fu);
    if (++acc_n_ == width_) {
      store(acc_);
      acc_ = 0;
      acc_n_ = 0;
    }
  }
  if (width_ == 3) {
    while (e - q >= 3) {
      const unsigned a = static_cast<unsigned char>(q[0]) - 0x30u;
      const unsigned b = static_cast<unsigned char>(q[1]) - 0x30u;
      const unsigned c = static_cast<unsigned char>(q[2]) - 0x30u;
      bad |= a | b | c;
      store((a << 12) | (b << 6) | c);
      q += 3;
    }
  } else {
    while (e - q >= width_) {
      std::uint32_t v = 0;
      for (int k = 0; k < width_; ++k) {
        const unsigned c = static_cast<unsigned char>(q[k]) - 0x30u;
        bad |= c;
        v = (v << 6) | (c & 0x3Fu);
      }
      store(v);
      q += width_;
    }
  }
  while (q < e) {
    const unsigned c = static_cast<unsigned char>(*q++) - 0x30u;
    bad |= c;
    acc_ = (acc_ << 6) | (c & 0x3Fu);
    ++acc_n_;
  }
  // Any character outside '0'..'o' sets bits above 0x3F (unsigned wrap for < '0').
  if ((bad & ~0x3Fu) != 0) return fail(ParseError::kMalformed, false);
  return ParseEvent::kNone;
}

}  // namespace agriloc::scip
