#include "agriloc/eval/metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace agriloc::eval {
namespace {

/// numpy.argmin(|stamps - t|) over `stamps` (first index of the minimum).
std::size_t nearest(std::span<const double> stamps, bool sorted, double t) {
  if (!sorted) {
    std::size_t best = 0;
    double best_d = std::abs(stamps[0] - t);
    for (std::size_t i = 1; i < stamps.size(); ++i) {
      const double d = std::abs(stamps[i] - t);
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    return best;
  }
  // fl(s - t) is monotone in s, so |s - t| is unimodal over sorted stamps.
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  const auto pos = static_cast<std::size_t>(it - stamps.begin());
  if (pos == 0) return 0;
  std::size_t left = pos - 1;
  while (left > 0 && stamps[left - 1] == stamps[left]) --left;  // first of equal stamps
  if (pos == stamps.size()) return left;
  return std::abs(stamps[left] - t) <= std::abs(stamps[pos] - t) ? left : pos;
}

double norm3(const Eigen::Vector3d& v) { return std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z()); }

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

Association associate(std::span<const io::TumPose> ref, std::span<const io::TumPose> est, double max_diff_s) {
  if (ref.empty() || est.empty()) throw std::invalid_argument("cannot associate an empty trajectory");
  const bool est_longer = est.size() > ref.size();
  const std::span<const io::TumPose> shorter = est_longer ? ref : est;
  const std::span<const io::TumPose> longer = est_longer ? est : ref;
  std::vector<double> long_stamps(longer.size());
  for (std::size_t i = 0; i < longer.size(); ++i) long_stamps[i] = longer[i].t_s;
  const bool sorted = std::is_sorted(long_stamps.begin(), long_stamps.end());
  Association a;
  a.max_pairs = shorter.size();
  for (std::size_t i = 0; i < shorter.size(); ++i) {
    const std::size_t j = nearest(long_stamps, sorted, shorter[i].t_s);
    if (!(std::abs(long_stamps[j] - shorter[i].t_s) <= max_diff_s)) continue;
    (est_longer ? a.ref : a.est).push_back(i);
    (est_longer ? a.est : a.ref).push_back(j);
  }
  if (a.ref.empty()) {
    throw std::invalid_argument("found no matching timestamps between reference and estimate with max. time diff " +
                                fmt(max_diff_s) + " (s)");
  }
  return a;
}

Statistics statistics(std::span<const double> e) {
  if (e.empty()) throw std::invalid_argument("statistics of an empty error array");
  Statistics s;
  s.n = e.size();
  const auto n = static_cast<double>(e.size());
  double sum = 0.0;
  double sse = 0.0;
  s.max = -std::numeric_limits<double>::infinity();
  s.min = std::numeric_limits<double>::infinity();
  for (const double v : e) {
    sum += v;
    sse += v * v;
    s.max = std::max(s.max, v);
    s.min = std::min(s.min, v);
  }
  s.mean = sum / n;
  s.sse = sse;
  s.rmse = std::sqrt(sse / n);
  double var = 0.0;
  for (const double v : e) var += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(var / n);
  std::vector<double> sorted(e.begin(), e.end());
  std::sort(sorted.begin(), sorted.end());
  const std::size_t mid = sorted.size() / 2;
  s.median = sorted.size() % 2 == 1 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return s;
}

Alignment umeyama_alignment(std::span<const Eigen::Vector3d> x, std::span<const Eigen::Vector3d> y) {
  if (x.size() != y.size() || x.empty()) throw std::invalid_argument("data matrices must have the same shape");
  const auto n = static_cast<double>(x.size());
  Eigen::Vector3d mx = Eigen::Vector3d::Zero();
  Eigen::Vector3d my = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < x.size(); ++i) cov += (y[i] - my) * (x[i] - mx).transpose();
  cov /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  int nonzero = 0;
  for (int i = 0; i < 3; ++i) nonzero += d(i) > std::numeric_limits<double>::epsilon() ? 1 : 0;
  if (nonzero < 2) throw std::invalid_argument("Degenerate covariance rank, Umeyama alignment is not possible");
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s(2, 2) = -1.0;
  Alignment a;
  a.r = svd.matrixU() * s * svd.matrixV().transpose();
  a.t = my - a.r * mx;
  return a;
}

std::vector<std::pair<std::size_t, std::size_t>> rpe_pairs(std::span<const Eigen::Vector3d> p, double delta,
                                                           DeltaUnit unit) {
  std::vector<std::size_t> ids;
  if (unit == DeltaUnit::kFrames) {
    if (!(delta >= 1.0) || delta != std::floor(delta)) {
      throw std::invalid_argument("delta must be a positive integer for delta unit frames, got " + fmt(delta));
    }
    const auto step = static_cast<std::size_t>(delta);
    for (std::size_t i = 0; i < p.size(); i += step) ids.push_back(i);
  } else {
    if (!(delta > 0.0)) throw std::invalid_argument("delta must be a positive number, got " + fmt(delta));
    double path = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      path += norm3(p[i] - p[i == 0 ? 0 : i - 1]);
      if (path >= delta) {
        ids.push_back(i);
        path = 0.0;
      }
    }
  }
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t k = 1; k < ids.size(); ++k) pairs.emplace_back(ids[k - 1], ids[k]);
  if (pairs.empty()) {
    throw std::invalid_argument("delta = " + fmt(delta) + (unit == DeltaUnit::kFrames ? " (frames)" : " (m)") +
                                " produced an empty index list - try lower values or a less strict tolerance");
  }
  return pairs;
}

Eigen::Isometry3d to_isometry(const io::TumPose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(p.qw, p.qx, p.qy, p.qz).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.x, p.y, p.z);
  return t;
}

EvalResult evaluate(std::span<const io::TumPose> ref, std::span<const io::TumPose> est, const EvalOptions& o) {
  EvalResult r;
  r.options = o;
  r.association = associate(ref, est, o.max_diff_s);
  const std::size_t n = r.association.ref.size();
  for (std::size_t k = 0; k < n; ++k) {
    r.ref.push_back(to_isometry(ref[r.association.ref[k]]));
    r.est.push_back(to_isometry(est[r.association.est[k]]));
    r.stamps_s.push_back(ref[r.association.ref[k]].t_s);
  }
  std::vector<Eigen::Vector3d> pe(n);
  std::vector<Eigen::Vector3d> pr(n);
  for (std::size_t k = 0; k < n; ++k) {
    pe[k] = r.est[k].translation();
    pr[k] = r.ref[k].translation();
  }
  if (o.align) {
    const Alignment a = umeyama_alignment(pe, pr);
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = a.r;
    t.translation() = a.t;
    for (std::size_t k = 0; k < n; ++k) {
      r.est[k] = t * r.est[k];
      pe[k] = r.est[k].translation();
    }
    r.alignment = a;
  }
  for (std::size_t k = 0; k < n; ++k) {
    r.ape.errors.push_back(norm3(pe[k] - pr[k]));
    r.ape.pairs.emplace_back(k, k);
  }
  r.ape.stats = statistics(r.ape.errors);
  r.rpe.pairs = rpe_pairs(pe, o.delta, o.delta_unit);
  for (const auto& [i, j] : r.rpe.pairs) {
    const Eigen::Isometry3d q_rel = r.ref[i].inverse() * r.ref[j];
    const Eigen::Isometry3d p_rel = r.est[i].inverse() * r.est[j];
    r.rpe.errors.push_back(norm3((q_rel.inverse() * p_rel).translation()));
  }
  r.rpe.stats = statistics(r.rpe.errors);
  return r;
}

}  // namespace agriloc::eval
