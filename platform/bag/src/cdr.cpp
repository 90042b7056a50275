#include "agriloc/bag/cdr.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

namespace agriloc::bag::cdr {

const char* to_string(DecodeError e) noexcept {
  switch (e) {
    case DecodeError::kOk: return "ok";
    case DecodeError::kNoHeader: return "shorter than the 4-byte encapsulation header";
    case DecodeError::kEncapsulation: return "encapsulation is not CDR_LE/CDR_BE (XCDR1)";
    case DecodeError::kTruncated: return "payload ends inside a field";
    case DecodeError::kStringTooLong: return "frame id longer than 127 bytes";
    case DecodeError::kTooManyBeams: return "more ranges than the 1081 supported";
    case DecodeError::kTooManyTransforms: return "more than 64 transforms in one TFMessage";
    case DecodeError::kBadString: return "string without its terminating NUL";
  }
  return "?";
}

Reader::Reader(std::span<const std::uint8_t> payload) noexcept {
  if (payload.size() < 4) {
    error_ = DecodeError::kNoHeader;
    return;
  }
  if (payload[0] != 0x00 || payload[1] > 0x01) {
    error_ = DecodeError::kEncapsulation;
    return;
  }
  little_ = payload[1] == 0x01;
  base_ = payload.data() + 4;
  end_ = payload.size() - 4;
}

bool Reader::fail(DecodeError e) noexcept {
  if (error_ == DecodeError::kOk) error_ = e;
  return false;
}

bool Reader::align(std::size_t n) noexcept {
  const std::size_t p = (pos_ + n - 1) / n * n;
  if (p > end_) return fail(DecodeError::kTruncated);
  pos_ = p;
  return true;
}

template <typename T>
bool Reader::raw(T& v) noexcept {
  if (error_ != DecodeError::kOk || !align(sizeof(T))) return false;
  if (end_ - pos_ < sizeof(T)) return fail(DecodeError::kTruncated);
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, base_ + pos_, sizeof(T));
  if (!little_) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  std::memcpy(&v, b, sizeof(T));
  pos_ += sizeof(T);
  return true;
}

bool Reader::u8(std::uint8_t& v) noexcept { return raw(v); }
bool Reader::u32(std::uint32_t& v) noexcept { return raw(v); }
bool Reader::i32(std::int32_t& v) noexcept { return raw(v); }
bool Reader::f32(float& v) noexcept { return raw(v); }
bool Reader::f64(double& v) noexcept { return raw(v); }

bool Reader::string(char* out, std::size_t cap, std::size_t& len) noexcept {
  std::uint32_t n = 0;
  if (!u32(n)) return false;
  if (n > end_ - pos_) return fail(DecodeError::kTruncated);
  if (n == 0) {  // not written by rmw, but unambiguous: the empty string
    len = 0;
    out[0] = '\0';
    return true;
  }
  if (base_[pos_ + n - 1] != 0) return fail(DecodeError::kBadString);
  const std::size_t chars = n - 1;
  if (chars > cap) return fail(DecodeError::kStringTooLong);
  std::memcpy(out, base_ + pos_, chars);
  out[chars] = '\0';
  len = chars;
  pos_ += n;
  return true;
}

bool Reader::count(std::uint32_t& n, std::size_t min_elem_bytes) noexcept {
  if (!u32(n)) return false;
  if (min_elem_bytes > 0 && n > (end_ - pos_) / min_elem_bytes + 1) return fail(DecodeError::kTruncated);
  return true;
}

