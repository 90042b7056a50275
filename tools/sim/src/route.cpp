#include "agriloc/sim/route.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "agriloc/sim/rng.hpp"

namespace agriloc::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kStepM = 0.05;            // route point spacing
constexpr double kTurnClearanceM = 1.5;    // U-turn centre beyond the last trunk
constexpr double kLoopExtensionM = 3.0;    // straight run into the headland before a loop
constexpr double kLoopRadiusM = 2.5;
constexpr double kLoopProbability = 0.4;   // after the first turn, which always loops
constexpr double kSpeedPreviewM = 3.0;
constexpr std::size_t kNearestWindow = 200;  // points searched ahead for the nearest one

class RouteBuilder {
 public:
  RouteBuilder(const World& w, Route& r) : world_(w), route_(r) {}

  void start(double x, double y, double heading) {
    route_.points.push_back({x, y, heading, 0.0, 0.0, lane_at(x, y)});
  }
  [[nodiscard]] const RoutePoint& last() const { return route_.points.back(); }

  void line_to(double x1, double y1) {
    const RoutePoint p0 = last();
    const double len = std::hypot(x1 - p0.x, y1 - p0.y);
    const int n = std::max(1, static_cast<int>(std::ceil(len / kStepM)));
    const double heading = std::atan2(y1 - p0.y, x1 - p0.x);
    for (int k = 1; k <= n; ++k) {
      const double u = static_cast<double>(k) / n;
      const double x = p0.x + u * (x1 - p0.x);
      const double y = p0.y + u * (y1 - p0.y);
      route_.points.push_back({x, y, heading, 0.0, p0.s + u * len, lane_at(x, y)});
    }
  }

  /// Arc around `centre` with radius `radius` from the current point (which
  /// must lie on the circle), sweeping `sweep` rad (positive = left turn).
  void arc(Point2 centre, double radius, double sweep) {
    const RoutePoint p0 = last();
    const double phi0 = std::atan2(p0.y - centre.y, p0.x - centre.x);
    const double len = std::abs(sweep) * radius;
    const int n = std::max(1, static_cast<int>(std::ceil(len / kStepM)));
    const double sign = sweep > 0.0 ? 1.0 : -1.0;
    for (int k = 1; k <= n; ++k) {
      const double u = static_cast<double>(k) / n;
      const double phi = phi0 + u * sweep;
      const double x = centre.x + radius * std::cos(phi);
      const double y = centre.y + radius * std::sin(phi);
      route_.points.push_back({x, y, normalize_angle(phi + sign * kPi / 2.0), sign / radius,
                               p0.s + u * len, -1});
    }
  }

 private:
  [[nodiscard]] std::int32_t lane_at(double x, double y) const {
    if (x < world_.trunk_x_min_m || x > world_.trunk_x_max_m) return -1;
    for (std::size_t i = 0; i < world_.lane_y_m.size(); ++i) {
      if (std::abs(world_.lane_y_m[i] - y) < 1e-6) return static_cast<std::int32_t>(i);
    }
    return -1;
  }
  const World& world_;
  Route& route_;
};

void find_passes(Route& route);

/// The pass containing route point `idx` with at least `margin` points to
/// either end, or passes.size().
std::size_t pass_inside(const Route& route, std::size_t idx, std::size_t margin) {
  for (std::size_t p = 0; p < route.passes.size(); ++p) {
    const auto [b, e] = route.passes[p];
    if (idx >= b + margin && idx + margin < e) return p;
  }
  return route.passes.size();
}

}  // namespace

