#include "agriloc/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "agriloc/sim/rng.hpp"

namespace agriloc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kClampSigmas = 3.0;
constexpr double kYoungRadiusMinM = 0.2;   // replanted palms: thin young trunks
constexpr double kYoungRadiusMaxM = 0.35;
constexpr double kYoungOffsetM = 0.4;      // replanting is not exactly in the old hole
constexpr double kMoverLaneOffsetM = 1.6;  // movers keep to one side of the lane
constexpr double kTurnClearanceM = 1.5;    // turn centres beyond the last trunk

double clamped_normal(Rng& rng, double mean, double sd) {
  return mean + sd * std::clamp(rng.normal(), -kClampSigmas, kClampSigmas);
}

/// The realistic 3D field: a palm for every mapped site (its own random
/// stream, so felling one changes no other), the current palms after the
/// map changes, undergrowth and fronds of now and of the mapping season, and
/// the survey circles the drawn maps are made from.
void build_field_of(const SimOptions& options, World& w, const std::vector<int>& change) {
  const FieldOptions& fo = options.field;
  w.realistic = true;
  w.field.terrain = make_terrain(fo, w.width_m, w.height_m, options.seed);
  const Terrain& terrain = w.field.terrain;
  const std::size_t n = w.mapped_trunks.size();
  std::vector<Palm> mapped(n);
  std::vector<PalmShape> mapped_shapes(n);
  std::vector<Trunk> surveyed(n);
  for (std::size_t i = 0; i < n; ++i) {
    Rng pr = make_rng(options.seed, Stream::kPalm, i);
    mapped[i] = make_palm(fo, pr, w.mapped_trunks[i].centre, terrain, false);
    mapped_shapes[i] = PalmShape::tabulate(mapped[i]);
    Rng sr = make_rng(options.seed, Stream::kSurvey, i);
    const auto [c, r] = survey_palm(fo, mapped[i], sr);
    surveyed[i] = {c, r};
  }
  std::vector<Trunk> now_survey;
  for (std::size_t i = 0, j = 0; i < n; ++i) {
    if (change[i] == 1) continue;
    if (change[i] == 2) {
      // w.trunks keeps the order of the surviving sites: j-th is this one.
      Rng yr = make_rng(options.seed, Stream::kYoungPalm, i);
      const Palm young = make_palm(fo, yr, w.trunks[j].centre, terrain, true);
      w.field.palms.push_back(young);
      w.field.shapes.push_back(PalmShape::tabulate(young));
      Rng sr = make_rng(options.seed, Stream::kSurvey, n + i);
      const auto [c, r] = survey_palm(fo, young, sr);
      now_survey.push_back({c, r});
    } else {
      w.field.palms.push_back(mapped[i]);
      w.field.shapes.push_back(mapped_shapes[i]);
      now_survey.push_back(surveyed[i]);
    }
    ++j;
  }
  w.mapped_field.terrain = terrain;
  w.mapped_field.palms = std::move(mapped);
  w.mapped_field.shapes = std::move(mapped_shapes);
  Rng now = make_rng(options.seed, Stream::kClutterNow);
  w.field.low = make_low_obstacles(fo, now, w.row_y_m, w.lane_y_m, w.trunk_x_min_m, w.trunk_x_max_m, terrain);
  Rng then = make_rng(options.seed, Stream::kClutterMap);
  w.mapped_field.low = make_low_obstacles(fo, then, w.row_y_m, w.lane_y_m, w.trunk_x_min_m, w.trunk_x_max_m, terrain);
  w.trunks = std::move(now_survey);
  w.mapped_trunks = std::move(surveyed);
}

}  // namespace

Pose2 MovingObstacle::pose_at(double t_s) const noexcept {
  const double lx = b.x - a.x;
  const double ly = b.y - a.y;
  const double len = std::hypot(lx, ly);
  if (len <= 0.0) return {a.x, a.y, 0.0};
  double u = std::fmod(phase_m + speed_mps * t_s, 2.0 * len);
  if (u < 0.0) u += 2.0 * len;
  const double heading = std::atan2(ly, lx);
  if (u < len) return {a.x + lx * u / len, a.y + ly * u / len, heading};
  const double back = u - len;
  return {b.x - lx * back / len, b.y - ly * back / len, normalize_angle(heading + std::numbers::pi)};
}