namespace {

bool header(Reader& r, Header& h) noexcept {
  return r.i32(h.sec) && r.u32(h.nanosec) && r.string(h.frame_id.chars.data(), FrameId::kCapacity, h.frame_id.size);
}
bool vec3(Reader& r, Vector3& v) noexcept { return r.f64(v.x) && r.f64(v.y) && r.f64(v.z); }
bool quat(Reader& r, Quaternion& q) noexcept { return r.f64(q.x) && r.f64(q.y) && r.f64(q.z) && r.f64(q.w); }
template <std::size_t N>
bool doubles(Reader& r, std::array<double, N>& a) noexcept {
  for (double& d : a) {
    if (!r.f64(d)) return false;
  }
  return true;
}
bool floats(Reader& r, std::array<float, kMaxBeams>& a, std::uint32_t& size) noexcept {
  std::uint32_t n = 0;
  if (!r.count(n, 4)) return false;
  if (n > static_cast<std::uint32_t>(kMaxBeams)) return r.fail(DecodeError::kTooManyBeams);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!r.f32(a[i])) return false;
  }
  size = n;
  return true;
}
bool transform(Reader& r, TransformStampedMsg& t) noexcept {
  return header(r, t.header) &&
         r.string(t.child_frame_id.chars.data(), FrameId::kCapacity, t.child_frame_id.size) &&
         vec3(r, t.translation) && quat(r, t.rotation);
}

}  // namespace

DecodeError decode(std::span<const std::uint8_t> payload, LaserScanMsg& m) noexcept {
  Reader r(payload);
  (void)(header(r, m.header) && r.f32(m.angle_min) && r.f32(m.angle_max) && r.f32(m.angle_increment) &&
         r.f32(m.time_increment) && r.f32(m.scan_time) && r.f32(m.range_min) && r.f32(m.range_max) &&
         floats(r, m.ranges, m.ranges_size) && floats(r, m.intensities, m.intensities_size));
  return r.error();
}

DecodeError decode(std::span<const std::uint8_t> payload, OdometryMsg& m) noexcept {
  Reader r(payload);
  (void)(header(r, m.header) &&
         r.string(m.child_frame_id.chars.data(), FrameId::kCapacity, m.child_frame_id.size) &&
         vec3(r, m.position) && quat(r, m.orientation) && doubles(r, m.pose_covariance) && vec3(r, m.linear) &&
         vec3(r, m.angular) && doubles(r, m.twist_covariance));
  return r.error();
}

DecodeError decode(std::span<const std::uint8_t> payload, TfMessage& m) noexcept {
  Reader r(payload);
  std::uint32_t n = 0;
  m.size = 0;
  if (!r.count(n, 4 + 4 + 4 + 4 + 7 * 8)) return r.error();
  if (n > TfMessage::kCapacity) {
    r.fail(DecodeError::kTooManyTransforms);
    return r.error();
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!transform(r, m.transforms[i])) return r.error();
  }
  m.size = n;
  return r.error();
}

DecodeError decode(std::span<const std::uint8_t> payload, ImuMsg& m) noexcept {
  Reader r(payload);
  (void)(header(r, m.header) && quat(r, m.orientation) && doubles(r, m.orientation_covariance) &&
         vec3(r, m.angular_velocity) && doubles(r, m.angular_velocity_covariance) &&
         vec3(r, m.linear_acceleration) && doubles(r, m.linear_acceleration_covariance));
  return r.error();
}

double yaw_of(const Quaternion& q) noexcept {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

void to_laser_scan(const LaserScanMsg& m, std::uint32_t sequence, LaserScan& out) noexcept {
  out.stamp_ns = m.header.stamp_ns();
  out.angle_min_rad = static_cast<double>(m.angle_min);
  out.angle_increment_rad = static_cast<double>(m.angle_increment);
  out.time_increment_s = static_cast<double>(m.time_increment);
  out.scan_time_s = static_cast<double>(m.scan_time);
  out.range_min_m = static_cast<double>(m.range_min);
  out.range_max_m = static_cast<double>(m.range_max);
  out.count = static_cast<std::int32_t>(m.ranges_size);
  out.sequence = sequence;
  std::copy_n(m.ranges.begin(), m.ranges_size, out.ranges_m.begin());
  out.has_intensities = m.intensities_size == m.ranges_size && m.ranges_size > 0;
  if (out.has_intensities) std::copy_n(m.intensities.begin(), m.intensities_size, out.intensities.begin());
}

}  // namespace agriloc::bag::cdr
