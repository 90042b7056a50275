#pragma once
// The engine of `agriloc echo`: subscribe to one of agriloc's topics with the ROS 2 name
// and the QoS a ROS 2 consumer uses, and print one line per message. In the library so
// tests can run it in-process and check what a subscriber sees.
//
// Reader QoS (what Nav2 / rviz2 consumers request):
//   amcl_pose       reliable, transient local, depth 1  -> also receives the latched last pose
//   tf              reliable, volatile, depth 100       (tf2_ros listener)
//   particle_cloud  best effort, depth 5                (nav2 / rviz2 sensor data)
//   scan            best effort, depth 5
//   odom            reliable, volatile, depth 10
//   diagnostics     reliable, volatile, depth 10
// Readers carry no type information (like rmw_cyclonedds), so they only match writers that
// register the exact rmw type name.
//
// Line formats (values in SI units, stamps as sec.nanosec):
//   amcl_pose t=<stamp> frame=<id> x=<m> y=<m> yaw=<rad> std_x=<m> std_y=<m> std_yaw=<rad>
//   tf t=<stamp> <parent>-><child> x=<m> y=<m> yaw=<rad> [; next transform ...]
//   particle_cloud t=<stamp> frame=<id> n=<count> weight_sum=<w> mean_x=<m> mean_y=<m>
//   scan t=<stamp> frame=<id> beams=<n> angle=[<min>, <max>] range=[<min>, <max>] finite=<n> intensities=<n>
//   odom t=<stamp> <frame>-><child> x= y= yaw= vx=<m/s> wz=<rad/s>
//   diagnostics t=<stamp> state=<name> scan_hz= odom_hz= processed= dropped= deadline_misses=
//               ndt_score= std_along= std_across= obs_along= obs_across= initialpose=<acc>/<rej>
//               search=<active|off> lead_nats=<nats> candidates=<n> [x=<m> y=<m> yaw=<rad> w=<weight>]...
//               (one [...] per listed candidate, best first; at most 8 even if n claims more)

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

#include "agriloc/dds/wire.hpp"

namespace agriloc::dds {

struct EchoOptions {
  Topic topic{Topic::kAmclPose};
  std::int64_t domain_id{0};
  std::string ros_namespace{};
  std::int64_t count{0};   ///< stop after this many messages; 0 = no limit
  double timeout_s{0.0};   ///< stop after this long; 0 = no limit
};

/// "amcl_pose", "tf", "particle_cloud", "diagnostics", "scan", "odom" (initialpose is not echoed).
[[nodiscard]] std::optional<Topic> echo_topic_from_name(std::string_view name) noexcept;
/// The QoS `agriloc echo` subscribes with (table above).
[[nodiscard]] QosProfile echo_reader_profile(Topic t) noexcept;

/// One line (no newline) for a sample of `t`'s C type; returns the length written
/// (truncated to size - 1). Allocation-free.
std::size_t format_sample(Topic t, const void* sample, char* buf, std::size_t size) noexcept;

/// Subscribe and print a line per message to `out` until `count` messages, `timeout_s`,
/// or `*stop` becomes true (checked every 100 ms). Status lines ("waiting for ...",
/// incompatible QoS offered by a writer) go to `err`. Returns the number of messages printed,
/// or an error (participant / topic / reader creation).
[[nodiscard]] tl::expected<std::int64_t, std::string> run_echo(const EchoOptions& options, std::FILE* out,
                                                               std::FILE* err,
                                                               const std::atomic<bool>* stop = nullptr);

}  // namespace agriloc::dds
