#pragma once
// ROS 2 over Cyclone DDS publishing parameters (section `dds`). Owner: platform/dds.
// Keep visit() in sync. Names follow nav2_amcl where it has one (global_frame_id,
// odom_frame_id, base_frame_id, transform_tolerance, tf_broadcast); units are in the names.
//
// Topic names (with ros_namespace "robot1" -> "rt/robot1/amcl_pose"; empty -> "rt/amcl_pose"):
//   rt/<ns>/amcl_pose, rt/<ns>/tf, rt/<ns>/particle_cloud, rt/<ns>/scan, rt/<ns>/odom,
//   rt/<ns>/agriloc/diagnostics, rt/diagnostics, ros_discovery_info (published),
//   rt/<ns>/initialpose (subscribed) and the services rq/<ns>/<node>/change_stateRequest,
//   .../get_state, rq/<ns>/{reinitialize_global_localization, request_nomotion_update,
//   set_initial_pose}Request (replies on rr/...Reply).
// Read when chosen (daemon.scan_source dds, daemon.odom_source dds_odom / dds_tf,
// map_from_topic): rt/<ns>/<scan_topic>, rt/<ns>/<odom_topic> or rt/<ns>/tf,
// rt/<ns>/tf_static, rt/<ns>/<map_topic> (docs/dds.md).

#include <array>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::dds {

/// dds.lifecycle: active from start-up, or driven by a lifecycle manager.
enum class LifecycleMode : std::uint8_t { kAutostart, kManaged };
constexpr std::array<std::string_view, 2> enum_names(LifecycleMode) { return {"autostart", "managed"}; }
/// dds.ros_distro: the ros_discovery_info layout (Gid is 16 bytes from Iron on, 24 on Humble).
enum class RosDistro : std::uint8_t { kJazzy, kHumble };
constexpr std::array<std::string_view, 2> enum_names(RosDistro) { return {"jazzy", "humble"}; }

struct DdsParams {
  bool enabled{true};
  std::int64_t domain_id{0};
  std::string ros_namespace{""};         ///< e.g. "robot1" -> rt/robot1/amcl_pose
  std::string global_frame_id{"map"};
  std::string odom_frame_id{"odom"};
  std::string base_frame_id{"base_link"};
  std::string laser_frame_id{"laser"};    ///< "" with scan_source dds: the first scan's frame (as nav2_amcl)
  double transform_tolerance_s{1.0};     ///< map->odom is stamped scan stamp + this (nav2_amcl)
  double particle_cloud_rate_hz{2.0};
  bool tf_broadcast{true};               ///< publish map->odom on rt/tf (nav2_amcl tf_broadcast)
  bool publish_scan{true};
  bool publish_odom{false};
  bool publish_diagnostics{true};
  bool publish_ros_diagnostics{true};   ///< rt/diagnostics (diagnostic_msgs/DiagnosticArray)
  /// ROS node name (ros_discovery_info, `<node>/change_state`, `<node>/get_state`); with
  /// ros_namespace "robot1" the node is /robot1/amcl. "amcl" is what nav2 bringup expects.
  std::string node_name{"amcl"};
  /// "autostart": active from start-up (standalone, as before). "managed": starts
  /// unconfigured and publishes only once a lifecycle manager has configured and activated it.
  LifecycleMode lifecycle{LifecycleMode::kAutostart};
  /// "jazzy" (Iron and later: 16-byte GIDs on ros_discovery_info) or "humble" (24-byte).
  RosDistro ros_distro{RosDistro::kJazzy};
  /// Longest a reliable write may wait for a slow reader's acknowledgements before it is
  /// dropped and counted (Cyclone's max_blocking_time; rmw uses infinity, which would let a
  /// stalled subscriber block the publish thread).
  double max_blocking_time_ms{2.0};
  // rt/initialpose validation (rviz2 "2D Pose Estimate" sends std 0.5 m, 0.5 m, 0.26 rad).
  double initial_pose_min_interval_s{0.5};  ///< accept at most one initial pose per interval
  double initial_pose_max_std_xy_m{50.0};   ///< larger x/y std is "absurd" and rejected
  double initial_pose_max_std_yaw_rad{std::numbers::pi};
  double initial_pose_map_margin_m{0.0};    ///< tolerance around the map's bounding box
  // DDS inputs (daemon.scan_source dds, daemon.odom_source dds_odom / dds_tf, map_from_topic);
  // topic names are ROS names relative to ros_namespace, as nav2_amcl's scan_topic / map_topic.
  std::string scan_topic{"scan"};        ///< sensor_msgs/LaserScan, sensor-data QoS
  std::string odom_topic{"odom"};        ///< nav_msgs/Odometry (odom_source dds_odom)
  std::string map_topic{"map"};          ///< nav_msgs/OccupancyGrid (map_from_topic)
  bool map_from_topic{false};            ///< take the map from map_topic instead of map.yaml
  double input_wait_s{10.0};             ///< start-up: longest wait for the laser mount and the map
  double max_laser_tilt_rad{0.1};        ///< laser plane tilt accepted from tf_static (upside down = level)

