#pragma once
// A synthetic drive through the test plantation: ground truth, noisy wheel
// odometry (scale and yaw-rate bias plus noise, fixed seed) and ray-cast scans.
#include <cmath>
#include <random>
#include <vector>

#include "synthetic_world.hpp"

namespace agriloc::testing {

struct DriveStep {
  Pose2 truth{};
  OdometrySample odom{};
  LaserScan scan{};
};

/// Drives along y = y0 from x0 at speed_mps for `steps` scans at rate_hz, with a
/// slow sinusoidal weave; odometry has 2 % scale error and a yaw-rate bias.
inline std::vector<DriveStep> drive(const World& w, Pose2 start, int steps, double speed_mps = 1.0,
                                    double rate_hz = 10.0, int beams = 1081, std::uint32_t seed = 3) {
  std::vector<DriveStep> out;
  out.reserve(static_cast<std::size_t>(steps));
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Pose2 truth = start;
  Pose2 odom{};
  const double dt = 1.0 / rate_hz;
  for (int i = 0; i < steps; ++i) {
    const double wz = 0.05 * std::sin(0.3 * i * dt);
    const Pose2 delta = se2_exp(speed_mps * dt, 0.0, wz * dt);
    truth = truth * delta;
    const Pose2 noisy = se2_exp(1.02 * speed_mps * dt + 0.002 * n(rng), 0.0,
                                (wz + 0.01) * dt + 0.001 * n(rng));
    odom = odom * noisy;
    DriveStep s;
    s.truth = truth;
    s.odom.stamp_ns = static_cast<StampNs>(i + 1) * (kNsPerSecond / 10);
    s.odom.odom_T_base = odom;
    s.odom.vx_mps = speed_mps;
    s.odom.wz_radps = wz;
    s.scan = simulate_scan(w, truth, beams, 1.5 * std::numbers::pi, 30.0, 0.01, seed + static_cast<std::uint32_t>(i));
    s.scan.stamp_ns = s.odom.stamp_ns;
    out.push_back(s);
  }
  return out;
}

}  // namespace agriloc::testing