Route plan_route(const World& world, std::uint64_t seed, double min_length_m) {
  Route route;
  if (world.lane_y_m.size() < 2) return route;  // validate() guarantees at least two lanes
  Rng rng = make_rng(seed, Stream::kRoute);
  const auto n_lanes = static_cast<std::int64_t>(world.lane_y_m.size());
  auto lane = static_cast<std::int64_t>(rng.below(static_cast<std::uint64_t>(n_lanes)));
  int dir_lane = lane < n_lanes / 2 ? 1 : -1;  // head for the far side first
  bool east = rng.bernoulli(0.5);
  const double x_w = world.trunk_x_min_m - kTurnClearanceM;
  const double x_e = world.trunk_x_max_m + kTurnClearanceM;

  RouteBuilder b(world, route);
  b.start(east ? x_w : x_e, world.lane_y_m[static_cast<std::size_t>(lane)], east ? 0.0 : kPi);
  int turn = 0;
  while (b.last().s < min_length_m) {
    const bool loop = turn == 0 || rng.bernoulli(kLoopProbability);
    ++turn;
    const double y = world.lane_y_m[static_cast<std::size_t>(lane)];
    const double x_end = east ? (loop ? x_e + kLoopExtensionM : x_e) : (loop ? x_w - kLoopExtensionM : x_w);
    b.line_to(x_end, y);
    if (lane + dir_lane < 0 || lane + dir_lane >= n_lanes) dir_lane = -dir_lane;
    const std::int64_t next = lane + dir_lane;
    const double y_next = world.lane_y_m[static_cast<std::size_t>(next)];
    // U-turn sweep: around the outside of the row ends.
    const bool up = y_next > y;
    const double uturn_sign = (east == up) ? 1.0 : -1.0;
    if (loop) {
      const double heading = east ? 0.0 : kPi;
      const double loop_sign = -uturn_sign;  // loop away from the next lane
      const Point2 left{-std::sin(heading), std::cos(heading)};
      const Point2 centre{x_end + loop_sign * kLoopRadiusM * left.x, y + loop_sign * kLoopRadiusM * left.y};
      b.arc(centre, kLoopRadiusM, loop_sign * 2.0 * kPi);
      ++route.loops;
    }
    b.arc({x_end, (y + y_next) / 2.0}, std::abs(y_next - y) / 2.0, uturn_sign * kPi);
    lane = next;
    east = !east;
  }
  find_passes(route);
  return route;
}

Route plan_coverage_route(const World& world) {
  Route route;
  if (world.lane_y_m.size() < 2) return route;
  const double x_w = world.trunk_x_min_m - kTurnClearanceM;
  const double x_e = world.trunk_x_max_m + kTurnClearanceM;
  RouteBuilder b(world, route);
  b.start(x_w, world.lane_y_m[0], 0.0);
  bool east = true;
  for (std::size_t lane = 0; lane < world.lane_y_m.size(); ++lane) {
    const double y = world.lane_y_m[lane];
    b.line_to(east ? x_e : x_w, y);
    if (lane + 1 == world.lane_y_m.size()) break;
    const double y_next = world.lane_y_m[lane + 1];
    const double sign = east ? 1.0 : -1.0;  // lanes go north: left turn heading east
    b.arc({east ? x_e : x_w, (y + y_next) / 2.0}, std::abs(y_next - y) / 2.0, sign * kPi);
    east = !east;
  }
  find_passes(route);
  return route;
}

namespace {
void find_passes(Route& route) {
  // Straight passes: maximal runs of points with a lane index.
  for (std::size_t i = 0; i < route.points.size();) {
    if (route.points[i].lane < 0) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < route.points.size() && route.points[j].lane == route.points[i].lane) ++j;
    route.passes.emplace_back(i, j);
    i = j;
  }
}
}  // namespace

