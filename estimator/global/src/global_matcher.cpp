#include "agriloc/global/global_matcher.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "agriloc/amcl/likelihood_field.hpp"

namespace agriloc::global {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr int kMinLevels = 2;
constexpr int kMaxLevels = 12;
// Levels 0..kDenseLevels and the top are stored; a level in between would be
// bounded by the next stored one above. Measured on the paper map: storing
// only 0..4 and the top saves 1.1 MiB but multiplies the nodes by 2.5 (each
// top node expands 64 nodes before any tighter bound), so all are stored.
constexpr int kDenseLevels = kMaxLevels;

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("global: " + what);
}

bool finite_pose(const Pose2& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw); }

// Yaw step that moves a point at range r by at most one cell of size res.
double yaw_step(double res, double r) {
  const double c = 1.0 - res * res / (2.0 * r * r);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

void check_params(const OccupancyGrid& map, const GlobalMatcherParams& p) {
  assert_params(p, "localizer.search");  // validated by the loader; the map is checked here
  static_assert(kMaxBeams >= 1081, "GlobalMatcherParams::visit() allows max_points up to 1081");
  require(!map.empty() && map.width() > 0 && map.height() > 0, "map is empty");
}

}  // namespace

GlobalMatcher::GlobalMatcher(const OccupancyGrid& map, const GlobalMatcherParams& p) : p_(p) {
  check_params(map, p);
  res_ = std::max(p.resolution_m, map.resolution());
  origin_ = map.origin();
  const double mres = map.resolution();
  w_ = std::max(1, static_cast<int>(std::ceil(map.width() * mres / res_ - 1e-9)));
  h_ = std::max(1, static_cast<int>(std::ceil(map.height() * mres / res_ - 1e-9)));
  max_cand_ = static_cast<int>(p.max_candidates);
  const std::vector<std::uint8_t> occ = coarsen(map);
  choose_levels();
  build_levels(occ);
  allocate_scratch();
}

std::vector<std::uint8_t> GlobalMatcher::coarsen(const OccupancyGrid& map) {
  // A coarse cell is occupied / free if any map cell whose centre falls in it is.
  const auto cells = static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_);
  require(w_ < 32767 && h_ < 32767, "map too large for the search grid (increase resolution_m)");
  const double mres = map.resolution();
  std::vector<std::uint8_t> occ(cells, 0);
  free_.assign((cells + 63) / 64, 0);
  bool any_occ = false;
  bool any_free = false;
  for (int r = 0; r < map.height(); ++r) {
    const int cr = std::min(h_ - 1, static_cast<int>((r + 0.5) * mres / res_));
    for (int c = 0; c < map.width(); ++c) {
      const int cc = std::min(w_ - 1, static_cast<int>((c + 0.5) * mres / res_));
      const std::int8_t v = map.at(c, r);
      const std::size_t i = static_cast<std::size_t>(cr) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(cc);
      if (v >= 65) {
        occ[i] = 1;
        any_occ = true;
      } else if (v >= 0 && v < 25) {
        free_[i / 64] |= std::uint64_t{1} << (i % 64);
        any_free = true;
      }
    }
  }
  require(any_occ, "map has no occupied cell to match against");
  require(any_free, "map has no free cell");
  return occ;
}

std::int64_t GlobalMatcher::top_count(int level) const noexcept {
  const std::int64_t s = std::int64_t{1} << level;
  return static_cast<std::int64_t>(max_angles_) * ((w_ + s - 1) / s) * ((h_ + s - 1) / s);
}

