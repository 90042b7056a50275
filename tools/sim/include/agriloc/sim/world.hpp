#pragma once
// The simulated plantation: continuous geometry (the truth) and its map.
//
// Frames: the world frame is the map frame; x along the planting rows (east),
// y across them (north); the map's origin is the world origin (0, 0, 0).
// Palms stand on a triangular grid: rows every spacing*sin(60 deg) (7.79 m at
// 9 m spacing), palms every `spacing` along a row, odd rows shifted by half a
// spacing. The robot drives in the lanes between rows and turns in the
// headlands west and east of the rows.
//
// The map is never the world: it is rasterised from `mapped_trunks` (the
// plantation as it was surveyed), while the laser sees `trunks` (as it is now,
// after felling/replanting) plus the moving obstacles.
//
// Thread rules: a World is built once and then read-only; ray casting is
// const and thread-safe.

#include <cstdint>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/sim/field.hpp"
#include "agriloc/sim/sim_options.hpp"

namespace agriloc::sim {

struct Trunk {
  Point2 centre{};
  double radius_m{0.75};
};

/// A person (circle) or a vehicle (box) moving back and forth along a line.
struct MovingObstacle {
  enum class Shape : std::uint8_t { kCircle, kBox };
  Shape shape{Shape::kCircle};
  double radius_m{0.3};       ///< circle radius [m]
  double half_length_m{1.5};  ///< box half extent along its heading [m]
  double half_width_m{0.8};   ///< box half extent across [m]
  Point2 a{};                 ///< one end of its beat
  Point2 b{};                 ///< the other end
  double speed_mps{1.2};
  double phase_m{0.0};        ///< distance travelled at t = 0 [m]

  /// Pose (centre, heading of travel) at `t_s` seconds from the start.
  [[nodiscard]] Pose2 pose_at(double t_s) const noexcept;
};

struct World {
  double width_m{0.0};
  double height_m{0.0};
  double row_pitch_m{0.0};             ///< distance between planting rows [m]
  std::vector<double> row_y_m;         ///< y of every planting row
  std::vector<double> lane_y_m;        ///< y of every lane centre (between rows)
  double trunk_x_min_m{0.0};           ///< westmost / eastmost trunk centre x
  double trunk_x_max_m{0.0};
  std::vector<Trunk> trunks;           ///< the world as the laser sees it
  std::vector<Trunk> mapped_trunks;    ///< the world as it was mapped
  std::int64_t felled{0};              ///< mapped palms no longer standing
  std::int64_t replanted{0};           ///< young palms not in the map
  std::vector<MovingObstacle> movers;  ///< dynamic obstacles (never in the map)
  /// WorldPreset::kRealistic: the 3D field as the laser sees it now, and as
  /// it was in the mapping season (the palms before felling/replanting, the
  /// undergrowth and fronds of then). `trunks` / `mapped_trunks` then hold
  /// the surveyed circles (survey_palm) of the palms now / when mapped.
  bool realistic{false};
  Field field;
  Field mapped_field;
};

/// Build the plantation of `options` (uses plantation, scenario.perfect_grid,
/// scenario.map_change_fraction and scenario.dynamic_objects).
[[nodiscard]] World build_world(const SimOptions& options);

/// Rasterise trunks into a map_server-style grid: a cell is occupied when its
/// centre lies inside a trunk circle, every other cell is free.
[[nodiscard]] OccupancyGrid rasterize(const std::vector<Trunk>& trunks, double width_m,
                                      double height_m, double resolution_m);

/// Ray casting against a set of trunk circles, accelerated by a uniform grid
/// of buckets (each trunk is listed in every bucket its bounding box touches;
/// rays walk the buckets in order, 3D-DDA style, and stop at the first bucket
/// that ends beyond the nearest hit). A 30 m beam costs a few dozen circle
/// tests. Immutable after construction; cast() is const, noexcept and does
/// not allocate.
class TrunkIndex {
 public:
  TrunkIndex() = default;
  TrunkIndex(const std::vector<Trunk>& trunks, double bucket_m);

  /// Distance [m] along the unit direction (cos a, sin a) from `origin` to the
  /// first trunk surface, or +inf if none within `max_range_m`.
  [[nodiscard]] double cast(Point2 origin, double angle_rad, double max_range_m) const noexcept;

 private:
  double bucket_m_{3.0};
  double x0_{0.0};
  double y0_{0.0};
  int nx_{0};
  int ny_{0};
  std::vector<std::uint32_t> start_;  ///< bucket b's trunks: ids_[start_[b] .. start_[b+1])
  std::vector<std::uint32_t> ids_;
  std::vector<Trunk> trunks_;
};

/// First intersection t >= 0 of the ray origin + t*(dx, dy) with a circle, or +inf.
[[nodiscard]] double ray_circle(Point2 origin, double dx, double dy, Point2 centre,
                                double radius) noexcept;
/// Chord of the ray origin + t*(dx, dy) through an oriented box (`pose` = centre and
/// heading): entry t_in = max(0, first crossing) and exit t_out; false if the ray misses.
[[nodiscard]] bool ray_box_chord(Point2 origin, double dx, double dy, const Pose2& pose, double half_length,
                                 double half_width, double& t_in, double& t_out) noexcept;
/// First intersection t >= 0 of the ray with an oriented box (`pose` = centre and heading).
[[nodiscard]] double ray_box(Point2 origin, double dx, double dy, const Pose2& pose,
                             double half_length, double half_width) noexcept;

}  // namespace agriloc::sim
