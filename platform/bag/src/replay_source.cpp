#include "agriloc/bag/replay_source.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

namespace agriloc::bag {
namespace {

constexpr const char* kLaserScan = "sensor_msgs/msg/LaserScan";
constexpr const char* kOdometry = "nav_msgs/msg/Odometry";
constexpr const char* kTfMessage = "tf2_msgs/msg/TFMessage";
constexpr const char* kImu = "sensor_msgs/msg/Imu";

/// tf2 frame ids carry no leading slash; ROS 1 conversions often do.
std::string_view frame(std::string_view f) {
  while (!f.empty() && f.front() == '/') f.remove_prefix(1);
  return f;
}

cdr::Quaternion qmul(const cdr::Quaternion& a, const cdr::Quaternion& b) {
  return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

cdr::Vector3 rotate(const cdr::Quaternion& q, const cdr::Vector3& v) {
  const cdr::Quaternion p{v.x, v.y, v.z, 0.0};
  const cdr::Quaternion c{-q.x, -q.y, -q.z, q.w};
  const cdr::Quaternion r = qmul(qmul(q, p), c);
  return {r.x, r.y, r.z};
}

cdr::Quaternion normalized(const cdr::Quaternion& q) {
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (!(n > 0.0) || !std::isfinite(n)) return {};
  return {q.x / n, q.y / n, q.z / n, q.w / n};
}

std::string seconds(StampNs t) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6f", ns_to_seconds(t));
  return buf;
}

}  // namespace

Transform3 compose(const Transform3& a_T_b, const Transform3& b_T_c) noexcept {
  const cdr::Vector3 r = rotate(a_T_b.q, b_T_c.t);
  return {{a_T_b.t.x + r.x, a_T_b.t.y + r.y, a_T_b.t.z + r.z}, normalized(qmul(a_T_b.q, b_T_c.q))};
}

Pose2 project_mount(const Transform3& base_T_laser, bool& mirrored) noexcept {
  const cdr::Quaternion q = normalized(base_T_laser.q);
  const cdr::Vector3 x_axis = rotate(q, {1.0, 0.0, 0.0});
  const cdr::Vector3 z_axis = rotate(q, {0.0, 0.0, 1.0});
  mirrored = z_axis.z < 0.0;
  return {base_T_laser.t.x, base_T_laser.t.y, std::atan2(x_axis.y, x_axis.x)};
}

BagReplaySource::BagReplaySource(const std::string& path, BagReplayOptions options)
    : path_(path), options_(std::move(options)), reader_(path) {
  // Topics and their types (MCAP channels appear while reading).
  std::vector<std::pair<TopicInfo, std::int64_t>> topics;
  {
    BagReader bag(path);
    BagMessage m;
    std::vector<std::int64_t> counts;
    while (bag.next(m)) {
      if (m.topic >= counts.size()) counts.resize(m.topic + 1, 0);
      ++counts[m.topic];
    }
    for (std::size_t i = 0; i < bag.topics().size(); ++i) topics.emplace_back(bag.topics()[i], counts[i]);
  }
  auto find = [&](const std::string& name) -> const std::pair<TopicInfo, std::int64_t>* {
    for (const auto& t : topics) {
      if (t.first.name == name) return &t;
    }
    return nullptr;
  };
  auto list_of = [&](const char* type) {
    std::string s;
    for (const auto& t : topics) {
      if (t.first.type == type) s += (s.empty() ? "" : ", ") + t.first.name;
    }
    return s.empty() ? std::string("none") : s;
  };

  // Scan topic.
  if (options_.scan_topic.empty()) {
    if (const auto* t = find("/scan"); t != nullptr && t->first.type == kLaserScan) {
      scan_topic_ = "/scan";
    } else {
      std::vector<std::string> scans;
      for (const auto& topic : topics) {
        if (topic.first.type == kLaserScan) scans.push_back(topic.first.name);
      }
      if (scans.size() != 1) {
        throw BagError(BagErrc::kFormat, path + ": " + (scans.empty() ? "no sensor_msgs/msg/LaserScan topic"
                                                                       : "several LaserScan topics (" +
                                                                             list_of(kLaserScan) +
                                                                             "): choose one with --scan-topic"));
      }
      scan_topic_ = scans.front();
    }
  } else {
    scan_topic_ = options_.scan_topic;
    const auto* t = find(scan_topic_);
    if (t == nullptr) {
      throw BagError(BagErrc::kFormat,
                     path + ": no topic " + scan_topic_ + " (LaserScan topics: " + list_of(kLaserScan) + ")");
    }
    if (t->first.type != kLaserScan) {
      throw BagError(BagErrc::kFormat, path + ": topic " + scan_topic_ + " is " + t->first.type + ", not " + kLaserScan);
    }
  }
  scan_count_ = find(scan_topic_)->second;
  if (scan_count_ == 0) throw BagError(BagErrc::kFormat, path + ": topic " + scan_topic_ + " has no messages");

  // Odometry topic.
  if (options_.odom_topic.empty()) {
    if (const auto* t = find("/odom"); t != nullptr && t->first.type == kOdometry) {
      odom_topic_ = "/odom";
    } else if (const auto* tf = find("/tf"); tf != nullptr && tf->first.type == kTfMessage) {
      odom_topic_ = "/tf";
    } else {
      throw BagError(BagErrc::kFormat, path + ": no odometry: neither /odom (nav_msgs/msg/Odometry) nor /tf; "
                                              "Odometry topics: " + list_of(kOdometry) + " (choose with --odom-topic)");
    }
  } else {
    odom_topic_ = options_.odom_topic;
    const auto* t = find(odom_topic_);
    if (t == nullptr) throw BagError(BagErrc::kFormat, path + ": no topic " + odom_topic_);
    if (t->first.type != kOdometry && t->first.type != kTfMessage) {
      throw BagError(BagErrc::kFormat, path + ": topic " + odom_topic_ + " is " + t->first.type + ", not " +
                                           kOdometry + " or " + kTfMessage);
    }
  }
  odom_from_tf_ = find(odom_topic_)->first.type == kTfMessage;
  if (!options_.imu_topic.empty()) {
    const auto* t = find(options_.imu_topic);
    if (t == nullptr) {
      throw BagError(BagErrc::kFormat, path + ": no topic " + options_.imu_topic + " (Imu topics: " + list_of(kImu) + ")");
    }
    if (t->first.type != kImu) {
      throw BagError(BagErrc::kFormat, path + ": topic " + options_.imu_topic + " is " + t->first.type + ", not " + kImu);
    }
  }
  if (odom_from_tf_ && options_.base_frame.empty()) options_.base_frame = "base_link";

  // Odometry samples and static transforms.
  {
    BagReader bag(path);
    BagMessage m;
    auto odom_msg = std::make_unique<cdr::OdometryMsg>();
    auto tf_msg = std::make_unique<cdr::TfMessage>();
    auto imu_msg = std::make_unique<cdr::ImuMsg>();
    while (bag.next(m)) {
      const TopicInfo& t = bag.topics()[m.topic];
      if (!options_.imu_topic.empty() && t.name == options_.imu_topic) {
        const cdr::DecodeError e = cdr::decode(m.data, *imu_msg);
        if (e != cdr::DecodeError::kOk) {
          fault(stats_.bad_imu, t.name, m.log_time_ns, cdr::to_string(e));
          continue;
        }
        imu_.push_back({imu_msg->header.stamp_ns(), imu_msg->angular_velocity.z});
        continue;
      }
      if (t.name == scan_topic_ && laser_frame_.empty()) {
        if (cdr::decode(m.data, msg_) == cdr::DecodeError::kOk) {
          laser_frame_ = std::string(frame(msg_.header.frame_id.view()));
        }
        continue;
      }
      if (t.name == odom_topic_ && !odom_from_tf_) {
        const cdr::DecodeError e = cdr::decode(m.data, *odom_msg);
        if (e != cdr::DecodeError::kOk) {
          fault(stats_.bad_odometry, t.name, m.log_time_ns, cdr::to_string(e));
          continue;
        }
        if (options_.base_frame.empty()) options_.base_frame = std::string(frame(odom_msg->child_frame_id.view()));
        OdomPoint p;
        p.stamp_ns = odom_msg->header.stamp_ns();
        p.pose = {odom_msg->position.x, odom_msg->position.y, cdr::yaw_of(odom_msg->orientation)};
        p.vx = odom_msg->linear.x;
        p.wz = odom_msg->angular.z;
        const auto& c = odom_msg->pose_covariance;
        p.cov = {c[0], c[1], c[5], c[6], c[7], c[11], c[30], c[31], c[35]};
        odom_.push_back(p);
      } else if (t.type == kTfMessage && (t.name == odom_topic_ || t.name == "/tf_static")) {
        const cdr::DecodeError e = cdr::decode(m.data, *tf_msg);
        if (e != cdr::DecodeError::kOk) {
          fault(stats_.bad_odometry, t.name, m.log_time_ns, cdr::to_string(e));
          continue;
        }
        for (std::size_t i = 0; i < tf_msg->size; ++i) {
          const cdr::TransformStampedMsg& x = tf_msg->transforms[i];
          const std::string_view parent = frame(x.header.frame_id.view());
          const std::string_view child = frame(x.child_frame_id.view());
          if (t.name == "/tf_static") {
            const Transform3 tr{x.translation, x.rotation};
            auto it = std::find_if(statics_.begin(), statics_.end(), [&](const auto& s) { return s.first == child; });
            if (it == statics_.end()) {
              statics_.push_back({std::string(child), {std::string(parent), tr}});
            } else {
              it->second = {std::string(parent), tr};
            }
          } else if (parent == options_.odom_frame && child == options_.base_frame) {
            OdomPoint p;
            p.stamp_ns = x.header.stamp_ns();
            p.pose = {x.translation.x, x.translation.y, cdr::yaw_of(x.rotation)};
            odom_.push_back(p);
          }
        }
      }
    }
  }
  if (options_.base_frame.empty()) options_.base_frame = "base_link";
  if (!laser_frame_.empty()) resolve_mount(laser_frame_);
  std::stable_sort(odom_.begin(), odom_.end(),
                   [](const OdomPoint& a, const OdomPoint& b) { return a.stamp_ns < b.stamp_ns; });
  if (!options_.imu_topic.empty()) {
    std::stable_sort(imu_.begin(), imu_.end(), [](const ImuPoint& a, const ImuPoint& b) { return a.stamp_ns < b.stamp_ns; });
    if (imu_.size() < 2) {
      throw BagError(BagErrc::kFormat, path + ": fewer than two decodable Imu messages on " + options_.imu_topic);
    }
    apply_imu_heading();
  }
  if (odom_.empty()) {
    throw BagError(BagErrc::kFormat,
                   path + ": no odometry on " + odom_topic_ +
                       (odom_from_tf_ ? " (no " + options_.odom_frame + " -> " + options_.base_frame + " transform)"
                                      : std::string(" (no decodable nav_msgs/msg/Odometry)")) +
                       (stats_.first_fault.empty() ? "" : "; first fault: " + stats_.first_fault));
  }
}

double BagReplaySource::imu_yaw_change(StampNs a, StampNs b) const noexcept {
  // Trapezoid integral of wz over [a, b], wz linear between IMU samples and held
  // constant beyond the first and last.
  auto wz_at = [&](StampNs t) {
    if (t <= imu_.front().stamp_ns) return imu_.front().wz;
    if (t >= imu_.back().stamp_ns) return imu_.back().wz;
    const auto it = std::lower_bound(imu_.begin(), imu_.end(), t,
                                     [](const ImuPoint& p, StampNs s) { return p.stamp_ns < s; });
    const ImuPoint& hi = *it;
    const ImuPoint& lo = *(it - 1);
    if (hi.stamp_ns == lo.stamp_ns) return hi.wz;
    const double u = static_cast<double>(t - lo.stamp_ns) / static_cast<double>(hi.stamp_ns - lo.stamp_ns);
    return lo.wz + u * (hi.wz - lo.wz);
  };
  double sum = 0.0;
  StampNs t = a;
  double w = wz_at(a);
  auto it = std::upper_bound(imu_.begin(), imu_.end(), a, [](StampNs s, const ImuPoint& p) { return s < p.stamp_ns; });
  for (; it != imu_.end() && it->stamp_ns < b; ++it) {
    sum += 0.5 * (w + it->wz) * ns_to_seconds(it->stamp_ns - t);
    t = it->stamp_ns;
    w = it->wz;
  }
  const double wb = wz_at(b);
  sum += 0.5 * (w + wb) * ns_to_seconds(b - t);
  return sum;
}

void BagReplaySource::apply_imu_heading() noexcept {
  // Wheel odometry keeps its body-frame steps; the heading of each step comes
  // from the gyro: q_k = q_{k-1} * (dx, dy, integral of wz over the step).
  if (odom_.size() < 2) return;
  Pose2 prev_wheel = odom_.front().pose;
  for (std::size_t k = 1; k < odom_.size(); ++k) {
    const Pose2 wheel = odom_[k].pose;
    const Pose2 step = prev_wheel.between(wheel);
    const double dyaw = imu_yaw_change(odom_[k - 1].stamp_ns, odom_[k].stamp_ns);
    odom_[k].pose = odom_[k - 1].pose * Pose2{step.x, step.y, dyaw};
    prev_wheel = wheel;
  }
}

void BagReplaySource::fault(std::int64_t& counter, const std::string& topic, StampNs t, const char* why) {
  ++counter;
  if (stats_.first_fault.empty()) stats_.first_fault = topic + " at " + seconds(t) + " s: " + why;
}

void BagReplaySource::resolve_mount(const std::string& laser_frame) {
  if (laser_frame == options_.base_frame) {
    base_T_laser_ = Pose2{0.0, 0.0, 0.0};
    return;
  }
  // Walk from the laser up its static parents until the base frame.
  Transform3 base_T = {};  // accumulates parent_T_laser as we go up
  std::string f = laser_frame;
  for (std::size_t depth = 0; depth < statics_.size() + 1; ++depth) {
    const auto it = std::find_if(statics_.begin(), statics_.end(), [&](const auto& s) { return s.first == f; });
    if (it == statics_.end()) return;  // not linked: the caller keeps its configured mount
    base_T = compose(it->second.second, base_T);
    f = it->second.first;
    if (f == options_.base_frame) {
      base_T_laser_ = project_mount(base_T, mirrored_);
      return;
    }
  }
}

bool BagReplaySource::odometry_at(StampNs t, OdometrySample& out) const {
  if (t < odom_.front().stamp_ns || t > odom_.back().stamp_ns) return false;
  const auto it = std::lower_bound(odom_.begin(), odom_.end(), t,
                                   [](const OdomPoint& p, StampNs s) { return p.stamp_ns < s; });
  out.stamp_ns = t;
  out.degraded = false;
  if (it->stamp_ns == t || it == odom_.begin()) {
    out.odom_T_base = it->pose;
    out.vx_mps = it->vx;
    out.wz_radps = it->wz;
    out.pose_cov = it->cov;
    return true;
  }
  const OdomPoint& b = *it;
  const OdomPoint& a = *(it - 1);
  const double u = static_cast<double>(t - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  out.odom_T_base = {a.pose.x + u * (b.pose.x - a.pose.x), a.pose.y + u * (b.pose.y - a.pose.y),
                     normalize_angle(a.pose.yaw + u * angle_diff(b.pose.yaw, a.pose.yaw))};
  out.vx_mps = a.vx + u * (b.vx - a.vx);
  out.wz_radps = a.wz + u * (b.wz - a.wz);
  for (std::size_t i = 0; i < out.pose_cov.size(); ++i) out.pose_cov[i] = a.cov[i] + u * (b.cov[i] - a.cov[i]);
  return true;
}

bool BagReplaySource::next(OdometrySample& odom, LaserScan& scan) {
  BagMessage m;
  while (reader_.next(m)) {
    const TopicInfo& t = reader_.topics()[m.topic];
    if (t.name != scan_topic_ || t.type != kLaserScan) continue;
    const cdr::DecodeError e = cdr::decode(m.data, msg_);
    if (e != cdr::DecodeError::kOk) {
      fault(stats_.bad_scans, t.name, m.log_time_ns, cdr::to_string(e));
      continue;
    }
    cdr::to_laser_scan(msg_, sequence_++, scan);
    if (mirrored_ && scan.count > 0) {
      const auto n = static_cast<std::size_t>(scan.count);
      std::reverse(scan.ranges_m.begin(), scan.ranges_m.begin() + static_cast<std::ptrdiff_t>(n));
      if (scan.has_intensities) {
        std::reverse(scan.intensities.begin(), scan.intensities.begin() + static_cast<std::ptrdiff_t>(n));
      }
      scan.angle_min_rad = -(scan.angle_min_rad + static_cast<double>(n - 1) * scan.angle_increment_rad);
    }
    if (!odometry_at(scan.stamp_ns, odom)) {
      ++stats_.skipped_no_odometry;
      continue;
    }
    ++stats_.scans;
    return true;
  }
  return false;
}

}  // namespace agriloc::bag