World build_world(const SimOptions& options) {
  const PlantationOptions& p = options.plantation;
  const bool perfect = options.scenario.perfect_grid;
  Rng rng = make_rng(options.seed, Stream::kWorld);

  World w;
  w.width_m = p.width_m;
  w.height_m = p.height_m;
  w.row_pitch_m = p.spacing_m * std::sqrt(3.0) / 2.0;
  const int n_rows = static_cast<int>(std::floor((p.height_m - w.row_pitch_m) / w.row_pitch_m)) + 1;
  const double span = (n_rows - 1) * w.row_pitch_m;
  const double row0_y = (p.height_m - span) / 2.0;
  for (int r = 0; r < n_rows; ++r) w.row_y_m.push_back(row0_y + r * w.row_pitch_m);
  for (int r = 0; r + 1 < n_rows; ++r) w.lane_y_m.push_back(row0_y + (r + 0.5) * w.row_pitch_m);

  const double x_first = p.headland_m;
  const double x_last = p.width_m - p.headland_m;
  w.trunk_x_min_m = x_first;
  w.trunk_x_max_m = x_first;
  const double radius = p.trunk_diameter_m / 2.0;
  for (int r = 0; r < n_rows; ++r) {
    for (double x = x_first + ((r % 2) != 0 ? p.spacing_m / 2.0 : 0.0); x <= x_last + 1e-9;
         x += p.spacing_m) {
      w.trunk_x_max_m = std::max(w.trunk_x_max_m, x);
      // Draw every variate for every slot, so the layout of one palm does not
      // depend on whether its neighbours are missing.
      const bool missing = rng.bernoulli(p.missing_fraction);
      const double jx = clamped_normal(rng, 0.0, p.jitter_sd_m);
      const double jy = clamped_normal(rng, 0.0, p.jitter_sd_m);
      const double rr = clamped_normal(rng, radius, p.trunk_diameter_sd_m / 2.0);
      if (perfect) {
        w.trunks.push_back({{x, w.row_y_m[static_cast<std::size_t>(r)]}, radius});
      } else if (!missing) {
        w.trunks.push_back({{x + jx, w.row_y_m[static_cast<std::size_t>(r)] + jy}, rr});
      }
    }
  }
  w.mapped_trunks = w.trunks;
  std::vector<int> change(w.trunks.size(), 0);  // 1 felled, 2 replanted

  // Map changes: a random subset of palms, half felled, half replanted young.
  const double f = options.scenario.map_change_fraction;
  if (f > 0.0) {
    Rng mc = make_rng(options.seed, Stream::kMapChange);
    std::vector<std::size_t> idx(w.trunks.size());
    std::iota(idx.begin(), idx.end(), std::size_t{0});
    const auto n_change = static_cast<std::size_t>(std::llround(f * static_cast<double>(idx.size())));
    for (std::size_t i = 0; i < n_change; ++i) {  // partial Fisher-Yates
      const std::size_t j = i + static_cast<std::size_t>(mc.below(idx.size() - i));
      std::swap(idx[i], idx[j]);
    }
    std::vector<bool> felled(w.trunks.size(), false);
    for (std::size_t i = 0; i < n_change; ++i) {
      Trunk& t = w.trunks[idx[i]];
      if (i % 2 == 0) {
        change[idx[i]] = 1;
        felled[idx[i]] = true;
        ++w.felled;
      } else {
        t.radius_m = mc.uniform(kYoungRadiusMinM, kYoungRadiusMaxM);
        t.centre.x += mc.uniform(-kYoungOffsetM, kYoungOffsetM);
        t.centre.y += mc.uniform(-kYoungOffsetM, kYoungOffsetM);
        change[idx[i]] = 2;
        ++w.replanted;
      }
    }
    std::vector<Trunk> kept;
    for (std::size_t i = 0; i < w.trunks.size(); ++i) {
      if (!felled[i]) kept.push_back(w.trunks[i]);
    }
    w.trunks = std::move(kept);
  }

  if (options.world == WorldPreset::kRealistic) build_field_of(options, w, change);

  // Moving obstacles: people (even index) and vehicles (odd index) walking or
  // driving the length of a lane, keeping to one side.
  Rng dr = make_rng(options.seed, Stream::kDynamic);
  const double xa = w.trunk_x_min_m - kTurnClearanceM;
  const double xb = w.trunk_x_max_m + kTurnClearanceM;
  for (std::int64_t i = 0; i < options.scenario.dynamic_objects; ++i) {
    MovingObstacle m;
    const double lane_y = w.lane_y_m[static_cast<std::size_t>(dr.below(w.lane_y_m.size()))];
    const double side = dr.bernoulli(0.5) ? 1.0 : -1.0;
    if (i % 2 == 0) {
      m.shape = MovingObstacle::Shape::kCircle;
      m.radius_m = 0.3;
      m.speed_mps = dr.uniform(0.8, 1.4);
    } else {
      m.shape = MovingObstacle::Shape::kBox;
      m.half_length_m = 1.6;
      m.half_width_m = 0.8;
      m.speed_mps = dr.uniform(1.5, 2.5);
    }
    m.a = {xa, lane_y + side * kMoverLaneOffsetM};
    m.b = {xb, lane_y + side * kMoverLaneOffsetM};
    m.phase_m = dr.uniform(0.0, 2.0 * (xb - xa));
    w.movers.push_back(m);
  }
  return w;
}

