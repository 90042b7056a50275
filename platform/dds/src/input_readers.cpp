#include "agriloc/dds/input_readers.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <span>
#include <stdexcept>
#include <utility>

#include "agriloc/bag/cdr.hpp"
#include "agriloc/bag/replay_source.hpp"
#include "agriloc/dds/wire.hpp"
#include "dds/ddsi/ddsi_serdata.h"

namespace agriloc::dds {
namespace {

namespace cdr = bag::cdr;

constexpr QosProfile kScanQos{false, false, 5};
constexpr QosProfile kOdomQos{false, false, 50};
constexpr QosProfile kTfQos{true, false, 100};
constexpr QosProfile kTfStaticQos{true, true, 100};
constexpr QosProfile kMapQos{true, true, 1};
constexpr int kMaxTakesPerCall = 100;  ///< = the deepest reader: a flood cannot hold a source thread
/// Largest serialized sample taken: a LaserScan of kMaxBeams ranges and intensities, or a
/// TFMessage of TfMessage::kCapacity transforms, with room to spare.
constexpr std::size_t kSampleBytes = 64 * 1024;
constexpr std::int64_t kStartupSliceNs = 100'000'000;

/// One serialized sample out of `reader` into `buf`.
enum class Took : std::uint8_t { kNone, kSample, kSkip, kOversize };
Took take_serialized(dds_entity_t reader, std::vector<std::uint8_t>& buf, std::span<const std::uint8_t>& out) noexcept {
  ddsi_serdata* sd = nullptr;
  dds_sample_info_t info{};
  if (dds_takecdr(reader, &sd, 1, &info, DDS_ANY_STATE) <= 0 || sd == nullptr) return Took::kNone;
  Took r = Took::kSkip;
  if (info.valid_data) {
    const std::uint32_t n = ddsi_serdata_size(sd);
    if (n > buf.size()) {
      r = Took::kOversize;
    } else {
      ddsi_serdata_to_ser(sd, 0, n, buf.data());
      out = {buf.data(), n};
      r = Took::kSample;
    }
  }
  ddsi_serdata_unref(sd);
  return r;
}

struct Endpoint {
  dds_entity_t reader{0};
  dds_entity_t waitset{0};
};

tl::expected<Endpoint, std::string> make_reader(dds_entity_t participant, const dds_topic_descriptor_t& desc,
                                                const std::string& name, const QosProfile& p, bool with_waitset,
                                                bool ignore_own_process = false) {
  const dds_entity_t topic = dds_create_topic(participant, &desc, name.c_str(), nullptr, nullptr);
  if (topic < 0) return tl::make_unexpected("dds: dds_create_topic(" + name + ") failed: " + dds_strretcode(topic));
  Qos qos;
  fill_ros_qos(qos.get(), p, 0);
  if (ignore_own_process) dds_qset_ignorelocal(qos.get(), DDS_IGNORELOCAL_PROCESS);
  Endpoint e;
  e.reader = dds_create_reader(participant, topic, qos.get(), nullptr);
  if (e.reader < 0) return tl::make_unexpected("dds: dds_create_reader(" + name + ") failed: " + dds_strretcode(e.reader));
  if (with_waitset) {
    e.waitset = dds_create_waitset(participant);
    const dds_entity_t cond = dds_create_readcondition(e.reader, DDS_ANY_STATE);
    if (e.waitset < 0 || cond < 0 || dds_waitset_attach(e.waitset, cond, 0) < 0)
      return tl::make_unexpected("dds: cannot create the waitset of " + name);
  }
  return e;
}

std::uint32_t matched(dds_entity_t reader) noexcept {
  dds_subscription_matched_status_t st{};
  if (dds_get_subscription_matched_status(reader, &st) < 0) return 0;
  return st.current_count;
}

bool waitset_wait(dds_entity_t ws, std::int64_t timeout_ns) noexcept {
  return dds_waitset_wait(ws, nullptr, 0, timeout_ns) > 0;
}

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string topic_of(const DdsParams& p, const std::string& ros_name) {
  auto ns = normalize_ros_namespace(p.ros_namespace);
  if (!ns) throw std::runtime_error("dds.ros_namespace: " + ns.error());
  return dds_topic_name(*ns, ros_name.c_str());
}

tl::expected<void, std::string> check_topic_name(const char* key, const std::string& name) {
  auto n = normalize_ros_namespace(name);  // the same token rules as a namespace
  if (!n || n->empty() || name.front() == '/')
    return tl::make_unexpected(std::string("dds.") + key + " '" + name +
                               "': not a relative ROS topic name ([A-Za-z0-9_] tokens separated by '/')");
  return {};
}

const dds_topic_descriptor_t& map_descriptor() {
  static const dds_topic_descriptor_t d = without_type_information(nav_msgs_msg_dds__OccupancyGrid__desc);
  return d;
}

bool pose_finite(const Pose2& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw); }

}  // namespace