void GlobalMatcher::choose_levels() {
  // Depth: the top level of a whole-map search holds at most max_top_nodes.
  max_angles_ = static_cast<int>(std::ceil(kTwoPi / yaw_step(res_, p_.max_range_m)));
  levels_ = kMinLevels;
  while (levels_ < kMaxLevels && top_count(levels_) > p_.max_top_nodes) ++levels_;
  // No padding: a block starting left of / below the grid is bounded by the
  // block at column / row 0 (which contains its in-grid part), see bound().
  pad_ = 0;
  pw_ = w_;
  ph_ = h_;
  // Stored levels: 0..kDenseLevels and the top; a level in between is
  // bounded with the next stored level above (a superset block: still an
  // upper bound, looser).
  int slot = 0;
  for (int lv = 0; lv <= levels_; ++lv) {
    if (lv <= kDenseLevels || lv == levels_) stored_level_[static_cast<std::size_t>(slot++)] = lv;
  }
  for (int lv = levels_, k = slot - 1; lv >= 0; --lv) {
    if (k > 0 && stored_level_[static_cast<std::size_t>(k - 1)] >= lv) --k;
    plane_of_[static_cast<std::size_t>(lv)] = k;
    eff_level_[static_cast<std::size_t>(lv)] = stored_level_[static_cast<std::size_t>(k)];
  }
  stored_planes_ = slot;
}

void GlobalMatcher::build_levels(const std::vector<std::uint8_t>& occ) {
  const auto plane = static_cast<std::size_t>(pw_) * static_cast<std::size_t>(ph_);
  grids_.assign(plane * static_cast<std::size_t>(stored_planes_), 0);
  // Level 0: the score kernel of the exact distance transform.
  std::vector<std::uint8_t> cur(plane, 0);
  {
    const std::vector<float> d2 = amcl::squared_distance_transform(occ, w_, h_);
    const double k = res_ * res_ / (2.0 * p_.sigma_m * p_.sigma_m);
    for (std::size_t i = 0; i < plane; ++i) {
      const double sc = 255.0 * std::exp(-k * static_cast<double>(d2[i]));
      cur[i] = static_cast<std::uint8_t>(std::lround(std::clamp(sc, 0.0, 255.0)));
    }
  }
  std::copy(cur.begin(), cur.end(), grids_.begin());
  // Level h: max over the 2^h block above/right, from level h-1 in 4 lookups.
  std::vector<std::uint8_t> next(plane, 0);
  for (int lv = 1, slot = 1; lv <= levels_; ++lv) {
    const int sft = 1 << (lv - 1);
    for (int r = 0; r < ph_; ++r) {
      for (int c = 0; c < pw_; ++c) {
        auto at = [&](int cc, int rr) -> std::uint8_t {
          return (cc < pw_ && rr < ph_) ? cur[static_cast<std::size_t>(rr) * static_cast<std::size_t>(pw_) + static_cast<std::size_t>(cc)]
                                        : std::uint8_t{0};
        };
        next[static_cast<std::size_t>(r) * static_cast<std::size_t>(pw_) + static_cast<std::size_t>(c)] =
            std::max(std::max(at(c, r), at(c + sft, r)), std::max(at(c, r + sft), at(c + sft, r + sft)));
      }
    }
    cur.swap(next);
    if (lv <= kDenseLevels || lv == levels_) {
      std::copy(cur.begin(), cur.end(), grids_.begin() + static_cast<std::ptrdiff_t>(plane * static_cast<std::size_t>(slot++)));
    }
  }
}

void GlobalMatcher::allocate_scratch() {
  const auto mp = static_cast<std::size_t>(p_.max_points);
  px_.assign(mp, 0.0F);
  py_.assign(mp, 0.0F);
  qx_.assign(mp, 0.0F);
  qy_.assign(mp, 0.0F);
  dx_.assign(mp, 0);
  dy_.assign(mp, 0);
  yaw_of_.assign(static_cast<std::size_t>(max_angles_), 0.0);
  top_.resize(static_cast<std::size_t>(top_count(levels_)));
}

GlobalMatcher::~GlobalMatcher() = default;

std::size_t GlobalMatcher::memory_bytes() const noexcept {
  return grids_.capacity() + free_.capacity() * sizeof(std::uint64_t) + (px_.capacity() + py_.capacity()) * sizeof(float) +
         (dx_.capacity() + dy_.capacity()) * sizeof(std::int32_t) + yaw_of_.capacity() * sizeof(double) +
         top_.capacity() * sizeof(Node);
}

