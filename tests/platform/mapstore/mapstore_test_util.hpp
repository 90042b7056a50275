#pragma once
// Helpers for the agriloc_mapstore tests: a temporary folder and small
// hand-built plantation-like maps written as map_server files.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/io/map_loader.hpp"
#include "temp_dir.hpp"

namespace agriloc::mapstore::test {

/// A fresh folder under the system temp dir, removed at destruction.
class TempDir : public agriloc::test::TempDir {
 public:
  TempDir() : agriloc::test::TempDir("agriloc_mapstore_") {}
};

/// A width x height map: free, an unknown band on the left, trunks (3x3
/// occupied) on a jittered 9 m grid, an empty (all free) corner far from
/// trunks; fixed seed.
inline OccupancyGrid plantation(int width, int height, double res = 0.05, unsigned seed = 7) {
  OccupancyGrid g(width, height, res, Pose2{-3.0, 2.0, 0.0});
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> jitter(-10, 10);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) g.set(c, r, c < 20 ? OccupancyGrid::kUnknown : OccupancyGrid::kFree);
  }
  const int pitch = static_cast<int>(9.0 / res);
  for (int r = pitch / 2; r < height * 2 / 3; r += pitch) {
    for (int c = 40; c < width; c += pitch) {
      const int cc = c + jitter(rng);
      const int rr = r + jitter(rng);
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          if (g.in_bounds(cc + dc, rr + dr)) g.set(cc + dc, rr + dr, OccupancyGrid::kOccupied);
        }
      }
    }
  }
  return g;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
inline void write_bytes(const std::string& path, const std::string& b) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
}

}  // namespace agriloc::mapstore::test
