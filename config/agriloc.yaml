# agriloc configuration: every parameter, grouped by component, with its default.
# Installed as /etc/agriloc/agriloc.yaml. Keys left out keep these defaults; unknown keys,
# wrong types and out-of-range values are rejected with FILE:LINE and the allowed range.
# Check a file:        agriloc config --check FILE
# Regenerate this one: agriloc config --print-defaults > config/agriloc.yaml
# Units are in the key names (_m, _s, _hz, _rad) or in the comment.

# Laser scanner geometry. Defaults: Hokuyo UTM-30LX (1081 steps over 270 deg, 0.1..30 m, 40 Hz),
# mounted at the base origin facing forward.
laser:
  # laser pose on the robot [x m, y m, yaw rad]; each in [-100, 100]
  base_T_laser: [0.0, 0.0, 0.0]
  # minimum valid range [m]; range [0, 10]
  range_min_m: 0.1
  # maximum valid range [m]; range [0.5, 200]
  range_max_m: 30.0
  # angle of the first beam [rad]; range [-3.1416, 3.1416]
  angle_min_rad: -2.356194490192345
  # angle of the last beam [rad]; range [-3.1416, 3.1416]
  angle_max_rad: 2.356194490192345
  # beams per scan; range [2, 1081]
  beams: 1081
  # scan rate [Hz]; range [1, 100]
  scan_rate_hz: 40.0
  # rule: range_min_m must be below range_max_m
  # rule: angle_min_rad must be below angle_max_rad

# AMCL particle filter. Names follow nav2_amcl, but with semantics agriloc (the default) several
# mean agriloc's models: pf_z is a probability, laser_model_type likelihood_field is a normalised
# log-likelihood sum, max_beams counts valid beams, the update trigger is the norm of the motion.
# Set semantics nav2 for nav2_amcl's maths, or give agrilocd / agriloc replay the Nav2 params file
# itself (docs/configuration.md, "nav2 params files"). Defaults: the paper's (section III.E:
# alpha1..alpha4 = 0.2, update_min_d = 0.2 m, update_min_a = 0.5 rad), tuned or nav2_amcl's otherwise.
amcl:
  # meaning of the nav2-named keys: agriloc's models, or nav2_amcl's maths (a nav2 params file selects nav2); one of agriloc, nav2
  semantics: "agriloc"
  # rotation noise from rotation; range [0, 10]
  alpha1: 0.2
  # rotation noise from translation; range [0, 10]
  alpha2: 0.2
  # translation noise from translation; range [0, 10]
  alpha3: 0.2
  # translation noise from rotation; range [0, 10]
  alpha4: 0.2
  # strafe noise (omni model only); range [0, 10]
  alpha5: 0.2
  # motion model; one of differential, omnidirectional
  robot_model_type: "differential"
  # minimum particle count; range [1, 1000000]
  min_particles: 500
  # maximum particle count; range [1, 1000000]
  max_particles: 2000
  # KLD bound: maximum error between true and estimated distribution; range [1e-06, 1]
  pf_err: 0.05
  # KLD bound: semantics agriloc: the probability of the upper standard-normal quantile; nav2: the quantile z itself; range [0, 10]
  pf_z: 0.99
  # translation before a filter update [m]; range [0, 100]
  update_min_d: 0.2
  # rotation before a filter update [rad]; range [0, 6.2832]
  update_min_a: 0.5
  # filter updates between resamplings; range [1, 1000]
  resample_interval: 1
  # sensor model; one of likelihood_field, beam, likelihood_field_prob
  laser_model_type: "likelihood_field"
  # beams used per scan; range [2, 1081]
  max_beams: 100
  # mixture weight of the hit component; range [0, 1]
  z_hit: 0.8
  # mixture weight of the short component (beam model); range [0, 1]
  z_short: 0.05
  # mixture weight of the max-range component (beam model); range [0, 1]
  z_max: 0.05
  # mixture weight of the random component; range [0, 1]
  z_rand: 0.2
  # std dev of the hit component [m]; range [1e-04, 10]
  sigma_hit: 0.1
  # exponential rate of the short component; range [1e-04, 100]
  lambda_short: 0.1
  # distance-map saturation for the likelihood field [m]; range [0.01, 20]
  laser_likelihood_max_dist: 2.0
  # max range used, -1 = sensor's [m]; range [-1, 200]
  laser_max_range: -1.0
  # min range used, -1 = sensor's [m]; range [-1, 200]
  laser_min_range: -1.0
  # slow average rate, 0 disables recovery; range [0, 1]
  recovery_alpha_slow: 0.0
  # fast average rate, 0 disables recovery; range [0, 1]
  recovery_alpha_fast: 0.0
  # skip beams most particles cannot explain; true or false
  do_beamskip: false
  # beam-skip distance [m]; range [0, 10]
  beam_skip_distance: 0.5
  # beam-skip particle fraction; range [0, 1]
  beam_skip_threshold: 0.3
  # beam-skip: fall back to all beams above this fraction skipped; range [0, 1]
  beam_skip_error_threshold: 0.9
  # random seed (deterministic replay); range [0, 9223372036854775807]
  seed: 42
  # resample only when the effective sample size is low; true or false
  selective_resampling: false
  # selective resampling: resample below this fraction of N; range [0, 1]
  resample_ess_fraction: 0.5
  # temper the scan log-likelihood to this many independent beams, 0 = off; range [0, 1081]
  likelihood_effective_beams: 0.0
  # tempering while not converged (cluster std > tracking_max_std_m), 0 = off; range [0, 1081]
  unconverged_effective_beams: 10.0
  # particles for global localisation / re-initialisation (0 = max_particles); range [0, 10000000]
  global_particles: 0
  # sensor updates after a global init before kTracking is possible; range [0, 1000000]
  global_min_updates: 25
  # mean log-likelihood per beam needed to leave kGlobal; range [-1e+09, 100]
  global_min_ll_per_beam: -1e+09
  # log-likelihood drop per beam (fast vs slow average) that means kLost, 0 = off; range [0, 100]
  lost_ll_drop: 0.8
  # sensor updates below the drop before kLost; range [1, 100000]
  lost_updates: 5
  # heaviest-cluster weight that counts as tracking; range [0, 1]
  tracking_cluster_weight: 0.8
  # heaviest-cluster position std below which the filter counts as converged [m]; range [0, 100]
  tracking_max_std_m: 0.5
  # second-cluster weight that counts as ambiguous; range [0, 1]
  ambiguous_cluster_weight: 0.2
  # rule: with semantics agriloc pf_z must be a probability in [0.5, 0.999999] (semantics nav2 reads it as z)
  # rule: min_particles must not exceed max_particles
  # rule: z_hit + z_short + z_max + z_rand must be > 0 for the beam model
  # rule: z_hit + z_rand must be > 0 for the likelihood-field models
  # rule: laser_min_range must be below laser_max_range when both are set

