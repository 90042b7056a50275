#include "agriloc/mapstore/tile_store.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <stdexcept>

namespace agriloc::mapstore {

TileStore::TileStore(AgrimapFile file, std::size_t slots, LoadMode mode) : file_(std::move(file)), mode_(mode) {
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
  bad_.assign(file_.tile_count(), 0);
  slot_tile_.assign(slots, -1);
  want_.resize(slots);
  free_.resize(slots);
  packed_.resize(std::max<std::size_t>(h.max_stored_bytes, 1));
  if (mode_ == LoadMode::kThread) {
    state_.assign(slots, SlotState::kFree);
    held_.assign(file_.tile_count(), -1);
    request_.resize(slots);
    loader_want_.resize(slots);
    loader_ = std::thread([this] { loader_main(); });
  }
}

TileStore::~TileStore() {
  if (loader_.joinable()) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    loader_.join();
  }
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
  // Published tiles (owned by the estimator thread in both modes).
  return static_cast<std::size_t>(
      std::count_if(slot_of_tile_.begin(), slot_of_tile_.end(), [](std::int32_t s) { return s >= 0; }));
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
         free_.capacity() * sizeof(std::int32_t) + bad_.capacity() + held_.capacity() * sizeof(std::int32_t) +
         state_.capacity() + (request_.capacity() + loader_want_.capacity()) * sizeof(std::uint32_t) + packed_.capacity() + file_.tile_count() * sizeof(IndexEntry) +
         kTileRawBytes;
}

std::size_t TileStore::plan(std::span<const Point2> centres, double radius_m, PrefetchStats& st) noexcept {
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
        if (mode_ == LoadMode::kInline && bad_[t] != 0) continue;  // the loader checks its own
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
  return n_want;
}

PrefetchStats TileStore::prefetch(std::span<const Point2> centres, double radius_m) noexcept {
  if (mode_ != LoadMode::kInline) std::abort();  // broken invariant: the loader thread owns the slots
  PrefetchStats st;
  const std::size_t n_want = plan(centres, radius_m, st);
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
      bad_[t] = 1;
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

namespace agriloc::mapstore {

PrefetchStats TileStore::request(std::span<const Point2> centres, double radius_m) noexcept {
  if (mode_ != LoadMode::kThread) std::abort();  // broken invariant: no loader thread
  PrefetchStats st;
  pending_n_ = plan(centres, radius_m, st);
  request_pending_ = true;
  totals_.overflow += st.overflow;
  return st;
}

PrefetchStats TileStore::commit() noexcept {
  if (mode_ != LoadMode::kThread) std::abort();
  PrefetchStats st;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return st;  // the loader is changing states: next scan
  bool freed = false;
  for (std::size_t s = 0; s < slot_tile_.size(); ++s) {
    const std::int64_t t64 = slot_tile_[s];
    if (t64 < 0) continue;
    const auto t = static_cast<std::size_t>(t64);
    const bool wanted = wanted_at_[t] == epoch_;
    switch (state_[s]) {
      case SlotState::kReady:
        if (wanted) {
          state_[s] = SlotState::kLive;
          slot_of_tile_[t] = static_cast<std::int32_t>(s);
          key_tile_[t] = keys_.data() + s * kTileCellCount;
          ++st.loaded;
          break;
        }
        [[fallthrough]];
      case SlotState::kFailed:
        st.faults += state_[s] == SlotState::kFailed ? 1U : 0U;
        state_[s] = SlotState::kFree;
        slot_tile_[s] = -1;
        held_[t] = -1;
        freed = true;
        break;
      case SlotState::kLive:
        if (!wanted) {
          slot_of_tile_[t] = -1;
          key_tile_[t] = saturated_tile_.data();
          state_[s] = SlotState::kFree;
          slot_tile_[s] = -1;
          held_[t] = -1;
          ++st.evicted;
          freed = true;
        }
        break;
      case SlotState::kFree:
      case SlotState::kLoading:
        break;
    }
  }
  if (request_pending_) {
    std::copy_n(want_.begin(), pending_n_, request_.begin());
    request_n_ = pending_n_;
    ++request_seq_;
    request_pending_ = false;
    freed = true;
  }
  dirty_ = dirty_ || freed;
  lock.unlock();
  if (freed) wake_.notify_one();
  totals_.loads += st.loaded;
  totals_.evictions += st.evicted;
  totals_.faults += st.faults;
  return st;
}

void TileStore::wait_idle() {
  for (;;) {
    (void)commit();
    std::unique_lock<std::mutex> lock(mutex_);
    const bool has_free = std::find(state_.begin(), state_.end(), SlotState::kFree) != state_.end();
    bool work = request_pending_ || dirty_ || loader_busy_;
    for (std::size_t i = 0; i < request_n_ && !work; ++i) {
      const std::uint32_t t = request_[i];
      const std::int32_t s = held_[t];
      work = s < 0 ? (has_free && bad_[t] == 0) : state_[static_cast<std::size_t>(s)] != SlotState::kLive;
    }
    if (!work) return;
    idle_.wait_for(lock, std::chrono::milliseconds(1));
  }
}

void TileStore::loader_main() noexcept {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || dirty_; });
    if (stop_) return;
    dirty_ = false;
    const std::size_t n = request_n_;
    std::copy_n(request_.begin(), n, loader_want_.begin());
    loader_busy_ = true;
    for (std::size_t i = 0; i < n && !stop_ && !dirty_; ++i) {
      const std::uint32_t t = loader_want_[i];
      if (held_[t] >= 0 || bad_[t] != 0) continue;
      const auto it = std::find(state_.begin(), state_.end(), SlotState::kFree);
      if (it == state_.end()) break;  // commit() frees slots and sets dirty_
      const auto s = static_cast<std::size_t>(it - state_.begin());
      *it = SlotState::kLoading;
      held_[t] = static_cast<std::int32_t>(s);
      slot_tile_[s] = t;
      lock.unlock();
      const std::size_t at = s * kTileCellCount;
      const TileCells cells{std::span<std::int8_t>(occ_.data() + at, kTileCellCount),
                            std::span<std::uint16_t>(keys_.data() + at, kTileCellCount)};
      const bool ok = file_.read_tile(t, packed_, decoder_, cells).has_value();
      lock.lock();
      state_[s] = ok ? SlotState::kReady : SlotState::kFailed;
      if (!ok) bad_[t] = 1;
    }
    loader_busy_ = false;
    idle_.notify_all();
  }
}

}  // namespace agriloc::mapstore
