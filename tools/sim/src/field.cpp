#include "agriloc/sim/field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "agriloc/sim/world.hpp"

namespace agriloc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;
constexpr double kTerrainMarginM = 40.0;     // terrain beyond the field (beams reach 30 m out)
constexpr int kTerrainWaves = 24;
constexpr double kWaveMinM = 8.0;
constexpr double kWaveMaxM = 60.0;
constexpr double kGroundMinStepM = 0.05;     // ground march: smallest step
constexpr int kGroundMaxSteps = 400;
constexpr int kBisections = 12;              // 0.05 m / 4096 < 0.02 mm
constexpr double kButtSwell = 0.25;          // core radius +25 % at the ground ...
constexpr double kButtSwellHeightM = 0.4;    // ... decaying over 0.4 m
constexpr double kLobeTwistPerM = 0.4;       // lobes turn slowly with height [rad/m]
constexpr double kGoldenAngle = 2.39996322972865332;  // 137.5 deg
constexpr double kMaxLeanRad = 10.0 * kPi / 180.0;
constexpr double kBoundHeightM = 1.5;        // palm bounding circle: axis at this height ...
constexpr double kBoundSpanM = 2.0;          // ... covering +-2 m of height
constexpr double kYoungRadiusMinM = 0.12;
constexpr double kYoungRadiusMaxM = 0.22;
constexpr double kYoungHeightM = 1.5;

double clamped_normal(Rng& rng, double mean, double sd) {
  return mean + sd * std::clamp(rng.normal(), -3.0, 3.0);
}

/// Both horizontal-parameter roots of a 2D ray (unit direction u) with a circle.
bool circle_chord(Point2 o, double ux, double uy, Point2 c, double r, double& u_in, double& u_out) {
  const double fx = o.x - c.x;
  const double fy = o.y - c.y;
  const double b = fx * ux + fy * uy;
  const double cc = fx * fx + fy * fy - r * r;
  const double disc = b * b - cc;
  if (disc < 0.0) return false;
  const double sq = std::sqrt(disc);
  u_in = -b - sq;
  u_out = -b + sq;
  if (u_out < 0.0) return false;
  u_in = std::max(0.0, u_in);
  return true;
}

std::uint64_t hash64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

struct AngleTable {
  std::array<double, PalmShape::kAngles + 1> c{};
  std::array<double, PalmShape::kAngles + 1> s{};
  AngleTable() {
    for (int k = 0; k <= PalmShape::kAngles; ++k) {
      const double a = 2.0 * kPi * k / PalmShape::kAngles;
      c[static_cast<std::size_t>(k)] = std::cos(a);
      s[static_cast<std::size_t>(k)] = std::sin(a);
    }
  }
};
const AngleTable& angles() {
  static const AngleTable t;
  return t;
}

}  // namespace

Pose3 pose3_from_rpy(double roll, double pitch, double yaw, const Vec3& t) noexcept {
  const double cr = std::cos(roll), sr = std::sin(roll);
  const double cp = std::cos(pitch), sp = std::sin(pitch);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  Pose3 p;
  p.r = {cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
         sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
         -sp,     cp * sr,                cp * cr};
  p.t = t;
  return p;
}

double Terrain::height(double x, double y) const noexcept {
  if (nx < 2 || ny < 2) return 0.0;
  const double fx = std::clamp((x - x0_m) / cell_m, 0.0, static_cast<double>(nx - 1) - 1e-9);
  const double fy = std::clamp((y - y0_m) / cell_m, 0.0, static_cast<double>(ny - 1) - 1e-9);
  const int ix = static_cast<int>(fx);
  const int iy = static_cast<int>(fy);
  const double wx = fx - ix;
  const double wy = fy - iy;
  const std::size_t i = static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(ix);
  const auto nxs = static_cast<std::size_t>(nx);
  return (1.0 - wy) * ((1.0 - wx) * h[i] + wx * h[i + 1]) + wy * ((1.0 - wx) * h[i + nxs] + wx * h[i + nxs + 1]);
}