# 2D NDT scan-to-map registration. Defaults: the paper's (section III.E: resolution 2.0 m,
# step size 0.1, transformation epsilon 0.01, fitness-score threshold 2.0).
ndt:
  # NDT cell size of the coarsest level [m]; range [0.1, 20]
  resolution_m: 2.0
  # resolution levels, each half the cell size of the previous; range [1, 4]
  levels: 3
  # overlapping grids per level (1, 2 or 4); range [1, 4]
  overlap_grids: 4
  # occupied map cells needed for an NDT cell; range [2, 100000]
  min_points_per_cell: 3
  # covariance eigenvalue floor relative to the largest; range [0, 1]
  eigen_ratio_min: 0.01
  # covariance standard-deviation floor [m]; range [1e-04, 10]
  min_std_m: 0.02
  # map points of the NDT cells: occupied/free edges, surface cells, all occupied cells, or auto (measured from the scans); one of edges, surface, occupied, auto
  map_points: "auto"
  # uniform outlier fraction of the score mixture; range [0, 0.99]
  outlier_ratio: 0.55
  # maximum step per Newton iteration [m, rad]; range [1e-04, 10]
  step_size: 0.1
  # stop when the step is smaller than this; range [1e-09, 1]
  transformation_epsilon: 0.01
  # accept the registration when the fitness score is below this [m^2]; range [0, 1000]
  fitness_score_threshold: 2.0
  # Newton iteration cap per level; range [1, 1000]
  max_iterations: 10
  # line-search halvings per iteration; range [0, 30]
  max_backtracks: 4
  # scan points used per registration; range [10, 1081]
  max_points: 500
  # minimum range of a used scan point [m]; range [0, 100]
  min_range_m: 0.3
  # maximum range of a used scan point [m]; range [0.1, 200]
  max_range_m: 30.0
  # minimum distance between consecutive used points [m]; range [0, 10]
  min_point_spacing_m: 0.1
  # Hessian eigenvalue ratio below which a direction is not updated; range [0, 1]
  degenerate_eigen_ratio: 0.01
  # distance cap of the fitness score [m]; range [0.05, 2.5]
  fitness_max_distance_m: 2.0
  # scale of the Hessian covariance; range [1e-06, 1e+06]
  covariance_scale: 1.0
  # rule: overlap_grids must be 1, 2 or 4

