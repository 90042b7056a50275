#include "agriloc/mapstore/tile_store.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace agriloc::mapstore {

TileStore::TileStore(AgrimapFile file, std::size_t slots) : file_(std::move(file)) {
  const Header& h = file_.header();
  if (slots == 0 || slots > (std::size_t{1} << 20)) {
    throw std::invalid_argument(file_.path() + ": tile pool of " + std::to_string(slots) + " slots (need 1..2^20)");
  }
  width_ = static_cast<int>(h.width);
  height_ = static_cast<int>(h.height);
  tiles_x_ = h.tiles_x;
  origin_ = Pose2{h.origin_x_m, h.origin_y_m, h.origin_yaw_rad};
  grid_T_world_ = origin_.inverse();
  sat_ = static_cast<std::uint16_t>(h.saturated_key);
  occ_.assign(slots * kTileCellCount, -1);
  keys_.assign(slots * kTileCellCount, sat_);
  slot_of_tile_.assign(file_.tile_count(), -1);
  saturated_tile_.assign(kTileCellCount, sat_);
  key_tile_.assign(file_.tile_count(), saturated_tile_.data());
  wanted_at_.assign(file_.tile_count(), 0);
  slot_tile_.assign(slots, -1);
  want_.resize(slots);
  free_.resize(slots);
  packed_.resize(std::max<std::size_t>(h.max_stored_bytes, 1));
}

std::size_t TileStore::slots_for(double radius_m, double resolution_m, std::size_t centres) noexcept {
  const double tile_m = kTileCells * resolution_m;
  const auto side = static_cast<std::size_t>(std::ceil(2.0 * std::max(radius_m, 0.0) / tile_m)) + 1;
  return side * side * std::max<std::size_t>(centres, 1);
}

void TileStore::world_to_cell(Point2 p, int& col, int& row) const noexcept {
  const Point2 g = grid_T_world_ * p;
  const double inv = 1.0 / resolution();
  const double gx = std::floor(g.x * inv);
  const double gy = std::floor(g.y * inv);
  constexpr double kLimit = 1e9;  // keeps NaN and huge values out of int range
  col = gx >= -kLimit && gx <= kLimit ? static_cast<int>(gx) : -1;
  row = gy >= -kLimit && gy <= kLimit ? static_cast<int>(gy) : -1;
}

std::size_t TileStore::resident() const noexcept {
  return static_cast<std::size_t>(std::count_if(slot_tile_.begin(), slot_tile_.end(), [](std::int64_t t) { return t >= 0; }));
}

bool TileStore::exact(int col, int row) const noexcept {
  if (static_cast<unsigned>(col) >= static_cast<unsigned>(width_) ||
      static_cast<unsigned>(row) >= static_cast<unsigned>(height_)) {
    return true;
  }
  const std::size_t t = tile_of(col, row);
  return slot_of_tile_[t] >= 0 || file_.entry(t).kind == TileKind::kUniform;
}

std::size_t TileStore::memory_bytes() const noexcept {
  return occ_.capacity() + keys_.capacity() * sizeof(std::uint16_t) +
         slot_of_tile_.capacity() * sizeof(std::int32_t) + key_tile_.capacity() * sizeof(void*) +
         saturated_tile_.capacity() * sizeof(std::uint16_t) + wanted_at_.capacity() * sizeof(std::uint32_t) +
         slot_tile_.capacity() * sizeof(std::int64_t) + want_.capacity() * sizeof(std::uint32_t) +
         free_.capacity() * sizeof(std::int32_t) + packed_.capacity() + file_.tile_count() * sizeof(IndexEntry) +
         kTileRawBytes;
}

PrefetchStats TileStore::prefetch(std::span<const Point2> centres, double radius_m) noexcept {
  PrefetchStats st;
  if (++epoch_ == 0) {  // wrapped: clear the marks once every 2^32 calls
    std::fill(wanted_at_.begin(), wanted_at_.end(), 0U);
    epoch_ = 1;
  }
  const double r_cells = std::max(radius_m, 0.0) / resolution();
  const int tiles_y = static_cast<int>(file_.header().tiles_y);
  const int tiles_x = static_cast<int>(tiles_x_);
  std::size_t n_want = 0;
  for (const Point2& p : centres) {
    int col = 0;
    int row = 0;
    world_to_cell(p, col, row);
    const double c0 = std::floor((col - r_cells) / kTileCells);
    const double c1 = std::floor((col + r_cells) / kTileCells);
    const double r0 = std::floor((row - r_cells) / kTileCells);
    const double r1 = std::floor((row + r_cells) / kTileCells);
    const int tx0 = static_cast<int>(std::clamp(c0, 0.0, static_cast<double>(tiles_x)));
    const int tx1 = static_cast<int>(std::clamp(c1, -1.0, static_cast<double>(tiles_x - 1)));
    const int ty0 = static_cast<int>(std::clamp(r0, 0.0, static_cast<double>(tiles_y)));
    const int ty1 = static_cast<int>(std::clamp(r1, -1.0, static_cast<double>(tiles_y - 1)));
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx) {
        const std::size_t t = static_cast<std::size_t>(ty) * tiles_x_ + static_cast<std::size_t>(tx);
        if (file_.entry(t).kind != TileKind::kZstd || wanted_at_[t] == epoch_) continue;
        ++st.wanted;
        if (n_want == want_.size()) {
          ++st.overflow;
          continue;
        }
        wanted_at_[t] = epoch_;
        want_[n_want++] = static_cast<std::uint32_t>(t);
      }
    }
  }
  // Evict what is no longer wanted.
  std::size_t n_free = 0;
  for (std::size_t s = 0; s < slot_tile_.size(); ++s) {
    const std::int64_t t = slot_tile_[s];
    if (t >= 0 && wanted_at_[static_cast<std::size_t>(t)] == epoch_) continue;
    if (t >= 0) {
      slot_of_tile_[static_cast<std::size_t>(t)] = -1;
      key_tile_[static_cast<std::size_t>(t)] = saturated_tile_.data();
      slot_tile_[s] = -1;
      ++st.evicted;
    }
    free_[n_free++] = static_cast<std::int32_t>(s);
  }
  // Load what is missing (n_want <= slots, and every unwanted slot is free).
  for (std::size_t i = 0; i < n_want; ++i) {
    const std::size_t t = want_[i];
    if (slot_of_tile_[t] >= 0) continue;
    const std::int32_t s = free_[--n_free];
    const std::size_t at = static_cast<std::size_t>(s) * kTileCellCount;
    const TileCells cells{std::span<std::int8_t>(occ_.data() + at, kTileCellCount),
                          std::span<std::uint16_t>(keys_.data() + at, kTileCellCount)};
    if (!file_.read_tile(t, packed_, decoder_, cells)) {
      ++st.faults;
      std::fill(cells.occupancy.begin(), cells.occupancy.end(), std::int8_t{-1});
      std::fill(cells.keys.begin(), cells.keys.end(), sat_);
      free_[n_free++] = s;
      continue;
    }
    slot_of_tile_[t] = s;
    key_tile_[t] = keys_.data() + at;
    slot_tile_[static_cast<std::size_t>(s)] = static_cast<std::int64_t>(t);
    ++st.loaded;
  }
  totals_.loads += st.loaded;
  totals_.evictions += st.evicted;
  totals_.overflow += st.overflow;
  totals_.faults += st.faults;
  return st;
}

}  // namespace agriloc::mapstore