Terrain make_terrain(const FieldOptions& o, double width_m, double height_m, std::uint64_t seed) {
  Terrain t;
  if (!(o.slope_rms_deg > 0.0)) return t;
  Rng rng = make_rng(seed, Stream::kTerrain);
  struct Wave {
    double kx, ky, phase, amp;
  };
  std::vector<Wave> waves;
  for (int i = 0; i < kTerrainWaves; ++i) {
    const double lambda = kWaveMinM * std::pow(kWaveMaxM / kWaveMinM, rng.uniform());
    const double dir = rng.uniform(0.0, 2.0 * kPi);
    const double k = 2.0 * kPi / lambda;
    // Equal slope contribution per wave (amplitude proportional to wavelength).
    waves.push_back({k * std::cos(dir), k * std::sin(dir), rng.uniform(0.0, 2.0 * kPi), lambda / (2.0 * kPi)});
  }
  t.cell_m = o.terrain_cell_m;
  t.x0_m = -kTerrainMarginM;
  t.y0_m = -kTerrainMarginM;
  t.nx = static_cast<int>(std::ceil((width_m + 2.0 * kTerrainMarginM) / t.cell_m)) + 1;
  t.ny = static_cast<int>(std::ceil((height_m + 2.0 * kTerrainMarginM) / t.cell_m)) + 1;
  t.h.assign(static_cast<std::size_t>(t.nx) * static_cast<std::size_t>(t.ny), 0.0F);
  std::vector<double> raw(t.h.size());
  for (int r = 0; r < t.ny; ++r) {
    for (int c = 0; c < t.nx; ++c) {
      const double x = t.x0_m + c * t.cell_m;
      const double y = t.y0_m + r * t.cell_m;
      double z = 0.0;
      for (const Wave& w : waves) z += w.amp * std::sin(w.kx * x + w.ky * y + w.phase);
      raw[static_cast<std::size_t>(r) * static_cast<std::size_t>(t.nx) + static_cast<std::size_t>(c)] = z;
    }
  }
  // Scale to the requested RMS slope angle, measured inside the field.
  const auto slope_rms = [&](double scale) {
    double acc = 0.0;
    std::int64_t n = 0;
    for (int r = 0; r + 1 < t.ny; r += 2) {
      for (int c = 0; c + 1 < t.nx; c += 2) {
        const double x = t.x0_m + c * t.cell_m;
        const double y = t.y0_m + r * t.cell_m;
        if (x < 0.0 || y < 0.0 || x > width_m || y > height_m) continue;
        const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(t.nx) + static_cast<std::size_t>(c);
        const double gx = (raw[i + 1] - raw[i]) / t.cell_m;
        const double gy = (raw[i + static_cast<std::size_t>(t.nx)] - raw[i]) / t.cell_m;
        const double a = std::atan(scale * std::hypot(gx, gy));
        acc += a * a;
        ++n;
      }
    }
    return n > 0 ? std::sqrt(acc / static_cast<double>(n)) : 0.0;
  };
  const double target = o.slope_rms_deg * kPi / 180.0;
  double scale = 1.0;
  for (int it = 0; it < 4; ++it) {
    const double m = slope_rms(scale);
    if (m <= 0.0) break;
    scale *= target / m;
  }
  double mean = 0.0;
  for (double z : raw) mean += z;
  mean /= static_cast<double>(raw.size());
  t.h_min_m = kInf;
  t.h_max_m = -kInf;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    t.h[i] = static_cast<float>(scale * (raw[i] - mean));
    t.h_min_m = std::min(t.h_min_m, static_cast<double>(t.h[i]));
    t.h_max_m = std::max(t.h_max_m, static_cast<double>(t.h[i]));
  }
  double smax = 0.0;
  for (int r = 0; r + 1 < t.ny; ++r) {
    for (int c = 0; c + 1 < t.nx; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(t.nx) + static_cast<std::size_t>(c);
      const double gx = std::abs(static_cast<double>(t.h[i + 1]) - t.h[i]) / t.cell_m;
      const double gy = std::abs(static_cast<double>(t.h[i + static_cast<std::size_t>(t.nx)]) - t.h[i]) / t.cell_m;
      smax = std::max(smax, gx + gy);
    }
  }
  t.slope_max = smax;
  return t;
}