  void visit(ParamVisitor& v) {
    v.boolean("enabled", enabled, "publish over DDS");
    v.integer("domain_id", domain_id, 0, 232, "DDS domain (ROS_DOMAIN_ID)");
    v.text("ros_namespace", ros_namespace, "ROS namespace prefix for every topic");
    v.text("global_frame_id", global_frame_id, "map frame");
    v.text("odom_frame_id", odom_frame_id, "odometry frame");
    v.text("base_frame_id", base_frame_id, "robot base frame");
    v.text("laser_frame_id", laser_frame_id,
           "laser frame of rt/scan; empty with daemon.scan_source dds: the frame of the first scan received");
    v.real("transform_tolerance_s", transform_tolerance_s, 0.0, 10.0, "map->odom post-dating [s]");
    v.real("particle_cloud_rate_hz", particle_cloud_rate_hz, 0.0, 40.0, "particle cloud rate [Hz], 0 = off");
    v.boolean("tf_broadcast", tf_broadcast, "publish map->odom on rt/tf");
    v.boolean("publish_scan", publish_scan, "republish scans on rt/scan");
    v.boolean("publish_odom", publish_odom, "publish rt/odom and odom->base_link");
    v.boolean("publish_diagnostics", publish_diagnostics, "publish rt/agriloc/diagnostics");
    v.boolean("publish_ros_diagnostics", publish_ros_diagnostics,
              "publish rt/diagnostics (diagnostic_msgs/DiagnosticArray)");
    v.text("node_name", node_name, "ROS node name (ros2 node list, lifecycle services)");
    v.choice("lifecycle", lifecycle, "autostart: active at start; managed: a nav2 lifecycle manager activates it");
    v.choice("ros_distro", ros_distro, "ros_discovery_info GID size (jazzy 16 / humble 24 bytes)");
    v.real("max_blocking_time_ms", max_blocking_time_ms, 0.0, 100.0,
           "longest a reliable write waits for slow readers [ms]");
    v.real("initial_pose_min_interval_s", initial_pose_min_interval_s, 0.0, 60.0,
           "rt/initialpose rate limit: minimum time between accepted poses [s]");
    v.real("initial_pose_max_std_xy_m", initial_pose_max_std_xy_m, 0.0, 1e4,
           "largest accepted initial pose x/y std [m]");
    v.real("initial_pose_max_std_yaw_rad", initial_pose_max_std_yaw_rad, 0.0, 100.0,
           "largest accepted initial pose yaw std [rad]");
    v.real("initial_pose_map_margin_m", initial_pose_map_margin_m, 0.0, 1e3,
           "accepted distance of an initial pose outside the map bounds [m]");
    v.text("scan_topic", scan_topic, "LaserScan topic read by daemon.scan_source dds");
    v.text("odom_topic", odom_topic, "Odometry topic read by daemon.odom_source dds_odom");
    v.text("map_topic", map_topic, "OccupancyGrid topic read with map_from_topic");
    v.boolean("map_from_topic", map_from_topic, "wait for the map on map_topic (map_server) instead of map.yaml");
    v.real("input_wait_s", input_wait_s, 0.1, 600.0,
           "start-up: longest wait for the base->laser mount on tf_static and for the map topic [s]");
    v.real("max_laser_tilt_rad", max_laser_tilt_rad, 0.0, 0.5,
           "largest laser plane tilt accepted from tf_static (an upside-down mount is level) [rad]");
  }
};

}  // namespace agriloc::dds