DriveResult drive(const Route& route, const DriveOptions& o, StampNs t0_ns, double duration_s,
                  std::uint64_t seed) {
  DriveResult out;
  if (route.points.empty()) return out;
  const auto& pts = route.points;
  const auto n_steps = static_cast<std::int64_t>(std::llround(duration_s / o.step_s));
  const auto step_ns = static_cast<StampNs>(std::llround(o.step_s * 1e9));
  out.states.reserve(static_cast<std::size_t>(n_steps) + 1);
  Rng rng = make_rng(seed, Stream::kKidnap);

  Pose2 pose{pts[0].x, pts[0].y, pts[0].heading};
  double v = 0.0;
  double w = 0.0;
  std::size_t idx = 0;
  bool kidnapped = false;
  bool reversed = false;
  std::int64_t reverse_until = -1;
  constexpr std::size_t kKidnapMargin = 60;   // 3 m of route points
  constexpr std::size_t kReverseMargin = 100; // 5 m
  for (std::int64_t k = 0; k <= n_steps; ++k) {
    const StampNs t = t0_ns + k * step_ns;
    const double t_s = static_cast<double>(k) * o.step_s;
    if (!kidnapped && o.kidnap_two_rows && o.kidnap_time_s >= 0.0 && t_s >= o.kidnap_time_s) {
      const std::size_t p = pass_inside(route, idx, kKidnapMargin);
      if (p < route.passes.size()) {
        const std::int32_t lane = pts[route.passes[p].first].lane;
        const double heading = pts[route.passes[p].first].heading;
        for (std::size_t q = p + 1; q < route.passes.size(); ++q) {
          const auto [b, e] = route.passes[q];
          if (std::abs(pts[b].lane - lane) != 2 || std::abs(angle_diff(pts[b].heading, heading)) > 0.1) continue;
          kidnapped = true;
          out.kidnap_from = pose;
          pose.y += pts[b].y - pts[route.passes[p].first].y;
          out.kidnap_to = pose;
          out.kidnap_step = k;
          std::size_t j = b;
          for (std::size_t i = b; i < e; ++i) {
            if (std::abs(pts[i].x - pose.x) < std::abs(pts[j].x - pose.x)) j = i;
          }
          idx = j;
          break;
        }
      }
    }
    if (!reversed && o.reverse_start_s >= 0.0 && t_s >= o.reverse_start_s &&
        pass_inside(route, idx, kReverseMargin) < route.passes.size()) {
      reversed = true;
      out.reverse_step = k;
      reverse_until = k + static_cast<std::int64_t>(std::llround(o.reverse_duration_s / o.step_s));
      out.reverse_end_step = reverse_until;
    }
    if (!kidnapped && !o.kidnap_two_rows && o.kidnap_time_s >= 0.0 && t_s >= o.kidnap_time_s) {
      kidnapped = true;
      // The pass we are in (or approaching), then two passes further.
      std::size_t p = 0;
      while (p < route.passes.size() && route.passes[p].second <= idx) ++p;
      const std::size_t target = std::min(p + 2, route.passes.size() - 1);
      const auto [b, e] = route.passes[target];
      const auto j = b + static_cast<std::size_t>(rng.uniform(0.3, 0.7) * static_cast<double>(e - b));
      out.kidnap_from = pose;
      pose = {pts[j].x, pts[j].y, pts[j].heading};
      out.kidnap_to = pose;
      out.kidnap_step = k;
      v = 0.0;
      w = 0.0;
      idx = j;
    }
    out.states.push_back({t, pose, v, w});

    // Nearest route point (searching forward only: the route crosses itself).
    double best = 1e300;
    std::size_t best_i = idx;
    for (std::size_t i = idx; i < std::min(pts.size(), idx + kNearestWindow); ++i) {
      const double d = std::hypot(pts[i].x - pose.x, pts[i].y - pose.y);
      if (d < best) {
        best = d;
        best_i = i;
      }
    }
    idx = best_i;
    std::size_t la = idx;
    while (la + 1 < pts.size() && pts[la].s < pts[idx].s + o.lookahead_m) ++la;
    double v_ref = o.cruise_mps;
    for (std::size_t i = idx; i < pts.size() && pts[i].s < pts[idx].s + kSpeedPreviewM; ++i) {
      if (std::abs(pts[i].curvature) > 1e-9) {
        v_ref = std::min(v_ref, std::sqrt(o.max_lateral_accel_mps2 / std::abs(pts[i].curvature)));
      }
    }
    if (la + 1 >= pts.size()) v_ref = 0.0;  // end of the route: stop
    const bool reversing = reversed && k < reverse_until;
    if (reversing) v_ref = -o.reverse_mps;
    v += std::clamp(v_ref - v, -o.decel_mps2 * o.step_s, o.accel_mps2 * o.step_s);

    const double c = std::cos(pose.yaw);
    const double s = std::sin(pose.yaw);
    const double lx = c * (pts[la].x - pose.x) + s * (pts[la].y - pose.y);
    const double ly = -s * (pts[la].x - pose.x) + c * (pts[la].y - pose.y);
    const double ld2 = lx * lx + ly * ly;
    const double kappa = ld2 > 1e-12 ? 2.0 * ly / ld2 : 0.0;
    const double w_cmd = reversing ? 0.0 : std::clamp(v * kappa, -o.max_yaw_rate_radps, o.max_yaw_rate_radps);
    w += std::clamp(w_cmd - w, -o.yaw_accel_radps2 * o.step_s, o.yaw_accel_radps2 * o.step_s);
    pose = pose * se2_exp(v * o.step_s, 0.0, w * o.step_s);
  }
  return out;
}

}  // namespace agriloc::sim
