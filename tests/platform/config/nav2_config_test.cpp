// Nav2 params files: the nav2_amcl block read with nav2's names, formats,
// defaults and semantics; every problem in one pass.
#include <gtest/gtest.h>

#include <string>

#include "agriloc/config/config.hpp"

namespace agriloc::config {
namespace {

std::string error_of(const std::string& yaml, std::string_view node = "amcl") {
  try {
    (void)load_config_text(yaml, "n.yaml", node);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(Nav2Config, ShippedBringupStyleFileLoadsWithOneNoteOnOtherNodes) {
  const Config c = load_config(AGRILOC_SOURCE_DIR "/config/nav2_params.yaml");
  EXPECT_EQ(c.amcl.semantics, amcl::Semantics::kNav2);
  EXPECT_EQ(c.amcl.max_beams, 60);
  EXPECT_DOUBLE_EQ(c.amcl.pf_z, 0.99);
  EXPECT_DOUBLE_EQ(c.amcl.update_min_d, 0.25);
  EXPECT_DOUBLE_EQ(c.amcl.laser_max_range, 100.0);
  EXPECT_EQ(c.amcl.robot_model_type, amcl::RobotModel::kDifferential);
  EXPECT_EQ(c.dds.base_frame_id, "base_link");
  EXPECT_EQ(c.dds.node_name, "amcl");
  EXPECT_EQ(c.localizer.mode, localizer::Mode::kAmcl);  // nav2's filter alone
  // nav2_amcl's inputs: the scan topic, odometry from tf, the map topic.
  EXPECT_EQ(c.daemon.scan_source, runtime::ScanSource::kDds);
  EXPECT_EQ(c.daemon.odom_source, runtime::OdomSource::kDdsTf);
  EXPECT_EQ(c.dds.scan_topic, "scan");
  EXPECT_TRUE(c.dds.map_from_topic);
  EXPECT_FALSE(c.dds.publish_scan);
  // A lifecycle node that nav2's lifecycle manager brings up; the laser frame from the scans.
  EXPECT_EQ(c.dds.lifecycle, dds::LifecycleMode::kManaged);
  EXPECT_EQ(c.dds.laser_frame_id, "");
  std::string notes;
  for (const auto& n : c.notes) notes += n + "\n";
  EXPECT_EQ(count_of(notes, "ignored the blocks of other nodes"), 1) << notes;
  for (const char* node : {"bt_navigator", "controller_server", "map_server", "lifecycle_manager_localization"}) {
    EXPECT_EQ(count_of(notes, node), 1) << node << "\n" << notes;
  }
  EXPECT_EQ(count_of(notes, "use_sim_time"), 1) << notes;
}

TEST(Nav2Config, LeftOutKeysTakeNav2Defaults) {
  const Config c = load_config_text("amcl:\n  ros__parameters: {}\n", "n.yaml");
  EXPECT_EQ(c.amcl.semantics, amcl::Semantics::kNav2);
  EXPECT_DOUBLE_EQ(c.amcl.z_hit, 0.5);
  EXPECT_DOUBLE_EQ(c.amcl.z_rand, 0.5);
  EXPECT_DOUBLE_EQ(c.amcl.sigma_hit, 0.2);
  EXPECT_DOUBLE_EQ(c.amcl.update_min_d, 0.25);
  EXPECT_DOUBLE_EQ(c.amcl.update_min_a, 0.2);
  EXPECT_EQ(c.amcl.max_beams, 60);
  EXPECT_EQ(c.dds.base_frame_id, "base_footprint");
  EXPECT_DOUBLE_EQ(c.dds.transform_tolerance_s, 1.0);
  EXPECT_DOUBLE_EQ(c.daemon.save_pose_rate_hz, 0.5);
  EXPECT_TRUE(c.daemon.initialize_at_saved_pose);
  // nav2's filter alone; otherwise agriloc's defaults stay.
  EXPECT_EQ(c.localizer.mode, localizer::Mode::kAmcl);
  EXPECT_DOUBLE_EQ(c.ndt.resolution_m, Config{}.ndt.resolution_m);
}

TEST(Nav2Config, Nav2ValueFormats) {
  const Config c = load_config_text(
      "amcl:\n"
      "  ros__parameters:\n"
      "    robot_model_type: nav2_amcl::OmniMotionModel\n"
      "    pf_z: 3.0\n"
      "    save_pose_rate: -1.0\n"
      "    laser_min_range: 0.0\n"
      "    transform_tolerance: 0.3\n"
      "    tf_broadcast: false\n"
      "    global_frame_id: world\n"
      "    set_initial_pose: true\n"
      "    initial_pose: {x: 1.5, y: -2.0, z: 0.0, yaw: 0.75}\n",
      "n.yaml");
  EXPECT_EQ(c.amcl.robot_model_type, amcl::RobotModel::kOmnidirectional);
  EXPECT_DOUBLE_EQ(c.amcl.pf_z, 3.0);  // nav2's z, not a probability
  EXPECT_DOUBLE_EQ(c.daemon.save_pose_rate_hz, 0.0);
  EXPECT_DOUBLE_EQ(c.amcl.laser_min_range, -1.0);
  EXPECT_DOUBLE_EQ(c.dds.transform_tolerance_s, 0.3);
  EXPECT_FALSE(c.dds.tf_broadcast);
  EXPECT_EQ(c.dds.global_frame_id, "world");
  EXPECT_EQ(c.daemon.initial_pose, (std::array<double, 3>{1.5, -2.0, 0.75}));
  EXPECT_FALSE(c.daemon.initialize_at_saved_pose);  // nav2 starts at initial_pose

  // Dotted names (as ROS 2 flattens them) and the old short model names.
  const Config d = load_config_text(
      "amcl:\n  ros__parameters:\n    initial_pose.x: 3.0\n    robot_model_type: omnidirectional\n"
      "    always_reset_initial_pose: true\n",
      "n.yaml");
  EXPECT_DOUBLE_EQ(d.daemon.initial_pose[0], 3.0);
  EXPECT_EQ(d.amcl.robot_model_type, amcl::RobotModel::kOmnidirectional);
  EXPECT_FALSE(d.daemon.initialize_at_saved_pose);
  EXPECT_EQ(load_config_text("amcl:\n  ros__parameters:\n    robot_model_type: differential\n", "n.yaml")
                .amcl.robot_model_type,
            amcl::RobotModel::kDifferential);
}

TEST(Nav2Config, BrokenFileReportsEveryProblemInOnePass) {
  const std::string text =
      "amcl:\n"                                               // 1
      "  ros__parameters:\n"                                  // 2
      "    pf_err: -1\n"                                      // 3
      "    robot_model_type: nav2_amcl::DifferentialMotionModle\n"  // 4
      "    laser_modle_type: beam\n"                          // 5
      "    totally_unknown_parameter: 1\n"                    // 6
      "    max_beams: 60.5\n"                                 // 7
      "    tf_broadcast: maybe\n"                             // 8
      "    initial_pose:\n"                                   // 9
      "      x: abc\n"                                        // 10
      "    min_particles: 3000\n"                             // 11
      "    set_initial_pose: 7\n"                             // 12
      "planner_server:\n"                                     // 13
      "  ros__parameters: {expected_planner_frequency: 20.0}\n"  // 14
      "agriloc:\n"                                            // 15
      "  ros__parameters:\n"                                  // 16
      "    ndt: {resolution_m: 100}\n";                       // 17
  const std::string e = error_of(text);
  EXPECT_EQ(e,
            "n.yaml:3: key 'amcl.ros__parameters.pf_err': value -1 out of range [1e-06, 1] (KLD bound: maximum error "
            "between true and estimated distribution)\n"
            "n.yaml:4: key 'amcl.ros__parameters.robot_model_type': value 'nav2_amcl::DifferentialMotionModle' is not one of "
            "[nav2_amcl::DifferentialMotionModel, nav2_amcl::OmniMotionModel, differential, omnidirectional] (did "
            "you mean 'nav2_amcl::DifferentialMotionModel'?)\n"
            "n.yaml:5: key 'amcl.ros__parameters.laser_modle_type': not a nav2_amcl parameter (did you mean "
            "'laser_model_type'?)\n"
            "n.yaml:6: key 'amcl.ros__parameters.totally_unknown_parameter': not a nav2_amcl parameter\n"
            "n.yaml:7: key 'amcl.ros__parameters.max_beams': value 60.5 is not an integer (beams used per scan)\n"
            "n.yaml:8: key 'amcl.ros__parameters.tf_broadcast': expected true or false, got 'maybe'\n"
            "n.yaml:10: key 'amcl.ros__parameters.initial_pose.x': expected a number, got 'abc'\n"
            "n.yaml:11: key 'amcl.ros__parameters.min_particles': min_particles must not exceed max_particles "
            "(min_particles 3000, max_particles 2000)\n"
            "n.yaml:12: key 'amcl.ros__parameters.set_initial_pose': expected true or false\n"
            "n.yaml:17: key 'agriloc.ros__parameters.ndt.resolution_m': value 100 out of range [0.1, 20] (NDT cell "
            "size of the coarsest level [m])");
}

TEST(Nav2Config, WildcardBlocksApplyUnderTheNodeBlock) {
  const std::string wild = "/**:\n  ros__parameters: {use_sim_time: true, z_hit: 0.7, some_other_node_param: 3}\n";
  EXPECT_DOUBLE_EQ(load_config_text(wild + "amcl:\n  ros__parameters: {}\n", "n.yaml").amcl.z_hit, 0.7);
  EXPECT_DOUBLE_EQ(load_config_text(wild + "amcl:\n  ros__parameters: {z_hit: 0.6}\n", "n.yaml").amcl.z_hit, 0.6);
}

TEST(Nav2Config, NodeNamesAndNamespaces) {
  EXPECT_EQ(error_of("/amcl:\n  ros__parameters: {z_hit: 0.6}\n"), "");
  const Config ns = load_config_text("robot1:\n  amcl:\n    ros__parameters: {z_hit: 0.6}\n", "n.yaml");
  EXPECT_DOUBLE_EQ(ns.amcl.z_hit, 0.6);
  EXPECT_EQ(ns.dds.ros_namespace, "robot1");
  EXPECT_EQ(load_config_text("/robot2/amcl:\n  ros__parameters: {}\n", "n.yaml").dds.ros_namespace, "robot2");
  EXPECT_EQ(load_config_text("/amcl:\n  ros__parameters: {}\n", "n.yaml").dds.ros_namespace, "");
  const Config c = load_config_text("localizer:\n  ros__parameters: {z_hit: 0.6}\n", "n.yaml", "localizer");
  EXPECT_DOUBLE_EQ(c.amcl.z_hit, 0.6);
  EXPECT_EQ(c.dds.node_name, "localizer");
  EXPECT_EQ(error_of("map_server:\n  ros__parameters: {yaml_filename: m.yaml}\n"),
            "n.yaml: nav2 params file without a 'amcl:' block with ros__parameters (the nav2_amcl node agriloc "
            "replaces)");
  EXPECT_EQ(error_of("amcl:\n  ros__parameters: {}\nstray: 3\n"),
            "n.yaml:3: 'stray' is not a node block (NODE: ros__parameters: {...}) in a nav2 params file");
}

TEST(Nav2Config, AgrilocBlockOverridesDefaultsButNotGivenNav2Keys) {
  const Config c = load_config_text(
      "amcl:\n  ros__parameters: {}\nagriloc:\n  ros__parameters:\n    dds: {base_frame_id: base_link}\n"
      "    amcl: {seed: 7}\n    localizer: {mode: amcl-ndt}\n",
      "n.yaml");
  EXPECT_EQ(c.localizer.mode, localizer::Mode::kAmclNdt);
  EXPECT_EQ(c.dds.base_frame_id, "base_link");
  EXPECT_EQ(c.amcl.seed, 7);
  EXPECT_EQ(c.amcl.semantics, amcl::Semantics::kNav2);
  EXPECT_EQ(error_of("amcl:\n  ros__parameters: {base_frame_id: a}\nagriloc:\n  ros__parameters:\n"
                     "    dds: {base_frame_id: b}\n"),
            "n.yaml:5: key 'agriloc.ros__parameters.dds.base_frame_id': also set by "
            "'amcl.ros__parameters.base_frame_id' (give it once)");
}

TEST(Nav2Config, AgrilocFormKeepsAgrilocSemantics) {
  EXPECT_EQ(load_config_text("amcl:\n  pf_z: 0.95\n", "t.yaml").amcl.semantics, amcl::Semantics::kAgriloc);
  EXPECT_EQ(error_of("amcl:\n  pf_z: 3.0\n"),
            "n.yaml:2: key 'amcl.pf_z': with semantics agriloc pf_z must be a probability in [0.5, 0.999999] (semantics "
            "nav2 reads it as z) (pf_z 3, semantics agriloc)");
  EXPECT_EQ(error_of("amcl:\n  semantics: nav2\n  pf_z: 3.0\n"), "");
}

}  // namespace
}  // namespace agriloc::config
