#include "agriloc/io/tum.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "text_util.hpp"

namespace agriloc::io {

std::string source_message(const std::string& file, int line, const std::string& what) {
  if (line <= 0) return file + ": " + what;
  return file + ":" + std::to_string(line) + ": " + what;
}

Pose2 TumPose::pose() const noexcept {
  const double yaw = std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
  return {x, y, normalize_angle(yaw)};
}

TumPose TumPose::from_pose2(StampNs stamp, const Pose2& p) noexcept {
  TumPose t;
  t.stamp_ns = stamp;
  t.t_s = ns_to_seconds(stamp);
  t.x = p.x;
  t.y = p.y;
  t.qz = std::sin(0.5 * p.yaw);
  t.qw = std::cos(0.5 * p.yaw);
  return t;
}

std::string format_stamp(StampNs stamp_ns) {
  // Avoid overflow on INT64_MIN by working in unsigned magnitude.
  const bool neg = stamp_ns < 0;
  const std::uint64_t mag = neg ? static_cast<std::uint64_t>(-(stamp_ns + 1)) + 1u
                                : static_cast<std::uint64_t>(stamp_ns);
  char buf[48];
  std::snprintf(buf, sizeof buf, "%s%" PRIu64 ".%09" PRIu64, neg ? "-" : "",
                mag / 1'000'000'000u, mag % 1'000'000'000u);
  return buf;
}

bool parse_stamp_ns(std::string_view s, StampNs& out) noexcept {
  if (s.empty()) return false;
  // Plain decimal: [+-]digits[.digits]
  std::size_t i = 0;
  bool neg = false;
  if (s[0] == '+' || s[0] == '-') {
    neg = s[0] == '-';
    i = 1;
  }
  bool plain = i < s.size();
  bool any_digit = false;
  bool dot = false;
  for (std::size_t k = i; k < s.size() && plain; ++k) {
    if (s[k] >= '0' && s[k] <= '9') {
      any_digit = true;
    } else if (s[k] == '.' && !dot) {
      dot = true;
    } else {
      plain = false;
    }
  }
  if (plain && any_digit) {
    constexpr std::uint64_t kMaxSeconds = 9'000'000'000u;  // keeps ns within int64
    std::uint64_t sec = 0;
    std::uint64_t frac = 0;
    int frac_digits = 0;
    bool round_up = false;
    bool in_frac = false;
    for (std::size_t k = i; k < s.size(); ++k) {
      const char c = s[k];
      if (c == '.') {
        in_frac = true;
        continue;
      }
      const auto d = static_cast<std::uint64_t>(c - '0');
      if (!in_frac) {
        sec = sec * 10u + d;
        if (sec > kMaxSeconds) return false;
      } else if (frac_digits < 9) {
        frac = frac * 10u + d;
        ++frac_digits;
      } else if (frac_digits == 9) {
        round_up = d >= 5;
        ++frac_digits;
      }
    }
    for (int k = frac_digits; k < 9; ++k) frac *= 10u;
    std::uint64_t ns = sec * 1'000'000'000u + frac + (round_up ? 1u : 0u);
    out = neg ? -static_cast<StampNs>(ns) : static_cast<StampNs>(ns);
    return true;
  }
  double v = 0.0;
  if (!detail::parse_real(s, v)) return false;
  if (std::abs(v) > 9.0e9) return false;
  out = seconds_to_ns(v);
  return true;
}

std::vector<TumPose> parse_tum(std::string_view text, const std::string& source) {
  std::vector<TumPose> out;
  std::vector<std::string_view> tok;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    std::size_t first = 0;
    while (first < line.size() && detail::is_space(line[first])) ++first;
    if (first == line.size() || line[first] == '#') continue;
    if (!detail::split(line, tok, 8)) {
      throw IoError(source_message(source, line_no, "expected 8 numbers 't x y z qx qy qz qw', got more"));
    }
    if (tok.size() != 8) {
      throw IoError(source_message(source, line_no,
                                   "expected 8 numbers 't x y z qx qy qz qw', got " +
                                       std::to_string(tok.size())));
    }
    TumPose p;
    p.line = line_no;
    double* fields[8] = {&p.t_s, &p.x, &p.y, &p.z, &p.qx, &p.qy, &p.qz, &p.qw};
    static constexpr const char* kNames[8] = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
    for (int k = 0; k < 8; ++k) {
      if (!detail::parse_real(tok[static_cast<std::size_t>(k)], *fields[k])) {
        throw IoError(source_message(source, line_no,
                                     std::string("field ") + kNames[k] + ": " +
                                         detail::quote(tok[static_cast<std::size_t>(k)]) +
                                         " is not a finite number"));
      }
    }
    if (!parse_stamp_ns(tok[0], p.stamp_ns)) {
      throw IoError(source_message(source, line_no, "timestamp " + detail::quote(tok[0]) + " out of range"));
    }
    const double n = std::sqrt(p.qx * p.qx + p.qy * p.qy + p.qz * p.qz + p.qw * p.qw);
    if (!(n > 1e-9) || !std::isfinite(n)) {
      throw IoError(source_message(source, line_no, "quaternion has zero norm"));
    }
    p.qx /= n;
    p.qy /= n;
    p.qz /= n;
    p.qw /= n;
    out.push_back(p);
  }
  return out;
}

std::vector<TumPose> read_tum(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw IoError(source_message(path, 0, "cannot open: is a directory"));
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(source_message(path, 0, std::string("cannot open: ") + std::strerror(errno)));
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw IoError(source_message(path, 0, "read error"));
  return parse_tum(ss.str(), path);
}

namespace {

/// All of `data` in as few write(2) calls as the kernel allows (one for a
/// line on a regular file). False on an error other than EINTR.
bool write_all(int fd, const char* data, std::size_t n) noexcept {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

TumWriter::TumWriter(const std::string& path, const std::string& header) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw IoError(source_message(path, 0, std::string("cannot create: ") + std::strerror(errno)));
  }
  if (!header.empty()) {
    std::string h = "# " + header;
    for (char& c : h) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    h += '\n';
    if (!write_all(fd_, h.data(), h.size())) failed_ = true;
  }
}

TumWriter::~TumWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void TumWriter::write(StampNs stamp_ns, const Pose2& map_T_base) {
  write(TumPose::from_pose2(stamp_ns, map_T_base));
}

void TumWriter::write(double t_s, const Pose2& map_T_base) { write(seconds_to_ns(t_s), map_T_base); }

void TumWriter::write(const TumPose& p) {
  if (fd_ < 0) throw IoError(source_message(path_, 0, "write after close"));
  // +0.0 avoids printing "-0.000000000" for tiny negative values.
  const auto fix = [](double v) { return std::abs(v) < 5e-10 ? 0.0 : v; };
  const std::string t = format_stamp(p.stamp_ns);
  char line[384];
  const int n = std::snprintf(line, sizeof line, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", t.c_str(), fix(p.x),
                              fix(p.y), fix(p.z), fix(p.qx), fix(p.qy), fix(p.qz), fix(p.qw));
  // A line that does not fit (|x| > 1e300) is not written: never half a line.
  if (n < 0 || static_cast<std::size_t>(n) >= sizeof line || !write_all(fd_, line, static_cast<std::size_t>(n))) {
    failed_ = true;
  }
  ++count_;
}

void TumWriter::close() {
  if (fd_ < 0) return;
  const bool close_failed = ::close(fd_) != 0;
  fd_ = -1;
  if (failed_ || close_failed) {
    throw IoError(source_message(path_, 0, "write failed (disk full or I/O error)"));
  }
}

}  // namespace agriloc::io
