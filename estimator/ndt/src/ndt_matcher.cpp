#include "agriloc/ndt/ndt_matcher.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cmath>
#include <cstring>
#include <numbers>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

namespace agriloc::ndt {
namespace {

constexpr double kArmijo = 1e-4;
// Points whose Gaussian weight is below exp(-kNegligibleExponent) contribute nothing.
constexpr double kNegligibleExponent = 30.0;

// Two doubles (the cells of two overlapping grids): GCC/Clang vector
// extension, one SSE2 register on x86-64. Element-wise IEEE arithmetic, so
// the result does not depend on the instruction set.
using V2 = double __attribute__((vector_size(16)));
using M2 = std::int64_t __attribute__((vector_size(16)));  // comparison result: all ones / zero
constexpr std::size_t kLanes = 2;

// {*a, *b} without a round trip through the stack.
inline V2 gather(const double* a, const double* b) noexcept {
#if defined(__SSE2__)
  return _mm_loadh_pd(_mm_load_sd(a), b);
#else
  return V2{*a, *b};
#endif
}

// The cell of a lane whose grid has no cell at the point: far away, so its
// exponent is never below kNegligibleExponent (its weight is masked to zero).
constexpr NdtCell kSentinelCell{1e30, 1e30, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0};

// v where m is all ones, +0.0 where it is zero.
inline void keep(V2& v, const M2& m) noexcept { v = __builtin_bit_cast(V2, __builtin_bit_cast(M2, v) & m); }

inline double lane_sum(const V2& v) noexcept { return v[0] + v[1]; }

inline V2 load(const double* p) noexcept {
  V2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// e = exp(-x), x >= 0, lane by lane; exact to < 3e-8 relative for x <=
// kNegligibleExponent (beyond, or NaN: any bits, possibly inf or NaN; callers
// mask those lanes with a bitwise AND, so nothing propagates): 2^n * 2^f,
// n = round(-x log2 e) by the 1.5 * 2^52 rounding trick, 2^f by a degree-6
// Taylor polynomial of exp(f ln 2) on f in [-0.5, 0.5]. Deterministic.
inline void exp_neg(V2& e, const V2& x) noexcept {
  constexpr double kRound = 6755399441055744.0;  // 1.5 * 2^52
  const V2 t = x * -std::numbers::log2e;
  const V2 big = t + kRound;                // n = round(t) in the low mantissa bits
  const V2 f = (t - (big - kRound)) * std::numbers::ln2;
  // Estrin's scheme (short dependency chains): (1 + f) + f^2 (1/2 + f/6) + f^4 (1/24 + f/120 + f^2/720)
  const V2 f2 = f * f;
  const V2 hi = (1.0 / 24.0 + f * (1.0 / 120.0)) + f2 * (1.0 / 720.0);
  const V2 p = (1.0 + f) + f2 * ((0.5 + f * (1.0 / 6.0)) + f2 * hi);
  const M2 n = __builtin_bit_cast(M2, big) - std::bit_cast<std::int64_t>(kRound);
  const M2 two_n = (n + 1023) << 52;
  e = p * __builtin_bit_cast(V2, two_n);
}

constexpr double kNumericalRatio = 1e-9;  // Hessian directions ignored as numerically zero

struct Eigen3 {
  Eigen::Matrix3d vectors;
  Eigen::Vector3d values;  // ascending
};

Eigen3 scaled_eigen(const std::array<double, 9>& h, double inv_l) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = h[static_cast<std::size_t>(r * 3 + c)];
  }
  const Eigen::Vector3d s(1.0, 1.0, inv_l);
  m = s.asDiagonal() * m * s.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.compute(m);  // iterative: computeDirect loses accuracy on ill-conditioned (degenerate) input
  return {es.eigenvectors(), es.eigenvalues()};
}

}  // namespace

NdtMatcher::NdtMatcher(const NdtMap& map, const NdtParams& params)
    : map_(&map), params_(params), moments_(std::make_unique<Moments>()) {}

