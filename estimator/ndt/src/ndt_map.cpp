#include "agriloc/ndt/ndt_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace agriloc::ndt {
namespace {

constexpr std::int8_t kOccupiedMin = 65;  // map_server occupied_thresh 0.65

// Free cells a beam can reach (1) in the 4-connected regions of non-occupied
// cells (free or unknown): regions with at least kReachableShare of the
// largest region's free cells. Two flood fills: sizes, then marks.
std::vector<std::uint8_t> reachable_free(const OccupancyGrid& g) {
  const auto w = static_cast<std::size_t>(g.width());
  const auto h = static_cast<std::size_t>(g.height());
  const std::int8_t* v = g.data().data();
  constexpr std::uint8_t kSeen = 2;
  std::vector<std::uint8_t> mark(w * h, 0);
  std::vector<std::size_t> stack;
  struct Region {
    std::size_t seed;
    std::size_t free_cells;
  };
  std::vector<Region> regions;
  const auto fill = [&](std::size_t seed, std::uint8_t value) {
    std::size_t free_cells = 0;
    stack.clear();
    stack.push_back(seed);
    mark[seed] = value;
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      free_cells += v[i] >= 0 ? 1U : 0U;
      const std::size_t c = i % w;
      const std::array<std::size_t, 4> next{c > 0 ? i - 1 : i, c + 1 < w ? i + 1 : i, i >= w ? i - w : i,
                                            i + w < w * h ? i + w : i};
      for (const std::size_t j : next) {
        if (mark[j] == value || mark[j] == 1 || v[j] >= kOccupiedMin) continue;
        mark[j] = value;
        stack.push_back(j);
      }
    }
    return free_cells;
  };
  std::size_t largest = 0;
  for (std::size_t i = 0; i < w * h; ++i) {
    if (mark[i] != 0 || v[i] >= kOccupiedMin) continue;
    const std::size_t n = fill(i, kSeen);
    regions.push_back({i, n});
    largest = std::max(largest, n);
  }
  const auto need = static_cast<std::size_t>(std::ceil(kReachableShare * static_cast<double>(largest)));
  for (const Region& r : regions) {
    if (r.free_cells >= need && r.free_cells > 0) fill(r.seed, 1);
  }
  for (std::size_t i = 0; i < w * h; ++i) mark[i] = (mark[i] == 1 && v[i] >= 0) ? 1 : 0;
  return mark;
}

bool is_free(const OccupancyGrid& g, const std::vector<std::uint8_t>& reachable, int c, int r) {
  if (!g.in_bounds(c, r)) return false;
  return reachable[static_cast<std::size_t>(r) * static_cast<std::size_t>(g.width()) + static_cast<std::size_t>(c)] != 0;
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

// Cell geometry of one grid: offset by `offset` cells from one cell below and
// left of the points' bounding box, one cell of margin above and right.
NdtGrid grid_over(const PointBounds& b, double res, std::array<double, 2> offset) {
  NdtGrid g;
  g.origin_x_m = b.min_x - res + offset[0] * res;
  g.origin_y_m = b.min_y - res + offset[1] * res;
  g.inv_resolution = 1.0 / res;
  g.nx = static_cast<int>(std::ceil((b.max_x - g.origin_x_m) / res)) + 1;
  g.ny = static_cast<int>(std::ceil((b.max_y - g.origin_y_m) / res)) + 1;
  return g;
}

std::size_t cell_of(const NdtGrid& g, Point2 p) {
  const auto ix = static_cast<std::size_t>((p.x - g.origin_x_m) * g.inv_resolution);
  const auto iy = static_cast<std::size_t>((p.y - g.origin_y_m) * g.inv_resolution);
  return iy * static_cast<std::size_t>(g.nx) + ix;
}

// The normal distribution of one cell's points: regularised covariance
// (eigenvalues floored), its inverse and the geometric information.
NdtCell cell_from(const Accum& a, Point2 anchor, const NdtParams& params) {
  const double min_var = params.min_std_m * params.min_std_m;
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
  NdtCell cell;
  cell.mean_x_m = anchor.x + mx;
  cell.mean_y_m = anchor.y + my;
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
  return cell;
}

// Exact Euclidean distance [cm, saturated at 255] of every cell to the nearest
// occupied cell, for grids of >= 1 cm cells: column distances beyond `cap`
// cells are saturated whatever the row pass finds, so while cap fits a byte
// the column pass runs in `out` itself (255 = farther than cap) and no float
// image of the grid is needed.
void distance_field_bytes(const OccupancyGrid& grid, double cap_cells, std::vector<std::uint8_t>& out) {
  const auto w = static_cast<std::size_t>(grid.width());
  const auto h = static_cast<std::size_t>(grid.height());
  const double cm_per_cell = grid.resolution() * 100.0;
  const auto occupied = [&grid](std::size_t i) { return grid.data()[i] >= kOccupiedMin; };
  const std::size_t longest = std::max(w, h);
  std::vector<float> f(longest);
  std::vector<float> d(longest);
  std::vector<float> z(longest + 1);
  std::vector<int> v(longest);
  const auto cap = static_cast<int>(cap_cells);
  std::uint8_t* col_d = out.data();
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
      const int dist = std::min<int>(col_d[r * w + c], below > cap ? 255 : below);
      col_d[r * w + c] = static_cast<std::uint8_t>(dist);
    }
  }
  constexpr float kInf = 1e20F;
  for (std::size_t r = 0; r < h; ++r) {  // rows
    std::uint8_t* row = col_d + r * w;
    for (std::size_t c = 0; c < w; ++c) {
      const auto cd = static_cast<float>(row[c]);
      f[c] = row[c] == 255 ? kInf : cd * cd;
    }
    edt_1d(f.data(), d.data(), grid.width(), v.data(), z.data());
    for (std::size_t c = 0; c < w; ++c) {
      const double cm = std::sqrt(static_cast<double>(d[c])) * cm_per_cell;
      row[c] = static_cast<std::uint8_t>(std::min(255.0, std::round(cm)));
    }
  }
}

