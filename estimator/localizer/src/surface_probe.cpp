#include "agriloc/localizer/surface_probe.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace agriloc::localizer {
namespace {
constexpr std::int8_t kOccupiedMin = 65;  // map_server occupied_thresh 0.65
}  // namespace

SurfaceProbe::SurfaceProbe(const OccupancyGrid& map)
    : width_(map.width()), height_(map.height()), resolution_m_(map.resolution()),
      grid_T_world_(map.origin().inverse()) {
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  bits_.assign((n + 63) / 64, 0);
  const std::int8_t* v = map.data().data();
  for (std::size_t i = 0; i < n; ++i) {
    if (v[i] >= kOccupiedMin) bits_[i / 64] |= std::uint64_t{1} << (i % 64);
  }
}

bool SurfaceProbe::occupied(int c, int r) const noexcept {
  if (c < 0 || r < 0 || c >= width_ || r >= height_) return false;
  const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(c);
  return ((bits_[i / 64] >> (i % 64)) & 1U) != 0U;
}

double SurfaceProbe::cast(double x, double y, double dx, double dy, double max_cells) const noexcept {
  // Amanatides & Woo: step cell by cell; t is the distance [cells] at which
  // the ray enters the current cell.
  int c = static_cast<int>(std::floor(x));
  int r = static_cast<int>(std::floor(y));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int sc = dx > 0.0 ? 1 : -1;
  const int sr = dy > 0.0 ? 1 : -1;
  const double tdx = dx != 0.0 ? std::abs(1.0 / dx) : kInf;
  const double tdy = dy != 0.0 ? std::abs(1.0 / dy) : kInf;
  double tx = dx > 0.0 ? (c + 1 - x) * tdx : (dx < 0.0 ? (x - c) * tdx : kInf);
  double ty = dy > 0.0 ? (r + 1 - y) * tdy : (dy < 0.0 ? (y - r) * tdy : kInf);
  double t = 0.0;
  if (occupied(c, r)) return -1.0;  // the laser inside an obstacle: no reading
  while (t <= max_cells) {
    if (tx < ty) {
      t = tx;
      tx += tdx;
      c += sc;
    } else {
      t = ty;
      ty += tdy;
      r += sr;
    }
    if (c < 0 || r < 0 || c >= width_ || r >= height_) return -1.0;
    if (occupied(c, r)) return t <= max_cells ? t : -1.0;
  }
  return -1.0;
}

void SurfaceProbe::add_scan(const LaserScan& scan, const Pose2& map_T_laser) noexcept {
  const Pose2 g = grid_T_world_ * map_T_laser;
  const double inv_res = 1.0 / resolution_m_;
  const double x = g.x * inv_res;
  const double y = g.y * inv_res;
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  const double window_m = kWindowCells * resolution_m_;
  const int n = std::clamp(scan.count, 0, kMaxBeams);
  for (int i = 0; i < n; i += kBeamStride) {
    const double range = scan.ranges_m[static_cast<std::size_t>(i)];
    const double rmax = scan.range_max_m > 0.0 ? std::min(kMaxRangeM, scan.range_max_m) : kMaxRangeM;
    if (!std::isfinite(range) || range <= scan.range_min_m || range >= rmax) {
      continue;
    }
    const double a = g.yaw + scan.angle(i);
    const double entry_cells = cast(x, y, std::cos(a), std::sin(a), (range + window_m) * inv_res);
    if (entry_cells < 0.0) continue;
    const double residual = range - entry_cells * resolution_m_;
    if (std::abs(residual) > window_m) continue;
    sum_m_ += residual;
    ++beams_;
  }
}

}  // namespace agriloc::localizer
