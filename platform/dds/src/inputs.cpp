#include "agriloc/dds/inputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {
namespace {

constexpr double kUnitQuaternionTolerance = 1e-3;
constexpr int kMaxScanTakes = 5;    // = the scan reader's depth
constexpr int kMaxOdomTakes = 50;   // = the odometry reader's depth
constexpr int kMaxTfTakes = 16;
constexpr QosProfile kScanReader{false, false, 5};
constexpr QosProfile kOdomReader{false, false, 50};
constexpr QosProfile kTfStaticReader{true, true, 100};

bool eq(const char* a, const std::string& b) noexcept { return a != nullptr && b == a; }

}  // namespace

const char* to_string(InputFault f) noexcept {
  switch (f) {
    case InputFault::kNone: return "none";
    case InputFault::kTooManyBeams: return "too many beams";
    case InputFault::kBadGeometry: return "bad angle increment";
    case InputFault::kWrongFrame: return "wrong frame";
    case InputFault::kNotFinite: return "not finite";
  }
  return "unknown";
}

tl::expected<LaserMount, std::string> laser_mount_from_transform(double tx, double ty, double tz, double qx,
                                                                  double qy, double qz, double qw,
                                                                  double max_tilt_rad) {
  (void)tz;
  const double n = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (!std::isfinite(n) || !std::isfinite(tx) || !std::isfinite(ty) || std::abs(n - 1.0) > kUnitQuaternionTolerance) {
    return tl::make_unexpected("base -> laser transform: quaternion not unit or not finite (|q| = " +
                               std::to_string(n) + ")");
  }
  qx /= n;
  qy /= n;
  qz /= n;
  qw /= n;
  // Columns of the rotation matrix: the laser's x and z axes in the base frame.
  const double xx = 1.0 - 2.0 * (qy * qy + qz * qz);
  const double xy = 2.0 * (qx * qy + qw * qz);
  const double zz = 1.0 - 2.0 * (qx * qx + qy * qy);
  LaserMount m;
  m.upside_down = zz < 0.0;
  m.tilt_rad = std::acos(std::min(1.0, std::abs(zz)));
  if (m.tilt_rad > max_tilt_rad) {
    return tl::make_unexpected("base -> laser transform: laser plane tilted by " + std::to_string(m.tilt_rad) +
                               " rad (more than " + std::to_string(max_tilt_rad) +
                               " rad from level or upside down): a 2D localiser cannot use it");
  }
  // A beam at laser angle t points along cos(t) x_l + sin(t) y_l; projected on the base plane
  // its angle is yaw + t (level) or yaw - t (upside down: y_l points the other way).
  m.base_T_laser = Pose2{tx, ty, normalize_angle(std::atan2(xy, xx))};
  return m;
}

InputFault convert_scan(const sensor_msgs_msg_dds__LaserScan_& in, const LaserMount& mount, LaserScan& out) noexcept {
  const std::uint32_t n = in.ranges._length;
  if (n > static_cast<std::uint32_t>(kMaxBeams) || (n > 0 && in.ranges._buffer == nullptr)) return InputFault::kTooManyBeams;
  if (!std::isfinite(in.angle_increment) || !(in.angle_increment > 0.0F) || !std::isfinite(in.angle_min)) {
    return InputFault::kBadGeometry;
  }
  out.stamp_ns = from_ros_time(in.header.stamp);
  out.angle_increment_rad = static_cast<double>(in.angle_increment);
  out.time_increment_s = static_cast<double>(in.time_increment);
  out.scan_time_s = static_cast<double>(in.scan_time);
  out.range_min_m = static_cast<double>(in.range_min);
  out.range_max_m = static_cast<double>(in.range_max);
  out.count = static_cast<std::int32_t>(n);
  out.has_intensities = in.intensities._length == n && n > 0 && in.intensities._buffer != nullptr;
  const double last = static_cast<double>(in.angle_min) + static_cast<double>(n > 0 ? n - 1 : 0) * out.angle_increment_rad;
  if (!mount.upside_down) {
    out.angle_min_rad = static_cast<double>(in.angle_min);
    std::copy_n(in.ranges._buffer, n, out.ranges_m.begin());
    if (out.has_intensities) std::copy_n(in.intensities._buffer, n, out.intensities.begin());
  } else {
    // Mirrored: beam i at angle t_i becomes beam n-1-i at -t_i, increasing again.
    out.angle_min_rad = -last;
    for (std::uint32_t i = 0; i < n; ++i) out.ranges_m[n - 1 - i] = in.ranges._buffer[i];
    if (out.has_intensities) {
      for (std::uint32_t i = 0; i < n; ++i) out.intensities[n - 1 - i] = in.intensities._buffer[i];
    }
  }
  return InputFault::kNone;
}

InputFault convert_odometry(const nav_msgs_msg_dds__Odometry_& in, const DdsParams& frames,
                            OdometrySample& out) noexcept {
  if (!eq(in.header.frame_id, frames.odom_frame_id) || !eq(in.child_frame_id, frames.base_frame_id)) {
    return InputFault::kWrongFrame;
  }
  const auto& p = in.pose.pose;
  const double yaw = quaternion_to_yaw(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w);
  const Cov3 cov = ros_to_cov3(in.pose.covariance);
  bool finite = std::isfinite(p.position.x) && std::isfinite(p.position.y) && std::isfinite(yaw) &&
                std::isfinite(in.twist.twist.linear.x) && std::isfinite(in.twist.twist.angular.z);
  for (double c : cov) finite = finite && std::isfinite(c);
  if (!finite) return InputFault::kNotFinite;
  out.stamp_ns = from_ros_time(in.header.stamp);
  out.odom_T_base = Pose2{p.position.x, p.position.y, yaw};
  out.vx_mps = in.twist.twist.linear.x;
  out.wz_radps = in.twist.twist.angular.z;
  out.pose_cov = cov;
  out.degraded = false;
  return InputFault::kNone;
}