Attitude attitude_on(const Terrain& terrain, const Pose2& p, double wheelbase_m, double track_m) noexcept {
  const double c = std::cos(p.yaw);
  const double s = std::sin(p.yaw);
  const double hx = wheelbase_m / 2.0;
  const double hy = track_m / 2.0;
  const auto at = [&](double fx, double fy) { return terrain.height(p.x + c * fx - s * fy, p.y + s * fx + c * fy); };
  const double fl = at(hx, hy);
  const double fr = at(hx, -hy);
  const double rl = at(-hx, hy);
  const double rr = at(-hx, -hy);
  const double a = ((fl + fr) - (rl + rr)) / (2.0 * wheelbase_m);  // dz per metre forward
  const double b = ((fl + rl) - (fr + rr)) / (2.0 * track_m);      // dz per metre left
  Attitude out;
  out.pitch_rad = -std::atan(a);
  out.roll_rad = std::asin(b / std::sqrt(1.0 + a * a + b * b));
  out.z_m = 0.25 * (fl + fr + rl + rr);
  return out;
}

double Palm::radius_at(double az, double z) const noexcept {
  if (z > trunk_height_m) return 0.0;
  const double zc = std::max(0.0, z);
  double r = core_radius_m * (1.0 + kButtSwell * std::exp(-zc / kButtSwellHeightM));
  for (std::size_t m = 0; m < lobe_m.size(); ++m) {
    r += lobe_m[m] * std::cos(static_cast<double>(m + 2) * az + lobe_phase[m] + kLobeTwistPerM * zc);
  }
  double bump = 0.0;
  for (const FrondBase& f : fronds) {
    const double dz = (zc - f.height_m) / f.half_height_m;
    if (std::abs(dz) >= 1.0) continue;
    const double da = angle_diff(az, f.azimuth_rad) / f.half_width_rad;
    if (std::abs(da) >= 1.0) continue;
    const double b = f.protrusion_m * 0.5 * (1.0 + std::cos(kPi * dz)) * std::sqrt(0.5 * (1.0 + std::cos(kPi * da)));
    bump = std::max(bump, b);
  }
  return r + bump;
}

PalmShape PalmShape::tabulate(const Palm& palm) {
  PalmShape s;
  s.n_z = static_cast<int>(std::floor(palm.trunk_height_m / kDzM)) + 1;
  s.r.resize(static_cast<std::size_t>(s.n_z) * kAngles);
  for (int zi = 0; zi < s.n_z; ++zi) {
    for (int a = 0; a < kAngles; ++a) {
      const double r = palm.radius_at(2.0 * kPi * a / kAngles, zi * kDzM);
      s.r[static_cast<std::size_t>(zi) * kAngles + static_cast<std::size_t>(a)] = static_cast<float>(r);
      s.r_max_m = std::max(s.r_max_m, r);
    }
  }
  return s;
}

