#include "agriloc/sim/map_styles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "agriloc/sim/field.hpp"
#include "agriloc/sim/rng.hpp"
#include "agriloc/sim/route.hpp"

namespace agriloc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kBucketM = 3.0;
constexpr double kStepS = 0.005;
constexpr double kDriveMarginS = 120.0;   // beyond the route length / speed (turns are slower)
constexpr int kBeamStride = 2;            // every other beam is inserted

/// The occupancy value of a cell at distance d from a surveyed circle of radius r.
std::int8_t style_value(MapStyle style, double d, double r, double res) {
  switch (style) {
    case MapStyle::kThinRing:
      return std::abs(d - r) <= res / 2.0 ? OccupancyGrid::kOccupied : OccupancyGrid::kFree;
    case MapStyle::kThickRing:
      if (d > r) return OccupancyGrid::kFree;
      return d >= r - kThickRingM ? OccupancyGrid::kOccupied : OccupancyGrid::kUnknown;
    case MapStyle::kOuterBand:
      if (d > r + kOuterBandM) return OccupancyGrid::kFree;
      return d >= r ? OccupancyGrid::kOccupied : OccupancyGrid::kUnknown;
    case MapStyle::kDisk:
    case MapStyle::kSlam:
      break;
  }
  return d <= r ? OccupancyGrid::kOccupied : OccupancyGrid::kFree;
}

int rank(std::int8_t v) {
  return v == OccupancyGrid::kOccupied ? 2 : (v == OccupancyGrid::kUnknown ? 1 : 0);
}

}  // namespace

OccupancyGrid draw_survey_map(const std::vector<Trunk>& trunks, double width_m, double height_m,
                              double resolution_m, MapStyle style) {
  if (style == MapStyle::kDisk || style == MapStyle::kSlam) return rasterize(trunks, width_m, height_m, resolution_m);
  const int nx = static_cast<int>(std::llround(width_m / resolution_m));
  const int ny = static_cast<int>(std::llround(height_m / resolution_m));
  OccupancyGrid g(nx, ny, resolution_m, Pose2{});
  std::fill(g.data().begin(), g.data().end(), OccupancyGrid::kFree);
  for (const Trunk& t : trunks) {
    const double reach = t.radius_m + kOuterBandM + resolution_m;
    const int c0 = std::max(0, static_cast<int>(std::floor((t.centre.x - reach) / resolution_m)));
    const int c1 = std::min(nx - 1, static_cast<int>(std::floor((t.centre.x + reach) / resolution_m)));
    const int r0 = std::max(0, static_cast<int>(std::floor((t.centre.y - reach) / resolution_m)));
    const int r1 = std::min(ny - 1, static_cast<int>(std::floor((t.centre.y + reach) / resolution_m)));
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const double d = std::hypot((c + 0.5) * resolution_m - t.centre.x, (r + 0.5) * resolution_m - t.centre.y);
        const std::int8_t v = style_value(style, d, t.radius_m, resolution_m);
        if (rank(v) > rank(g.at(c, r))) g.set(c, r, v);
      }
    }
  }
  return g;
}

OccupancyGrid make_map(const SimOptions& o, const World& world, MapStyle style, SlamMapStats* stats) {
  const double res = o.plantation.resolution_m;
  switch (style) {
    case MapStyle::kDisk: return rasterize(world.mapped_trunks, world.width_m, world.height_m, res);
    case MapStyle::kSlam: return build_slam_map(o, world, stats);
    default: return draw_survey_map(world.mapped_trunks, world.width_m, world.height_m, res, style);
  }
}

std::int8_t threshold_log_odds(float l, bool seen) noexcept {
  if (!seen) return OccupancyGrid::kUnknown;
  const double p = 1.0 / (1.0 + std::exp(-static_cast<double>(l)));
  if (p >= kMapOccupiedThresh) return OccupancyGrid::kOccupied;
  if (p <= kMapFreeThresh) return OccupancyGrid::kFree;
  return OccupancyGrid::kUnknown;
}