# The AMCL+NDT loop.
localizer:
  # estimator pipeline; one of amcl, amcl-ndt
  mode: "amcl-ndt"
  # how an accepted NDT pose is fed back into the particle filter; one of paper, observable, inject, none
  fusion: "inject"
  # refine every scan, not only on filter updates; true or false
  ndt_every_scan: true
  # NDT initial guess; one of tracking, amcl
  ndt_guess: "tracking"
  # publish an accepted tracked registration before AMCL's filter update runs; true or false
  publish_before_update: true
  # largest accepted NDT correction [m]; range [0, 10]
  max_correction_m: 0.5
  # largest accepted NDT correction [rad]; range [0, 3.1416]
  max_correction_rad: 0.2
  # largest accepted NDT correction of a tracked guess [m]; range [0, 10]
  max_tracking_correction_m: 0.1
  # largest accepted NDT correction of a tracked guess [rad]; range [0, 3.1416]
  max_tracking_correction_rad: 0.05
  # tracking vs AMCL distance that re-seeds NDT [m]; range [0, 100]
  reseed_min_m: 0.5
  # tracking vs AMCL yaw that re-seeds NDT [rad]; range [0, 3.1416]
  reseed_min_rad: 0.15
  # tracking vs AMCL gate in AMCL standard deviations; range [0, 100]
  reseed_sigmas: 4.0
  # consecutive rejected scans bridged by odometry before falling back to AMCL; range [0, 100000]
  max_tracking_rejections: 20
  # fusion inject: fraction of particles replaced; range [0, 1]
  inject_fraction: 0.2
  # published standard-deviation floor [m]; range [0, 10]
  min_std_m: 0.005
  # published standard-deviation floor [rad]; range [0, 3.1416]
  min_std_rad: 0.002
  # rejected low-inlier registrations in a row that mean a lost belief, 0 = never; range [0, 1000000]
  lost_ndt_scans: 20
  # inlier fraction below which a rejected registration counts towards lost; range [0, 1]
  lost_max_inlier_fraction: 0.3
  # travel after a false alarm before AMCL's kLost starts another search [m]; range [0, 1e+06]
  lost_cooldown_m: 10.0

  # Internal constants: defaults measured on the simulated plantation and MIT CSAIL; a site