int NdtMatcher::set_scan(const LaserScan& scan, const Pose2& base_T_laser) noexcept {
  const std::int32_t n = std::clamp(scan.count, 0, kMaxBeams);
  if (n != cached_count_ || scan.angle_min_rad != cached_angle_min_ ||
      scan.angle_increment_rad != cached_increment_) {
    for (int i = 0; i < n; ++i) {
      cos_[static_cast<std::size_t>(i)] = std::cos(scan.angle(i));
      sin_[static_cast<std::size_t>(i)] = std::sin(scan.angle(i));
    }
    cached_count_ = n;
    cached_angle_min_ = scan.angle_min_rad;
    cached_increment_ = scan.angle_increment_rad;
  }
  const double lo = std::max(scan.range_min_m, params_.min_range_m);
  const double hi = std::min(scan.range_max_m > 0.0 ? scan.range_max_m : params_.max_range_m,
                             params_.max_range_m);
  const double spacing2 = params_.min_point_spacing_m * params_.min_point_spacing_m;
  const double c = std::cos(base_T_laser.yaw);
  const double s = std::sin(base_T_laser.yaw);
  count_ = 0;
  for (int i = 0; i < n; ++i) {
    const double r = static_cast<double>(scan.ranges_m[static_cast<std::size_t>(i)]);
    if (!std::isfinite(r) || r < lo || r >= hi) continue;
    const double lx = r * cos_[static_cast<std::size_t>(i)];
    const double ly = r * sin_[static_cast<std::size_t>(i)];
    const Point2 p{base_T_laser.x + c * lx - s * ly, base_T_laser.y + s * lx + c * ly};
    if (count_ > 0 && spacing2 > 0.0) {
      const Point2& q = points_[static_cast<std::size_t>(count_ - 1)];
      const double dx = p.x - q.x;
      const double dy = p.y - q.y;
      if (dx * dx + dy * dy < spacing2) continue;
    }
    points_[static_cast<std::size_t>(count_++)] = p;
  }
  finish_points();
  return count_;
}

int NdtMatcher::set_points(std::span<const Point2> base_points) noexcept {
  count_ = static_cast<int>(std::min<std::size_t>(base_points.size(), kMaxBeams));
  std::copy_n(base_points.begin(), count_, points_.begin());
  finish_points();
  return count_;
}

void NdtMatcher::finish_points() noexcept {
  const auto cap = static_cast<int>(params_.max_points);
  if (count_ > cap) {  // even subsampling, in place (source index >= destination)
    for (int i = 0; i < cap; ++i) {
      const auto src = static_cast<std::size_t>(static_cast<std::int64_t>(i) * count_ / cap);
      points_[static_cast<std::size_t>(i)] = points_[src];
    }
    count_ = cap;
  }
  double sum = 0.0;
  for (int i = 0; i < count_; ++i) {
    const Point2& p = points_[static_cast<std::size_t>(i)];
    sum += p.x * p.x + p.y * p.y;
  }
  scale_length_m_ = count_ > 0 ? std::max(1.0, std::sqrt(sum / count_)) : 1.0;
}

ScoreDerivatives NdtMatcher::evaluate(const Pose2& pose, int level) const noexcept {
  return evaluate_strided(pose, level, 1);
}

ScoreDerivatives NdtMatcher::evaluate_strided(const Pose2& pose, int level, int stride) const noexcept {
  // Pass 1a looks up every point's cells; pass 1b scores them into the
  // point's weighted moments (with the loads' addresses known up front, no
  // arithmetic waits on a lookup); pass 2 maps the moments through the
  // point's Jacobian J = [I | (-ry, rx)] into score, gradient, Hessian and
  // information (the same sums as term by term, J being linear per point,
  // with half the arithmetic).
  const std::size_t used = look_up_cells(pose, level, stride);
  score_cells(pose, level, used);
  return sum_derivatives(level, used);
}

std::size_t NdtMatcher::look_up_cells(const Pose2& pose, int level, int stride) const noexcept {
  // Every point's cells in the level's overlapping grids (the sentinel where
  // a grid has none); a point with no cell is dropped.
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  const NdtCell* cells = map_->cells();
  const int grids = map_->grids_per_level();
  std::array<const NdtGrid*, kMaxOverlapGrids> grid{};
  for (int gi = 0; gi < grids; ++gi) grid[static_cast<std::size_t>(gi)] = &map_->grid(level, gi);
  Moments& mo = *moments_;
  std::size_t n = 0;
  for (int i = 0; i < count_; i += stride) {
    const Point2& p = points_[static_cast<std::size_t>(i)];
    const double rx = c * p.x - s * p.y;  // R * p
    const double ry = s * p.x + c * p.y;
    const double x = pose.x + rx;
    const double y = pose.y + ry;
    std::array<const NdtCell*, kMaxOverlapGrids>& cp = mo.cells[n];
    bool any = false;
    for (std::size_t gi = 0; gi < kMaxOverlapGrids; ++gi) {
      const NdtCell* cell = grid[gi] != nullptr ? grid[gi]->lookup(x, y, cells) : nullptr;
      any = any || cell != nullptr;
      cp[gi] = cell != nullptr ? cell : &kSentinelCell;
    }
    mo.rx[n] = rx;
    mo.ry[n] = ry;
    n += any ? 1U : 0U;
  }
  return n;
}