OccupancyGrid build_slam_map(const SimOptions& o, const World& world, SlamMapStats* stats) {
  const double res = o.plantation.resolution_m;
  const int nx = static_cast<int>(std::llround(world.width_m / res));
  const int ny = static_cast<int>(std::llround(world.height_m / res));
  std::vector<float> lo(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), 0.0F);
  std::vector<std::uint8_t> seen(lo.size(), 0);

  const Route route = plan_coverage_route(world);
  const FieldOptions& fo = o.field;
  DriveOptions dopt;
  dopt.cruise_mps = fo.slam_speed_mps;
  const double length = route.points.empty() ? 0.0 : route.points.back().s;
  const DriveResult dr = drive(route, dopt, 0, length / fo.slam_speed_mps + kDriveMarginS, o.seed ^ 0x51A3ULL);

  const FieldIndex field_index = world.realistic ? FieldIndex(world.mapped_field, kBucketM) : FieldIndex();
  const TrunkIndex trunk_index(world.mapped_trunks, kBucketM);
  const LaserParams& laser = o.laser;
  const auto n = static_cast<int>(laser.beams);
  const double inc = (laser.angle_max_rad - laser.angle_min_rad) / static_cast<double>(n - 1);
  const Pose2 base_T_laser = laser.base_T_laser_pose();
  const auto every = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(1.0 / (fo.slam_scan_rate_hz * kStepS))));
  const double dt = static_cast<double>(every) * kStepS;
  Rng er = make_rng(o.seed, Stream::kSlam);
  const double yaw_sd = fo.slam_yaw_sd_deg * std::numbers::pi / 180.0;
  const double decay = std::exp(-dt / fo.slam_error_tau_s);
  const double kick = std::sqrt(1.0 - decay * decay);
  double ex = fo.slam_xy_sd_m * er.normal();
  double ey = fo.slam_xy_sd_m * er.normal();
  double eyaw = yaw_sd * er.normal();
  double se_xy = 0.0;
  double se_yaw = 0.0;
  std::int64_t n_scans = 0;
  const LaserNoiseOptions& ln = o.laser_noise;

  // Trace one beam from (x0, y0) to (x1, y1) in map coordinates.
  const auto insert = [&](double x0, double y0, double x1, double y1) {
    int cx = static_cast<int>(std::floor(x0 / res));
    int cy = static_cast<int>(std::floor(y0 / res));
    const int ex_c = static_cast<int>(std::floor(x1 / res));
    const int ey_c = static_cast<int>(std::floor(y1 / res));
    const double dx = x1 - x0;
    const double dy = y1 - y0;
    const int sx = dx > 0 ? 1 : -1;
    const int sy = dy > 0 ? 1 : -1;
    const double tdx = std::abs(dx) < 1e-12 ? kInf : res / std::abs(dx);
    const double tdy = std::abs(dy) < 1e-12 ? kInf : res / std::abs(dy);
    double tmx = std::abs(dx) < 1e-12 ? kInf : ((cx + (dx > 0 ? 1 : 0)) * res - x0) / dx;
    double tmy = std::abs(dy) < 1e-12 ? kInf : ((cy + (dy > 0 ? 1 : 0)) * res - y0) / dy;
    const int max_steps = std::abs(ex_c - cx) + std::abs(ey_c - cy) + 2;
    for (int step = 0; step < max_steps; ++step) {
      if (cx == ex_c && cy == ey_c) break;
      if (cx >= 0 && cy >= 0 && cx < nx && cy < ny) {
        const std::size_t i = static_cast<std::size_t>(cy) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(cx);
        lo[i] = static_cast<float>(std::max(-kSlamLogOddsClamp, lo[i] + kSlamLogOddsMiss));
        seen[i] = 1;
      }
      if (tmx < tmy) {
        cx += sx;
        tmx += tdx;
      } else {
        cy += sy;
        tmy += tdy;
      }
    }
    if (ex_c >= 0 && ey_c >= 0 && ex_c < nx && ey_c < ny) {
      const std::size_t i = static_cast<std::size_t>(ey_c) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(ex_c);
      lo[i] = static_cast<float>(std::min(kSlamLogOddsClamp, lo[i] + kSlamLogOddsHit));
      seen[i] = 1;
    }
  };

  double distance = 0.0;
  for (std::size_t k = 0; k < dr.states.size(); k += every) {
    const TrueState& s = dr.states[k];
    distance += std::abs(s.v_mps) * dt;
    ex = decay * ex + kick * fo.slam_xy_sd_m * er.normal();
    ey = decay * ey + kick * fo.slam_xy_sd_m * er.normal();
    eyaw = decay * eyaw + kick * yaw_sd * er.normal();
    se_xy += ex * ex + ey * ey;
    se_yaw += eyaw * eyaw;
    const Pose2 true_laser = s.map_T_base * base_T_laser;
    const Pose2 slam_laser{true_laser.x + ex, true_laser.y + ey, normalize_angle(true_laser.yaw + eyaw)};
    Pose3 base3{};
    if (world.realistic) {
      const Attitude att = attitude_on(world.mapped_field.terrain, s.map_T_base, fo.wheelbase_m, fo.track_m);
      base3 = pose3_from_rpy(att.roll_rad, att.pitch_rad, s.map_T_base.yaw, {s.map_T_base.x, s.map_T_base.y, att.z_m});
    }
    const Vec3 origin = base3.apply({base_T_laser.x, base_T_laser.y, fo.laser_height_m});
    Rng nr = make_rng(o.seed, Stream::kSlamLaser, static_cast<std::uint64_t>(n_scans));
    const std::uint64_t key = (o.seed * 0xD1B54A32D192ED03ULL) ^ (static_cast<std::uint64_t>(n_scans) << 20);
    for (int i = 0; i < n; i += kBeamStride) {
      const double a = base_T_laser.yaw + laser.angle_min_rad + i * inc;
      double r = kInf;
      if (world.realistic) {
        const Vec3 d = base3.rotate({std::cos(a), std::sin(a), 0.0});
        r = field_index.cast(origin, d, laser.range_max_m, key ^ (static_cast<std::uint64_t>(i) << 1), nullptr);
      } else {
        r = trunk_index.cast({true_laser.x, true_laser.y}, true_laser.yaw + (a - base_T_laser.yaw), laser.range_max_m);
      }
      const double gauss = nr.normal();
      if (!std::isfinite(r)) continue;
      r += gauss * (ln.range_sd_m + ln.range_sd_per_m * r);
      if (r < laser.range_min_m || r > laser.range_max_m) continue;
      const double beam = slam_laser.yaw + (a - base_T_laser.yaw);
      insert(slam_laser.x, slam_laser.y, slam_laser.x + r * std::cos(beam), slam_laser.y + r * std::sin(beam));
    }
    ++n_scans;
  }

  OccupancyGrid g(nx, ny, res, Pose2{});
  for (std::size_t i = 0; i < lo.size(); ++i) g.data()[i] = threshold_log_odds(lo[i], seen[i] != 0);
  if (stats != nullptr) {
    stats->duration_s = static_cast<double>(dr.states.size()) * kStepS;
    stats->distance_m = distance;
    stats->scans = n_scans;
    stats->xy_error_rms_m = n_scans > 0 ? std::sqrt(se_xy / static_cast<double>(n_scans)) : 0.0;
    stats->yaw_error_rms_rad = n_scans > 0 ? std::sqrt(se_yaw / static_cast<double>(n_scans)) : 0.0;
  }
  return g;
}

}  // namespace agriloc::sim