struct DdsInputs::Impl {
  DdsParams params;
  double max_tilt_rad{0.1};
  Entity participant;
  dds_entity_t r_scan{0}, r_odom{0}, r_tf_static{0};
  std::optional<LaserMount> mount;
  DdsInputStats stats{};

  void poll_tf_static() noexcept {
    for (int k = 0; k < kMaxTfTakes; ++k) {
      void* s[1] = {nullptr};
      dds_sample_info_t info{};
      const dds_return_t n = dds_take(r_tf_static, s, &info, 1, 1);
      if (n <= 0) return;
      if (info.valid_data) {
        const auto& m = *static_cast<const tf2_msgs_msg_dds__TFMessage_*>(s[0]);
        for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
          const auto& t = m.transforms._buffer[i];
          if (!eq(t.header.frame_id, params.base_frame_id) || !eq(t.child_frame_id, params.laser_frame_id)) continue;
          const auto& tr = t.transform;
          auto lm = laser_mount_from_transform(tr.translation.x, tr.translation.y, tr.translation.z, tr.rotation.x,
                                               tr.rotation.y, tr.rotation.z, tr.rotation.w, max_tilt_rad);
          if (lm) {
            mount = *lm;
            ++stats.mounts;
          } else {
            ++stats.mounts_rejected;
          }
        }
      }
      dds_return_loan(r_tf_static, s, n);
    }
  }
};

DdsInputs::DdsInputs(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsInputs::~DdsInputs() = default;

tl::expected<std::unique_ptr<DdsInputs>, std::string> DdsInputs::create(const DdsParams& params,
                                                                       double max_mount_tilt_rad) {
  auto ns = normalize_ros_namespace(params.ros_namespace);
  if (!ns) return tl::make_unexpected("dds." + ns.error());
  auto impl = std::make_unique<Impl>();
  impl->params = params;
  impl->max_tilt_rad = max_mount_tilt_rad;
  auto pp = create_ros_participant(params.domain_id);
  if (!pp) return tl::make_unexpected(pp.error());
  impl->participant = std::move(*pp);
  const dds_entity_t participant = impl->participant.get();
  auto make_reader = [&](Topic t, const char* ros_name, const QosProfile& p, dds_entity_t& out)
      -> tl::expected<void, std::string> {
    const std::string name = dds_topic_name(*ns, ros_name);
    const dds_entity_t topic = dds_create_topic(participant, &ros_descriptor(t), name.c_str(), nullptr, nullptr);
    if (topic < 0) return tl::make_unexpected("dds_create_topic(" + name + ") failed: " + dds_strretcode(topic));
    Qos qos;
    fill_ros_qos(qos.get(), p, 0);
    out = dds_create_reader(participant, topic, qos.get(), nullptr);
    if (out < 0) return tl::make_unexpected("dds_create_reader(" + name + ") failed: " + dds_strretcode(out));
    return {};
  };
  tl::expected<void, std::string> ok;
  if (ok) ok = make_reader(Topic::kScan, "scan", kScanReader, impl->r_scan);
  if (ok) ok = make_reader(Topic::kOdom, "odom", kOdomReader, impl->r_odom);
  if (ok) ok = make_reader(Topic::kTf, "tf_static", kTfStaticReader, impl->r_tf_static);
  if (!ok) return tl::make_unexpected(ok.error());
  return std::unique_ptr<DdsInputs>(new DdsInputs(std::move(impl)));
}

bool DdsInputs::poll_scan(LaserScan& out) noexcept {
  Impl& m = *impl_;
  m.poll_tf_static();
  for (int k = 0; k < kMaxScanTakes; ++k) {
    void* s[1] = {nullptr};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(m.r_scan, s, &info, 1, 1);
    if (n <= 0) return false;
    bool got = false;
    if (info.valid_data) {
      const auto& scan = *static_cast<const sensor_msgs_msg_dds__LaserScan_*>(s[0]);
      if (!m.mount) {
        ++m.stats.scans_without_mount;
      } else if (!eq(scan.header.frame_id, m.params.laser_frame_id) ||
                 convert_scan(scan, *m.mount, out) != InputFault::kNone) {
        ++m.stats.scans_rejected;
      } else {
        out.sequence = static_cast<std::uint32_t>(m.stats.scans);
        ++m.stats.scans;
        got = true;
      }
    }
    dds_return_loan(m.r_scan, s, n);
    if (got) return true;
  }
  return false;
}

bool DdsInputs::poll_odometry(OdometrySample& out) noexcept {
  Impl& m = *impl_;
  for (int k = 0; k < kMaxOdomTakes; ++k) {
    void* s[1] = {nullptr};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(m.r_odom, s, &info, 1, 1);
    if (n <= 0) return false;
    bool got = false;
    if (info.valid_data) {
      if (convert_odometry(*static_cast<const nav_msgs_msg_dds__Odometry_*>(s[0]), m.params, out) == InputFault::kNone) {
        ++m.stats.odometry;
        got = true;
      } else {
        ++m.stats.odometry_rejected;
      }
    }
    dds_return_loan(m.r_odom, s, n);
    if (got) return true;
  }
  return false;
}

std::optional<LaserMount> DdsInputs::mount() const noexcept { return impl_->mount; }
DdsInputStats DdsInputs::stats() const noexcept { return impl_->stats; }

}  // namespace agriloc::dds
