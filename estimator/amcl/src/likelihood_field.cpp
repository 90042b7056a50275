#include "agriloc/amcl/likelihood_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace agriloc::amcl {
namespace {

constexpr std::int8_t kOccupiedThreshold = 65;  // nav2 occupied_thresh 0.65
constexpr std::uint32_t kMaxKey = 65535;          // largest uint16 key (the saturated one when quantised)
constexpr std::size_t kColumnFar = 65534;         // column-distance saturation of the transform [cells]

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

// In-place exact squared EDT of a w x h image stored with row stride `stride`:
// on entry 0 at sites and `big` elsewhere.
void sdt_inplace(float* g, std::size_t w, std::size_t h, std::size_t stride, float big) {
  // Phase 1 (columns): distance in cells to the nearest site in the same
  // column, by a top-down and a bottom-up sweep done row by row (contiguous,
  // vectorisable), then squared.
  const float far = static_cast<float>(w + h);
  for (std::size_t c = 0; c < w; ++c) g[c] = g[c] == 0.0F ? 0.0F : far;
  for (std::size_t r = 1; r < h; ++r) {
    const float* up = g + (r - 1) * stride;
    float* row = g + r * stride;
    for (std::size_t c = 0; c < w; ++c) row[c] = row[c] == 0.0F ? 0.0F : std::min(up[c] + 1.0F, far);
  }
  for (std::size_t r = h - 1; r-- > 0;) {
    const float* down = g + (r + 1) * stride;
    float* row = g + r * stride;
    for (std::size_t c = 0; c < w; ++c) row[c] = std::min(row[c], down[c] + 1.0F);
  }
  // Phase 2 (rows): lower envelope of parabolas.
  std::vector<std::size_t> v(w + 1);
  std::vector<double> z(w + 2);
  std::vector<float> d(w);
  for (std::size_t r = 0; r < h; ++r) {
    float* row = g + r * stride;
    for (std::size_t c = 0; c < w; ++c) row[c] = row[c] >= far ? big : row[c] * row[c];
    dt_1d(row, w, 1, v, z, d);
    for (std::size_t c = 0; c < w; ++c) row[c] = std::min(row[c], big);
  }
}

}  // namespace

std::vector<float> squared_distance_transform(std::span<const std::uint8_t> occupied, int width,
                                              int height) {
  const auto w = static_cast<std::size_t>(width);
  const auto h = static_cast<std::size_t>(height);
  // "No site" value: larger than any real squared distance, exact in float.
  const float big = static_cast<float>(w * w + h * h) + 1.0F;
  std::vector<float> g(w * h);
  for (std::size_t i = 0; i < w * h; ++i) g[i] = occupied[i] != 0 ? 0.0F : big;
  sdt_inplace(g.data(), w, h, w, big);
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
  const auto pw = w + 2;
  const auto ph = h + 2;
  saturated_ll_ = log_likelihood_of_distance(p.max_dist_m);

  // Keys: the exact squared distance in cells while it fits a uint16, else the
  // distance quantised to max_dist / (kMaxKey - 1).
  const double res = map.resolution();
  const double max_cells = p.max_dist_m / res;
  if (!(max_cells < static_cast<double>(kColumnFar))) {
    throw std::invalid_argument("likelihood field: laser_likelihood_max_dist / map resolution must be < " +
                                std::to_string(kColumnFar) + " cells");
  }
  const double max_sq_d = std::ceil(max_cells * max_cells);
  exact_keys_ = max_sq_d + 1.0 < static_cast<double>(kMaxKey);
  const std::size_t nkeys = exact_keys_ ? static_cast<std::size_t>(max_sq_d) + 2 : std::size_t{kMaxKey} + 1;
  const double keys_per_cell = exact_keys_ ? 0.0 : static_cast<double>(kMaxKey - 1) / max_cells;
  distance_of_key_.assign(nkeys, static_cast<float>(p.max_dist_m));
  ll_of_key_.assign(nkeys, saturated_ll_);
  for (std::size_t k = 0; k + 1 < nkeys; ++k) {
    const double cells = exact_keys_ ? std::sqrt(static_cast<double>(k)) : static_cast<double>(k) / keys_per_cell;
    const double d = std::min(cells * res, p.max_dist_m);
    distance_of_key_[k] = static_cast<float>(d);
    ll_of_key_[k] = log_likelihood_of_distance(d);
  }
  const auto sat_key = static_cast<std::uint16_t>(nkeys - 1);
  const auto sat_sq = static_cast<float>(nkeys - 1);
  const auto to_key = [&](float sq) -> std::uint16_t {
    if (exact_keys_) return static_cast<std::uint16_t>(static_cast<std::int32_t>(std::min(sq, sat_sq) + 0.5F));
    const double k = std::sqrt(static_cast<double>(sq)) * keys_per_cell + 0.5;
    return k >= static_cast<double>(kMaxKey) ? sat_key : static_cast<std::uint16_t>(k);
  };

  // Exact squared EDT with the key table as the work buffer (interior at
  // offset pw + 1, row stride pw). Phase 1 (columns): distance in cells to the
  // nearest site in the same column, top-down then bottom-up (row by row,
  // vectorisable), saturated at kColumnFar (beyond any saturation distance).
  key_.assign(pw * ph, sat_key);
  const auto& data = map.data();
  std::uint16_t* interior = key_.data() + pw + 1;
  const auto far = static_cast<std::uint16_t>(std::min<std::size_t>(w + h, kColumnFar));
  for (std::size_t c = 0; c < w; ++c) interior[c] = data[c] >= kOccupiedThreshold ? 0 : far;
  for (std::size_t r = 1; r < h; ++r) {
    const std::int8_t* src = data.data() + r * w;
    const std::uint16_t* up = interior + (r - 1) * pw;
    std::uint16_t* row = interior + r * pw;
    for (std::size_t c = 0; c < w; ++c) {
      const auto next = static_cast<std::uint16_t>(std::min<int>(up[c] + 1, far));
      row[c] = src[c] >= kOccupiedThreshold ? std::uint16_t{0} : next;
    }
  }
  for (std::size_t r = h - 1; r-- > 0;) {
    const std::uint16_t* down = interior + (r + 1) * pw;
    std::uint16_t* row = interior + r * pw;
    for (std::size_t c = 0; c < w; ++c) {
      row[c] = static_cast<std::uint16_t>(std::min<int>(row[c], down[c] + 1));
    }
  }
  // Phase 2 (rows): lower envelope of parabolas on one float row, then keys.
  const float big = static_cast<float>(w * w + h * h) + 1.0F;
  std::vector<float> f(w);
  std::vector<std::size_t> v(w + 1);
  std::vector<double> z(w + 2);
  std::vector<float> d(w);
  for (std::size_t r = 0; r < h; ++r) {
    std::uint16_t* row = interior + r * pw;
    for (std::size_t c = 0; c < w; ++c) {
      const auto cd = static_cast<float>(row[c]);
      f[c] = row[c] >= far ? big : cd * cd;
    }
    dt_1d(f.data(), w, 1, v, z, d);
    for (std::size_t c = 0; c < w; ++c) row[c] = to_key(f[c]);
  }
}

std::size_t LikelihoodField::memory_bytes() const noexcept {
  return key_.capacity() * sizeof(std::uint16_t) + (distance_of_key_.capacity() + ll_of_key_.capacity()) * sizeof(float);
}

}  // namespace agriloc::amcl
