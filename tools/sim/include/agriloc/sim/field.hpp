#pragma once
// The realistic plantation in 3D: terrain, oil palms with frond bases,
// undergrowth and fallen fronds, and the beam caster that sees them.
//
// Frames: the world (map) frame with z up; the terrain height h(x, y) is 0 on
// average. The robot base frame has its origin on the ground midway between
// the wheels, x forward, z up along the chassis normal; its attitude follows
// the terrain under the wheels (attitude_on()). The laser sits at
// base_T_laser (x, y, yaw) and laser_height_m above the ground along the base
// z axis; its scan plane is the base's x-y plane, so on a slope the beams
// rise or fall and strike the ground or cut trunks at other heights.
//
// Oil palm (Palm): a vertical or leaning axis, a core whose radius varies with
// height and azimuth (butt swell, low-order lobes), and frond bases (the
// stumps of pruned fronds) in a 137.5 deg spiral up the trunk, each sticking
// out 0.2-0.4 m over a limited azimuth and height. radius_at(azimuth, z) is
// the exact shape; PalmShape tabulates it every 3 deg and 5 cm of height
// (linear in between), which is what the caster reads.
//
// Casting (FieldIndex::cast): a 3D ray from the laser against the terrain
// (marched in 0.2 m steps, refined by bisection to < 1 mm), the palms (the
// cross-section at the height where the beam passes the axis, intersected as
// a star-shaped polygon in the order the ray meets it) and the low obstacles
// (vertical-sided bushes and fronds lying on the ground, with a top height;
// a seed-keyed fraction of beams passes through their foliage). The ray's
// height changes by less than 0.15 m across one palm at 8 deg of tilt, so one
// cross-section per palm and beam is exact to well under the frond-base
// height extent.
//
// Thread rules: built once, then read-only; cast() is const, noexcept and
// allocation-free.

#include <array>
#include <cstdint>
#include <vector>

#include "agriloc/core/se2.hpp"
#include "agriloc/sim/rng.hpp"
#include "agriloc/sim/sim_options.hpp"

namespace agriloc::sim {

struct Vec3 {
  double x{0.0};
  double y{0.0};
  double z{0.0};
};

/// A rotation (row-major 3x3) and a translation: world_T_frame.
struct Pose3 {
  std::array<double, 9> r{1, 0, 0, 0, 1, 0, 0, 0, 1};
  Vec3 t{};
  [[nodiscard]] Vec3 rotate(const Vec3& v) const noexcept {
    return {r[0] * v.x + r[1] * v.y + r[2] * v.z, r[3] * v.x + r[4] * v.y + r[5] * v.z,
            r[6] * v.x + r[7] * v.y + r[8] * v.z};
  }
  [[nodiscard]] Vec3 apply(const Vec3& v) const noexcept {
    const Vec3 q = rotate(v);
    return {q.x + t.x, q.y + t.y, q.z + t.z};
  }
};

/// R = Rz(yaw) * Ry(pitch) * Rx(roll) (REP 103: pitch > 0 is nose down).
[[nodiscard]] Pose3 pose3_from_rpy(double roll, double pitch, double yaw, const Vec3& t) noexcept;

/// Height field on a regular grid (bilinear), or flat (empty grid: h = 0).
struct Terrain {
  double x0_m{0.0};
  double y0_m{0.0};
  double cell_m{0.25};
  int nx{0};
  int ny{0};
  std::vector<float> h;  ///< ny rows of nx heights [m]
  double h_min_m{0.0};
  double h_max_m{0.0};
  double slope_max{0.0};  ///< bound on |grad h| (for the ground march)
  [[nodiscard]] double height(double x, double y) const noexcept;
};

/// Smooth random terrain over [0, width] x [0, height] (plus a 40 m margin):
/// a sum of sinusoids with wavelengths 8-60 m scaled so that the RMS slope
/// angle is options.slope_rms_deg. Deterministic per seed.
[[nodiscard]] Terrain make_terrain(const FieldOptions& options, double width_m, double height_m,
                                   std::uint64_t seed);

/// Roll, pitch and height of the base standing at `map_T_base` on `terrain`:
/// the plane through the ground under the four wheels (wheelbase, track).
struct Attitude {
  double roll_rad{0.0};
  double pitch_rad{0.0};
  double z_m{0.0};
};
[[nodiscard]] Attitude attitude_on(const Terrain& terrain, const Pose2& map_T_base,
                                   double wheelbase_m, double track_m) noexcept;

struct FrondBase {
  double azimuth_rad{0.0};     ///< direction it points to (world frame)
  double height_m{0.0};        ///< height of its centre above the palm's ground
  double protrusion_m{0.3};    ///< how far it sticks out beyond the core
  double half_width_rad{0.25}; ///< azimuth half-extent (raised cosine)
  double half_height_m{0.15};  ///< height half-extent (raised cosine)
};

struct Palm {
  Point2 base{};                 ///< axis at ground level
  double ground_z_m{0.0};        ///< terrain height at the base
  double lean_x{0.0};            ///< axis offset per metre of height (tan of the lean)
  double lean_y{0.0};
  double core_radius_m{0.42};
  double trunk_height_m{5.0};    ///< no trunk above this height
  std::array<double, 3> lobe_m{};     ///< amplitudes of the cos(2, 3, 4 azimuth) lobes
  std::array<double, 3> lobe_phase{};
  std::vector<FrondBase> fronds;

