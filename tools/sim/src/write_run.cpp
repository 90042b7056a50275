#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "agriloc/can/lynx_candump_writer.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::sim {
namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
std::string pose_text(const Pose2& p) { return num(p.x) + "," + num(p.y) + "," + num(p.yaw); }

void write_params(io::CarmenWriter& w, const SimRun& run, StampNs t0) {
  const SimOptions& o = run.options;
  const ScenarioOptions& s = o.scenario;
  const auto param = [&](const char* name, const std::string& value) { w.write_param(name, value, t0); };
  param("agriloc_sim_seed", std::to_string(o.seed));
  param("agriloc_sim_minutes", num(o.minutes));
  param("agriloc_sim_speed_mps", num(o.speed_mps));
  param("agriloc_sim_plantation_m", num(run.world.width_m) + "x" + num(run.world.height_m));
  param("agriloc_sim_palms_world", std::to_string(run.world.trunks.size()));
  param("agriloc_sim_palms_mapped", std::to_string(run.world.mapped_trunks.size()));
  param("agriloc_sim_grid", s.perfect_grid ? "perfect" : "irregular");
  param("agriloc_sim_clutter_fraction", num(s.clutter_fraction));
  param("agriloc_sim_dynamic_objects", std::to_string(s.dynamic_objects));
  param("agriloc_sim_map_change_fraction", num(s.map_change_fraction));
  param("agriloc_sim_palms_felled", std::to_string(run.world.felled));
  param("agriloc_sim_palms_replanted", std::to_string(run.world.replanted));
  param("agriloc_sim_slip_bursts", std::to_string(s.slip_bursts));
  param("agriloc_sim_drop_scan_fraction", num(s.drop_scan_fraction));
  param("agriloc_sim_motion_skew", o.laser_noise.motion_skew ? "on" : "off");
  if (o.world != WorldPreset::kIdeal || o.map_style != MapStyle::kDisk) {
    param("agriloc_sim_world", to_string(o.world));
    param("agriloc_sim_map_style", to_string(o.map_style));
  }
  if (run.world.realistic) {
    param("agriloc_sim_slope_rms_deg", num(o.field.slope_rms_deg));
    param("agriloc_sim_laser_height_m", num(o.field.laser_height_m));
    param("agriloc_sim_low_obstacles", std::to_string(run.world.field.low.size()));
  }
  if (o.timing.latency_s > 0.0 || o.timing.jitter_s > 0.0) {
    param("agriloc_sim_odom_latency_s", num(o.timing.latency_s));
    param("agriloc_sim_odom_jitter_s", num(o.timing.jitter_s));
  }
  if (run.odometry_fault) {
    param("agriloc_sim_odom_fault_start_s", num(run.fault_start_s));
    param("agriloc_sim_odom_fault_end_s", num(run.fault_end_s));
    param("agriloc_sim_odom_fault_stamp", io::format_stamp(t0 + seconds_to_ns(run.fault_start_s)));
  }
  param("agriloc_sim_dropped_scans", std::to_string(run.dropped_scans));
  if (run.kidnapped) {
    param("agriloc_sim_kidnap_time_s", num(run.kidnap_time_s));
    param("agriloc_sim_kidnap_stamp", io::format_stamp(t0 + seconds_to_ns(run.kidnap_time_s)));
    param("agriloc_sim_kidnap_from", pose_text(run.kidnap_from));
    param("agriloc_sim_kidnap_to", pose_text(run.kidnap_to));
  } else {
    param("agriloc_sim_kidnap_time_s", "none");
  }
  param("agriloc_sim_true_scale_error", num(run.wheel_geometry.scale_error));
  param("agriloc_sim_true_track_error", num(run.wheel_geometry.track_error));
  param("agriloc_sim_true_side_asymmetry", num(run.wheel_geometry.side_asymmetry));
  param("agriloc_sim_initial_pose", pose_text(run.truth.front().map_T_base));
  param("laser_base_T_laser", pose_text(o.laser.base_T_laser_pose()));
  param("laser_beams", std::to_string(o.laser.beams));
  param("laser_angle_min_rad", num(o.laser.angle_min_rad));
  param("laser_angle_max_rad", num(o.laser.angle_max_rad));
  param("laser_range_min_m", num(o.laser.range_min_m));
  param("laser_range_max_m", num(o.laser.range_max_m));
  param("laser_scan_rate_hz", num(o.laser.scan_rate_hz));
  param("can_wheel_radius_m", num(o.can.wheel_radius_m));
  param("can_wheel_separation_m", num(o.can.wheel_separation_m));
  param("can_wheel_separation_multiplier", num(o.can.wheel_separation_multiplier));
  param("can_feedback_rate_hz", num(o.can.feedback_rate_hz));
}

}  // namespace