Palm make_palm(const FieldOptions& o, Rng& rng, Point2 site, const Terrain& terrain, bool young) {
  Palm p;
  p.base = site;
  p.ground_z_m = terrain.height(site.x, site.y);
  const double lean = std::min(kMaxLeanRad, std::abs(rng.normal()) * o.lean_sd_deg * kPi / 180.0);
  const double lean_dir = rng.uniform(0.0, 2.0 * kPi);
  p.lean_x = std::tan(lean) * std::cos(lean_dir);
  p.lean_y = std::tan(lean) * std::sin(lean_dir);
  p.core_radius_m = std::max(0.1, clamped_normal(rng, o.core_radius_m, o.core_radius_sd_m));
  p.trunk_height_m = rng.uniform(o.trunk_height_min_m, o.trunk_height_max_m);
  for (std::size_t m = 0; m < p.lobe_m.size(); ++m) {
    p.lobe_m[m] = rng.uniform(0.0, o.lobe_max_m) / static_cast<double>(m + 1);
    p.lobe_phase[m] = rng.uniform(0.0, 2.0 * kPi);
  }
  const double z_start = rng.uniform(0.0, o.clean_trunk_max_m);
  const double az0 = rng.uniform(0.0, 2.0 * kPi);
  for (int k = 0;; ++k) {
    const double z = z_start + k * o.frond_pitch_m;
    if (z > p.trunk_height_m) break;
    FrondBase f;
    f.height_m = z;
    f.azimuth_rad = normalize_angle(az0 + k * kGoldenAngle);
    f.protrusion_m = rng.uniform(o.frond_protrusion_min_m, o.frond_protrusion_max_m);
    f.half_width_rad = rng.uniform(0.22, 0.35);
    f.half_height_m = rng.uniform(0.12, 0.20);
    if (rng.bernoulli(o.frond_present)) p.fronds.push_back(f);
  }
  if (young) {
    p.core_radius_m = rng.uniform(kYoungRadiusMinM, kYoungRadiusMaxM);
    p.trunk_height_m = kYoungHeightM;
    p.fronds.clear();
    p.lean_x *= 0.3;
    p.lean_y *= 0.3;
  }
  return p;
}

std::vector<LowObstacle> make_low_obstacles(const FieldOptions& o, Rng& rng, const std::vector<double>& row_y,
                                            const std::vector<double>& lane_y, double x_min_m, double x_max_m,
                                            const Terrain& terrain) {
  std::vector<LowObstacle> out;
  if (row_y.size() < 2 || lane_y.empty()) return out;
  const double pitch = row_y[1] - row_y[0];
  const double band = std::max(0.0, pitch / 2.0 - o.clear_lane_half_width_m);  // row line .. wheel track
  const double palms_per_row = std::max(1.0, (x_max_m - x_min_m) / 9.0 + 1.0);
  const double palms = palms_per_row * static_cast<double>(row_y.size());
  const auto n_bush = static_cast<std::int64_t>(std::llround(o.bushes_per_palm * palms));
  const auto n_frond = static_cast<std::int64_t>(std::llround(o.fronds_per_palm * palms));
  const auto place = [&](double extent_across, Point2& c) {
    const double y_row = row_y[static_cast<std::size_t>(rng.below(row_y.size()))];
    const double side = rng.bernoulli(0.5) ? 1.0 : -1.0;
    const double room = std::max(0.0, band - extent_across);
    c.x = rng.uniform(x_min_m - 3.0, x_max_m + 3.0);
    c.y = y_row + side * rng.uniform(0.0, room);
  };
  for (std::int64_t i = 0; i < n_bush; ++i) {
    LowObstacle l;
    l.kind = LowObstacle::Kind::kBush;
    l.radius_m = rng.uniform(0.15, 0.5);
    l.top_m = rng.uniform(0.25, 0.8);
    l.porosity = rng.uniform(0.2, 0.5);
    place(l.radius_m, l.centre);
    l.ground_z_m = terrain.height(l.centre.x, l.centre.y);
    out.push_back(l);
  }
  for (std::int64_t i = 0; i < n_frond; ++i) {
    LowObstacle l;
    l.kind = LowObstacle::Kind::kFrond;
    l.heading_rad = rng.uniform(-0.7, 0.7) + (rng.bernoulli(0.5) ? 0.0 : kPi);
    l.half_length_m = rng.uniform(1.5, 3.0);
    l.half_width_m = rng.uniform(0.2, 0.5);
    l.top_m = rng.uniform(0.15, 0.4);
    l.porosity = rng.uniform(0.2, 0.4);
    const double across = std::abs(std::sin(l.heading_rad)) * l.half_length_m +
                          std::abs(std::cos(l.heading_rad)) * l.half_width_m;
    place(across, l.centre);
    l.ground_z_m = terrain.height(l.centre.x, l.centre.y);
    out.push_back(l);
  }
  return out;
}