  /// Axis position at height z above the palm's ground.
  [[nodiscard]] Point2 axis_at(double z_m) const noexcept {
    return {base.x + lean_x * z_m, base.y + lean_y * z_m};
  }
  /// Distance from the axis to the surface at (azimuth, height) [m]; 0 above the trunk.
  [[nodiscard]] double radius_at(double azimuth_rad, double z_m) const noexcept;
};

/// Tabulated cross-sections of one palm.
struct PalmShape {
  static constexpr int kAngles = 120;        ///< 3 deg
  static constexpr double kDzM = 0.05;
  int n_z{0};                                ///< heights 0, 5 cm, ... (n_z - 1) * 5 cm
  std::vector<float> r;                      ///< n_z x kAngles
  double r_max_m{0.0};
  [[nodiscard]] static PalmShape tabulate(const Palm& palm);
};

/// Undergrowth (a vertical-sided circle) or a fallen frond (a box on the ground).
struct LowObstacle {
  enum class Kind : std::uint8_t { kBush, kFrond };
  Kind kind{Kind::kBush};
  Point2 centre{};
  double radius_m{0.3};      ///< bush
  double heading_rad{0.0};   ///< frond
  double half_length_m{2.0};
  double half_width_m{0.3};
  double top_m{0.4};         ///< height of its top above the ground
  double ground_z_m{0.0};
  double porosity{0.3};      ///< fraction of beams passing through
};

struct Field {
  Terrain terrain;
  std::vector<Palm> palms;
  std::vector<PalmShape> shapes;  ///< one per palm
  std::vector<LowObstacle> low;
};

/// What a beam ended on.
enum class HitKind : std::uint8_t { kNone, kTrunk, kGround, kLow };

/// Spatial index over one Field (which must outlive it).
class FieldIndex {
 public:
  FieldIndex() = default;
  FieldIndex(const Field& field, double bucket_m);

  /// Range [m] along the unit 3D direction `d` from `o` to the first surface,
  /// +inf if none within max_range_m. `beam_key` seeds the foliage
  /// pass-through draws (same key, same result).
  [[nodiscard]] double cast(const Vec3& o, const Vec3& d, double max_range_m, std::uint64_t beam_key,
                            HitKind* kind) const noexcept;
  /// The palm part only (2D ray in the horizontal projection): for tests.
  [[nodiscard]] double cast_palm(std::size_t palm, const Vec3& o, const Vec3& d) const noexcept;
  [[nodiscard]] double cast_ground(const Vec3& o, const Vec3& d, double max_range_m) const noexcept;

 private:
  [[nodiscard]] double cast_low(const LowObstacle& l, const Vec3& o, const Vec3& d, double hnorm,
                                std::uint64_t key) const noexcept;
  const Field* field_{nullptr};
  double bucket_m_{3.0};
  double x0_{0.0};
  double y0_{0.0};
  int nx_{0};
  int ny_{0};
  std::vector<std::uint32_t> start_;
  std::vector<std::uint32_t> ids_;  ///< < palms.size(): palm; else low obstacle (id - palms)
  std::vector<double> bound_r_;     ///< bounding radius per object
  std::vector<Point2> bound_c_;     ///< bounding centre per object
};

/// A mature palm standing at `site` (axis at ground level), drawn from `rng`.
/// `young`: a replanted palm (thin core, no frond bases, 1.5 m tall).
[[nodiscard]] Palm make_palm(const FieldOptions& options, Rng& rng, Point2 site, const Terrain& terrain,
                             bool young);

/// Undergrowth and fallen fronds: in the bands between the palm rows and the
/// lanes' wheel tracks (never within options.clear_lane_half_width_m of a
/// lane centre), and between the palms of a row. Drawn from `rng`.
[[nodiscard]] std::vector<LowObstacle> make_low_obstacles(const FieldOptions& options, Rng& rng,
                                                          const std::vector<double>& row_y,
                                                          const std::vector<double>& lane_y,
                                                          double x_min_m, double x_max_m,
                                                          const Terrain& terrain);

/// What a surveyor draws: the axis at options.survey_height_m plus position
/// noise, and a radius from calipers (the mean half-width of the
/// cross-section there along x and along y) plus noise.
[[nodiscard]] std::pair<Point2, double> survey_palm(const FieldOptions& options, const Palm& palm, Rng& rng);

}  // namespace agriloc::sim
