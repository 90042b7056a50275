#include "agriloc/ndt/ndt_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace agriloc::ndt {
namespace {

constexpr std::int8_t kOccupiedMin = 65;  // map_server occupied_thresh 0.65

bool is_free(const OccupancyGrid& g, int c, int r) {
  if (!g.in_bounds(c, r)) return false;
  const std::int8_t v = g.at(c, r);
  return v >= 0 && v < kOccupiedMin;
}

LevelConstants level_constants(double resolution_m, double outlier_ratio) {
  // Magnusson 2009, eq. 6.8, with the uniform density over a 2D cell.
  const double c1 = 10.0 * (1.0 - outlier_ratio);
  const double c2 = std::max(outlier_ratio, 1e-9) / (resolution_m * resolution_m);
  const double d3 = -std::log(c2);
  LevelConstants k;
  k.resolution_m = resolution_m;
  k.d1 = -std::log(c1 + c2) - d3;
  k.d2 = -2.0 * std::log((-std::log(c1 * std::exp(-0.5) + c2) - d3) / k.d1);
  return k;
}

struct Accum {
  double n{0.0};
  double sx{0.0};
  double sy{0.0};
  double sxx{0.0};
  double sxy{0.0};
  double syy{0.0};
};

// Felzenszwalb & Huttenlocher 1D squared-distance transform of f (length n) into d.
void edt_1d(const float* f, float* d, int n, int* v, float* z) {
  constexpr float kInfinity = std::numeric_limits<float>::infinity();
  const auto intersect = [f](int q, int p) {
    const auto qf = static_cast<float>(q);
    const auto pf = static_cast<float>(p);
    return ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0F * qf - 2.0F * pf);
  };
  int k = 0;
  v[0] = 0;
  z[0] = -kInfinity;
  z[1] = kInfinity;
  for (int q = 1; q < n; ++q) {
    float s = intersect(q, v[k]);
    while (s <= z[k]) {
      --k;
      s = intersect(q, v[k]);
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInfinity;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < static_cast<float>(q)) ++k;
    const auto dq = static_cast<float>(q - v[k]);
    d[q] = dq * dq + f[v[k]];
  }
}

}  // namespace

