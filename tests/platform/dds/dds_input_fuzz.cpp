// Fuzzes what arrives from the network or the configuration: rt/initialpose contents
// through InitialPoseFilter (any bit pattern of doubles, any frame id, any receive time),
// and ROS namespaces through normalize_ros_namespace. Invariants: an accepted pose is finite,
// inside the bounds, with non-negative variances; a normalised namespace never starts or
// ends with '/' and normalises to itself.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "agriloc/dds/initial_pose.hpp"
#include "agriloc/dds/wire.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace agriloc;
  using namespace agriloc::dds;
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  auto ns = normalize_ros_namespace(text);
  if (ns) {
    check(ns->empty() || (ns->front() != '/' && ns->back() != '/'));
    auto again = normalize_ros_namespace(*ns);
    check(again && *again == *ns);
    check(dds_topic_name(*ns, "amcl_pose").rfind("rt/", 0) == 0);
  } else {
    check(!ns.error().empty());
  }

  // Structured interpretation: 43 doubles (3 position, 4 orientation, 36 covariance),
  // one int64 receive time, the rest is the frame id.
  static DdsParams params;
  static InitialPoseFilter filter(params, MapBounds{-50.0, -50.0, 50.0, 50.0});
  InitialPoseMsg m;
  double values[43] = {};
  std::size_t off = 0;
  for (double& v : values) {
    if (off + sizeof(double) > size) break;
    std::memcpy(&v, data + off, sizeof(double));
    off += sizeof(double);
  }
  std::int64_t receive_ns = 0;
  if (off + sizeof receive_ns <= size) {
    std::memcpy(&receive_ns, data + off, sizeof receive_ns);
    off += sizeof receive_ns;
  }
  // A valid-looking message half of the time, so the deeper checks are reached.
  if ((data[0] & 1U) != 0U) {
    values[3] = values[4] = values[5] = 0.0;
    values[6] = 1.0;
    m.frame_id = "map";
  } else {
    m.frame_id = text.substr(std::min(off, size));
  }
  std::memcpy(m.position.data(), values, sizeof(double) * 3);
  std::memcpy(m.orientation.data(), values + 3, sizeof(double) * 4);
  std::memcpy(m.covariance.data(), values + 7, sizeof(double) * 36);
  InitialPoseRequest out;
  if (filter.check(m, receive_ns, out) == InitialPoseVerdict::kAccepted) {
    check(std::isfinite(out.map_T_base.x) && std::isfinite(out.map_T_base.y) && std::isfinite(out.map_T_base.yaw));
    check(filter.bounds().contains(out.map_T_base.x, out.map_T_base.y, params.initial_pose_map_margin_m));
    check(out.cov[0] >= 0.0 && out.cov[4] >= 0.0 && out.cov[8] >= 0.0);
    check(std::abs(out.map_T_base.yaw) <= 3.14159266);
  }
  return 0;
}
