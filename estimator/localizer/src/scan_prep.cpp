#include "agriloc/localizer/scan_prep.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace agriloc::localizer {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int kMaxGapBeams = 3;        // invalid beams bridged inside one segment
constexpr double kJoinBaseM = 0.15;    // end-point gap that always joins ...
constexpr double kJoinSpacing = 8.0;   // ... plus this many beam spacings (a surface seen at 7 deg)
constexpr double kSplitBaseM = 0.04;   // Douglas-Peucker tolerance ...
constexpr double kSplitPerM = 0.005;   // ... plus this share of the range
constexpr int kMinPieceBeams = 6;
constexpr int kMinShortBeams = 2;   // single beams are left to the sensor models

bool valid_range(float r, double lo, double hi) noexcept { return std::isfinite(r) && r >= lo && r < hi; }

}  // namespace

OdometrySample delayed_odometry(const OdometrySample& odom, double vx_mps, double wz_radps, double delay_s) noexcept {
  if (!(delay_s > 0.0) || !std::isfinite(vx_mps) || !std::isfinite(wz_radps)) return odom;
  OdometrySample out = odom;
  out.odom_T_base = odom.odom_T_base * se2_exp(vx_mps * delay_s, 0.0, wz_radps * delay_s);
  return out;
}

int deskew_scan(const LaserScan& in, LaserScan& out, const Pose2& base_T_laser, double vx_mps, double wz_radps,
                double dt_s) noexcept {
  out = in;
  const int n = std::clamp(in.count, 0, kMaxBeams);
  if (!(dt_s > 0.0) || n < 2 || !(in.angle_increment_rad > 0.0) || !std::isfinite(vx_mps) ||
      !std::isfinite(wz_radps) || (vx_mps == 0.0 && wz_radps == 0.0)) {
    return 0;
  }
  for (int i = 0; i < n; ++i) {
    const float r = in.ranges_m[static_cast<std::size_t>(i)];
    // Invalid readings keep their slot unless a moved point lands there.
    out.ranges_m[static_cast<std::size_t>(i)] = std::isfinite(r) ? kNaN : r;
  }
  const Pose2 laser_T_base = base_T_laser.inverse();
  const double inc = in.angle_increment_rad;
  const double a0 = in.angle_min_rad;
  const auto put = [&](long j, double r) {
    if (j < 0 || j >= n || !(r > 0.0)) return;
    float& slot = out.ranges_m[static_cast<std::size_t>(j)];
    const auto v = static_cast<float>(r);
    if (!std::isfinite(slot) || slot <= 0.0F || v < slot) slot = v;
  };
  int moved = 0;
  bool have_prev = false;
  double prev_x = 0.0, prev_y = 0.0, prev_r = 0.0, prev_f = 0.0;
  int prev_i = -10;
  for (int i = 0; i < n; ++i) {
    const float r = in.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r) || r <= 0.0F) continue;
    const double a = in.angle(i);
    const double t = static_cast<double>(i) * dt_s;
    // laser(stamp) <- base(stamp) <- base(t) <- laser(t)
    const Pose2 m = laser_T_base * se2_exp(vx_mps * t, 0.0, wz_radps * t) * base_T_laser;
    const Point2 p = m * Point2{r * std::cos(a), r * std::sin(a)};
    const double rr = std::hypot(p.x, p.y);
    const double f = (std::atan2(p.y, p.x) - a0) / inc;  // fractional slot of the moved point
    const long j = std::lround(f);
    if (j != i) ++moved;
    // Consecutive beams on one surface: every slot between them gets the
    // range where its ray crosses the chord (exact on straight surfaces).
    const bool joined = have_prev && i - prev_i == 1 && std::abs(rr - prev_r) <= 0.1 + 0.05 * rr && f > prev_f;
    if (joined) {
      const double dx = p.x - prev_x;
      const double dy = p.y - prev_y;
      for (long k = static_cast<long>(std::ceil(prev_f)); static_cast<double>(k) <= f; ++k) {
        const double th = a0 + static_cast<double>(k) * inc;
        const double ux = std::cos(th);
        const double uy = std::sin(th);
        const double den = ux * dy - uy * dx;
        if (std::abs(den) < 1e-12) continue;
        const double s = -(ux * prev_y - uy * prev_x) / den;
        put(k, ux * (prev_x + s * dx) + uy * (prev_y + s * dy));
      }
    } else {
      put(j, rr);
    }
    prev_x = p.x;
    prev_y = p.y;
    prev_r = rr;
    prev_f = f;
    prev_i = i;
    have_prev = true;
  }
  return moved;
}

