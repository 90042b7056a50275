#include "agriloc/io/carmen.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>

#include "agriloc/io/tum.hpp"
#include "text_util.hpp"

namespace agriloc::io {
namespace {

constexpr std::size_t kMaxTokens = 2 * static_cast<std::size_t>(kMaxBeams) + 64;
constexpr std::size_t kReadChunk = 1u << 16;
constexpr double kDeg = std::numbers::pi / 180.0;

bool looks_like_type(std::string_view s) noexcept {
  if (s.empty() || s.size() > 32 || s[0] < 'A' || s[0] > 'Z') return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
}

/// Cursor over the tokens of one line; the first failure sets `reason`.
class Fields {
 public:
  Fields(const std::vector<std::string_view>& t, std::string_view type, std::string& reason, CarmenSkip& cause)
      : t_(t), type_(type), reason_(reason), cause_(cause) {}

  [[nodiscard]] std::size_t size() const noexcept { return t_.size(); }
  bool need(std::size_t at_least, const char* what) {
    if (t_.size() >= at_least) return true;
    cause_ = CarmenSkip::kFieldCount;
    return fail(std::string("line ends early: missing ") + what + " (" + std::to_string(t_.size()) +
                " fields)");
  }
  bool real(std::size_t i, const char* name, double& v) {
    if (detail::parse_real(t_[i], v)) return true;
    return fail(std::string(name) + ": " + detail::quote(t_[i]) + " is not a finite number");
  }
  bool integer(std::size_t i, const char* name, std::int64_t lo, std::int64_t hi, std::int64_t& v) {
    if (!detail::parse_int(t_[i], v)) return fail(std::string(name) + ": " + detail::quote(t_[i]) + " is not an integer");
    if (v < lo || v > hi) {
      return fail(std::string(name) + " " + std::to_string(v) + " out of range [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
    }
    return true;
  }
  bool pose(std::size_t i, const char* name, Pose2& p) {
    double x = 0.0;
    double y = 0.0;
    double th = 0.0;
    if (!real(i, name, x) || !real(i + 1, name, y) || !real(i + 2, name, th)) return false;
    p = {x, y, normalize_angle(th)};
    return true;
  }
  bool exact(std::size_t n, std::string_view what) {
    if (t_.size() == n) return true;
    cause_ = CarmenSkip::kFieldCount;
    return fail(std::string("expected ") + std::to_string(n) + " fields" + std::string(what) + ", got " +
                std::to_string(t_.size()));
  }
  /// The trailing "ipc_timestamp host logger_timestamp" starting at i.
  bool triplet(std::size_t i, CarmenRecord& r) {
    if (!parse_stamp_ns(t_[i], r.stamp_ns)) {
      return fail("ipc_timestamp: " + detail::quote(t_[i]) + " is not a valid time");
    }
    r.host.assign(t_[i + 1]);
    return real(i + 2, "logger_timestamp", r.logger_stamp_s);
  }
  bool fail(const std::string& what) {
    reason_.assign(type_);
    reason_ += ": ";
    reason_ += what;
    return false;
  }
  [[nodiscard]] std::string_view tok(std::size_t i) const noexcept { return t_[i]; }

 private:
  const std::vector<std::string_view>& t_;
  std::string_view type_;
  std::string& reason_;
  CarmenSkip& cause_;  ///< kBadValue unless a field-count check failed
};

void reset(CarmenRecord& r) noexcept {
  r.stamp_ns = 0;
  r.logger_stamp_s = 0.0;
  r.host.clear();
  r.odom_pose = {};
  r.laser_pose = {};
  r.true_pose = {};
  r.tv_mps = r.rv_radps = r.accel_mps2 = 0.0;
  r.laser_id = 0;
  r.laser_type = 0;
  r.fov_rad = r.accuracy_m = 0.0;
  r.remission_mode = 0;
  r.forward_safety_m = r.side_safety_m = r.turn_axis_m = 0.0;
  r.imu_accel_mps2 = {};
  r.imu_q_wxyz = {1.0, 0.0, 0.0, 0.0};
  r.imu_gyro_radps = {};
  r.param_name.clear();
  r.param_value.clear();
  r.scan.stamp_ns = 0;
  r.scan.angle_min_rad = r.scan.angle_increment_rad = 0.0;
  r.scan.time_increment_s = r.scan.scan_time_s = 0.0;
  r.scan.range_min_m = r.scan.range_max_m = 0.0;
  r.scan.count = 0;
  r.scan.has_intensities = false;
  r.scan.sequence = 0;
}

/// Ranges from tokens [first, first + n): >= max -> +inf, negative -> NaN.
bool read_ranges(Fields& f, std::size_t first, std::int64_t n, double max_range, LaserScan& s) {
  for (std::int64_t k = 0; k < n; ++k) {
    double v = 0.0;
    if (!f.real(first + static_cast<std::size_t>(k), "range reading", v)) return false;
    float out = static_cast<float>(v);
    if (v < 0.0) {
      out = std::numeric_limits<float>::quiet_NaN();
    } else if (v >= max_range) {
      out = std::numeric_limits<float>::infinity();
    }
    s.ranges_m[static_cast<std::size_t>(k)] = out;
  }
  s.count = static_cast<std::int32_t>(n);
  return true;
}

double flaser_resolution(std::int64_t n) noexcept {
  if (n == 180 || n == 181) return 1.0 * kDeg;
  if (n == 360 || n == 361) return 0.5 * kDeg;
  return std::numbers::pi / static_cast<double>(n);
}

LineResult parse_flaser(Fields& f, const LogParams& p, CarmenRecord& r) {
  if (!f.need(2, "num_readings")) return LineResult::kMalformed;
  std::int64_t n = 0;
  if (!f.integer(1, "num_readings", 1, kMaxBeams, n)) return LineResult::kMalformed;
  const auto nu = static_cast<std::size_t>(n);
  if (!f.exact(nu + 11, " for num_readings " + std::to_string(n))) {
    return LineResult::kMalformed;
  }
  if (!read_ranges(f, 2, n, p.flaser_max_range_m, r.scan)) return LineResult::kMalformed;
  if (!f.pose(2 + nu, "x y theta", r.laser_pose) || !f.pose(5 + nu, "odom_x odom_y odom_theta", r.odom_pose) ||
      !f.triplet(8 + nu, r)) {
    return LineResult::kMalformed;
  }
  const double res = flaser_resolution(n);
  r.kind = CarmenKind::kFlaser;
  r.laser_id = 1;
  r.fov_rad = std::numbers::pi;
  r.scan.angle_increment_rad = res;
  r.scan.angle_min_rad = p.flaser_angles == FlaserAngles::kCarmen ? -0.5 * std::numbers::pi : -0.5 * res * static_cast<double>(n);
  r.scan.range_max_m = p.flaser_max_range_m;
  return LineResult::kRecord;
}

/// RAWLASERn and ROBOTLASER1 share the first part; returns the index after the remissions.
bool parse_laser_body(Fields& f, CarmenRecord& r, std::size_t& next) {
  if (!f.need(9, "laser header and num_readings")) return false;
  std::int64_t laser_type = 0;
  std::int64_t rem_mode = 0;
  std::int64_t n = 0;
  double start = 0.0;
  double fov = 0.0;
  double res = 0.0;
  double max_range = 0.0;
  if (!f.integer(1, "laser_type", -1000, 1000, laser_type) || !f.real(2, "start_angle", start) ||
      !f.real(3, "fov", fov) || !f.real(4, "angular_res", res) || !f.real(5, "max_range", max_range) ||
      !f.real(6, "accuracy", r.accuracy_m) || !f.integer(7, "remission_mode", -1000, 1000, rem_mode) ||
      !f.integer(8, "num_readings", 0, kMaxBeams, n)) {
    return false;
  }
  if (std::abs(start) > 2.0 * std::numbers::pi + 1e-3) return f.fail("start_angle out of range [-2 pi, 2 pi]");
  if (std::abs(res) > std::numbers::pi) return f.fail("angular_res out of range [-pi, pi]");
  if (!(max_range > 0.0)) return f.fail("max_range must be > 0");
  const auto nu = static_cast<std::size_t>(n);
  if (!f.need(10 + nu, "num_remissions")) return false;
  if (!read_ranges(f, 9, n, max_range, r.scan)) return false;
  std::int64_t m = 0;
  if (!f.integer(9 + nu, "num_remissions", 0, kMaxBeams, m)) return false;
  const auto mu = static_cast<std::size_t>(m);
  if (!f.need(10 + nu + mu, "remissions")) return false;
  for (std::size_t k = 0; k < mu; ++k) {
    double v = 0.0;
    if (!f.real(10 + nu + k, "remission", v)) return false;
    if (m == n) r.scan.intensities[k] = static_cast<float>(v);
  }
  r.scan.has_intensities = m == n && m > 0;
  r.laser_type = static_cast<int>(laser_type);
  r.remission_mode = static_cast<int>(rem_mode);
  r.fov_rad = fov;
  r.scan.angle_min_rad = start;
  r.scan.angle_increment_rad = res;
  r.scan.range_max_m = max_range;
  next = 10 + nu + mu;
  return true;
}

LineResult parse_imu(Fields& f, CarmenRecord& out) {
  double mag = 0.0;
  if (!f.exact(17, " (accel 3, quaternion 4, magnetic field 3, gyro 3, ts host ts)")) return LineResult::kMalformed;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!f.real(1 + i, "accel", out.imu_accel_mps2[i]) || !f.real(8 + i, "magnetic field", mag) ||
        !f.real(11 + i, "gyro", out.imu_gyro_radps[i])) {
      return LineResult::kMalformed;
    }
  }
  for (std::size_t i = 0; i < 4; ++i) {
    if (!f.real(4 + i, "quaternion", out.imu_q_wxyz[i])) return LineResult::kMalformed;
  }
  if (!f.triplet(14, out)) return LineResult::kMalformed;
  out.kind = CarmenKind::kImu;
  return LineResult::kRecord;
}

}  // namespace

