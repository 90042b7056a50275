std_msgs/Header header        # stamp of the last processed scan, frame_id = map
uint8 state                   # 0 uninitialized, 1 global, 2 tracking, 3 ambiguous, 4 lost
float32 scan_rate_hz          # scans received per second
float32 odom_rate_hz          # odometry samples received per second
uint32 scans_processed        # since start
uint32 scans_dropped          # queue overflow, stale or invalid scans, since start
uint32 deadline_misses        # scans processed later than daemon.deadline_ms, since start
float32 ndt_score             # NDT fitness of the last match, 0..1 (1 = every point explained); NaN if not run
float32 std_x_m               # pose std in the map frame
float32 std_y_m
float32 std_yaw_rad
float32 std_along_m           # pose std along the robot heading (along the plantation row)
float32 std_across_m          # pose std across the heading
float32 observability_along   # 0..1, how well the last scan match constrains motion along the heading
float32 observability_across  # 0..1, across the heading (in a row, "along" is the weak one)
uint32 initial_pose_accepted  # /initialpose messages accepted since start
uint32 initial_pose_rejected  # rejected since start (all reasons)
uint8 candidate_count         # candidate poses listed below (0..8); 0 while tracking
float32[8] candidate_x_m      # map frame, best first; entries >= candidate_count are 0
float32[8] candidate_y_m
float32[8] candidate_yaw_rad  # (-pi, pi]
float32[8] candidate_weight   # normalised: sums to 1 over the listed candidates
bool search_active            # the multi-hypothesis search (not the tracker) handled the last scan
float32 search_lead_nats      # evidence lead of the best candidate over the runner-up; inf if alone
uint8 integrity               # 0 tracking, 1 degraded, 2 lost, 3 global search (docs/integrity.md)
uint8 degraded_inputs         # while degraded, the stale inputs: bit 0 odometry, bit 1 laser, bit 2 clock
float32 integrity_age_s       # time in the current integrity state, on the sensor time base [s]
```
