#pragma once
// An occupancy grid in the ROS nav_msgs/OccupancyGrid convention.
//
// Cell (col, row) = data[row * width + col]; row 0 is the row at the map
// origin (the *bottom* of a map_server image: the loader flips it).
// The origin pose is the world pose of the corner of cell (0, 0), so the
// centre of cell (col, row) is origin * ((col + 0.5) * res, (row + 0.5) * res).
// Values: -1 unknown, 0 free, 100 occupied (trinary maps use only those).
//
// Built once at start-up; afterwards read-only and safe to share across threads.

#include <cmath>
#include <cstdint>
#include <vector>

#include "agriloc/core/se2.hpp"

namespace agriloc {

class OccupancyGrid {
 public:
  static constexpr std::int8_t kUnknown = -1;
  static constexpr std::int8_t kFree = 0;
  static constexpr std::int8_t kOccupied = 100;

  OccupancyGrid() = default;
  OccupancyGrid(int width, int height, double resolution_m, Pose2 origin)
      : width_(width), height_(height), resolution_m_(resolution_m), origin_(origin),
        data_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), kUnknown) {}

  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  [[nodiscard]] double resolution() const noexcept { return resolution_m_; }
  [[nodiscard]] const Pose2& origin() const noexcept { return origin_; }
  [[nodiscard]] bool empty() const noexcept { return data_.empty(); }

  [[nodiscard]] bool in_bounds(int col, int row) const noexcept {
    return col >= 0 && row >= 0 && col < width_ && row < height_;
  }
  [[nodiscard]] std::int8_t at(int col, int row) const noexcept {
    return data_[index(col, row)];
  }
  void set(int col, int row, std::int8_t v) noexcept { data_[index(col, row)] = v; }
  [[nodiscard]] std::size_t index(int col, int row) const noexcept {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(width_) +
           static_cast<std::size_t>(col);
  }
  [[nodiscard]] const std::vector<std::int8_t>& data() const noexcept { return data_; }
  [[nodiscard]] std::vector<std::int8_t>& data() noexcept { return data_; }

  /// World point -> continuous grid coordinates (cell units, cell (c,r) spans [c, c+1)).
  [[nodiscard]] Point2 world_to_grid(Point2 p) const noexcept {
    const Point2 local = origin_.inverse() * p;
    return {local.x / resolution_m_, local.y / resolution_m_};
  }
  /// World point -> containing cell (floor). May be out of bounds.
  void world_to_cell(Point2 p, int& col, int& row) const noexcept {
    const Point2 g = world_to_grid(p);
    col = static_cast<int>(std::floor(g.x));
    row = static_cast<int>(std::floor(g.y));
  }
  /// Centre of cell (col, row) in the world frame (ROS convention).
  [[nodiscard]] Point2 cell_center(int col, int row) const noexcept {
    return origin_ * Point2{(col + 0.5) * resolution_m_, (row + 0.5) * resolution_m_};
  }

 private:
  int width_{0};
  int height_{0};
  double resolution_m_{0.05};
  Pose2 origin_{};
  std::vector<std::int8_t> data_{};
};

}  // namespace agriloc