void write_run(const SimRun& run, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot create directory: " + ec.message());
  const fs::path d(dir);
  const StampNs t0 = run.truth.empty() ? 0 : run.truth.front().stamp_ns;

  io::write_map(run.map, dir, "map");

  {
    io::CarmenWriter w((d / "run.clf").string(), "agriloc-sim");
    w.write_comment("agriloc sim: simulated Husky + UTM-30LX in a palm-oil plantation");
    w.write_comment("ODOM at the Lynx feedback rate; ROBOTLASER1 + TRUEPOS per scan (odometry pose, laser pose, truth)");
    write_params(w, run, t0);
    const Pose2 base_T_laser = run.options.laser.base_T_laser_pose();
    LaserScan scan;
    std::size_t k = 0;
    std::size_t m = 0;
    for (std::size_t j = 0; j <= run.scans.size(); ++j) {
      const StampNs until = j < run.scans.size() ? run.scans[j].stamp_ns : INT64_MAX;
      while (true) {  // ODOM and IMU up to the scan, in stamp order
        const bool odom = k < run.odometry.size() && run.odometry[k].stamp_ns <= until;
        const bool imu = m < run.imu.size() && run.imu[m].stamp_ns <= until;
        if (!odom && !imu) break;
        if (imu && (!odom || run.imu[m].stamp_ns < run.odometry[k].stamp_ns)) {
          const ImuSample& s = run.imu[m++];
          w.write_imu(s.stamp_ns, s.accel_mps2, s.q_wxyz, s.gyro_radps);
          continue;
        }
        const OdometrySample& os = run.odometry[k++];
        w.write_odom(os.stamp_ns, os.odom_T_base, os.vx_mps, os.wz_radps);
      }
      if (j == run.scans.size()) break;
      const ScanRecord& r = run.scans[j];
      run.fill_scan(j, scan);
      w.write_robotlaser1(scan, r.odom_T_base * base_T_laser, r.odom_T_base, r.v_mps, r.w_radps);
      w.write_truepos(r.stamp_ns, r.map_T_base, r.odom_T_base);
    }
    w.close();
  }
  {
    io::TumWriter t((d / "gt.tum").string(), "agriloc sim ground truth: map_T_base at every logged scan stamp");
    for (const ScanRecord& r : run.scans) t.write(r.stamp_ns, r.map_T_base);
    t.close();
  }
  if (run.world.realistic) {
    const std::string path = (d / "gt_6dof.tum").string();
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot create file");
    out << "# agriloc sim ground truth in 3D: map_T_base (x y z, quaternion of roll pitch yaw) at every scan stamp\n";
    for (const ScanRecord& r : run.scans) {
      const double cr = std::cos(r.roll_rad / 2), sr = std::sin(r.roll_rad / 2);
      const double cp = std::cos(r.pitch_rad / 2), sp = std::sin(r.pitch_rad / 2);
      const double cy = std::cos(r.map_T_base.yaw / 2), sy = std::sin(r.map_T_base.yaw / 2);
      char buf[256];
      std::snprintf(buf, sizeof buf, "%s %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", io::format_stamp(r.stamp_ns).c_str(),
                    r.map_T_base.x, r.map_T_base.y, r.z_m, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                    cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy);
      out << buf;
    }
    out.flush();
    if (!out) throw std::runtime_error(path + ": write failed");
  }
  {
    const std::string path = (d / "can.log").string();
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot create file");
    can::write_lynx_candump(out, run.wheels, run.options.can);
    out.flush();
    if (!out) throw std::runtime_error(path + ": write failed");
  }
}

}  // namespace agriloc::sim
