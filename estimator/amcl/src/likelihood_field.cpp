#include "agriloc/amcl/likelihood_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace agriloc::amcl {
namespace {

constexpr std::int8_t kOccupiedThreshold = 65;  // nav2 occupied_thresh 0.65

// 1D squared distance transform of f (length n, stride `stride`) by the lower
// envelope of parabolas (Felzenszwalb & Huttenlocher 2012). v, z, d: scratch.
void dt_1d(float* f, std::size_t n, std::size_t stride, std::vector<std::size_t>& v,
           std::vector<double>& z, std::vector<float>& d) {
  const auto at = [&](std::size_t q) { return static_cast<double>(f[q * stride]); };
  const auto sq = [](std::size_t q) { return static_cast<double>(q) * static_cast<double>(q); };
  std::size_t k = 0;
  v[0] = 0;
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  for (std::size_t q = 1; q < n; ++q) {
    double s = 0.0;
    for (;;) {
      const std::size_t vk = v[k];
      s = ((at(q) + sq(q)) - (at(vk) + sq(vk))) /
          (2.0 * (static_cast<double>(q) - static_cast<double>(vk)));
      if (s > z[k]) break;
      --k;  // z[0] = -inf, so this stops at k = 0
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  k = 0;
  for (std::size_t q = 0; q < n; ++q) {
    while (z[k + 1] < static_cast<double>(q)) ++k;
    const double dq = static_cast<double>(q) - static_cast<double>(v[k]);
    d[q] = static_cast<float>(dq * dq + at(v[k]));
  }
  for (std::size_t q = 0; q < n; ++q) f[q * stride] = d[q];
}

}  // namespace

std::vector<float> squared_distance_transform(std::span<const std::uint8_t> occupied, int width,
                                              int height) {
  const auto w = static_cast<std::size_t>(width);
  const auto h = static_cast<std::size_t>(height);
  // "No site" value: larger than any real squared distance, small enough that
  // sums in the envelope stay exact in float.
  const float big = static_cast<float>(w * w + h * h) + 1.0F;
  std::vector<float> g(w * h);
  for (std::size_t i = 0; i < w * h; ++i) g[i] = occupied[i] != 0 ? 0.0F : big;
  const std::size_t n = std::max(w, h);
  std::vector<std::size_t> v(n + 1);
  std::vector<double> z(n + 2);
  std::vector<float> d(n);
  for (std::size_t c = 0; c < w; ++c) dt_1d(g.data() + c, h, w, v, z, d);  // columns
  for (std::size_t r = 0; r < h; ++r) dt_1d(g.data() + r * w, w, 1, v, z, d);  // rows
  for (auto& x : g) x = std::min(x, big);
  return g;
}

float LikelihoodField::log_likelihood_of_distance(double d_m) const noexcept {
  const double d = std::min(std::max(d_m, 0.0), params_.max_dist_m);
  const double s = params_.sigma_hit_m;
  const double gauss = std::exp(-0.5 * d * d / (s * s)) / (std::sqrt(2.0 * std::numbers::pi) * s);
  const double p = params_.z_hit * gauss + params_.z_rand / params_.range_max_m;
  return static_cast<float>(std::log(std::max(p, 1e-300)));
}

LikelihoodField::LikelihoodField(const OccupancyGrid& map, const LikelihoodFieldParams& p)
    : width_(map.width()), height_(map.height()), params_(p) {
  if (map.empty() || width_ <= 0 || height_ <= 0) {
    throw std::invalid_argument("likelihood field: empty map");
  }
  if (!(p.sigma_hit_m > 0.0) || !(p.range_max_m > 0.0) || !(p.max_dist_m > 0.0)) {
    throw std::invalid_argument(
        "likelihood field: sigma_hit, laser range max and laser_likelihood_max_dist must be > 0");
  }
  if (!(p.z_hit + p.z_rand > 0.0)) {
    throw std::invalid_argument("likelihood field: z_hit + z_rand must be > 0");
  }
  const auto w = static_cast<std::size_t>(width_);
  const auto h = static_cast<std::size_t>(height_);
  std::vector<std::uint8_t> occ(w * h);
  const auto& data = map.data();
  for (std::size_t i = 0; i < w * h; ++i) occ[i] = data[i] >= kOccupiedThreshold ? 1 : 0;
  const std::vector<float> sq = squared_distance_transform(occ, width_, height_);

  saturated_ll_ = log_likelihood_of_distance(p.max_dist_m);
  const auto pw = w + 2;
  const auto ph = h + 2;
  distance_m_.assign(pw * ph, static_cast<float>(p.max_dist_m));
  log_likelihood_.assign(pw * ph, saturated_ll_);
  // log p is a function of the integer squared distance in cells: tabulate it
  // once per distinct value up to saturation instead of calling exp/log per cell.
  const double res = map.resolution();
  const auto max_sq_cells = static_cast<std::size_t>(std::ceil(p.max_dist_m * p.max_dist_m / (res * res)));
  std::vector<float> ll_of_sq(max_sq_cells + 1);
  std::vector<float> d_of_sq(max_sq_cells + 1);
  for (std::size_t s = 0; s <= max_sq_cells; ++s) {
    const double d = std::min(std::sqrt(static_cast<double>(s)) * res, p.max_dist_m);
    d_of_sq[s] = static_cast<float>(d);
    ll_of_sq[s] = log_likelihood_of_distance(d);
  }
  for (std::size_t r = 0; r < h; ++r) {
    float* drow = distance_m_.data() + (r + 1) * pw + 1;
    float* lrow = log_likelihood_.data() + (r + 1) * pw + 1;
    const float* srow = sq.data() + r * w;
    for (std::size_t c = 0; c < w; ++c) {
      const float s = srow[c];
      if (s <= static_cast<float>(max_sq_cells)) {
        const auto si = static_cast<std::size_t>(s + 0.5F);
        drow[c] = d_of_sq[si];
        lrow[c] = ll_of_sq[si];
      }
    }
  }
}

}  // namespace agriloc::amcl
