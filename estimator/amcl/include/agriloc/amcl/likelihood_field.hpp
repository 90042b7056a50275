#pragma once
// The likelihood field of an occupancy grid: the exact Euclidean distance from
// every cell centre to the nearest occupied cell centre (Felzenszwalb &
// Huttenlocher's separable lower-envelope transform, O(cells)), saturated at
// max_dist_m, and from it a per-cell float table of the log-likelihood of a
// beam endpoint falling in that cell:
//
//   log p(d) = log( z_hit * N(d; 0, sigma_hit) + z_rand / range_max )
//
// with N the *normalised* Gaussian density [1/m] (nav2 drops the 1/(sqrt(2 pi)
// sigma) factor, which makes the z_hit : z_rand balance depend on sigma).
//
// Storage (memory: 2 bytes per cell, was 8): one uint16 *key* per cell, the
// exact squared distance in cells saturated at max_dist_m (or, when
// (max_dist / resolution)^2 >= 65535, the distance quantised to max_dist / 65534),
// plus two tiny per-key tables (distance [m] and log p, a few KB, cache
// resident). distance_m() and log_likelihood() are key -> table lookups, so
// they return exactly the values a per-cell float table would; the sensor
// model gathers log_likelihood_of_key()[key_table()[cell]]. The distance
// transform runs in the key table itself (no float image of the grid, no
// temporaries beyond one row).
//
// The tables are stored padded by one cell on every side; the padding holds
// the saturated value, so a clamped index is a valid "outside the map" lookup.
// This lets the sensor model's inner loop clamp instead of branch.
//
// Built once at start-up (allocates); afterwards read-only, thread-safe to
// share. Distances are in metres, cells indexed (col, row) as OccupancyGrid.

#include <cstdint>
#include <span>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"

namespace agriloc::amcl {

/// Exact squared Euclidean distance transform, in cells^2, of a width x height
/// binary image (`occupied[row * width + col] != 0` are the sites). Cells with
/// no site anywhere get a large finite value (>= (width^2 + height^2)).
/// Exposed for tests and for other modules (the NDT helper may reuse it).
[[nodiscard]] std::vector<float> squared_distance_transform(std::span<const std::uint8_t> occupied,
                                                            int width, int height);

struct LikelihoodFieldParams {
  double max_dist_m{2.0};    ///< laser_likelihood_max_dist
  double z_hit{0.5};
  double z_rand{0.5};
  double sigma_hit_m{0.2};
  double range_max_m{30.0};  ///< for the uniform z_rand density 1 / range_max
};

class LikelihoodField {
 public:
  LikelihoodField() = default;
  /// Cells with value >= 65 (nav2's occupied_thresh 0.65) are obstacles; unknown
  /// (-1) and free cells are not.
  LikelihoodField(const OccupancyGrid& map, const LikelihoodFieldParams& p);

  [[nodiscard]] int width() const noexcept { return width_; }    ///< map cells
  [[nodiscard]] int height() const noexcept { return height_; }  ///< map cells
  [[nodiscard]] int padded_width() const noexcept { return width_ + 2; }
  [[nodiscard]] int padded_height() const noexcept { return height_ + 2; }
  [[nodiscard]] const LikelihoodFieldParams& params() const noexcept { return params_; }

  /// Distance [m] from the centre of map cell (col, row) to the nearest obstacle
  /// centre, saturated at max_dist_m. Out-of-map cells return max_dist_m.
  [[nodiscard]] float distance_m(int col, int row) const noexcept {
    return distance_of_key_[key_[padded_index(col, row)]];
  }
  /// log p(endpoint in cell (col, row)), see above. Out-of-map: the saturated value.
  [[nodiscard]] float log_likelihood(int col, int row) const noexcept {
    return ll_of_key_[key_[padded_index(col, row)]];
  }
  /// log p of a distance [m] (saturated), the function the table samples.
  [[nodiscard]] float log_likelihood_of_distance(double d_m) const noexcept;
  /// log p of the saturated distance (a beam explained by nothing).
  [[nodiscard]] float saturated_log_likelihood() const noexcept { return saturated_ll_; }

  /// Padded tables, row-major (padded_width x padded_height); map cell
  /// (col, row) is at (row + 1) * padded_width + col + 1.
  /// key_table()[i] indexes distance_of_key() and log_likelihood_of_key().
  [[nodiscard]] std::span<const std::uint16_t> key_table() const noexcept { return key_; }
  [[nodiscard]] std::span<const float> distance_of_key() const noexcept { return distance_of_key_; }
  [[nodiscard]] std::span<const float> log_likelihood_of_key() const noexcept { return ll_of_key_; }
  /// True when keys are exact squared cell distances (no quantisation).
  [[nodiscard]] bool exact_keys() const noexcept { return exact_keys_; }
  /// Heap bytes held by all tables (for the memory budget, see above).
  [[nodiscard]] std::size_t memory_bytes() const noexcept;
  [[nodiscard]] std::size_t padded_index(int col, int row) const noexcept {
    const int c = col < -1 ? -1 : (col > width_ ? width_ : col);
    const int r = row < -1 ? -1 : (row > height_ ? height_ : row);
    return static_cast<std::size_t>(r + 1) * static_cast<std::size_t>(width_ + 2) +
           static_cast<std::size_t>(c + 1);
  }

 private:
  int width_{0};
  int height_{0};
  LikelihoodFieldParams params_{};
  float saturated_ll_{0.0F};
  bool exact_keys_{true};
  std::vector<std::uint16_t> key_{};
  std::vector<float> distance_of_key_{};
  std::vector<float> ll_of_key_{};
};

}  // namespace agriloc::amcl