void NdtMatcher::score_cells(const Pose2& pose, int level, std::size_t used) const noexcept {
  // Per point, its cells two at a time in the lanes of a V2 (the sentinel's
  // weight masked to zero), summed into the point's weighted moments.
  const LevelConstants& k = map_->constants(level);
  const double d1 = k.d1;
  const double d2 = k.d2;
  const double half_d2 = 0.5 * d2;
  const int grids = map_->grids_per_level();
  Moments& mo = *moments_;
  for (std::size_t n = 0; n < used; ++n) {
    const std::array<const NdtCell*, kMaxOverlapGrids>& cp = mo.cells[n];
    const double rx = mo.rx[n];
    const double ry = mo.ry[n];
    const double x = pose.x + rx;
    const double y = pose.y + ry;
    V2 e{}, fbx{}, fby{}, m00{}, m01{}, m11{}, gxx{}, gxy{}, gyy{};
    for (int g = 0; g < grids; g += static_cast<int>(kLanes)) {
      const NdtCell* a = cp[static_cast<std::size_t>(g)];
      const NdtCell* b = cp[static_cast<std::size_t>(g) + 1];
      const V2 qx = x - gather(&a->mean_x_m, &b->mean_x_m);
      const V2 qy = y - gather(&a->mean_y_m, &b->mean_y_m);
      const V2 cxx = gather(&a->inv_xx, &b->inv_xx);
      const V2 cxy = gather(&a->inv_xy, &b->inv_xy);
      const V2 cyy = gather(&a->inv_yy, &b->inv_yy);
      const V2 bx = cxx * qx + cxy * qy;  // Sigma^-1 q
      const V2 by = cxy * qx + cyy * qy;
      const V2 expo = half_d2 * (qx * bx + qy * by);
      V2 w;
      exp_neg(w, expo);
      keep(w, __builtin_bit_cast(M2, expo <= kNegligibleExponent));
      const V2 f = (-d1 * d2) * w;  // > 0
      const V2 fx = f * bx;
      const V2 fy = f * by;
      e += w;
      fbx += fx;
      fby += fy;
      // M = f (C - d2 b b^T)
      m00 += f * cxx - d2 * (fx * bx);
      m01 += f * cxy - d2 * (fx * by);
      m11 += f * cyy - d2 * (fy * by);
      gxx += w * gather(&a->geo_xx, &b->geo_xx);
      gxy += w * gather(&a->geo_xy, &b->geo_xy);
      gyy += w * gather(&a->geo_yy, &b->geo_yy);
    }
    mo.e[n] = lane_sum(e);
    mo.bx[n] = lane_sum(fbx);
    mo.by[n] = lane_sum(fby);
    mo.m00[n] = lane_sum(m00);
    mo.m01[n] = lane_sum(m01);
    mo.m11[n] = lane_sum(m11);
    mo.gxx[n] = lane_sum(gxx);
    mo.gxy[n] = lane_sum(gxy);
    mo.gyy[n] = lane_sum(gyy);
  }
}