std::pair<Point2, double> survey_palm(const FieldOptions& o, const Palm& palm, Rng& rng) {
  const double z = std::min(o.survey_height_m, palm.trunk_height_m * 0.5);
  const Point2 c = palm.axis_at(z);
  double wx[2] = {kInf, -kInf};
  double wy[2] = {kInf, -kInf};
  constexpr int kN = 360;
  for (int k = 0; k < kN; ++k) {
    const double a = 2.0 * kPi * k / kN;
    const double r = palm.radius_at(a, z);
    wx[0] = std::min(wx[0], r * std::cos(a));
    wx[1] = std::max(wx[1], r * std::cos(a));
    wy[0] = std::min(wy[0], r * std::sin(a));
    wy[1] = std::max(wy[1], r * std::sin(a));
  }
  const double radius = 0.25 * ((wx[1] - wx[0]) + (wy[1] - wy[0])) + o.survey_radius_sd_m * std::clamp(rng.normal(), -3.0, 3.0);
  const Point2 centre{c.x + o.survey_centre_sd_m * std::clamp(rng.normal(), -3.0, 3.0),
                      c.y + o.survey_centre_sd_m * std::clamp(rng.normal(), -3.0, 3.0)};
  return {centre, std::max(0.05, radius)};
}

FieldIndex::FieldIndex(const Field& field, double bucket_m) : field_(&field), bucket_m_(bucket_m) {
  const std::size_t n = field.palms.size() + field.low.size();
  bound_c_.resize(n);
  bound_r_.resize(n);
  for (std::size_t i = 0; i < field.palms.size(); ++i) {
    const Palm& p = field.palms[i];
    bound_c_[i] = p.axis_at(kBoundHeightM);
    bound_r_[i] = field.shapes[i].r_max_m + std::hypot(p.lean_x, p.lean_y) * kBoundSpanM + 0.01;
  }
  for (std::size_t j = 0; j < field.low.size(); ++j) {
    const LowObstacle& l = field.low[j];
    const std::size_t i = field.palms.size() + j;
    bound_c_[i] = l.centre;
    bound_r_[i] = l.kind == LowObstacle::Kind::kBush ? l.radius_m : std::hypot(l.half_length_m, l.half_width_m);
  }
  if (n == 0) return;
  double xmin = kInf, ymin = kInf, xmax = -kInf, ymax = -kInf;
  for (std::size_t i = 0; i < n; ++i) {
    xmin = std::min(xmin, bound_c_[i].x - bound_r_[i]);
    ymin = std::min(ymin, bound_c_[i].y - bound_r_[i]);
    xmax = std::max(xmax, bound_c_[i].x + bound_r_[i]);
    ymax = std::max(ymax, bound_c_[i].y + bound_r_[i]);
  }
  x0_ = xmin;
  y0_ = ymin;
  nx_ = std::max(1, static_cast<int>(std::ceil((xmax - xmin) / bucket_m_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((ymax - ymin) / bucket_m_)));
  std::vector<std::vector<std::uint32_t>> lists(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_));
  for (std::size_t i = 0; i < n; ++i) {
    const auto cell = [&](double v, double v0, int nmax) {
      return std::clamp(static_cast<int>(std::floor((v - v0) / bucket_m_)), 0, nmax - 1);
    };
    const int c0 = cell(bound_c_[i].x - bound_r_[i], x0_, nx_);
    const int c1 = cell(bound_c_[i].x + bound_r_[i], x0_, nx_);
    const int r0 = cell(bound_c_[i].y - bound_r_[i], y0_, ny_);
    const int r1 = cell(bound_c_[i].y + bound_r_[i], y0_, ny_);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        lists[static_cast<std::size_t>(r) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(c)].push_back(
            static_cast<std::uint32_t>(i));
      }
    }
  }
  start_.push_back(0);
  for (const auto& l : lists) {
    ids_.insert(ids_.end(), l.begin(), l.end());
    start_.push_back(static_cast<std::uint32_t>(ids_.size()));
  }
}