OccupancyGrid rasterize(const std::vector<Trunk>& trunks, double width_m, double height_m,
                        double resolution_m) {
  const int nx = static_cast<int>(std::llround(width_m / resolution_m));
  const int ny = static_cast<int>(std::llround(height_m / resolution_m));
  OccupancyGrid g(nx, ny, resolution_m, Pose2{});
  std::fill(g.data().begin(), g.data().end(), OccupancyGrid::kFree);
  for (const Trunk& t : trunks) {
    const int c0 = std::max(0, static_cast<int>(std::floor((t.centre.x - t.radius_m) / resolution_m)));
    const int c1 = std::min(nx - 1, static_cast<int>(std::floor((t.centre.x + t.radius_m) / resolution_m)));
    const int r0 = std::max(0, static_cast<int>(std::floor((t.centre.y - t.radius_m) / resolution_m)));
    const int r1 = std::min(ny - 1, static_cast<int>(std::floor((t.centre.y + t.radius_m) / resolution_m)));
    const double r2 = t.radius_m * t.radius_m;
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const double dx = (c + 0.5) * resolution_m - t.centre.x;
        const double dy = (r + 0.5) * resolution_m - t.centre.y;
        if (dx * dx + dy * dy <= r2) g.set(c, r, OccupancyGrid::kOccupied);
      }
    }
  }
  return g;
}

double ray_circle(Point2 o, double dx, double dy, Point2 c, double radius) noexcept {
  const double fx = o.x - c.x;
  const double fy = o.y - c.y;
  const double b = fx * dx + fy * dy;
  const double cc = fx * fx + fy * fy - radius * radius;
  if (cc > 0.0 && b > 0.0) return kInf;  // outside and moving away
  const double disc = b * b - cc;
  if (disc < 0.0) return kInf;
  return std::max(0.0, -b - std::sqrt(disc));
}

bool ray_box_chord(Point2 o, double dx, double dy, const Pose2& pose, double hl, double hw, double& t_in,
                   double& t_out) noexcept {
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  // Origin and direction in the box frame.
  const double ox = c * (o.x - pose.x) + s * (o.y - pose.y);
  const double oy = -s * (o.x - pose.x) + c * (o.y - pose.y);
  const double ux = c * dx + s * dy;
  const double uy = -s * dx + c * dy;
  double t0 = -kInf;
  double t1 = kInf;
  const double org[2] = {ox, oy};
  const double dir[2] = {ux, uy};
  const double half[2] = {hl, hw};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(dir[k]) < 1e-15) {
      if (std::abs(org[k]) > half[k]) return false;
      continue;
    }
    double ta = (-half[k] - org[k]) / dir[k];
    double tb = (half[k] - org[k]) / dir[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t1 < 0.0) return false;
  t_in = std::max(0.0, t0);
  t_out = t1;
  return true;
}

double ray_box(Point2 o, double dx, double dy, const Pose2& pose, double hl, double hw) noexcept {
  double t_in = 0.0;
  double t_out = 0.0;
  return ray_box_chord(o, dx, dy, pose, hl, hw, t_in, t_out) ? t_in : kInf;
}