tl::expected<Entity, std::string> create_input_participant(const DdsParams& params) {
  return create_ros_participant(params.domain_id);
}

// ---- ScanReader ---------------------------------------------------------------
struct ScanReader::Impl {
  DdsParams params;
  Endpoint scan;
  Endpoint tf_static;
  std::vector<std::uint8_t> buf = std::vector<std::uint8_t>(kSampleBytes);
  std::unique_ptr<cdr::LaserScanMsg> msg = std::make_unique<cdr::LaserScanMsg>();
  std::unique_ptr<cdr::TfMessage> tf = std::make_unique<cdr::TfMessage>();
  LaserMount mount{};
  bag::Transform3 mount3{};
  std::uint32_t sequence{0};
};

ScanReader::ScanReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ScanReader::~ScanReader() = default;

tl::expected<std::unique_ptr<ScanReader>, std::string> ScanReader::create(dds_entity_t participant,
                                                                        const DdsParams& params) {
  if (auto ok = check_topic_name("scan_topic", params.scan_topic); !ok) return tl::make_unexpected(ok.error());
  auto impl = std::make_unique<Impl>();
  impl->params = params;
  const std::string name = topic_of(params, params.scan_topic);
  auto s = make_reader(participant, ros_descriptor(Topic::kScan), name, kScanQos, true);
  if (!s) return tl::make_unexpected(s.error());
  impl->scan = *s;
  auto t = make_reader(participant, ros_descriptor(Topic::kTf), topic_of(params, "tf_static"), kTfStaticQos, false);
  if (!t) return tl::make_unexpected(t.error());
  impl->tf_static = *t;
  std::unique_ptr<ScanReader> r(new ScanReader(std::move(impl)));
  r->topic_ = name;
  return r;
}