double FieldIndex::cast_palm(std::size_t i, const Vec3& o, const Vec3& d) const noexcept {
  const Palm& p = field_->palms[i];
  const PalmShape& s = field_->shapes[i];
  const double hd = std::hypot(d.x, d.y);
  if (hd < 1e-9 || s.n_z < 2) return kInf;
  const double ux = d.x / hd;
  const double uy = d.y / hd;
  const double slope = d.z / hd;  // height change per horizontal metre
  // The height where the beam passes the axis (two fixed-point steps).
  double zr = kBoundHeightM;
  Point2 c{};
  for (int it = 0; it < 2; ++it) {
    c = p.axis_at(zr);
    const double uc = (c.x - o.x) * ux + (c.y - o.y) * uy;
    zr = o.z + uc * slope - p.ground_z_m;
    zr = std::clamp(zr, -1.0, p.trunk_height_m + 1.0);
  }
  if (zr < 0.0 || zr > p.trunk_height_m) return kInf;
  c = p.axis_at(zr);
  const Point2 o2{o.x, o.y};
  double u_in = 0.0;
  double u_out = 0.0;
  if (!circle_chord(o2, ux, uy, c, s.r_max_m, u_in, u_out)) return kInf;
  const double fz = std::min(zr / PalmShape::kDzM, static_cast<double>(s.n_z - 1) - 1e-9);
  const int z0 = static_cast<int>(fz);
  const double wz = fz - z0;
  const float* r0 = &s.r[static_cast<std::size_t>(z0) * PalmShape::kAngles];
  const float* r1 = r0 + PalmShape::kAngles;
  const auto radius = [&](int k) {
    const int kk = ((k % PalmShape::kAngles) + PalmShape::kAngles) % PalmShape::kAngles;
    return (1.0 - wz) * r0[kk] + wz * r1[kk];
  };
  const AngleTable& at = angles();
  const double ex = o.x + u_in * ux - c.x;
  const double ey = o.y + u_in * uy - c.y;
  const double xx = o.x + u_out * ux - c.x;
  const double xy = o.y + u_out * uy - c.y;
  const double lz = (o.x - c.x) * uy - (o.y - c.y) * ux;  // > 0: the ray turns counter-clockwise around c
  const int dir = lz >= 0.0 ? 1 : -1;
  const double dtheta = 2.0 * kPi / PalmShape::kAngles;
  double th_in = std::atan2(ey, ex);
  if (th_in < 0.0) th_in += 2.0 * kPi;
  double span = std::atan2(ex * xy - ey * xx, ex * xx + ey * xy);  // signed angle entry -> exit
  span = std::abs(span);
  if (u_in <= 0.0) span = 2.0 * kPi;  // inside the bounding circle: search all round
  const int e0 = static_cast<int>(std::floor(th_in / dtheta));
  const int n_edges = std::min(PalmShape::kAngles, static_cast<int>(std::ceil(span / dtheta)) + 2);
  for (int step = 0; step < n_edges; ++step) {
    const int e = e0 + dir * step;
    const int ka = ((e % PalmShape::kAngles) + PalmShape::kAngles) % PalmShape::kAngles;
    const int kb = ka + 1;
    const double ra = radius(ka);
    const double rb = radius(kb);
    const double ax = c.x + ra * at.c[static_cast<std::size_t>(ka)];
    const double ay = c.y + ra * at.s[static_cast<std::size_t>(ka)];
    const double bx = c.x + rb * at.c[static_cast<std::size_t>(kb)];
    const double by = c.y + rb * at.s[static_cast<std::size_t>(kb)];
    // o2 + u * (ux, uy) = a + v * (b - a)
    const double sx = bx - ax;
    const double sy = by - ay;
    const double den = ux * sy - uy * sx;
    if (std::abs(den) < 1e-15) continue;
    const double qx = ax - o.x;
    const double qy = ay - o.y;
    const double u = (qx * sy - qy * sx) / den;
    const double v = (qx * uy - qy * ux) / den;
    if (u >= 0.0 && v >= 0.0 && v <= 1.0) return u / hd;
  }
  return kInf;
}