int GlobalMatcher::set_scan(const LaserScan& scan, const Pose2& base_T_laser) noexcept {
  n_points_ = 0;
  const int n = std::clamp(scan.count, 0, kMaxBeams);
  const double rmin = std::max(scan.range_min_m, 0.0);
  const double rmax = std::min(scan.range_max_m > 0.0 ? scan.range_max_m : p_.max_range_m, p_.max_range_m);
  const double sp2 = p_.min_point_spacing_m * p_.min_point_spacing_m;
  // Thin first into a local buffer of up to kMaxBeams points, then stride down.
  std::array<float, kMaxBeams> tx{};
  std::array<float, kMaxBeams> ty{};
  int m = 0;
  double lx = 1e18;
  double ly = 1e18;
  for (int i = 0; i < n; ++i) {
    const float r = scan.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r) || r < rmin || r > rmax) continue;
    const double a = scan.angle(i);
    const Point2 pb = base_T_laser * Point2{r * std::cos(a), r * std::sin(a)};
    if ((pb.x - lx) * (pb.x - lx) + (pb.y - ly) * (pb.y - ly) < sp2) continue;
    lx = pb.x;
    ly = pb.y;
    tx[static_cast<std::size_t>(m)] = static_cast<float>(pb.x);
    ty[static_cast<std::size_t>(m)] = static_cast<float>(pb.y);
    ++m;
  }
  const int cap = static_cast<int>(p_.max_points);
  if (m <= cap) {
    for (int i = 0; i < m; ++i) {
      px_[static_cast<std::size_t>(i)] = tx[static_cast<std::size_t>(i)];
      py_[static_cast<std::size_t>(i)] = ty[static_cast<std::size_t>(i)];
    }
    n_points_ = m;
  } else {
    for (int j = 0; j < cap; ++j) {
      const auto i = static_cast<std::size_t>((static_cast<std::int64_t>(j) * m) / cap);
      px_[static_cast<std::size_t>(j)] = tx[i];
      py_[static_cast<std::size_t>(j)] = ty[i];
    }
    n_points_ = cap;
  }
  return n_points_;
}

double GlobalMatcher::max_point_range() const noexcept {
  double r2 = 0.0;
  for (int i = 0; i < n_points_; ++i) {
    const double x = px_[static_cast<std::size_t>(i)];
    const double y = py_[static_cast<std::size_t>(i)];
    r2 = std::max(r2, x * x + y * y);
  }
  return std::max(std::sqrt(r2), res_);
}

void GlobalMatcher::prepare_angles(double yaw0, int n_angles, double step) noexcept {
  for (int a = 0; a < n_angles; ++a) yaw_of_[static_cast<std::size_t>(a)] = yaw0 + step * a;
  angle_ready_ = -1;
}