std::string_view to_string(CarmenKind k) noexcept {
  switch (k) {
    case CarmenKind::kOdom: return "ODOM";
    case CarmenKind::kFlaser: return "FLASER";
    case CarmenKind::kRawLaser: return "RAWLASER";
    case CarmenKind::kRobotLaser1: return "ROBOTLASER1";
    case CarmenKind::kTruePos: return "TRUEPOS";
    case CarmenKind::kParam: return "PARAM";
    case CarmenKind::kImu: return "IMU";
  }
  return "?";
}

OdometrySample to_odometry(const CarmenRecord& r) noexcept {
  OdometrySample s;
  s.stamp_ns = r.stamp_ns;
  s.odom_T_base = r.odom_pose;
  s.vx_mps = r.tv_mps;
  s.wz_radps = r.rv_radps;
  return s;
}

std::string_view to_string(CarmenSkip s) noexcept {
  switch (s) {
    case CarmenSkip::kFieldCount: return "field count";
    case CarmenSkip::kBadValue: return "bad value";
    case CarmenSkip::kNotCarmen: return "not CARMEN";
    case CarmenSkip::kTooLong: return "too long";
    case CarmenSkip::kReadError: return "read error";
  }
  return "?";
}

std::string CarmenStats::summary() const {
  if (malformed == 0 && unknown == 0) return "none";
  std::string s = std::to_string(malformed) + " malformed";
  if (malformed > 0) {
    s += " (";
    bool first = true;
    for (std::size_t i = 0; i < kCarmenSkipCount; ++i) {
      if (skipped[i] == 0) continue;
      if (!first) s += ", ";
      first = false;
      s += std::string(to_string(static_cast<CarmenSkip>(i))) + " " + std::to_string(skipped[i]);
    }
    s += "; " + std::to_string(malformed_lasers) + " laser, " + std::to_string(malformed_odom) + " ODOM)";
  }
  s += ", " + std::to_string(unknown) + " unknown type";
  return s;
}