double FieldIndex::cast_low(const LowObstacle& l, const Vec3& o, const Vec3& d, double hd,
                            std::uint64_t key) const noexcept {
  const double ux = d.x / hd;
  const double uy = d.y / hd;
  double u_in = 0.0;
  double u_out = 0.0;
  const Point2 o2{o.x, o.y};
  const bool chord = l.kind == LowObstacle::Kind::kBush
                         ? circle_chord(o2, ux, uy, l.centre, l.radius_m, u_in, u_out)
                         : ray_box_chord(o2, ux, uy, {l.centre.x, l.centre.y, l.heading_rad}, l.half_length_m, l.half_width_m, u_in, u_out);
  if (!chord) return kInf;
  const double slope = d.z / hd;
  const double z_in = o.z + u_in * slope - l.ground_z_m;
  const double z_out = o.z + u_out * slope - l.ground_z_m;
  double u_hit = kInf;
  if (z_in <= l.top_m) {
    u_hit = u_in;
  } else if (z_out <= l.top_m && slope < 0.0) {
    u_hit = u_in + (z_in - l.top_m) / -slope;
  }
  if (!std::isfinite(u_hit)) return kInf;
  const double pass = static_cast<double>(hash64(key) >> 11) * 0x1.0p-53;
  if (pass < l.porosity) return kInf;
  return u_hit / hd;
}

double FieldIndex::cast_ground(const Vec3& o, const Vec3& d, double max_range_m) const noexcept {
  const Terrain& t = field_->terrain;
  if (t.nx < 2) {
    if (d.z >= 0.0) return kInf;
    const double r = -o.z / d.z;
    return r <= max_range_m ? r : kInf;
  }
  const auto f = [&](double r) { return o.z + r * d.z - t.height(o.x + r * d.x, o.y + r * d.y); };
  const double rate = std::max(0.0, -d.z) + t.slope_max * std::hypot(d.x, d.y);
  double r = 0.0;
  double fr = f(0.0);
  if (fr <= 0.0) return 0.0;
  for (int it = 0; it < kGroundMaxSteps && r < max_range_m; ++it) {
    if (d.z >= 0.0 && o.z + r * d.z > t.h_max_m) return kInf;
    const double step = std::max(kGroundMinStepM, rate > 0.0 ? fr / rate : max_range_m);
    const double r1 = std::min(max_range_m, r + step);
    const double f1 = f(r1);
    if (f1 <= 0.0) {
      double lo = r;
      double hi = r1;
      for (int b = 0; b < kBisections; ++b) {
        const double mid = 0.5 * (lo + hi);
        (f(mid) > 0.0 ? lo : hi) = mid;
      }
      return hi;
    }
    if (r1 >= max_range_m) break;
    r = r1;
    fr = f1;
  }
  return kInf;
}