NdtMap::NdtMap(const OccupancyGrid& grid, const NdtParams& params) {
  if (grid.empty()) throw std::invalid_argument("ndt: the occupancy grid is empty");
  if (params.levels < 1 || params.levels > kMaxLevels) {
    throw std::invalid_argument("ndt.levels must be in [1, " + std::to_string(kMaxLevels) + "]");
  }
  if (params.overlap_grids != 1 && params.overlap_grids != 2 && params.overlap_grids != 4) {
    throw std::invalid_argument("ndt.overlap_grids must be 1, 2 or 4");
  }
  levels_ = static_cast<int>(params.levels);
  grids_per_level_ = static_cast<int>(params.overlap_grids);

  // Map points in the world frame.
  std::vector<Point2> points;
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = min_x;
  double max_x = -min_x;
  double max_y = -min_x;
  const auto add = [&](Point2 p) {
    points.push_back(p);
    min_x = std::min(min_x, p.x);
    min_y = std::min(min_y, p.y);
    max_x = std::max(max_x, p.x);
    max_y = std::max(max_y, p.y);
  };
  constexpr std::array<std::array<int, 2>, 4> kNeighbours{{{1, 0}, {-1, 0}, {0, 1}, {0, -1}}};
  const MapPoints mode = params.map_points;
  for (int r = 0; r < grid.height(); ++r) {
    for (int c = 0; c < grid.width(); ++c) {
      if (grid.at(c, r) < kOccupiedMin) continue;
      if (mode == MapPoints::kOccupied) {
        add(grid.cell_center(c, r));
        continue;
      }
      if (mode == MapPoints::kSurface) {
        bool surface = false;
        for (const auto& n : kNeighbours) surface = surface || is_free(grid, c + n[0], r + n[1]);
        if (surface) add(grid.cell_center(c, r));
        continue;
      }
      // Surface points: midpoints of the edges between this occupied cell and
      // its free 4-neighbours (where a rasterised surface is, on average).
      for (const auto& n : kNeighbours) {
        if (!is_free(grid, c + n[0], r + n[1])) continue;
        const Point2 a = grid.cell_center(c, r);
        const Point2 b = grid.cell_center(c + n[0], r + n[1]);
        add({0.5 * (a.x + b.x), 0.5 * (a.y + b.y)});
      }
    }
  }
  point_count_ = points.size();
  if (points.empty()) throw std::invalid_argument("ndt: the map has no occupied cells");

  // Grid geometry and index sizes.
  constexpr std::array<std::array<double, 2>, 4> kOffsets{{{0.0, 0.0}, {0.5, 0.5}, {0.5, 0.0}, {0.0, 0.5}}};
  grids_.resize(static_cast<std::size_t>(levels_ * grids_per_level_));
  std::vector<std::size_t> index_begin(grids_.size());
  std::size_t index_size = 0;
  for (int l = 0; l < levels_; ++l) {
    const double res = params.resolution_m / static_cast<double>(1 << l);
    constants_[static_cast<std::size_t>(l)] = level_constants(res, params.outlier_ratio);
    for (int k = 0; k < grids_per_level_; ++k) {
      NdtGrid& g = grids_[static_cast<std::size_t>(l * grids_per_level_ + k)];
      g.origin_x_m = min_x - res + kOffsets[static_cast<std::size_t>(k)][0] * res;
      g.origin_y_m = min_y - res + kOffsets[static_cast<std::size_t>(k)][1] * res;
      g.inv_resolution = 1.0 / res;
      g.nx = static_cast<int>(std::ceil((max_x - g.origin_x_m) / res)) + 1;
      g.ny = static_cast<int>(std::ceil((max_y - g.origin_y_m) / res)) + 1;
      index_begin[static_cast<std::size_t>(l * grids_per_level_ + k)] = index_size;
      index_size += static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
    }
  }
  index_.assign(index_size, 0);

  // Pass 1: count points per cell; pass 2: accumulate into compact cells.
  const auto cell_of = [](const NdtGrid& g, Point2 p) {
    const auto ix = static_cast<std::size_t>((p.x - g.origin_x_m) * g.inv_resolution);
    const auto iy = static_cast<std::size_t>((p.y - g.origin_y_m) * g.inv_resolution);
    return iy * static_cast<std::size_t>(g.nx) + ix;
  };
  std::int32_t next = 0;
  for (std::size_t gi = 0; gi < grids_.size(); ++gi) {
    std::int32_t* idx = index_.data() + index_begin[gi];
    for (const Point2& p : points) ++idx[cell_of(grids_[gi], p)];
    const std::size_t n = static_cast<std::size_t>(grids_[gi].nx) * static_cast<std::size_t>(grids_[gi].ny);
    const std::int32_t first = next;
    for (std::size_t i = 0; i < n; ++i) idx[i] = idx[i] >= params.min_points_per_cell ? next++ : -1;
    level_cells_[gi / static_cast<std::size_t>(grids_per_level_)] += static_cast<std::size_t>(next - first);
  }
  if (next == 0) {
    throw std::invalid_argument("ndt: no cell has min_points_per_cell = " +
                                std::to_string(params.min_points_per_cell) + " map points");
  }
  std::vector<Accum> acc(static_cast<std::size_t>(next));
  std::vector<Point2> anchor(static_cast<std::size_t>(next));
  for (std::size_t gi = 0; gi < grids_.size(); ++gi) {
    const std::int32_t* idx = index_.data() + index_begin[gi];
    for (const Point2& p : points) {
      const std::int32_t c = idx[cell_of(grids_[gi], p)];
      if (c < 0) continue;
      Accum& a = acc[static_cast<std::size_t>(c)];
      if (a.n == 0.0) anchor[static_cast<std::size_t>(c)] = p;  // shifted sums for precision
      const double dx = p.x - anchor[static_cast<std::size_t>(c)].x;
      const double dy = p.y - anchor[static_cast<std::size_t>(c)].y;
      a.n += 1.0;
      a.sx += dx;
      a.sy += dy;
      a.sxx += dx * dx;
      a.sxy += dx * dy;
      a.syy += dy * dy;
    }
  }
  cells_.resize(static_cast<std::size_t>(next));
  const double min_var = params.min_std_m * params.min_std_m;
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    const Accum& a = acc[i];
    const double mx = a.sx / a.n;
    const double my = a.sy / a.n;
    const double cxx = (a.sxx - a.n * mx * mx) / (a.n - 1.0);
    const double cxy = (a.sxy - a.n * mx * my) / (a.n - 1.0);
    const double cyy = (a.syy - a.n * my * my) / (a.n - 1.0);
    // Eigen-decomposition of the symmetric 2x2 covariance.
    const double tr = 0.5 * (cxx + cyy);
    const double det_part = std::sqrt(std::max(0.0, 0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy));
    double l1 = tr + det_part;  // largest
    double l2 = tr - det_part;
    const double theta = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);  // direction of l1
    l1 = std::max(l1, min_var);
    l2 = std::max({l2, params.eigen_ratio_min * l1, min_var});
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    NdtCell& cell = cells_[i];
    cell.mean_x_m = anchor[i].x + mx;
    cell.mean_y_m = anchor[i].y + my;
    cell.inv_xx = c * c / l1 + s * s / l2;
    cell.inv_xy = c * s / l1 - c * s / l2;
    cell.inv_yy = s * s / l1 + c * c / l2;
    if (l1 >= kElongatedRatio * l2) {  // normal n = (-s, c)
      cell.geo_xx = s * s / l2;
      cell.geo_xy = -c * s / l2;
      cell.geo_yy = c * c / l2;
    } else {
      cell.geo_xx = cell.inv_xx;
      cell.geo_xy = cell.inv_xy;
      cell.geo_yy = cell.inv_yy;
    }
  }
  for (std::size_t gi = 0; gi < grids_.size(); ++gi) grids_[gi].index = index_.data() + index_begin[gi];

  // Distance field (exact Euclidean, two separable passes) over all occupied cells.
  df_width_ = grid.width();
  df_height_ = grid.height();
  grid_T_world_ = grid.origin().inverse();
  grid_cos_ = std::cos(grid_T_world_.yaw);
  grid_sin_ = std::sin(grid_T_world_.yaw);
  inv_map_resolution_ = 1.0 / grid.resolution();
  const auto w = static_cast<std::size_t>(df_width_);
  const auto h = static_cast<std::size_t>(df_height_);
  const double cm_per_cell = grid.resolution() * 100.0;
  const auto occupied = [&grid](std::size_t i) { return grid.data()[i] >= kOccupiedMin; };
  distance_cm_.resize(w * h);
  const std::size_t longest = std::max(w, h);
  std::vector<float> f(longest);
  std::vector<float> out(longest);
  std::vector<float> z(longest + 1);
  std::vector<int> v(longest);
  // Column distances beyond `cap` cells are saturated whatever the row pass
  // finds, so while cap fits a byte the column pass runs in distance_cm_
  // itself (255 = farther than cap) and no float image of the grid is needed.
  const double cap_cells = std::ceil(kDistanceCapM / grid.resolution()) + 1.0;
  if (cap_cells < 255.0) {
    const auto cap = static_cast<int>(cap_cells);
    std::uint8_t* col_d = distance_cm_.data();
    for (std::size_t c = 0; c < w; ++c) col_d[c] = occupied(c) ? 0 : 255;
    for (std::size_t r = 1; r < h; ++r) {  // top-down, row by row
      for (std::size_t c = 0; c < w; ++c) {
        const int above = std::min(col_d[(r - 1) * w + c] + 1, 255);
        col_d[r * w + c] = occupied(r * w + c) ? std::uint8_t{0} : static_cast<std::uint8_t>(above > cap ? 255 : above);
      }
    }
    for (std::size_t r = h - 1; r-- > 0;) {  // bottom-up
      for (std::size_t c = 0; c < w; ++c) {
        const int below = std::min(col_d[(r + 1) * w + c] + 1, 255);
        const int d = std::min<int>(col_d[r * w + c], below > cap ? 255 : below);
        col_d[r * w + c] = static_cast<std::uint8_t>(d);
      }
    }
    constexpr float kInf = 1e20F;
    for (std::size_t r = 0; r < h; ++r) {  // rows
      std::uint8_t* row = col_d + r * w;
      for (std::size_t c = 0; c < w; ++c) {
        const auto cd = static_cast<float>(row[c]);
        f[c] = row[c] == 255 ? kInf : cd * cd;
      }
      edt_1d(f.data(), out.data(), df_width_, v.data(), z.data());
      for (std::size_t c = 0; c < w; ++c) {
        const double cm = std::sqrt(static_cast<double>(out[c])) * cm_per_cell;
        row[c] = static_cast<std::uint8_t>(std::min(255.0, std::round(cm)));
      }
    }
    return;
  }
  // Fine grids (< 1 cm cells): float image, two separable passes.
  constexpr float kInf = 1e20F;
  std::vector<float> d2(w * h);
  for (std::size_t i = 0; i < w * h; ++i) d2[i] = occupied(i) ? 0.0F : kInf;
  for (std::size_t c = 0; c < w; ++c) {  // columns
    for (std::size_t r = 0; r < h; ++r) f[r] = d2[r * w + c];
    edt_1d(f.data(), out.data(), df_height_, v.data(), z.data());
    for (std::size_t r = 0; r < h; ++r) d2[r * w + c] = out[r];
  }
  for (std::size_t r = 0; r < h; ++r) {  // rows
    edt_1d(d2.data() + r * w, out.data(), df_width_, v.data(), z.data());
    for (std::size_t c = 0; c < w; ++c) {
      const double cm = std::sqrt(static_cast<double>(out[c])) * cm_per_cell;
      distance_cm_[r * w + c] = static_cast<std::uint8_t>(std::min(255.0, std::round(cm)));
    }
  }
}

double NdtMap::distance_m(Point2 p) const noexcept {
  const Point2 g{grid_T_world_.x + grid_cos_ * p.x - grid_sin_ * p.y,
                 grid_T_world_.y + grid_sin_ * p.x + grid_cos_ * p.y};  // grid_T_world_ * p
  const double gx = g.x * inv_map_resolution_;
  const double gy = g.y * inv_map_resolution_;
  // Bounds in floating point (also rejects NaN and values beyond int range).
  if (!(gx >= 0.0 && gx < static_cast<double>(df_width_)) || !(gy >= 0.0 && gy < static_cast<double>(df_height_))) {
    return kDistanceCapM;
  }
  const int c = static_cast<int>(gx);
  const int r = static_cast<int>(gy);
  return 0.01 * static_cast<double>(
                    distance_cm_[static_cast<std::size_t>(r) * static_cast<std::size_t>(df_width_) +
                                 static_cast<std::size_t>(c)]);
}

std::size_t NdtMap::memory_bytes() const noexcept {
  return index_.size() * sizeof(std::int32_t) + cells_.size() * sizeof(NdtCell) +
         distance_cm_.size() + grids_.size() * sizeof(NdtGrid);
}

}  // namespace agriloc::ndt