# should not need to change them.
  advanced:
    # publish_before_update only while tracking is within this share of the reseed gate of AMCL's prior; range [0, 1]
    early_pose_gate_fraction: 0.25
    # inlier fraction that accepts a converged tracked registration above the fitness threshold, > 1 = off; range [0, 2]
    robust_accept_inliers: 0.3
    # tracked-guess correction gate growth per unit of odometry motion; range [0, 10]
    tracking_gate_motion_fraction: 0.5
    # cluster radius for the feedback shift [std]; range [0.1, 100]
    cluster_sigmas: 3.0
    # minimum cluster radius [m]; range [0, 100]
    cluster_min_radius_m: 0.5
    # fusion inject: NDT covariance inflation; range [1, 1e+06]
    inject_cov_scale: 4.0

  covariance:
    # scale of the registration's inverse information matrix; range [0, 1e+09]
    hessian_scale: 3.0
    # position std floor in map cells; range [0, 100]
    floor_cells: 0.02
    # map-error position std per unit NDT fitness [m/m^2]; range [0, 100]
    k_fitness: 0.0
    # yaw std floor [rad]; range [0, 3.1416]
    floor_rad: 0.001
    # map-error position std per unit share of unexplained scan points [m]; range [0, 100]
    k_outliers: 0.1
    # map-error yaw std per unit share of unexplained scan points [rad]; range [0, 100]
    k_outliers_rad: 0.01
    # map-error yaw std per unit NDT fitness [rad/m^2]; range [0, 100]
    k_fitness_rad: 0.0
    # registration covariance inflation right after a (re)initialisation; range [0, 1e+06]
    reinit_gain: 4.0
    # propagated position variance per metre driven [m^2/m]; range [0, 100]
    q_m2_per_m: 1e-04
    # propagated position std per metre driven [m/m]; range [0, 10]
    q_frac: 0.02
    # propagated yaw variance per radian turned [rad]; range [0, 100]
    q_rad2_per_rad: 0.00025
    # propagated yaw variance per metre driven [rad^2/m]; range [0, 100]
    q_rad2_per_m: 1e-04
    # position std growth without a confirming registration [m/s]; range [0, 100]
    unconfirmed_mps: 1.0
    # yaw std growth without a confirming registration [rad/s]; range [0, 100]
    unconfirmed_radps: 0.5
    # weight of AMCL's disagreement beyond 3 sigma; range [0, 100]
    disagreement_weight: 0.25
    # cap of the position std [m]; range [0.01, 1e+06]
    max_std_m: 50.0

  scan:
    # de-skew each scan with the odometry twist over its sweep; true or false
    deskew: true
    # time between beams for scans that do not carry it [s], 0 = instantaneous; range [0, 0.01]
    time_increment_s: 0.0
    # odometry latency behind the motion it measures [s]; range [0, 0.5]
    odom_delay_s: 0.01
    # remove extended surfaces not in the map (ground strikes, fallen fronds) before AMCL and NDT; true or false
    extended_filter: true
    # length of a straight scan piece that counts as extended [m]; range [0.2, 100]
    extended_m: 1.0
    # share of an extended piece that must match the map; range [0, 1]
    min_consistent: 0.3
    # map distance a matching point may have [m]; range [0, 10]
    map_tolerance_m: 0.5
    # also remove short scan segments that do not lie on the map; true or false
    short_segments: false
    # the filter runs with a prior at most this uncertain [m]; range [0, 100]
    max_prior_std_m: 0.5

  search:
    # global localisation by multi-hypothesis search (else uniform particles); true or false
    global: true
    # what a lost belief (kLost) starts; one of search, none
    on_lost: "search"
    # initial position std above which the prior window is searched [m]; range [0, 1000]
    wide_init_std_m: 1.0
    # initial yaw std above which the prior window is searched [rad]; range [0, 10]
    wide_init_std_rad: 0.35
    # prior window half-size [std]; range [0.5, 10]
    window_sigmas: 3.0
    # hypotheses tracked at once; range [1, 16]
    max_hypotheses: 8
    # evidence lead over every other hypothesis to decide [nats]; range [0, 1e+06]
    decide_nats: 15.0
    # hypothesis updates before a decision; range [0, 100000]
    min_updates: 5
    # travel between repeated searches [m], 0 = never; range [0, 1e+06]
    research_every_m: 5.0
    # travel between confirming searches once one leads [m]; range [0, 1e+06]
    confirm_every_m: 1.0

    # Internal constants: defaults measured on the simulated plantation and MIT CSAIL; a site