TrunkIndex::TrunkIndex(const std::vector<Trunk>& trunks, double bucket_m)
    : bucket_m_(bucket_m), trunks_(trunks) {
  if (trunks.empty()) return;
  double xmin = kInf, ymin = kInf, xmax = -kInf, ymax = -kInf;
  for (const Trunk& t : trunks) {
    xmin = std::min(xmin, t.centre.x - t.radius_m);
    ymin = std::min(ymin, t.centre.y - t.radius_m);
    xmax = std::max(xmax, t.centre.x + t.radius_m);
    ymax = std::max(ymax, t.centre.y + t.radius_m);
  }
  x0_ = xmin;
  y0_ = ymin;
  nx_ = std::max(1, static_cast<int>(std::ceil((xmax - xmin) / bucket_m_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((ymax - ymin) / bucket_m_)));
  const auto n_buckets = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  std::vector<std::vector<std::uint32_t>> lists(n_buckets);
  for (std::size_t i = 0; i < trunks.size(); ++i) {
    const Trunk& t = trunks[i];
    const int c0 = std::clamp(static_cast<int>(std::floor((t.centre.x - t.radius_m - x0_) / bucket_m_)), 0, nx_ - 1);
    const int c1 = std::clamp(static_cast<int>(std::floor((t.centre.x + t.radius_m - x0_) / bucket_m_)), 0, nx_ - 1);
    const int r0 = std::clamp(static_cast<int>(std::floor((t.centre.y - t.radius_m - y0_) / bucket_m_)), 0, ny_ - 1);
    const int r1 = std::clamp(static_cast<int>(std::floor((t.centre.y + t.radius_m - y0_) / bucket_m_)), 0, ny_ - 1);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        lists[static_cast<std::size_t>(r) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(c)]
            .push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
  start_.reserve(n_buckets + 1);
  start_.push_back(0);
  for (const auto& l : lists) {
    ids_.insert(ids_.end(), l.begin(), l.end());
    start_.push_back(static_cast<std::uint32_t>(ids_.size()));
  }
}

double TrunkIndex::cast(Point2 o, double angle_rad, double max_range_m) const noexcept {
  if (trunks_.empty()) return kInf;
  const double dx = std::cos(angle_rad);
  const double dy = std::sin(angle_rad);
  // Clip the ray to the bucket grid's box.
  const double x1 = x0_ + nx_ * bucket_m_;
  const double y1 = y0_ + ny_ * bucket_m_;
  double t_enter = 0.0;
  double t_exit = max_range_m;
  const double org[2] = {o.x, o.y};
  const double dir[2] = {dx, dy};
  const double lo[2] = {x0_, y0_};
  const double hi[2] = {x1, y1};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(dir[k]) < 1e-15) {
      if (org[k] < lo[k] || org[k] > hi[k]) return kInf;
      continue;
    }
    double ta = (lo[k] - org[k]) / dir[k];
    double tb = (hi[k] - org[k]) / dir[k];
    if (ta > tb) std::swap(ta, tb);
    t_enter = std::max(t_enter, ta);
    t_exit = std::min(t_exit, tb);
  }
  if (t_enter > t_exit) return kInf;

  const double px = o.x + t_enter * dx;
  const double py = o.y + t_enter * dy;
  int ix = std::clamp(static_cast<int>(std::floor((px - x0_) / bucket_m_)), 0, nx_ - 1);
  int iy = std::clamp(static_cast<int>(std::floor((py - y0_) / bucket_m_)), 0, ny_ - 1);
  const int step_x = dx > 0.0 ? 1 : -1;
  const int step_y = dy > 0.0 ? 1 : -1;
  const double t_delta_x = std::abs(dx) < 1e-15 ? kInf : bucket_m_ / std::abs(dx);
  const double t_delta_y = std::abs(dy) < 1e-15 ? kInf : bucket_m_ / std::abs(dy);
  double t_max_x = std::abs(dx) < 1e-15 ? kInf : (x0_ + (ix + (dx > 0.0 ? 1 : 0)) * bucket_m_ - o.x) / dx;
  double t_max_y = std::abs(dy) < 1e-15 ? kInf : (y0_ + (iy + (dy > 0.0 ? 1 : 0)) * bucket_m_ - o.y) / dy;

  double best = kInf;
  while (ix >= 0 && iy >= 0 && ix < nx_ && iy < ny_) {
    const std::size_t b = static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(ix);
    for (std::uint32_t k = start_[b]; k < start_[b + 1]; ++k) {
      const Trunk& t = trunks_[ids_[k]];
      best = std::min(best, ray_circle(o, dx, dy, t.centre, t.radius_m));
    }
    const double t_next = std::min(t_max_x, t_max_y);
    if (best <= t_next || t_next > t_exit) break;
    if (t_max_x < t_max_y) {
      ix += step_x;
      t_max_x += t_delta_x;
    } else {
      iy += step_y;
      t_max_y += t_delta_y;
    }
  }
  return best <= max_range_m ? best : kInf;
}

}  // namespace agriloc::sim
