#pragma once
// ROS 2 over Cyclone DDS publishing parameters. Owner: platform/dds (issue 8). Keep visit() in sync.

#include <cstdint>
#include <string>

#include "agriloc/core/params.hpp"

namespace agriloc::dds {

struct DdsParams {
  bool enabled{true};
  std::int64_t domain_id{0};
  std::string ros_namespace{""};         ///< e.g. "robot1" -> rt/robot1/amcl_pose
  std::string global_frame_id{"map"};
  std::string odom_frame_id{"odom"};
  std::string base_frame_id{"base_link"};
  std::string laser_frame_id{"laser"};
  double transform_tolerance_s{1.0};
  double particle_cloud_rate_hz{2.0};
  bool publish_scan{true};
  bool publish_odom{false};

  void visit(ParamVisitor& v) {
    v.boolean("enabled", enabled, "publish over DDS");
    v.integer("domain_id", domain_id, 0, 232, "DDS domain (ROS_DOMAIN_ID)");
    v.text("ros_namespace", ros_namespace, "ROS namespace prefix for every topic");
    v.text("global_frame_id", global_frame_id, "map frame");
    v.text("odom_frame_id", odom_frame_id, "odometry frame");
    v.text("base_frame_id", base_frame_id, "robot base frame");
    v.text("laser_frame_id", laser_frame_id, "laser frame of rt/scan");
    v.real("transform_tolerance_s", transform_tolerance_s, 0.0, 10.0, "map->odom post-dating [s]");
    v.real("particle_cloud_rate_hz", particle_cloud_rate_hz, 0.0, 40.0, "particle cloud rate [Hz], 0 = off");
    v.boolean("publish_scan", publish_scan, "republish scans on rt/scan");
    v.boolean("publish_odom", publish_odom, "publish rt/odom and odom->base_link");
  }
};

}  // namespace agriloc::dds