// The same for fine grids (< 1 cm cells): float image, two separable passes.
void distance_field_float(const OccupancyGrid& grid, std::vector<std::uint8_t>& out) {
  const auto w = static_cast<std::size_t>(grid.width());
  const auto h = static_cast<std::size_t>(grid.height());
  const double cm_per_cell = grid.resolution() * 100.0;
  const std::size_t longest = std::max(w, h);
  std::vector<float> f(longest);
  std::vector<float> d(longest);
  std::vector<float> z(longest + 1);
  std::vector<int> v(longest);
  constexpr float kInf = 1e20F;
  std::vector<float> d2(w * h);
  for (std::size_t i = 0; i < w * h; ++i) d2[i] = grid.data()[i] >= kOccupiedMin ? 0.0F : kInf;
  for (std::size_t c = 0; c < w; ++c) {  // columns
    for (std::size_t r = 0; r < h; ++r) f[r] = d2[r * w + c];
    edt_1d(f.data(), d.data(), grid.height(), v.data(), z.data());
    for (std::size_t r = 0; r < h; ++r) d2[r * w + c] = d[r];
  }
  for (std::size_t r = 0; r < h; ++r) {  // rows
    edt_1d(d2.data() + r * w, d.data(), grid.width(), v.data(), z.data());
    for (std::size_t c = 0; c < w; ++c) {
      const double cm = std::sqrt(static_cast<double>(d[c])) * cm_per_cell;
      out[r * w + c] = static_cast<std::uint8_t>(std::min(255.0, std::round(cm)));
    }
  }
}

// Start-up checks: the parameters were validated by the loader (asserted
// here); the grid is what the loader cannot see.
void check_params(const OccupancyGrid& grid, const NdtParams& params) {
  assert_params(params, "ndt");
  static_assert(kMaxLevels == 4, "NdtParams::visit() states levels in [1, 4]");
  if (grid.empty()) throw std::invalid_argument("ndt: the occupancy grid is empty");
}

constexpr std::array<std::array<int, 2>, 4> kNeighbours{{{1, 0}, {-1, 0}, {0, 1}, {0, -1}}};

// Map points of occupied cell (c, r), one extraction mode each.
// "edges": midpoints of the edges to its free 4-neighbours (where a
// rasterised surface is, on average).
template <class Add>
void edge_points(const OccupancyGrid& grid, const std::vector<std::uint8_t>& reachable, int c, int r, const Add& add) {
  for (const auto& n : kNeighbours) {
    if (!is_free(grid, reachable, c + n[0], r + n[1])) continue;
    const Point2 a = grid.cell_center(c, r);
    const Point2 b = grid.cell_center(c + n[0], r + n[1]);
    add({0.5 * (a.x + b.x), 0.5 * (a.y + b.y)});
  }
}

// "surface": its centre if it has a free 4-neighbour.
template <class Add>
void surface_points(const OccupancyGrid& grid, const std::vector<std::uint8_t>& reachable, int c, int r,
                    const Add& add) {
  bool surface = false;
  for (const auto& n : kNeighbours) surface = surface || is_free(grid, reachable, c + n[0], r + n[1]);
  if (surface) add(grid.cell_center(c, r));
}