LineResult parse_carmen_line(std::string_view line, const LogParams& params, CarmenRecord& out,
                             std::vector<std::string_view>& tokens, std::string& reason) {
  CarmenSkip cause = CarmenSkip::kBadValue;
  return parse_carmen_line(line, params, out, tokens, reason, cause);
}

LineResult parse_carmen_line(std::string_view line, const LogParams& params, CarmenRecord& out,
                             std::vector<std::string_view>& tokens, std::string& reason, CarmenSkip& cause) {
  cause = CarmenSkip::kBadValue;
  std::size_t first = 0;
  while (first < line.size() && detail::is_space(line[first])) ++first;
  if (first == line.size() || line[first] == '#') return LineResult::kSkip;
  if (!detail::split(line, tokens, kMaxTokens)) {
    reason = "too many fields (more than " + std::to_string(kMaxTokens) + ")";
    cause = CarmenSkip::kFieldCount;
    return LineResult::kMalformed;
  }
  const std::string_view type = tokens[0];
  if (!looks_like_type(type)) {
    reason = "not a CARMEN message: line starts with " + detail::quote(type);
    cause = CarmenSkip::kNotCarmen;
    return LineResult::kMalformed;
  }
  reset(out);
  Fields f(tokens, type, reason, cause);
  if (type == "ODOM") {
    if (!f.exact(10, "") || !f.pose(1, "x y theta", out.odom_pose) || !f.real(4, "tv", out.tv_mps) ||
        !f.real(5, "rv", out.rv_radps) || !f.real(6, "accel", out.accel_mps2) || !f.triplet(7, out)) {
      return LineResult::kMalformed;
    }
    out.kind = CarmenKind::kOdom;
    return LineResult::kRecord;
  }
  if (type == "TRUEPOS") {
    if (!f.exact(10, "") || !f.pose(1, "true x y theta", out.true_pose) ||
        !f.pose(4, "odom x y theta", out.odom_pose) || !f.triplet(7, out)) {
      return LineResult::kMalformed;
    }
    out.kind = CarmenKind::kTruePos;
    return LineResult::kRecord;
  }
  if (type == "FLASER") {
    const LineResult res = parse_flaser(f, params, out);
    if (res == LineResult::kRecord) out.scan.stamp_ns = out.stamp_ns;
    return res;
  }
  const bool raw = type.size() == 9 && type.substr(0, 8) == "RAWLASER" && type[8] >= '1' && type[8] <= '4';
  if (raw || type == "ROBOTLASER1") {
    std::size_t next = 0;
    if (!parse_laser_body(f, out, next)) return LineResult::kMalformed;
    if (raw) {
      if (!f.exact(next + 3, " (header, readings, remissions, ts host ts)") || !f.triplet(next, out)) {
        return LineResult::kMalformed;
      }
      out.kind = CarmenKind::kRawLaser;
      out.laser_id = type[8] - '0';
    } else {
      if (!f.exact(next + 14, " (header, readings, remissions, 2 poses, 5 values, ts host ts)") ||
          !f.pose(next, "laser_pose", out.laser_pose) || !f.pose(next + 3, "robot_pose", out.odom_pose) ||
          !f.real(next + 6, "tv", out.tv_mps) || !f.real(next + 7, "rv", out.rv_radps) ||
          !f.real(next + 8, "forward_safety", out.forward_safety_m) ||
          !f.real(next + 9, "side_safety", out.side_safety_m) || !f.real(next + 10, "turn_axis", out.turn_axis_m) ||
          !f.triplet(next + 11, out)) {
        return LineResult::kMalformed;
      }
      out.kind = CarmenKind::kRobotLaser1;
      out.laser_id = 1;
    }
    out.scan.stamp_ns = out.stamp_ns;
    return LineResult::kRecord;
  }
  if (type == "IMU") return parse_imu(f, out);
  if (type == "PARAM") {
    if (f.size() != 3 && f.size() != 6) {
      f.fail("expected 'PARAM name value' optionally followed by 'ts host ts', got " +
             std::to_string(f.size()) + " fields");
      return LineResult::kMalformed;
    }
    if (f.size() == 6 && !f.triplet(3, out)) return LineResult::kMalformed;
    out.param_name.assign(f.tok(1));
    out.param_value.assign(f.tok(2));
    out.kind = CarmenKind::kParam;
    return LineResult::kRecord;
  }
  reason.assign(type);
  return LineResult::kUnknown;
}

