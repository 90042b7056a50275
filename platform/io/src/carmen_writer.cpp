// CarmenWriter (see carmen.hpp); the reader and line parser are in carmen.cpp.
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include "agriloc/io/carmen.hpp"
#include "agriloc/io/tum.hpp"
#include "text_util.hpp"

namespace agriloc::io {

// ---------------------------------------------------------------------------
// Writer
// ---------------------------------------------------------------------------
namespace {

void put_fixed(std::string& s, double v, int decimals) {
  if (std::abs(v) < 0.5 * std::pow(10.0, -decimals)) v = 0.0;  // no "-0.000"
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  s += ' ';
  s.append(buf, r.ptr);
}

void put_shortest(std::string& s, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s += ' ';
  s.append(buf, r.ptr);
}

void put_pose(std::string& s, const Pose2& p) {
  put_fixed(s, p.x, 6);
  put_fixed(s, p.y, 6);
  put_fixed(s, p.yaw, 6);
}

bool is_token(std::string_view s) noexcept {
  return !s.empty() && std::none_of(s.begin(), s.end(), [](char c) {
    return detail::is_space(c) || c == '\n' || c == '\0';
  });
}

}  // namespace

CarmenWriter::CarmenWriter(const std::string& path, std::string host) : path_(path), host_(std::move(host)) {
  if (!is_token(host_)) throw IoError(source_message(path, 0, "host name '" + host_ + "' must be one word"));
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) throw IoError(source_message(path, 0, std::string("cannot create: ") + std::strerror(errno)));
}

CarmenWriter::~CarmenWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void CarmenWriter::triplet(StampNs stamp_ns) {
  if (!have_first_) {
    have_first_ = true;
    first_stamp_ns_ = stamp_ns;
  }
  line_ += ' ';
  line_ += format_stamp(stamp_ns);
  line_ += ' ';
  line_ += host_;
  put_fixed(line_, ns_to_seconds(stamp_ns - first_stamp_ns_), 6);
}

void CarmenWriter::end_line() {
  if (file_ == nullptr) throw IoError(source_message(path_, 0, "write after close"));
  line_ += '\n';
  if (std::fwrite(line_.data(), 1, line_.size(), file_) != line_.size()) failed_ = true;
  ++lines_;
}

void CarmenWriter::write_comment(std::string_view text) {
  line_ = "# ";
  line_.append(text);
  for (std::size_t i = 2; i < line_.size(); ++i) {
    if (line_[i] == '\n' || line_[i] == '\r') line_[i] = ' ';
  }
  end_line();
}

void CarmenWriter::write_param(std::string_view name, std::string_view value, StampNs stamp_ns) {
  if (!is_token(name) || !is_token(value)) {
    throw IoError(source_message(path_, 0, "PARAM name and value must be single words"));
  }
  line_ = "PARAM ";
  line_.append(name);
  line_ += ' ';
  line_.append(value);
  triplet(stamp_ns);
  end_line();
}

void CarmenWriter::write_odom(StampNs stamp_ns, const Pose2& odom_T_base, double tv_mps, double rv_radps,
                              double accel_mps2) {
  line_ = "ODOM";
  put_pose(line_, odom_T_base);
  put_fixed(line_, tv_mps, 6);
  put_fixed(line_, rv_radps, 6);
  put_fixed(line_, accel_mps2, 6);
  triplet(stamp_ns);
  end_line();
}

void CarmenWriter::write_imu(StampNs stamp_ns, const std::array<double, 3>& accel_mps2,
                             const std::array<double, 4>& q_wxyz, const std::array<double, 3>& gyro_radps) {
  line_ = "IMU";
  for (double v : accel_mps2) put_fixed(line_, v, 6);
  for (double v : q_wxyz) put_fixed(line_, v, 6);
  for (int i = 0; i < 3; ++i) put_fixed(line_, 0.0, 1);
  for (double v : gyro_radps) put_fixed(line_, v, 6);
  triplet(stamp_ns);
  end_line();
}

void CarmenWriter::write_robotlaser1(const LaserScan& scan, const Pose2& laser_pose, const Pose2& robot_odom_pose,
                                     double tv_mps, double rv_radps, const RobotLaserMeta& meta) {
  const int n = std::clamp(scan.count, 0, kMaxBeams);
  line_ = "ROBOTLASER1 ";
  line_ += std::to_string(meta.laser_type);
  put_shortest(line_, scan.angle_min_rad);
  put_shortest(line_, n > 0 ? static_cast<double>(n - 1) * scan.angle_increment_rad : 0.0);
  put_shortest(line_, scan.angle_increment_rad);
  put_shortest(line_, scan.range_max_m);
  put_shortest(line_, meta.accuracy_m);
  line_ += ' ';
  line_ += std::to_string(meta.remission_mode);
  line_ += ' ';
  line_ += std::to_string(n);
  for (int i = 0; i < n; ++i) {
    const float r = scan.ranges_m[static_cast<std::size_t>(i)];
    double v = static_cast<double>(r);
    if (std::isnan(r) || r == std::numeric_limits<float>::infinity()) v = scan.range_max_m;
    if (r == -std::numeric_limits<float>::infinity()) v = 0.0;
    put_fixed(line_, v, 3);
  }
  const int m = scan.has_intensities ? n : 0;
  line_ += ' ';
  line_ += std::to_string(m);
  for (int i = 0; i < m; ++i) {
    const float v = scan.intensities[static_cast<std::size_t>(i)];
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, std::isfinite(v) ? v : 0.0f);
    line_ += ' ';
    line_.append(buf, res.ptr);
  }
  put_pose(line_, laser_pose);
  put_pose(line_, robot_odom_pose);
  put_fixed(line_, tv_mps, 6);
  put_fixed(line_, rv_radps, 6);
  put_fixed(line_, meta.forward_safety_m, 6);
  put_fixed(line_, meta.side_safety_m, 6);
  put_fixed(line_, meta.turn_axis_m, 6);
  triplet(scan.stamp_ns);
  end_line();
}

void CarmenWriter::write_truepos(StampNs stamp_ns, const Pose2& true_pose, const Pose2& odom_pose) {
  line_ = "TRUEPOS";
  put_pose(line_, true_pose);
  put_pose(line_, odom_pose);
  triplet(stamp_ns);
  end_line();
}

void CarmenWriter::close() {
  if (file_ == nullptr) return;
  const bool flush_failed = std::fflush(file_) != 0 || std::ferror(file_) != 0;
  const bool close_failed = std::fclose(file_) != 0;
  file_ = nullptr;
  if (failed_ || flush_failed || close_failed) {
    throw IoError(source_message(path_, 0, "write failed (disk full or I/O error)"));
  }
}

}  // namespace agriloc::io