ScanPrep::ScanPrep(const ScanParams& params, const amcl::LikelihoodField& field, const OccupancyGrid& map,
                   const Pose2& base_T_laser) noexcept
    : params_(params), field_(&field), origin_(map.origin()), inv_res_(1.0 / map.resolution()),
      base_T_laser_(base_T_laser) {}

bool ScanPrep::near_map(const Pose2& map_T_laser, double lx, double ly, double tol_m) const noexcept {
  const Point2 w = map_T_laser * Point2{lx, ly};
  const Point2 g = origin_.inverse() * w;
  const auto col = static_cast<int>(std::floor(g.x * inv_res_));
  const auto row = static_cast<int>(std::floor(g.y * inv_res_));
  return field_->distance_m(col, row) <= tol_m;
}

void ScanPrep::filter(LaserScan& s, const Pose2& map_T_base, double tol_m, double tol_rad) noexcept {
  const int n = std::clamp(s.count, 0, kMaxBeams);
  const double lo = std::max(s.range_min_m, 0.01);
  const double hi = s.range_max_m > 0.0 ? s.range_max_m : std::numeric_limits<double>::infinity();
  const double inc = std::abs(s.angle_increment_rad);
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const float r = s.ranges_m[static_cast<std::size_t>(i)];
    if (!valid_range(r, lo, hi)) continue;
    const double a = s.angle(i);
    px_[static_cast<std::size_t>(m)] = static_cast<float>(r * std::cos(a));
    py_[static_cast<std::size_t>(m)] = static_cast<float>(r * std::sin(a));
    idx_[static_cast<std::size_t>(m)] = static_cast<std::int16_t>(i);
    ++m;
  }
  const Pose2 map_T_laser = map_T_base * base_T_laser_;
  const auto P = [&](int k) { return Point2{px_[static_cast<std::size_t>(k)], py_[static_cast<std::size_t>(k)]}; };
  const double ext = params_.extended_m;
  int a = 0;
  while (a < m) {
    // Segment [a, b]: range-continuous valid points.
    int b = a;
    double path = 0.0;
    while (b + 1 < m) {
      const int gap = idx_[static_cast<std::size_t>(b + 1)] - idx_[static_cast<std::size_t>(b)];
      const Point2 p = P(b);
      const Point2 q = P(b + 1);
      const double d = std::hypot(q.x - p.x, q.y - p.y);
      const double rq = std::hypot(q.x, q.y);
      if (gap > kMaxGapBeams + 1 || d > kJoinBaseM + kJoinSpacing * rq * inc * gap) break;
      path += d;
      ++b;
    }
    if (params_.short_segments && (b - a + 1 < kMinPieceBeams || path < ext) && b - a + 1 >= kMinShortBeams) {
      // A short segment (undergrowth, a piece of a ground arc between gaps)
      // with too few points near the map: removed as a whole.
      int near = 0;
      for (int k = a; k <= b; ++k) {
        const Point2 q = P(k);
        if (near_map(map_T_laser, q.x, q.y, tol_m + tol_rad * std::hypot(q.x, q.y))) ++near;
      }
      if (static_cast<double>(near) < params_.min_consistent * static_cast<double>(b - a + 1)) {
        ++stats_.removed_pieces;
        for (int k = a; k <= b; ++k) {
          float& r = s.ranges_m[static_cast<std::size_t>(idx_[static_cast<std::size_t>(k)])];
          if (std::isfinite(r)) {
            r = kNaN;
            ++stats_.removed_beams;
          }
        }
      }
    }
    if (b - a + 1 >= kMinPieceBeams && path >= ext) {
      // Douglas-Peucker into nearly straight pieces; test the long ones.
      int top = 0;
      stack_[static_cast<std::size_t>(top++)] = static_cast<std::int16_t>(a);
      stack_[static_cast<std::size_t>(top++)] = static_cast<std::int16_t>(b);
      while (top > 0) {
        const int e = stack_[static_cast<std::size_t>(--top)];
        const int f = stack_[static_cast<std::size_t>(--top)];
        const Point2 p0 = P(f);
        const Point2 p1 = P(e);
        const double cx = p1.x - p0.x;
        const double cy = p1.y - p0.y;
        const double chord = std::hypot(cx, cy);
        int worst = -1;
        double worst_d = 0.0;
        if (e - f >= 2) {
          for (int k = f + 1; k < e; ++k) {
            const Point2 q = P(k);
            const double dd = chord > 1e-9 ? std::abs(cx * (q.y - p0.y) - cy * (q.x - p0.x)) / chord
                                           : std::hypot(q.x - p0.x, q.y - p0.y);
            if (dd > worst_d) {
              worst_d = dd;
              worst = k;
            }
          }
        }
        const Point2 mid = P((f + e) / 2);
        const double tol = kSplitBaseM + kSplitPerM * std::hypot(mid.x, mid.y);
        if (worst >= 0 && worst_d > tol) {
          stack_[static_cast<std::size_t>(top++)] = static_cast<std::int16_t>(f);
          stack_[static_cast<std::size_t>(top++)] = static_cast<std::int16_t>(worst);
          stack_[static_cast<std::size_t>(top++)] = static_cast<std::int16_t>(worst);
          stack_[static_cast<std::size_t>(top++)] = static_cast<std::int16_t>(e);
          continue;
        }
        if (chord < ext || e - f + 1 < kMinPieceBeams) continue;
        ++stats_.extended_pieces;
        int near = 0;
        for (int k = f; k <= e; ++k) {
          const Point2 q = P(k);
          if (near_map(map_T_laser, q.x, q.y, tol_m + tol_rad * std::hypot(q.x, q.y))) ++near;
        }
        if (static_cast<double>(near) >= params_.min_consistent * static_cast<double>(e - f + 1)) continue;
        ++stats_.removed_pieces;
        for (int k = f; k <= e; ++k) {
          float& r = s.ranges_m[static_cast<std::size_t>(idx_[static_cast<std::size_t>(k)])];
          if (std::isfinite(r)) {
            r = kNaN;
            ++stats_.removed_beams;
          }
        }
      }
    }
    a = b + 1;
  }
}

const LaserScan& ScanPrep::prepare(const LaserScan& scan, double vx_mps, double wz_radps, bool have_prior,
                                   const Pose2& prior, double prior_std_m, double prior_yaw_tol_rad) noexcept {
  stats_ = ScanPrepStats{};
  const double dt = scan.time_increment_s > 0.0 ? scan.time_increment_s : params_.time_increment_s;
  if (params_.deskew && dt > 0.0) {
    stats_.moved_beams = deskew_scan(scan, out_, base_T_laser_, vx_mps, wz_radps, dt);
  } else {
    out_ = scan;
  }
  if (params_.extended_filter && have_prior && std::isfinite(prior_std_m) && prior_std_m <= params_.max_prior_std_m) {
    stats_.filtered = true;
    filter(out_, prior, params_.map_tolerance_m + 2.0 * prior_std_m,
           std::isfinite(prior_yaw_tol_rad) ? std::max(0.0, prior_yaw_tol_rad) : 0.0);
  }
  return out_;
}

}  // namespace agriloc::localizer