# should not need to change them.
    advanced:
      # tempering: independent beams per scan; range [0.1, 1081]
      effective_beams: 10.0
      # evidence decay per hypothesis update; range [0, 1]
      evidence_decay: 0.95
      # matcher score the decided pose must reach; range [0, 1]
      min_decide_score: 0.3
      # hypotheses this far behind the best are dropped [nats]; range [0, 1e+06]
      drop_nats: 40.0
      # an untracked candidate scoring this fraction of the best blocks a decision; range [0, 1]
      conclusive_ratio: 0.9
      # a new hypothesis starts this far behind the best [nats]; range [0, 1e+06]
      evidence_penalty_nats: 15.0
      # prior bonus of the current pose in a lost search [nats]; range [0, 1e+06]
      lost_prior_nats: 40.0
      # runner-up weight that makes the state kAmbiguous; range [0, 1]
      ambiguous_weight: 0.05
      # tracking start std after a decision [m]; range [0.001, 100]
      decision_std_m: 0.2
      # tracking start yaw std after a decision [rad]; range [1e-04, 10]
      decision_std_rad: 0.05
    # matcher nodes a running search evaluates per scan, 0 = all at once; range [0, 2000000000]
    step_nodes: 20000
    # search grid cell size (>= map resolution) [m]; range [0.01, 2]
    resolution_m: 0.15
    # score kernel width [m]; range [0.01, 5]
    sigma_m: 0.15
    # farthest scan point used [m]; range [1, 200]
    max_range_m: 25.0
    # scan point thinning distance [m]; range [0, 10]
    min_point_spacing_m: 0.2
    # scan points used per search; range [8, 1081]
    max_points: 100
    # distinct candidates kept; range [1, 64]
    max_candidates: 32
    # smallest candidate score (mean point score, 0..1); range [0, 1]
    min_score: 0.3
    # candidates score at least this fraction of the best; range [0, 1]
    candidate_ratio: 0.8
    # candidates closer than this are one [m]; range [0, 100]
    separation_m: 1.0
    # ... and within this yaw [rad]; range [0, 3.1416]
    separation_rad: 0.5
    # node budget of one search (bounded time); range [1000, 2000000000]
    max_nodes: 20000000
    # top-level nodes of a whole-map search; range [1000, 100000000]
    max_top_nodes: 100000

# Hokuyo driver (SCIP 2.0 over tty, TCP or USB).
scip:
  # how the sensor is connected; one of tty, tcp, usb
  transport: "tcp"
  # serial device for transport tty
  device: "/dev/ttyACM0"
  # sensor address for transport tcp
  host: "192.168.0.10"
  # sensor TCP port; range [1, 65535]
  port: 10940
  # select the sensor by serial number (VV SERI); empty = any
  serial: ""
  # first step of the scan; range [0, 1080]
  start_step: 0
  # last step of the scan; range [0, 1080]
  end_step: 1080
  # steps merged per reported beam; range [1, 99]
  cluster: 1
  # request intensities (ME); true or false
  intensity: false
  # reply timeout and no-scan timeout [s]; range [0.05, 60]
  timeout_s: 1.0
  # scans skipped between delivered scans (MD interval); range [0, 9]
  skip: 0
  # TM1 round trips to measure the clock offset (0 = none); range [0, 100]
  tm_samples: 5
  # first reconnect delay [s], doubled per failure; range [0.01, 60]
  reconnect_min_s: 0.1
  # reconnect delay cap [s]; range [0.01, 600]
  reconnect_max_s: 5.0
  # rule: start_step must not exceed end_step
  # rule: reconnect_min_s must not exceed reconnect_max_s

# Husky A300 wheel odometry over SocketCAN (Lynx motor drivers).
can:
  # frame source: live SocketCAN or a candump log; one of socket, replay
  source: "socket"
  # SocketCAN interface of the motor bus
  iface: "vcan0"
  # candump -l log for source replay
  replay_file: ""
  # pace replay by the log's stamps; true or false
  replay_realtime: true
  # Lynx ids of [rear-left, front-left, front-right, rear-right]; each in [0, 127]
  device_ids: [101, 102, 103, 104]
  # sign of each wheel's joint; each in [-1, 1]
  joint_directions: [1, 1, -1, -1]
  # wheel radius [m]; range [0.01, 2]
  wheel_radius_m: 0.1625
  # track width [m]; range [0.05, 5]
  wheel_separation_m: 0.562
  # skid-steer effective-track multiplier; range [0.1, 10]
  wheel_separation_multiplier: 1.75
  # Lynx feedback rate [Hz]; range [1, 1000]
  feedback_rate_hz: 50.0
  # feedback periods without a frame before a wheel is stale; range [1.5, 50]
  stale_periods: 3.5
  # longest integrated frame interval [s]; range [0.001, 0.5]
  max_integration_dt_s: 0.1
  # reject faster wheel speeds [rad/s]; range [1, 500]
  max_wheel_speed_radps: 20.0
  # forward variance growth [m^2/m]; range [0, 1]
  var_forward_per_m: 0.0025
  # lateral variance growth [m^2/m]; range [0, 1]
  var_lateral_per_m: 5e-04
  # yaw variance growth per turn [rad^2/rad]; range [0, 1]
  var_yaw_per_rad: 0.01
  # yaw variance growth per distance [rad^2/m]; range [0, 1]
  var_yaw_per_m: 5e-04

