// Covariance calibration scoring and the covariance sidecar (see coverage.hpp).

#include "agriloc/bench/coverage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace agriloc::bench {

void Coverage::add(const Pose2& truth, const Pose2& estimate, const Cov3& cov) {
  const double ex = estimate.x - truth.x;
  const double ey = estimate.y - truth.y;
  const double a = cov[0], b = cov[1], d = cov[4];
  const double det = a * d - b * b;
  double nees = std::numeric_limits<double>::infinity();
  if (det > 0.0 && std::isfinite(det)) nees = (d * ex * ex - 2.0 * b * ex * ey + a * ey * ey) / det;
  nees_.push_back(nees);
  std_.push_back(std::sqrt(std::max(0.0, 0.5 * (a + d))));
  const double eyaw = angle_diff(estimate.yaw, truth.yaw);
  if (std::abs(eyaw) <= 1.96 * std::sqrt(std::max(0.0, cov[8]))) ++yaw_in_;
  const double e2 = ex * ex + ey * ey;
  sse_ += e2;
  max_err_ = std::max(max_err_, std::sqrt(e2));
}

CoverageResult Coverage::result() const {
  CoverageResult r;
  r.scans = size();
  if (r.scans == 0) return r;
  const double n = static_cast<double>(r.scans);
  double sum = 0.0;
  std::int64_t in95 = 0;
  std::int64_t in99 = 0;
  for (double v : nees_) {
    sum += std::min(v, 1e6);  // one singular covariance does not make the mean infinite
    in95 += v <= kChi2Dof2P95 ? 1 : 0;
    in99 += v <= kChi2Dof2P99 ? 1 : 0;
  }
  r.nees_mean = sum / n;
  r.in95 = static_cast<double>(in95) / n;
  r.in99 = static_cast<double>(in99) / n;
  r.yaw_in95 = static_cast<double>(yaw_in_) / n;
  std::vector<double> s = std_;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
  r.median_std_m = s[s.size() / 2];
  r.rmse_m = std::sqrt(sse_ / n);
  r.max_err_m = max_err_;
  return r;
}

std::string format_cov_record(const CovRecord& r) {
  char buf[320];
  const Cov3& c = r.cov;
  std::snprintf(buf, sizeof buf, "%lld.%09lld %.6f %.6f %.6f %.9g %.9g %.9g %.9g %.9g %.9g %d",
                static_cast<long long>(r.stamp_ns / 1'000'000'000), static_cast<long long>(r.stamp_ns % 1'000'000'000),
                r.map_T_base.x, r.map_T_base.y, r.map_T_base.yaw, c[0], c[1], c[2], c[4], c[5], c[8],
                static_cast<int>(r.state));
  return buf;
}

std::vector<CovRecord> read_cov_records(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::vector<CovRecord> out;
  std::string line;
  std::int64_t n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    double t = 0.0;
    CovRecord r;
    double v[6]{};
    int state = 0;
    if (!(is >> t >> r.map_T_base.x >> r.map_T_base.y >> r.map_T_base.yaw >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >>
          v[5] >> state) ||
        !std::isfinite(t)) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": not a covariance sidecar line (want 11 fields)");
    }
    r.stamp_ns = static_cast<StampNs>(std::llround(t * 1e9));
    r.cov = {v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]};
    r.state = static_cast<LocalizationState>(state);
    out.push_back(r);
  }
  return out;
}

}  // namespace agriloc::bench