tl::expected<LaserMount, std::string> ScanReader::wait_for_mount(double timeout_s) {
  Impl& m = *impl_;
  const std::int64_t deadline = steady_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  char secs[32];
  std::snprintf(secs, sizeof secs, "%.1f", timeout_s);
  if (m.params.laser_frame_id.empty()) {
    // The frame of the first scan that decodes (nav2_amcl takes the scan's frame).
    std::span<const std::uint8_t> payload;
    while (m.params.laser_frame_id.empty()) {
      const Took k = take_serialized(m.scan.reader, m.buf, payload);
      if (k == Took::kSample && cdr::decode(payload, *m.msg) == cdr::DecodeError::kOk &&
          !m.msg->header.frame_id.view().empty()) {
        m.params.laser_frame_id = std::string(m.msg->header.frame_id.view());
        break;
      }
      if (k != Took::kNone) continue;
      const std::int64_t now = steady_ns();
      if (now >= deadline)
        return tl::make_unexpected("dds: no LaserScan on " + topic_ + " within " + secs + " s (" +
                                   std::to_string(matched(m.scan.reader)) +
                                   " publishers matched) to learn the laser frame from (dds.laser_frame_id is "
                                   "empty): is the laser driver running? Or set dds.laser_frame_id");
      (void)waitset_wait(m.scan.waitset, std::min<std::int64_t>(deadline - now, kStartupSliceNs));
    }
  }
  const std::string& base = m.params.base_frame_id;
  const std::string& laser = m.params.laser_frame_id;
  const std::string topic = topic_of(m.params, "tf_static");
  if (base == laser) return LaserMount{};
  // child -> (parent, parent_T_child), as tf2 keeps static transforms.
  std::vector<std::pair<std::string, std::pair<std::string, bag::Transform3>>> statics;
  auto resolve = [&]() -> std::optional<bag::Transform3> {
    bag::Transform3 base_T{};
    std::string f = laser;
    for (std::size_t depth = 0; depth <= statics.size(); ++depth) {
      const auto it = std::find_if(statics.begin(), statics.end(), [&](const auto& s) { return s.first == f; });
      if (it == statics.end()) return std::nullopt;
      base_T = bag::compose(it->second.second, base_T);
      f = it->second.first;
      if (f == base) return base_T;
    }
    return std::nullopt;
  };
  for (;;) {
    std::span<const std::uint8_t> payload;
    bool any = false;
    for (Took k; (k = take_serialized(m.tf_static.reader, m.buf, payload)) != Took::kNone;) {
      if (k != Took::kSample || cdr::decode(payload, *m.tf) != cdr::DecodeError::kOk) continue;
      any = true;
      for (std::size_t i = 0; i < m.tf->size; ++i) {
        const cdr::TransformStampedMsg& t = m.tf->transforms[i];
        std::string child(t.child_frame_id.view());
        std::pair<std::string, bag::Transform3> entry{std::string(t.header.frame_id.view()),
                                                      bag::Transform3{t.translation, t.rotation}};
        const auto it = std::find_if(statics.begin(), statics.end(), [&](const auto& s) { return s.first == child; });
        if (it == statics.end()) statics.emplace_back(std::move(child), std::move(entry));
        else it->second = std::move(entry);
      }
    }
    if (any) {
      if (const auto b = resolve()) {
        const bag::Transform3& x = *b;
        auto lm = laser_mount_from_transform(x.t.x, x.t.y, x.t.z, x.q.x, x.q.y, x.q.z, x.q.w,
                                             m.params.max_laser_tilt_rad);
        if (!lm) return tl::make_unexpected("dds: " + topic + " " + base + " -> " + laser + ": " + lm.error());
        m.mount = *lm;
        m.mount3 = x;
        return m.mount;
      }
    }
    const std::int64_t now = steady_ns();
    if (now >= deadline) break;
    dds_sleepfor(std::min<std::int64_t>(deadline - now, kStartupSliceNs / 4));
  }
  std::string seen;
  for (const auto& s : statics) seen += (seen.empty() ? "" : ", ") + s.second.first + " -> " + s.first;
  return tl::make_unexpected("dds: no " + base + " -> " + laser + " transform on " + topic + " within " + secs +
                             " s (" + std::to_string(matched(m.tf_static.reader)) + " publishers matched; " +
                             (seen.empty() ? std::string("nothing received") : "received " + seen) +
                             "): start robot_state_publisher or a static_transform_publisher for the laser, or "
                             "set dds.base_frame_id / dds.laser_frame_id to the frames your robot uses");
}

const std::string& ScanReader::laser_frame() const noexcept { return impl_->params.laser_frame_id; }