# agrilocd runtime: input sources, deadlines, pose persistence, initial pose, threads.
daemon:
  # where scans come from; one of scip, log, dds
  scan_source: "scip"
  # where wheel odometry comes from; one of can, candump, dds_odom, dds_tf
  odom_source: "can"
  # candump -l log for odom_source candump
  candump_log: ""
  # processing budget per scan [ms]; range [0.1, 1000]
  deadline_ms: 10.0
  # where the last good pose is persisted
  state_file: "/var/lib/agriloc/pose.yaml"
  # pose persistence rate [Hz], 0 = off; range [0, 100]
  save_pose_rate_hz: 0.5
  # resume from the state file; true or false
  initialize_at_saved_pose: true
  # oldest saved pose resumed [s]; range [0, 1e+09]
  saved_pose_max_age_s: 3600.0
  # initial pose [x m, y m, yaw rad]; each in [-1e+06, 1e+06]
  initial_pose: [0.0, 0.0, 0.0]
  # initial pose std dev [m, m, rad]; each in [0, 1000]
  initial_pose_std: [0.5, 0.5, 0.25]
  # start with global localisation; true or false
  global_localization: false
  # SCHED_FIFO priorities and mlockall (needs CAP_SYS_NICE, CAP_IPC_LOCK); true or false
  realtime: false
  # SCHED_FIFO priority of the estimator; range [1, 99]
  estimator_priority: 40
  # SCHED_FIFO priority of the drivers; range [1, 99]
  driver_priority: 50
  # CPU for the estimator thread, -1 = any; range [-1, 1023]
  cpu_affinity: -1
  # CPU for the scip, can, publish and main threads (and DDS's), -1 = any; range [-1, 1023]
  io_cpu_affinity: -1
  # a helper thread (est-helper, on io_cpu_affinity) shares AMCL's sensor update; needs >= 2 CPUs; true or false
  estimator_helper: true
  # scans queued for the estimator (drop oldest); range [1, 1024]
  scan_queue_capacity: 4
  # odometry samples queued (reject newest); range [2, 65536]
  odom_queue_capacity: 256
  # poses queued for publishing (drop oldest); range [1, 1024]
  pose_queue_capacity: 16
  # log lines queued per thread (reject newest); range [8, 65536]
  log_queue_capacity: 256
  # odometry gap flagged as a dropout [s]; range [0.001, 10]
  max_odom_gap_s: 0.2
  # longest odometry extrapolation [s]; range [0, 10]
  max_extrapolation_s: 0.1
  # how long a scan waits for odometry [s]; range [0, 10]
  max_scan_wait_s: 0.1
  # heartbeat timeout per thread [s]; range [0.05, 600]
  thread_stall_timeout_s: 2.0
  # STATUS= update rate [Hz]; range [0.01, 100]
  status_rate_hz: 1.0
  # no scan this long reports the laser lost [s]; range [0.01, 600]
  scan_timeout_s: 0.5
  # no odometry this long reports it stale [s]; range [0.01, 600]
  odom_timeout_s: 0.5
  # fewer beams, fewer particles, then NDT skipped when the scan deadline is tight; true or false
  adaptive_degradation: true
  # write every pose to this TUM file, empty = off
  trajectory_tum: ""
  # replay: exit when every source has ended; true or false
  exit_at_end_of_input: false
  # replay: silence that ends the input [s]; range [0.1, 600]
  end_of_input_timeout_s: 2.0
  # replay: CARMEN log served by the fake (scan stamps become its log time), or read by scan_source log
  replay_log: ""
  # replay: speed factor of the fake and the candump replay; range [0.01, 100]
  replay_speed: 1.0
  # scan_source log: pace scans by their stamps at replay_speed (false: as fast as processed); true or false
  replay_realtime: true