// ---------------------------------------------------------------------------
// Reader
// ---------------------------------------------------------------------------

CarmenReader::CarmenReader(const std::string& path, const LogParams& params)
    : CarmenReader(path, params, kReadChunk) {}

CarmenReader::CarmenReader(const std::string& path, const LogParams& params, std::size_t read_chunk_bytes)
    : path_(path), params_(params) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw IoError(source_message(path, 0, "cannot open: is a directory"));
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) throw IoError(source_message(path, 0, std::string("cannot open: ") + std::strerror(errno)));
  buf_.resize(std::max<std::size_t>(1, read_chunk_bytes));
  line_.reserve(kReadChunk);  // lines spanning two reads are assembled here
  tokens_.reserve(kMaxTokens);
  reason_.reserve(256);
}

CarmenReader::~CarmenReader() {
  if (file_ != nullptr) std::fclose(file_);
}

std::string CarmenReader::format(const CarmenDiagnostic& d) const { return source_message(path_, d.line, d.reason); }

void CarmenReader::add_diagnostic(int line, std::string reason, CarmenSkip cause) {
  ++stats_.skipped[static_cast<std::size_t>(cause)];
  ++stats_.malformed;
  if (diagnostics_.size() < kMaxDiagnostics) diagnostics_.push_back({line, std::move(reason)});
}