void ScanReader::check_tf_static() noexcept {
  Impl& m = *impl_;
  std::span<const std::uint8_t> payload;
  for (int k = 0; k < kMaxTakesPerCall; ++k) {
    const Took t = take_serialized(m.tf_static.reader, m.buf, payload);
    if (t == Took::kNone) return;
    if (t != Took::kSample || cdr::decode(payload, *m.tf) != cdr::DecodeError::kOk) continue;
    for (std::size_t i = 0; i < m.tf->size; ++i) {
      const cdr::TransformStampedMsg& x = m.tf->transforms[i];
      if (x.child_frame_id.view() != m.params.laser_frame_id || x.header.frame_id.view() != m.params.base_frame_id)
        continue;
      const double d = std::abs(x.translation.x - m.mount3.t.x) + std::abs(x.translation.y - m.mount3.t.y) +
                       std::abs(x.translation.z - m.mount3.t.z) +
                       (1.0 - std::abs(x.rotation.x * m.mount3.q.x + x.rotation.y * m.mount3.q.y +
                                       x.rotation.z * m.mount3.q.z + x.rotation.w * m.mount3.q.w));
      if (d > 1e-6) stats_.mounts_changed.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

bool ScanReader::wait(std::int64_t timeout_ns) noexcept { return waitset_wait(impl_->scan.waitset, timeout_ns); }

bool ScanReader::take(LaserScan& out) noexcept {
  Impl& m = *impl_;
  check_tf_static();
  std::span<const std::uint8_t> payload;
  for (int k = 0; k < kMaxTakesPerCall; ++k) {
    const Took t = take_serialized(m.scan.reader, m.buf, payload);
    if (t == Took::kNone) return false;
    if (t == Took::kSkip) continue;
    if (t == Took::kOversize || cdr::decode(payload, *m.msg) != cdr::DecodeError::kOk) {
      stats_.undecodable.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    const cdr::LaserScanMsg& s = *m.msg;
    if (s.header.frame_id.view() != m.params.laser_frame_id) {
      stats_.wrong_frame.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    if (!std::isfinite(s.angle_min) || !std::isfinite(s.angle_increment) || !(s.angle_increment > 0.0F) ||
        s.ranges_size == 0) {
      stats_.invalid.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    cdr::to_laser_scan(s, m.sequence++, out);
    if (m.mount.upside_down) {
      // Mirrored: beam i at angle t_i becomes beam n-1-i at -t_i, increasing again.
      const auto n = static_cast<std::ptrdiff_t>(out.count);
      std::reverse(out.ranges_m.begin(), out.ranges_m.begin() + n);
      if (out.has_intensities) std::reverse(out.intensities.begin(), out.intensities.begin() + n);
      out.angle_min_rad = -(out.angle_min_rad + static_cast<double>(n - 1) * out.angle_increment_rad);
    }
    stats_.taken.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  return false;
}

std::uint32_t ScanReader::matched_writers() const noexcept { return matched(impl_->scan.reader); }
void ScanReader::append_readers(std::vector<dds_entity_t>& out) const {
  out.push_back(impl_->scan.reader);
  out.push_back(impl_->tf_static.reader);
}

// ---- OdomReader ---------------------------------------------------------------
struct OdomReader::Impl {
  DdsParams params;
  bool from_tf{false};
  Endpoint ep;
  std::vector<std::uint8_t> buf = std::vector<std::uint8_t>(kSampleBytes);
  std::unique_ptr<cdr::OdometryMsg> odom = std::make_unique<cdr::OdometryMsg>();
  std::unique_ptr<cdr::TfMessage> tf = std::make_unique<cdr::TfMessage>();
  OdometrySample prev{};
  bool have_prev{false};

  /// The odom -> base transform of one TFMessage; false if it has none.
  bool from_tf_message(OdometrySample& out) const noexcept {
    for (std::size_t i = 0; i < tf->size; ++i) {
      const cdr::TransformStampedMsg& t = tf->transforms[i];
      if (t.header.frame_id.view() != params.odom_frame_id || t.child_frame_id.view() != params.base_frame_id)
        continue;
      out = OdometrySample{};
      out.stamp_ns = t.header.stamp_ns();
      out.odom_T_base = Pose2{t.translation.x, t.translation.y, cdr::yaw_of(t.rotation)};
      return true;
    }
    return false;
  }
};

OdomReader::OdomReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
OdomReader::~OdomReader() = default;

tl::expected<std::unique_ptr<OdomReader>, std::string> OdomReader::create(dds_entity_t participant,
                                                                        const DdsParams& params, bool from_tf,
                                                                        bool tf_from_own_process) {
  if (!from_tf) {
    if (auto ok = check_topic_name("odom_topic", params.odom_topic); !ok) return tl::make_unexpected(ok.error());
  }
  auto impl = std::make_unique<Impl>();
  impl->params = params;
  impl->from_tf = from_tf;
  const std::string name = topic_of(params, from_tf ? std::string("tf") : params.odom_topic);
  // rt/tf: not agrilocd's own map -> odom (Cyclone writers of this process are ignored).
  auto e = from_tf ? make_reader(participant, ros_descriptor(Topic::kTf), name, kTfQos, true, !tf_from_own_process)
                   : make_reader(participant, ros_descriptor(Topic::kOdom), name, kOdomQos, true);
  if (!e) return tl::make_unexpected(e.error());
  impl->ep = *e;
  std::unique_ptr<OdomReader> r(new OdomReader(std::move(impl)));
  r->topic_ = name;
  return r;
}

bool OdomReader::wait(std::int64_t timeout_ns) noexcept { return waitset_wait(impl_->ep.waitset, timeout_ns); }

bool OdomReader::take(OdometrySample& out) noexcept {
  Impl& m = *impl_;
  std::span<const std::uint8_t> payload;
  for (int k = 0; k < kMaxTakesPerCall; ++k) {
    const Took t = take_serialized(m.ep.reader, m.buf, payload);
    if (t == Took::kNone) return false;
    if (t == Took::kSkip) continue;
    if (t == Took::kOversize) {
      stats_.undecodable.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    OdometrySample s{};
    if (m.from_tf) {
      if (cdr::decode(payload, *m.tf) != cdr::DecodeError::kOk) {
        stats_.undecodable.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (!m.from_tf_message(s)) {
        stats_.ignored.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (!pose_finite(s.odom_T_base) || (m.have_prev && s.stamp_ns <= m.prev.stamp_ns)) {
        stats_.invalid.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (m.have_prev) {
        // Twist by finite difference, in the base frame.
        const double dt = static_cast<double>(s.stamp_ns - m.prev.stamp_ns) * 1e-9;
        const Pose2 step = m.prev.odom_T_base.between(s.odom_T_base);
        s.vx_mps = step.x / dt;
        s.wz_radps = step.yaw / dt;
      }
    } else {
      if (cdr::decode(payload, *m.odom) != cdr::DecodeError::kOk) {
        stats_.undecodable.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      const cdr::OdometryMsg& o = *m.odom;
      if (o.header.frame_id.view() != m.params.odom_frame_id || o.child_frame_id.view() != m.params.base_frame_id) {
        stats_.wrong_frame.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      s.stamp_ns = o.header.stamp_ns();
      s.odom_T_base = Pose2{o.position.x, o.position.y, cdr::yaw_of(o.orientation)};
      s.vx_mps = o.linear.x;
      s.wz_radps = o.angular.z;
      s.pose_cov = ros_to_cov3(o.pose_covariance);
      bool finite = pose_finite(s.odom_T_base) && std::isfinite(s.vx_mps) && std::isfinite(s.wz_radps);
      for (const double c : s.pose_cov) finite = finite && std::isfinite(c);
      if (!finite) {
        stats_.invalid.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
    }
    m.prev = s;
    m.have_prev = true;
    out = s;
    stats_.taken.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  return false;
}

std::uint32_t OdomReader::matched_writers() const noexcept { return matched(impl_->ep.reader); }
void OdomReader::append_readers(std::vector<dds_entity_t>& out) const { out.push_back(impl_->ep.reader); }

// ---- map ------------------------------------------------------------------------
tl::expected<OccupancyGrid, std::string> grid_from_message(const nav_msgs_msg_dds__OccupancyGrid_& m,
                                                           std::int64_t max_cells) {
  const auto& info = m.info;
  const std::int64_t cells = static_cast<std::int64_t>(info.width) * static_cast<std::int64_t>(info.height);
  if (info.width == 0 || info.height == 0) return tl::make_unexpected(std::string("info.width / info.height is 0"));
  if (cells > max_cells)
    return tl::make_unexpected("info.width x info.height = " + std::to_string(cells) + " cells, more than map.max_cells " +
                               std::to_string(max_cells));
  if (!std::isfinite(info.resolution) || !(info.resolution > 0.0F))
    return tl::make_unexpected("info.resolution " + std::to_string(info.resolution) + " is not a positive number");
  if (static_cast<std::int64_t>(m.data._length) != cells || (cells > 0 && m.data._buffer == nullptr))
    return tl::make_unexpected("data has " + std::to_string(m.data._length) + " cells, width x height is " +
                               std::to_string(cells));
  const auto& o = info.origin;
  const Pose2 origin{o.position.x, o.position.y,
                     quaternion_to_yaw(o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w)};
  if (!pose_finite(origin)) return tl::make_unexpected(std::string("info.origin is not finite"));
  OccupancyGrid g(static_cast<int>(info.width), static_cast<int>(info.height), static_cast<double>(info.resolution),
                  origin);
  auto& d = g.data();
  for (std::size_t i = 0; i < d.size(); ++i) {
    const std::int8_t v = m.data._buffer[i];
    d[i] = v >= 0 && v <= 100 ? v : OccupancyGrid::kUnknown;
  }
  return g;
}

tl::expected<OccupancyGrid, std::string> receive_map(dds_entity_t participant, const DdsParams& params,
                                                     double timeout_s, std::int64_t max_cells) {
  if (auto ok = check_topic_name("map_topic", params.map_topic); !ok) return tl::make_unexpected(ok.error());
  const std::string name = topic_of(params, params.map_topic);
  auto e = make_reader(participant, map_descriptor(), name, kMapQos, true);
  if (!e) return tl::make_unexpected(e.error());
  struct Cleanup {
    Endpoint ep;
    ~Cleanup() {
      if (ep.waitset > 0) dds_delete(ep.waitset);
      if (ep.reader > 0) dds_delete(ep.reader);
    }
  } cleanup{*e};
  const std::int64_t deadline = steady_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  for (;;) {
    void* s[1] = {nullptr};
    dds_sample_info_t info{};
    const dds_return_t n = dds_take(e->reader, s, &info, 1, 1);
    if (n > 0) {
      tl::expected<OccupancyGrid, std::string> g = tl::make_unexpected(std::string());
      const bool valid = info.valid_data;
      if (valid) g = grid_from_message(*static_cast<const nav_msgs_msg_dds__OccupancyGrid_*>(s[0]), max_cells);
      dds_return_loan(e->reader, s, n);
      if (valid) {
        if (!g) return tl::make_unexpected("dds: map on " + name + ": " + g.error());
        return g;
      }
    }
    const std::int64_t now = steady_ns();
    if (now >= deadline) break;
    (void)waitset_wait(e->waitset, std::min<std::int64_t>(deadline - now, kStartupSliceNs));
  }
  char secs[32];
  std::snprintf(secs, sizeof secs, "%.1f", timeout_s);
  return tl::make_unexpected("dds: no map on " + name + " within " + secs + " s (dds.input_wait_s; " +
                             std::to_string(matched(e->reader)) +
                             " publishers matched): is map_server running and active (nav2's lifecycle manager "
                             "activates it)? Or set dds.map_from_topic: false and map.yaml");
}

}  // namespace agriloc::dds