ScoreDerivatives NdtMatcher::sum_derivatives(int level, std::size_t used) const noexcept {
  // J^T (.) J, the second-order term -q^T C R p = -(b . r) in h22; two points
  // per register (an odd count is padded with a zero point).
  Moments& mo = *moments_;
  std::size_t n = used;
  if ((n & 1U) != 0) {
    for (auto* a : {&mo.rx, &mo.ry, &mo.e, &mo.bx, &mo.by, &mo.m00, &mo.m01, &mo.m11, &mo.gxx, &mo.gxy, &mo.gyy}) {
      (*a)[n] = 0.0;
    }
    ++n;
  }
  V2 sc{}, g0{}, g1{}, g2{};
  for (std::size_t j = 0; j < n; j += 2) {
    const V2 bx = load(&mo.bx[j]), by = load(&mo.by[j]);
    sc += load(&mo.e[j]);
    g0 += bx;
    g1 += by;
    g2 += load(&mo.rx[j]) * by - load(&mo.ry[j]) * bx;
  }
  V2 h00{}, h01{}, h02{}, h11{}, h12{}, h22{};
  for (std::size_t j = 0; j < n; j += 2) {
    const V2 rx = load(&mo.rx[j]), ry = load(&mo.ry[j]);
    const V2 m00 = load(&mo.m00[j]), m01 = load(&mo.m01[j]), m11 = load(&mo.m11[j]);
    h00 += m00;
    h01 += m01;
    h11 += m11;
    h02 += rx * m01 - ry * m00;
    h12 += rx * m11 - ry * m01;
    h22 += (ry * ry) * m00 - (2.0 * rx * ry) * m01 + (rx * rx) * m11 -
           (rx * load(&mo.bx[j]) + ry * load(&mo.by[j]));
  }
  V2 i00{}, i01{}, i02{}, i11{}, i12{}, i22{};
  for (std::size_t j = 0; j < n; j += 2) {
    const V2 rx = load(&mo.rx[j]), ry = load(&mo.ry[j]);
    const V2 gxx = load(&mo.gxx[j]), gxy = load(&mo.gxy[j]), gyy = load(&mo.gyy[j]);
    i00 += gxx;
    i01 += gxy;
    i11 += gyy;
    i02 += rx * gxy - ry * gxx;
    i12 += rx * gyy - ry * gxy;
    i22 += (ry * ry) * gxx - (2.0 * rx * ry) * gxy + (rx * rx) * gyy;
  }
  ScoreDerivatives out;
  out.score = map_->constants(level).d1 * lane_sum(sc);
  out.gradient = {lane_sum(g0), lane_sum(g1), lane_sum(g2)};
  const double s01 = lane_sum(h01), s02 = lane_sum(h02), s12 = lane_sum(h12);
  out.hessian = {lane_sum(h00), s01, s02, s01, lane_sum(h11), s12, s02, s12, lane_sum(h22)};
  const double t01 = lane_sum(i01), t02 = lane_sum(i02), t12 = lane_sum(i12);
  out.information = {lane_sum(i00), t01, t02, t01, lane_sum(i11), t12, t02, t12, lane_sum(i22)};
  return out;
}

double NdtMatcher::fitness(const Pose2& pose, double* inlier_fraction) const noexcept {
  const double cap = params_.fitness_max_distance_m;
  double sum = 0.0;
  int inliers = 0;
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  for (int i = 0; i < count_; ++i) {
    const Point2& p = points_[static_cast<std::size_t>(i)];
    const double d = std::min(cap, map_->distance_m({pose.x + c * p.x - s * p.y, pose.y + s * p.x + c * p.y}));
    sum += d * d;
    if (d < kInlierDistanceM) ++inliers;
  }
  if (inlier_fraction != nullptr) {
    *inlier_fraction = count_ > 0 ? static_cast<double>(inliers) / count_ : 0.0;
  }
  return count_ > 0 ? sum / count_ : 0.0;
}