# ROS 2 publishing over Cyclone DDS. Cyclone itself is configured through CYCLONEDDS_URI:
# config/cyclonedds-lo.xml (loopback only; development and tests) or
# config/cyclonedds-robot.xml (the robot's network; installed with the package).
dds:
  # publish over DDS; true or false
  enabled: true
  # DDS domain (ROS_DOMAIN_ID); range [0, 232]
  domain_id: 0
  # ROS namespace prefix for every topic
  ros_namespace: ""
  # map frame
  global_frame_id: "map"
  # odometry frame
  odom_frame_id: "odom"
  # robot base frame
  base_frame_id: "base_link"
  # laser frame of rt/scan; empty with daemon.scan_source dds: the frame of the first scan received
  laser_frame_id: "laser"
  # map->odom post-dating [s]; range [0, 10]
  transform_tolerance_s: 1.0
  # particle cloud rate [Hz], 0 = off; range [0, 40]
  particle_cloud_rate_hz: 2.0
  # publish map->odom on rt/tf; true or false
  tf_broadcast: true
  # republish scans on rt/scan; true or false
  publish_scan: true
  # publish rt/odom and odom->base_link; true or false
  publish_odom: false
  # publish rt/agriloc/diagnostics; true or false
  publish_diagnostics: true
  # publish rt/diagnostics (diagnostic_msgs/DiagnosticArray); true or false
  publish_ros_diagnostics: true
  # ROS node name (ros2 node list, lifecycle services)
  node_name: "amcl"
  # autostart: active at start; managed: a nav2 lifecycle manager activates it; one of autostart, managed
  lifecycle: "autostart"
  # ros_discovery_info GID size (jazzy 16 / humble 24 bytes); one of jazzy, humble
  ros_distro: "jazzy"
  # longest a reliable write waits for slow readers [ms]; range [0, 100]
  max_blocking_time_ms: 2.0
  # rt/initialpose rate limit: minimum time between accepted poses [s]; range [0, 60]
  initial_pose_min_interval_s: 0.5
  # largest accepted initial pose x/y std [m]; range [0, 10000]
  initial_pose_max_std_xy_m: 50.0
  # largest accepted initial pose yaw std [rad]; range [0, 100]
  initial_pose_max_std_yaw_rad: 3.141592653589793
  # accepted distance of an initial pose outside the map bounds [m]; range [0, 1000]
  initial_pose_map_margin_m: 0.0
  # LaserScan topic read by daemon.scan_source dds
  scan_topic: "scan"
  # Odometry topic read by daemon.odom_source dds_odom
  odom_topic: "odom"
  # OccupancyGrid topic read with map_from_topic
  map_topic: "map"
  # wait for the map on map_topic (map_server) instead of map.yaml; true or false
  map_from_topic: false
  # start-up: longest wait for the base->laser mount on tf_static and for the map topic [s]; range [0.1, 600]
  input_wait_s: 10.0
  # largest laser plane tilt accepted from tf_static (an upside-down mount is level) [rad]; range [0, 0.5]
  max_laser_tilt_rad: 0.1

# The map_server map (YAML + PGM, ROS conventions). On a robot the map lives at
# /etc/agriloc/map.yaml with its image next to it.
map:
  # map_server map YAML file
  yaml: "/etc/agriloc/map.yaml"
  # largest map accepted [cells]; range [1, 2000000000]
  max_cells: 100000000

# Replay of CARMEN logs (.clf).
log:
  # FLASER beam angle convention; one of gmapping, carmen
  flaser_angles: "gmapping"
  # FLASER readings at or beyond this are no-return (+inf) [m]; range [0.1, 1000]
  flaser_max_range_m: 80.0
# rule: daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log)
# rule: daemon.scan_source 'log' needs odometry from a log too (daemon.odom_source 'candump' or can.source 'replay'): logged scans and live wheels share no clock
# rule: daemon.replay_realtime must equal can.replay_realtime with daemon.scan_source 'log': both logs paced by their stamps, or both as fast as processed
# rule: daemon.scan_source 'dds' reads rt/scan, which dds.publish_scan would write every scan back onto: set dds.publish_scan: false (the driver already publishes it)
# rule: daemon.odom_source 'dds_odom' / 'dds_tf' reads the robot's own odometry, which dds.publish_odom would publish a second time (rt/odom and odom->base_link on rt/tf): set dds.publish_odom: false
# rule: dds.laser_frame_id may be empty (the frame of the first scan) only with daemon.scan_source 'dds'
# rule: daemon.scan_source 'dds' needs live odometry (daemon.odom_source can with can.source socket, dds_odom or dds_tf): DDS scans and a logged odometry share no clock
# rule: daemon.odom_source 'dds_odom' / 'dds_tf' needs live scans (daemon.scan_source scip or dds): a logged scan and DDS odometry share no clock