// The map points the cells are built from (NdtParams::map_points), and their bounding box.
std::vector<Point2> extract_points(const OccupancyGrid& grid, const NdtParams& params, PointBounds& bounds) {
  const MapPoints mode = params.map_points;
  const std::vector<std::uint8_t> reachable =
      mode == MapPoints::kOccupied ? std::vector<std::uint8_t>{} : reachable_free(grid);
  std::vector<Point2> points;
  const auto add = [&](Point2 p) {
    points.push_back(p);
    bounds.min_x = std::min(bounds.min_x, p.x);
    bounds.min_y = std::min(bounds.min_y, p.y);
    bounds.max_x = std::max(bounds.max_x, p.x);
    bounds.max_y = std::max(bounds.max_y, p.y);
  };
  for (int r = 0; r < grid.height(); ++r) {
    for (int c = 0; c < grid.width(); ++c) {
      if (grid.at(c, r) < kOccupiedMin) continue;
      switch (mode) {
        case MapPoints::kOccupied: add(grid.cell_center(c, r)); break;
        case MapPoints::kSurface: surface_points(grid, reachable, c, r, add); break;
        case MapPoints::kEdges:
        case MapPoints::kAuto: edge_points(grid, reachable, c, r, add); break;
      }
    }
  }
  return points;
}

}  // namespace

NdtMap::NdtMap(const OccupancyGrid& grid, const NdtParams& params) {
  check_params(grid, params);
  levels_ = static_cast<int>(params.levels);
  grids_per_level_ = static_cast<int>(params.overlap_grids);
  PointBounds bounds;
  const std::vector<Point2> points = extract_points(grid, params, bounds);
  point_count_ = points.size();
  if (points.empty()) throw std::invalid_argument("ndt: the map has no occupied cells");
  const std::vector<std::size_t> index_begin = lay_out_grids(bounds, params);
  build_cells(points, index_begin, params);
  build_distance_field(grid);
}

std::vector<std::size_t> NdtMap::lay_out_grids(const PointBounds& bounds, const NdtParams& params) {
  constexpr std::array<std::array<double, 2>, 4> kOffsets{{{0.0, 0.0}, {0.5, 0.5}, {0.5, 0.0}, {0.0, 0.5}}};
  grids_.resize(static_cast<std::size_t>(levels_ * grids_per_level_));
  std::vector<std::size_t> index_begin(grids_.size());
  std::size_t index_size = 0;
  for (int l = 0; l < levels_; ++l) {
    const double res = params.resolution_m / static_cast<double>(1 << l);
    constants_[static_cast<std::size_t>(l)] = level_constants(res, params.outlier_ratio);
    for (int k = 0; k < grids_per_level_; ++k) {
      const auto gi = static_cast<std::size_t>(l * grids_per_level_ + k);
      grids_[gi] = grid_over(bounds, res, kOffsets[static_cast<std::size_t>(k)]);
      index_begin[gi] = index_size;
      index_size += static_cast<std::size_t>(grids_[gi].nx) * static_cast<std::size_t>(grids_[gi].ny);
    }
  }
  index_.assign(index_size, 0);
  return index_begin;
}

void NdtMap::build_cells(const std::vector<Point2>& points, const std::vector<std::size_t>& index_begin,
                         const NdtParams& params) {
  // Pass 1: count points per cell and number the cells with enough of them.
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
  // Pass 2: accumulate the moments into the compact cells.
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
  for (std::size_t i = 0; i < cells_.size(); ++i) cells_[i] = cell_from(acc[i], anchor[i], params);
  for (std::size_t gi = 0; gi < grids_.size(); ++gi) grids_[gi].index = index_.data() + index_begin[gi];
}

void NdtMap::build_distance_field(const OccupancyGrid& grid) {
  df_width_ = grid.width();
  df_height_ = grid.height();
  grid_T_world_ = grid.origin().inverse();
  grid_cos_ = std::cos(grid_T_world_.yaw);
  grid_sin_ = std::sin(grid_T_world_.yaw);
  inv_map_resolution_ = 1.0 / grid.resolution();
  distance_cm_.resize(static_cast<std::size_t>(df_width_) * static_cast<std::size_t>(df_height_));
  const double cap_cells = std::ceil(kDistanceCapM / grid.resolution()) + 1.0;
  if (cap_cells < 255.0) {
    distance_field_bytes(grid, cap_cells, distance_cm_);
  } else {
    distance_field_float(grid, distance_cm_);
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