bool CarmenReader::read_line(std::string_view& line) {
  line_.clear();
  bool partial = false;   // line_ holds the beginning of the line
  bool too_long = false;
  for (;;) {
    if (buf_begin_ == buf_end_) {
      if (eof_) {
        if (!partial) return false;
        break;
      }
      const std::size_t n = std::fread(buf_.data(), 1, buf_.size(), file_);
      buf_begin_ = 0;
      buf_end_ = n;
      if (n == 0) {
        if (std::ferror(file_) != 0) add_diagnostic(line_no_ + 1, "read error: " + std::string(std::strerror(errno)), CarmenSkip::kReadError);
        eof_ = true;
      }
      continue;
    }
    const char* b = buf_.data() + buf_begin_;
    const std::size_t avail = buf_end_ - buf_begin_;
    const void* nl = std::memchr(b, '\n', avail);
    const std::size_t len = nl != nullptr ? static_cast<std::size_t>(static_cast<const char*>(nl) - b) : avail;
    buf_begin_ += nl != nullptr ? len + 1 : len;
    if (nl != nullptr && !partial) {
      line = std::string_view(b, len);  // zero-copy: the whole line is in the buffer
      too_long = len > kMaxLineBytes;
      break;
    }
    if (line_.size() + len > kMaxLineBytes) {
      too_long = true;
    } else {
      line_.append(b, len);
    }
    partial = true;
    if (nl != nullptr) break;
  }
  if (partial) line = line_;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  too_long_ = too_long;
  return true;
}

bool CarmenReader::next(CarmenRecord& out) {
  std::string_view line;
  while (read_line(line)) {
    ++line_no_;
    ++stats_.lines;
    if (too_long_) {
      add_diagnostic(line_no_, "line longer than " + std::to_string(kMaxLineBytes) + " bytes", CarmenSkip::kTooLong);
      continue;
    }
    CarmenSkip cause = CarmenSkip::kBadValue;
    switch (parse_carmen_line(line, params_, out, tokens_, reason_, cause)) {
      case LineResult::kRecord:
        out.line = line_no_;
        if (out.is_laser()) out.scan.sequence = laser_sequence_++;
        ++stats_.records;
        switch (out.kind) {
          case CarmenKind::kOdom: ++stats_.odom; break;
          case CarmenKind::kFlaser: ++stats_.flaser; break;
          case CarmenKind::kRawLaser: ++stats_.rawlaser; break;
          case CarmenKind::kRobotLaser1: ++stats_.robotlaser1; break;
          case CarmenKind::kTruePos: ++stats_.truepos; break;
          case CarmenKind::kParam: ++stats_.param; break;
          case CarmenKind::kImu: ++stats_.imu; break;
        }
        return true;
      case LineResult::kSkip: ++stats_.comments; break;
      case LineResult::kUnknown:
        ++stats_.unknown;
        if (unknown_types_.size() < 64 &&
            std::find(unknown_types_.begin(), unknown_types_.end(), reason_) == unknown_types_.end()) {
          unknown_types_.push_back(reason_);
        }
        break;
      case LineResult::kMalformed: {
        const std::string_view type = tokens_.empty() ? std::string_view{} : tokens_[0];
        if (type == "ODOM") ++stats_.malformed_odom;
        if (type == "FLASER" || type == "ROBOTLASER1" || (type.size() == 9 && type.substr(0, 8) == "RAWLASER")) {
          ++stats_.malformed_lasers;
        }
        add_diagnostic(line_no_, reason_, cause);
        break;
      }
    }
  }
  return false;
}

}  // namespace agriloc::io
