/**:
  ros__parameters: {use_sim_time: true, z_hit: 0.7}
robot1:
  amcl:
    ros__parameters:
      initial_pose: {x: 1, y: 2, yaw: 0.5}
      initial_pose.z: 0.0
      robot_model_type: nav2_amcl::OmniMotionModel
      laser_modle_type: beam
agriloc:
  ros__parameters:
    dds: {base_frame_id: b}
    ndt: {resolution_m: 100}
