// Fuzzes what arrives from the network or the configuration: rt/initialpose contents
// through InitialPoseFilter (any bit pattern of doubles, any frame id, any receive time),
// and ROS namespaces through normalize_ros_namespace. Invariants: an accepted pose is finite,
// inside the bounds, with non-negative variances; a normalised namespace never starts or
// ends with '/' and normalises to itself. Also: search candidates of any bit pattern through
// set_candidates (at most 8 listed, all finite, weights in [0, 1] summing to 1, unused slots 0)
// and a diagnostics sample with any candidate bytes (e.g. a count of 255) through the echo
// formatter (bounded line, no read past the arrays).
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <string_view>

#include "agriloc/dds/diagnostics.hpp"
#include "agriloc/dds/echo.hpp"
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

  // Candidates: the same bytes as (x, y, yaw, weight) quadruples, up to 16 like the estimator.
  Pose2 poses[16] = {};
  double weights[16] = {};
  std::size_t n = 0;
  for (off = 0; n < 16 && off + 4 * sizeof(double) <= size; ++n, off += 4 * sizeof(double)) {
    std::memcpy(&poses[n].x, data + off, sizeof(double));
    std::memcpy(&poses[n].y, data + off + 8, sizeof(double));
    std::memcpy(&poses[n].yaw, data + off + 16, sizeof(double));
    std::memcpy(&weights[n], data + off + 24, sizeof(double));
  }
  LocalizationDiagnostics d;
  set_candidates(d, std::span<const Pose2>(poses, n), std::span<const double>(weights, n), (data[0] & 2U) != 0U,
                 values[0]);
  check(d.candidate_count <= kMaxDiagnosticsCandidates && d.candidate_count <= n);
  double sum = 0.0;
  for (std::size_t i = 0; i < kMaxDiagnosticsCandidates; ++i) {
    const float w = d.candidate_weight[i];
    if (i < d.candidate_count) {
      // Finite doubles beyond float range become inf in float: a range fact, not a fault.
      check(!std::isnan(d.candidate_x_m[i]) && !std::isnan(d.candidate_y_m[i]));
      check(std::abs(d.candidate_yaw_rad[i]) <= 3.1415927F);
      check(w >= 0.0F && w <= 1.0F);
      sum += static_cast<double>(w);
    } else {
      check(w == 0.0F && d.candidate_x_m[i] == 0.0F && d.candidate_y_m[i] == 0.0F && d.candidate_yaw_rad[i] == 0.0F);
    }
  }
  check(d.candidate_count == 0 || std::abs(sum - 1.0) < 1e-5);
  check(!std::isnan(d.search_lead_nats));

  agriloc_msgs_msg_dds__LocalizationDiagnostics_ wire{};
  wire.header.frame_id = const_cast<char*>("map");
  const std::size_t raw = std::min(size, sizeof wire.candidate_x_m);
  std::memcpy(wire.candidate_x_m, data, raw);
  std::memcpy(wire.candidate_weight, data, raw);
  wire.candidate_count = data[size - 1];
  wire.search_active = (data[0] & 4U) != 0U;
  std::memcpy(&wire.search_lead_nats, data, std::min(size, sizeof(float)));
  char line[1024];
  const std::size_t len = format_sample(Topic::kDiagnostics, &wire, line, sizeof line);
  check(len < sizeof line && len == std::strlen(line));
  return 0;
}
