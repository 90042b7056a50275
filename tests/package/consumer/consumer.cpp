// Localises in a 10 m square room from the installed headers and archives:
// one scan from the true pose, started 0.2 m off; prints the estimate and
// exits 0 if it moved towards the truth.
#include <cmath>
#include <cstdio>

#include "agriloc/localizer/localizer.hpp"
#include "agriloc/scip/scip_params.hpp"

int main() {
  using namespace agriloc;
  const double res = 0.05;
  const int n = 200;
  OccupancyGrid map(n, n, res, Pose2{});
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const bool wall = r < 2 || c < 2 || r >= n - 2 || c >= n - 2;
      map.set(c, r, wall ? OccupancyGrid::kOccupied : OccupancyGrid::kFree);
    }
  }
  const Pose2 truth{4.0, 5.0, 0.3};
  LaserParams laser;
  LaserScan scan;
  scan.count = static_cast<std::int32_t>(laser.beams);
  scan.angle_min_rad = laser.angle_min_rad;
  scan.angle_increment_rad = (laser.angle_max_rad - laser.angle_min_rad) / static_cast<double>(laser.beams - 1);
  scan.range_min_m = laser.range_min_m;
  scan.range_max_m = laser.range_max_m;
  const double lo = 2 * res;
  const double hi = n * res - 2 * res;
  for (int i = 0; i < scan.count; ++i) {  // ray to the inner face of the walls
    const double a = truth.yaw + scan.angle(i);
    const double dx = std::cos(a);
    const double dy = std::sin(a);
    double t = 1e9;
    if (dx > 0) t = std::min(t, (hi - truth.x) / dx);
    if (dx < 0) t = std::min(t, (lo - truth.x) / dx);
    if (dy > 0) t = std::min(t, (hi - truth.y) / dy);
    if (dy < 0) t = std::min(t, (lo - truth.y) / dy);
    scan.ranges_m[static_cast<std::size_t>(i)] = static_cast<float>(t);
  }
  localizer::LocalizerParams lp;
  lp.search.global = false;
  localizer::Localizer loc(map, amcl::AmclParams{}, ndt::NdtParams{}, lp, laser);
  const Pose2 start{truth.x + 0.2, truth.y - 0.1, truth.yaw};
  loc.init_gaussian(start, Cov3{0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.002});
  OdometrySample odom;
  Pose2 est{};
  for (int k = 0; k < 5; ++k) {
    odom.stamp_ns = scan.stamp_ns = (k + 1) * 100'000'000LL;
    est = loc.process(odom, scan).pose.estimate.map_T_base;
  }
  const double before = std::hypot(start.x - truth.x, start.y - truth.y);
  const double after = std::hypot(est.x - truth.x, est.y - truth.y);
  std::printf("consumer: estimate %.3f %.3f %.3f, error %.3f m (start %.3f m); scip transport %s\n", est.x, est.y,
              est.yaw, after, before, name_of(scip::ScipParams{}.transport).data());
  return after < before ? 0 : 1;
}
