#pragma once
// Laser geometry shared by the estimator, the simulator and the drivers.
// Defaults: Hokuyo UTM-30LX (1081 steps over 270 deg, 0.1..30 m, 40 Hz),
// mounted at the base origin facing forward.

#include <array>

#include "agriloc/core/params.hpp"
#include "agriloc/core/se2.hpp"

namespace agriloc {

struct LaserParams {
  /// base_T_laser as [x m, y m, yaw rad].
  std::array<double, 3> base_T_laser{0.0, 0.0, 0.0};
  double range_min_m{0.1};
  double range_max_m{30.0};
  double angle_min_rad{-2.35619449019234492885};  // -135 deg
  double angle_max_rad{2.35619449019234492885};   // +135 deg
  std::int64_t beams{1081};
  double scan_rate_hz{40.0};

  [[nodiscard]] Pose2 base_T_laser_pose() const noexcept {
    return {base_T_laser[0], base_T_laser[1], base_T_laser[2]};
  }

  void visit(ParamVisitor& v) {
    v.real_list("base_T_laser", base_T_laser, -100.0, 100.0,
                "laser pose on the robot [x m, y m, yaw rad]");
    v.real("range_min_m", range_min_m, 0.0, 10.0, "minimum valid range [m]");
    v.real("range_max_m", range_max_m, 0.5, 200.0, "maximum valid range [m]");
    v.real("angle_min_rad", angle_min_rad, -3.1416, 3.1416, "angle of the first beam [rad]");
    v.real("angle_max_rad", angle_max_rad, -3.1416, 3.1416, "angle of the last beam [rad]");
    v.integer("beams", beams, 2, 1081, "beams per scan");
    v.real("scan_rate_hz", scan_rate_hz, 1.0, 100.0, "scan rate [Hz]");
    v.rule(range_min_m < range_max_m, {"range_min_m", "range_max_m"}, "range_min_m must be below range_max_m");
    v.rule(angle_min_rad < angle_max_rad, {"angle_min_rad", "angle_max_rad"},
           "angle_min_rad must be below angle_max_rad");
  }
};

}  // namespace agriloc