void GlobalMatcher::use_angle(int a) noexcept {
  if (a == angle_ready_) return;
  angle_ready_ = a;
  const double yaw = yaw_of_[static_cast<std::size_t>(a)];
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  for (int i = 0; i < n_search_points_; ++i) {
    const double x = qx_[static_cast<std::size_t>(i)];
    const double y = qy_[static_cast<std::size_t>(i)];
    // Robot at a cell centre: the point's cell is x_robot + floor(0.5 + offset).
    dx_[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(std::floor(0.5 + (c * x - s * y) / res_));
    dy_[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(std::floor(0.5 + (s * x + c * y) / res_));
  }
}

std::uint32_t GlobalMatcher::bound(int level, int a, int x, int y) noexcept {
  use_angle(a);
  const std::uint8_t* g = grids_.data() + static_cast<std::size_t>(pw_) * static_cast<std::size_t>(ph_) *
                                              static_cast<std::size_t>(plane_of_[static_cast<std::size_t>(level)]);
  const std::int32_t* dx = dx_.data();
  const std::int32_t* dy = dy_.data();
  // A block [c, c + 2^L) with -2^L < c < 0 (L the stored level used) overlaps
  // the grid only in [0, c + 2^L), which block 0 contains: an upper bound.
  const int lo = 1 - (1 << eff_level_[static_cast<std::size_t>(level)]);
  std::uint32_t sum = 0;
  for (int i = 0; i < n_search_points_; ++i) {
    int cx = x + dx[i];
    int cy = y + dy[i];
    if (cx >= pw_ || cy >= ph_ || cx < lo || cy < lo) continue;
    cx = cx < 0 ? 0 : cx;
    cy = cy < 0 ? 0 : cy;
    sum += g[static_cast<std::size_t>(cy) * static_cast<std::size_t>(pw_) + static_cast<std::size_t>(cx)];
  }
  return sum;
}

std::uint32_t GlobalMatcher::threshold() const noexcept {
  std::uint32_t best = 0;
  std::uint32_t worst = ~0U;
  for (int i = 0; i < result_.count; ++i) {
    best = std::max(best, cand_sum_[static_cast<std::size_t>(i)]);
    worst = std::min(worst, cand_sum_[static_cast<std::size_t>(i)]);
  }
  std::uint32_t t = min_sum_;
  t = std::max(t, static_cast<std::uint32_t>(p_.candidate_ratio * static_cast<double>(best)));
  if (result_.count >= max_cand_) t = std::max(t, worst + 1);
  return t;
}

Pose2 GlobalMatcher::pose_of(int a, int x, int y) const noexcept {
  const Pose2 grid_T_base{(x + 0.5) * res_, (y + 0.5) * res_, yaw_of_[static_cast<std::size_t>(a)]};
  Pose2 m = origin_ * grid_T_base;
  m.yaw = normalize_angle(m.yaw);
  return m;
}

void GlobalMatcher::insert(int a, int x, int y, std::uint32_t s) noexcept {
  const double sep_cells = p_.separation_m / res_;
  const double sep2 = sep_cells * sep_cells;
  const double yaw = yaw_of_[static_cast<std::size_t>(a)];
  for (int i = 0; i < result_.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double ddx = x - cand_cell_[k * 3 + 1];
    const double ddy = y - cand_cell_[k * 3 + 2];
    const double dyaw = angle_diff(yaw, yaw_of_[static_cast<std::size_t>(cand_cell_[k * 3])]);
    if (ddx * ddx + ddy * ddy < sep2 && std::abs(dyaw) < p_.separation_rad) {
      if (s > cand_sum_[k]) {
        cand_sum_[k] = s;
        cand_cell_[k * 3] = a;
        cand_cell_[k * 3 + 1] = x;
        cand_cell_[k * 3 + 2] = y;
      }
      return;
    }
  }
  int slot = result_.count;
  if (result_.count >= max_cand_) {
    result_.saturated = true;
    slot = 0;
    for (int i = 1; i < result_.count; ++i) {
      if (cand_sum_[static_cast<std::size_t>(i)] < cand_sum_[static_cast<std::size_t>(slot)]) slot = i;
    }
    if (s <= cand_sum_[static_cast<std::size_t>(slot)]) return;
  } else {
    ++result_.count;
  }
  const auto k = static_cast<std::size_t>(slot);
  cand_sum_[k] = s;
  cand_cell_[k * 3] = a;
  cand_cell_[k * 3 + 1] = x;
  cand_cell_[k * 3 + 2] = y;
}

void GlobalMatcher::branch(int level, int a, int x, int y, std::uint32_t b) noexcept {
  if (b < threshold()) return;
  if (level == 0) {
    if (x < x_lo_ || x > x_hi_ || y < y_lo_ || y > y_hi_) return;
    const std::size_t cell = static_cast<std::size_t>(y) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(x);
    if (((free_[cell / 64] >> (cell % 64)) & 1U) == 0U) return;
    insert(a, x, y, b);
    return;
  }
  const int s = 1 << (level - 1);
  std::array<Node, 4> ch{};
  int n = 0;
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      const int cx = x + i * s;
      const int cy = y + j * s;
      if (cx > x_hi_ || cy > y_hi_ || cx + s - 1 < x_lo_ || cy + s - 1 < y_lo_) continue;
      if (result_.nodes >= p_.max_nodes) {
        result_.complete = false;
        return;
      }
      ++result_.nodes;
      ch[static_cast<std::size_t>(n++)] = {bound(level - 1, a, cx, cy), static_cast<std::int16_t>(cx),
                                           static_cast<std::int16_t>(cy), static_cast<std::uint16_t>(a)};
    }
  }
  for (int i = 1; i < n; ++i) {  // insertion sort, best bound first
    const Node v = ch[static_cast<std::size_t>(i)];
    int j = i;
    for (; j > 0 && ch[static_cast<std::size_t>(j - 1)].bound < v.bound; --j) {
      ch[static_cast<std::size_t>(j)] = ch[static_cast<std::size_t>(j - 1)];
    }
    ch[static_cast<std::size_t>(j)] = v;
  }
  for (int i = 0; i < n; ++i) {
    const Node& c = ch[static_cast<std::size_t>(i)];
    branch(level - 1, a, c.x, c.y, c.bound);
  }
}