NdtResult NdtMatcher::align(const Pose2& guess, int first_level) noexcept {
  NdtResult res;
  res.map_T_base = guess;
  res.points = count_;
  res.scale_length_m = scale_length_m_;
  if (count_ < kMinPoints) return res;
  res.ran = true;
  const double inv_l = 1.0 / scale_length_m_;
  const double ratio = params_.degenerate_eigen_ratio;
  Pose2 pose = guess;
  ScoreDerivatives cur;
  const int levels = map_->levels();
  for (int level = std::clamp(first_level, 0, levels - 1); level < levels; ++level) {
    // Coarse levels use every 2^(levels-1-level)-th point (at least kMinPoints).
    int stride = 1 << (levels - 1 - level);
    while (stride > 1 && count_ / stride < kMinPoints) stride /= 2;
    cur = evaluate_strided(pose, level, stride);
    bool level_converged = false;
    for (std::int64_t it = 0; it < params_.max_iterations; ++it) {
      ++res.iterations;
      const Eigen3 h = scaled_eigen(cur.hessian, inv_l);
      const Eigen3 info = scaled_eigen(cur.information, inv_l);
      const double hmax = h.values.cwiseAbs().maxCoeff();
      if (!(hmax > 0.0)) break;
      const Eigen::Vector3d gu(cur.gradient[0], cur.gradient[1], cur.gradient[2] * inv_l);
      Eigen::Vector3d du = Eigen::Vector3d::Zero();
      for (int i = 0; i < 3; ++i) {
        const double li = std::abs(h.values(i));
        if (li > kNumericalRatio * hmax) du -= (h.vectors.col(i).dot(gu) / li) * h.vectors.col(i);
      }
      for (int i = 0; i < 3; ++i) {  // keep the prior along unobservable directions
        if (!(info.values(i) > ratio * info.values(2))) {
          du -= info.vectors.col(i).dot(du) * info.vectors.col(i);
        }
      }
      Eigen::Vector3d dp(du(0), du(1), du(2) * inv_l);
      const double norm = dp.norm();
      if (norm > params_.step_size) dp *= params_.step_size / norm;
      const double slope = cur.gradient[0] * dp(0) + cur.gradient[1] * dp(1) + cur.gradient[2] * dp(2);
      if (!(norm > 0.0) || !(slope < 0.0)) {
        level_converged = true;
        break;
      }
      if (level < levels - 1 && norm < params_.transformation_epsilon) {
        // A coarse level has converged: take its last (tiny) step unverified;
        // the next level starts from it and its derivatives are not needed.
        pose = Pose2{pose.x + dp(0), pose.y + dp(1), normalize_angle(pose.yaw + dp(2))};
        level_converged = true;
        break;
      }
      // Backtracking line search (Armijo); trial derivatives are reused.
      double alpha = 1.0;
      bool moved = false;
      for (std::int64_t bt = 0; bt <= params_.max_backtracks; ++bt) {
        const Pose2 trial{pose.x + alpha * dp(0), pose.y + alpha * dp(1),
                          normalize_angle(pose.yaw + alpha * dp(2))};
        const ScoreDerivatives next = evaluate_strided(trial, level, stride);
        if (next.score <= cur.score + kArmijo * alpha * slope) {
          pose = trial;
          cur = next;
          moved = true;
          break;
        }
        alpha *= 0.5;
      }
      if (!moved || alpha * dp.norm() < params_.transformation_epsilon) {
        level_converged = true;
        break;
      }
    }
    if (level == map_->levels() - 1) res.converged = level_converged;
  }
  // Final-level diagnostics at the result, from the information matrix.
  const Eigen3 eig = scaled_eigen(cur.information, inv_l);
  const double lmax = eig.values(2);
  Eigen::Matrix3d cov_u = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const double li = eig.values(i);
    res.eigenvalues[static_cast<std::size_t>(i)] = li;
    for (int r = 0; r < 3; ++r) res.eigenvectors[static_cast<std::size_t>(r * 3 + i)] = eig.vectors(r, i);
    if (!(li > ratio * lmax)) res.weak_mask = static_cast<std::uint8_t>(res.weak_mask | (1U << i));
    const double floor_l = std::max({li, ratio * lmax, 1e-12});
    cov_u += eig.vectors.col(i) * eig.vectors.col(i).transpose() / floor_l;
  }
  const Eigen::Vector3d sv(1.0, 1.0, inv_l);
  const Eigen::Matrix3d cov = params_.covariance_scale * (sv.asDiagonal() * cov_u * sv.asDiagonal());
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) res.cov[static_cast<std::size_t>(r * 3 + c)] = cov(r, c);
  }
  // Translation-block observability.
  const double a = cur.information[0];
  const double b = cur.information[1];
  const double d = cur.information[4];
  const double mid = 0.5 * (a + d);
  const double rad = std::sqrt(std::max(0.0, 0.25 * (a - d) * (a - d) + b * b));
  res.eig_cross = mid + rad;
  res.eig_along = mid - rad;
  // Heading of the eigenvector of the smaller eigenvalue.
  double axis = 0.5 * std::atan2(2.0 * b, a - d) + 0.5 * std::numbers::pi;
  if (axis > 0.5 * std::numbers::pi) axis -= std::numbers::pi;
  res.weak_axis_yaw_rad = axis;

  res.map_T_base = pose;
  res.score = cur.score;
  res.score_per_point = cur.score / count_;
  res.fitness_m2 = fitness(pose, &res.inlier_fraction);
  const bool finite = std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.yaw) &&
                      std::isfinite(res.fitness_m2);
  res.accepted = finite && res.fitness_m2 < params_.fitness_score_threshold;
  return res;
}

}  // namespace agriloc::ndt