double FieldIndex::cast(const Vec3& o, const Vec3& d, double max_range_m, std::uint64_t beam_key,
                        HitKind* kind) const noexcept {
  HitKind k = HitKind::kNone;
  double best = kInf;  // range [m]
  const double hd = std::hypot(d.x, d.y);
  if (!start_.empty() && hd > 1e-9) {
    const double ux = d.x / hd;
    const double uy = d.y / hd;
    const double u_max = max_range_m * hd;
    // Clip to the bucket grid's box, then walk the buckets (horizontal distance u).
    double u_enter = 0.0;
    double u_exit = u_max;
    const double org[2] = {o.x, o.y};
    const double dir[2] = {ux, uy};
    const double lo[2] = {x0_, y0_};
    const double hi[2] = {x0_ + nx_ * bucket_m_, y0_ + ny_ * bucket_m_};
    bool inside = true;
    for (int a = 0; a < 2 && inside; ++a) {
      if (std::abs(dir[a]) < 1e-15) {
        inside = org[a] >= lo[a] && org[a] <= hi[a];
        continue;
      }
      double ta = (lo[a] - org[a]) / dir[a];
      double tb = (hi[a] - org[a]) / dir[a];
      if (ta > tb) std::swap(ta, tb);
      u_enter = std::max(u_enter, ta);
      u_exit = std::min(u_exit, tb);
    }
    if (inside && u_enter <= u_exit) {
      const double px = o.x + u_enter * ux;
      const double py = o.y + u_enter * uy;
      int ix = std::clamp(static_cast<int>(std::floor((px - x0_) / bucket_m_)), 0, nx_ - 1);
      int iy = std::clamp(static_cast<int>(std::floor((py - y0_) / bucket_m_)), 0, ny_ - 1);
      const int sx = ux > 0.0 ? 1 : -1;
      const int sy = uy > 0.0 ? 1 : -1;
      const double tdx = std::abs(ux) < 1e-15 ? kInf : bucket_m_ / std::abs(ux);
      const double tdy = std::abs(uy) < 1e-15 ? kInf : bucket_m_ / std::abs(uy);
      double tmx = std::abs(ux) < 1e-15 ? kInf : (x0_ + (ix + (ux > 0.0 ? 1 : 0)) * bucket_m_ - o.x) / ux;
      double tmy = std::abs(uy) < 1e-15 ? kInf : (y0_ + (iy + (uy > 0.0 ? 1 : 0)) * bucket_m_ - o.y) / uy;
      const std::size_t n_palms = field_->palms.size();
      while (ix >= 0 && iy >= 0 && ix < nx_ && iy < ny_) {
        const std::size_t b = static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(ix);
        for (std::uint32_t j = start_[b]; j < start_[b + 1]; ++j) {
          const std::uint32_t id = ids_[j];
          // Cheap reject: the bounding circle is behind the best hit or missed.
          const double fx = o.x - bound_c_[id].x;
          const double fy = o.y - bound_c_[id].y;
          const double bb = fx * ux + fy * uy;
          const double cc = fx * fx + fy * fy - bound_r_[id] * bound_r_[id];
          if (bb * bb - cc < 0.0 || (cc > 0.0 && bb > 0.0)) continue;
          if ((-bb - std::sqrt(std::max(0.0, bb * bb - cc))) / hd > best) continue;
          double r = kInf;
          HitKind hk = HitKind::kTrunk;
          if (id < n_palms) {
            r = cast_palm(id, o, d);
          } else {
            r = cast_low(field_->low[id - n_palms], o, d, hd, hash64(beam_key ^ (0x9E3779B97F4A7C15ULL * (id + 1))));
            hk = HitKind::kLow;
          }
          if (r < best) {
            best = r;
            k = hk;
          }
        }
        const double t_next = std::min(tmx, tmy);
        if (best * hd <= t_next || t_next > u_exit) break;
        if (tmx < tmy) {
          ix += sx;
          tmx += tdx;
        } else {
          iy += sy;
          tmy += tdy;
        }
      }
    }
  }
  const double g = cast_ground(o, d, std::min(best, max_range_m));
  if (g < best) {
    best = g;
    k = HitKind::kGround;
  }
  if (!(best <= max_range_m)) {
    best = kInf;
    k = HitKind::kNone;
  }
  if (kind != nullptr) *kind = k;
  return best;
}

}  // namespace agriloc::sim