void GlobalMatcher::begin_run(int x_lo, int x_hi, int y_lo, int y_hi, double yaw0, int n_angles,
                              double step) noexcept {
  // The search works on its own copy of the scan points, so score() and
  // set_scan() stay usable (on newer scans) while an incremental search runs.
  n_search_points_ = n_points_;
  for (int i = 0; i < n_points_; ++i) {
    qx_[static_cast<std::size_t>(i)] = px_[static_cast<std::size_t>(i)];
    qy_[static_cast<std::size_t>(i)] = py_[static_cast<std::size_t>(i)];
  }
  result_ = SearchResult{};
  result_.points = n_search_points_;
  result_.angles = n_angles;
  result_.yaw_step_rad = step;
  x_lo_ = x_lo;
  x_hi_ = x_hi;
  y_lo_ = y_lo;
  y_hi_ = y_hi;
  n_angles_ = n_angles;
  next_angle_ = 0;
  n_top_ = 0;
  next_top_ = 0;
  phase_ = Phase::kTop;
  running_ = !(n_search_points_ < 3 || x_lo > x_hi || y_lo > y_hi);
  min_sum_ = static_cast<std::uint32_t>(std::ceil(p_.min_score * 255.0 * n_search_points_));
  prepare_angles(yaw0, n_angles, step);
}

bool GlobalMatcher::step(std::int64_t node_budget) noexcept {
  if (!running_) return true;
  const std::int64_t stop_at = result_.nodes + result_.top_nodes + std::max<std::int64_t>(node_budget, 1);
  auto spent = [&] { return result_.nodes + result_.top_nodes >= stop_at; };
  if (phase_ == Phase::kTop) {
    // Top-level tiles aligned on the window's low corner, one yaw step at a time.
    const int s = 1 << levels_;
    while (next_angle_ < n_angles_) {
      const int a = next_angle_++;
      for (int y = y_lo_; y <= y_hi_; y += s) {
        for (int x = x_lo_; x <= x_hi_ && n_top_ < top_.size(); x += s) {
          ++result_.top_nodes;
          top_[n_top_++] = {bound(levels_, a, x, y), static_cast<std::int16_t>(x), static_cast<std::int16_t>(y),
                            static_cast<std::uint16_t>(a)};
        }
      }
      if (spent()) return false;
    }
    std::sort(top_.begin(), top_.begin() + static_cast<std::ptrdiff_t>(n_top_), [](const Node& l, const Node& r) {
      return l.bound > r.bound ||
             (l.bound == r.bound && (l.a < r.a || (l.a == r.a && (l.y < r.y || (l.y == r.y && l.x < r.x)))));
    });
    phase_ = Phase::kBranch;
    if (spent()) return false;
  }
  while (next_top_ < n_top_) {
    const Node t = top_[next_top_];
    if (t.bound < threshold()) break;  // sorted: nothing below can pass
    if (result_.nodes >= p_.max_nodes) {
      result_.complete = false;
      break;
    }
    branch(levels_, t.a, t.x, t.y, t.bound);
    ++next_top_;
    if (spent() && next_top_ < n_top_) return false;
  }
  finish();
  return true;
}

