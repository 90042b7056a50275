amcl:
  alpha1: 0.3
  max_particles: 3000
  laser_model_type: beam
daemon:
  initial_pose: [1, 2, 0.5]