void GlobalMatcher::finish() noexcept {
  running_ = false;
  // Best first.
  std::array<int, kMaxCandidates> order{};
  for (int i = 0; i < result_.count; ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.begin() + result_.count, [this](int l, int r) {
    return cand_sum_[static_cast<std::size_t>(l)] > cand_sum_[static_cast<std::size_t>(r)];
  });
  const double norm = 1.0 / (255.0 * std::max(n_search_points_, 1));
  // Drop candidates below the final ratio to the best.
  const std::uint32_t best = result_.count > 0 ? cand_sum_[static_cast<std::size_t>(order[0])] : 0;
  int kept = 0;
  for (int i = 0; i < result_.count; ++i) {
    const auto k = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
    if (static_cast<double>(cand_sum_[k]) < p_.candidate_ratio * best) continue;
    result_.candidates[static_cast<std::size_t>(kept++)] = {pose_of(cand_cell_[k * 3], cand_cell_[k * 3 + 1], cand_cell_[k * 3 + 2]),
                                                            cand_sum_[k] * norm};
  }
  result_.count = kept;
}

void GlobalMatcher::begin_global() noexcept {
  const double step0 = yaw_step(res_, max_point_range());
  const int n = std::clamp(static_cast<int>(std::ceil(kTwoPi / step0)), 1, max_angles_);
  begin_run(0, w_ - 1, 0, h_ - 1, -std::numbers::pi, n, kTwoPi / n);
}

void GlobalMatcher::begin_window(const Pose2& centre, double half_xy_m, double half_yaw_rad) noexcept {
  if (!finite_pose(centre) || !std::isfinite(half_xy_m) || !std::isfinite(half_yaw_rad)) {
    begin_run(0, -1, 0, -1, 0.0, 1, 1.0);  // empty window: finishes at once with no candidate
    return;
  }
  const Pose2 g = origin_.inverse() * centre;
  const int cx = static_cast<int>(std::floor(g.x / res_));
  const int cy = static_cast<int>(std::floor(g.y / res_));
  const int hw = static_cast<int>(std::ceil(std::max(half_xy_m, 0.0) / res_));
  const double step0 = yaw_step(res_, max_point_range());
  const double half = std::clamp(half_yaw_rad, 0.0, std::numbers::pi);
  int n_half = static_cast<int>(std::ceil(half / step0));
  n_half = std::min(n_half, (max_angles_ - 1) / 2);
  begin_run(std::max(0, cx - hw), std::min(w_ - 1, cx + hw), std::max(0, cy - hw), std::min(h_ - 1, cy + hw),
            g.yaw - n_half * step0, 2 * n_half + 1, step0);
}

const SearchResult& GlobalMatcher::search_global() noexcept {
  begin_global();
  step(std::numeric_limits<std::int64_t>::max() / 4);
  return result_;
}

const SearchResult& GlobalMatcher::search_window(const Pose2& centre, double half_xy_m, double half_yaw_rad) noexcept {
  begin_window(centre, half_xy_m, half_yaw_rad);
  step(std::numeric_limits<std::int64_t>::max() / 4);
  return result_;
}

double GlobalMatcher::score(const Pose2& map_T_base) const noexcept {
  if (n_points_ == 0 || !finite_pose(map_T_base)) return 0.0;
  const Pose2 g = origin_.inverse() * map_T_base;
  const double c = std::cos(g.yaw);
  const double s = std::sin(g.yaw);
  std::uint32_t sum = 0;
  for (int i = 0; i < n_points_; ++i) {
    const double x = px_[static_cast<std::size_t>(i)];
    const double y = py_[static_cast<std::size_t>(i)];
    const int col = static_cast<int>(std::floor((g.x + c * x - s * y) / res_)) + pad_;
    const int row = static_cast<int>(std::floor((g.y + s * x + c * y) / res_)) + pad_;
    if (col >= 0 && row >= 0 && col < pw_ && row < ph_) {
      sum += grids_[static_cast<std::size_t>(row) * static_cast<std::size_t>(pw_) + static_cast<std::size_t>(col)];
    }
  }
  return sum / (255.0 * n_points_);
}

}  // namespace agriloc::global
