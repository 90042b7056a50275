#pragma once
// A fixed working set of a compiled map: a pool of tile slots allocated at
// start-up, filled around the poses the estimator cares about.
//
//   TileStore store(AgrimapFile(path), TileStore::slots_for(range + margin, 1));
//   per scan, after the estimator's update (the between-scan step):
//     store.prefetch(centres, radius_m);      // pose estimate, particle clusters
//   anywhere in the estimator:
//     store.key(col, row), store.occupancy(col, row)
//
// Memory: slots * (kTileCellCount * 3 bytes) (192 KiB per slot) plus the
// index (24 B per tile) and two int32 per tile; nothing grows after start.
// A lookup is two array reads (tile -> slot, slot cell), whatever the map's
// size. A stored tile that is not resident reads as unknown with the
// saturated distance (a beam there is "explained by nothing"), and is counted
// by prefetch as a miss when it was wanted but no slot was free.
//
// prefetch() loads the wanted tiles missing from the pool with pread (the
// between-scan step: about 0.1-0.3 ms per tile) and never allocates. A tile
// that fails its checksum or decoding is a data fault, counted once: it stays
// out of the pool for good and reads as unknown.
//
// Two ways to fill the pool, chosen at construction:
//   * LoadMode::kInline: prefetch() reads the missing tiles itself (a
//     between-scan step on the estimator thread; ~0.1-0.3 ms per tile);
//   * LoadMode::kThread: a loader thread reads them. The estimator thread
//     calls request(centres, radius) (marks the wanted tiles, no I/O) and
//     commit() between scans: commit publishes the tiles the loader has
//     finished and frees the unwanted ones, in O(slots), under a try_lock
//     (it never waits for the loader: when the loader holds the lock, the
//     work is left to the next commit). A tile appears one commit after it
//     was read, so the margin in the radius must cover the travel of a scan
//     or two.
//
// Thread rules: one thread (the estimator's) owns prefetch/request/commit and
// the lookups. The loader thread only writes slots that are not published,
// and hands them over through the lock; nothing it does is visible to a
// lookup until commit(). Lookups are const and may be shared with other
// readers only while no prefetch/commit runs.

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "agriloc/core/se2.hpp"
#include "agriloc/mapstore/agrimap_file.hpp"

namespace agriloc::mapstore {

struct PrefetchStats {
  std::uint32_t wanted{0};    ///< stored tiles within the radius of a centre
  std::uint32_t loaded{0};    ///< read into a slot this call
  std::uint32_t evicted{0};   ///< slots freed this call
  std::uint32_t overflow{0};  ///< wanted tiles left out: more than the pool holds
  std::uint32_t faults{0};    ///< tiles that failed their checksum or decoding
};

struct TileStoreTotals {
  std::uint64_t loads{0};
  std::uint64_t evictions{0};
  std::uint64_t overflow{0};
  std::uint64_t faults{0};
};

enum class LoadMode : std::uint8_t { kInline, kThread };

class TileStore {
 public:
  /// Pool of `slots` tiles (>= 1). Allocates everything (and starts the
  /// loader thread with kThread); throws on bad sizes.
  TileStore(AgrimapFile file, std::size_t slots, LoadMode mode = LoadMode::kInline);
  ~TileStore();
  TileStore(const TileStore&) = delete;
  TileStore& operator=(const TileStore&) = delete;

  /// Slots that cover `centres` discs of radius_m on any map (a disc of
  /// radius r touches at most (ceil(2 r / tile) + 1)^2 tiles).
  [[nodiscard]] static std::size_t slots_for(double radius_m, double resolution_m, std::size_t centres) noexcept;

  /// Make resident the stored tiles within radius_m of each centre (world
  /// frame), earlier centres first when the pool cannot hold them all;
  /// evict the others. Allocation-free; noexcept.
  /// kInline only (aborts otherwise).
  PrefetchStats prefetch(std::span<const Point2> centres, double radius_m) noexcept;

  /// kThread only: the wanted tiles for the loader (wanted and overflow of
  /// the result are set; loading happens on the loader thread).
  PrefetchStats request(std::span<const Point2> centres, double radius_m) noexcept;
  /// kThread only: publish finished tiles, free unwanted ones (loaded,
  /// evicted and faults of the result are set). Never blocks.
  PrefetchStats commit() noexcept;
  /// Blocks until the loader has no work left for the last request (tests,
  /// start-up: the first window before the first scan). Not for the estimator loop.
  void wait_idle();

  [[nodiscard]] const AgrimapFile& file() const noexcept { return file_; }
  [[nodiscard]] const Header& header() const noexcept { return file_.header(); }
  [[nodiscard]] int width() const noexcept { return width_; }
  [[nodiscard]] int height() const noexcept { return height_; }
  [[nodiscard]] double resolution() const noexcept { return file_.header().resolution_m; }
  [[nodiscard]] const Pose2& origin() const noexcept { return origin_; }
  [[nodiscard]] std::uint16_t saturated_key() const noexcept { return sat_; }
  [[nodiscard]] std::size_t slots() const noexcept { return slot_tile_.size(); }
  [[nodiscard]] std::size_t resident() const noexcept;
  [[nodiscard]] const TileStoreTotals& totals() const noexcept { return totals_; }
  /// Heap bytes held (pool, index, tables).
  [[nodiscard]] std::size_t memory_bytes() const noexcept;

  /// World point -> cell (floor), may be out of the map.
  void world_to_cell(Point2 p, int& col, int& row) const noexcept;

  /// Squared distance in cells to the nearest occupied cell, saturated at saturated_key().
  [[nodiscard]] std::uint16_t key(int col, int row) const noexcept {
    if (static_cast<unsigned>(col) >= static_cast<unsigned>(width_) ||
        static_cast<unsigned>(row) >= static_cast<unsigned>(height_)) {
      return sat_;
    }
    return key_tile_[tile_of(col, row)][local_of(col, row)];
  }
  /// Occupancy value (-1 unknown, 0..100); -1 outside the map or not resident.
  [[nodiscard]] std::int8_t occupancy(int col, int row) const noexcept {
    if (static_cast<unsigned>(col) >= static_cast<unsigned>(width_) ||
        static_cast<unsigned>(row) >= static_cast<unsigned>(height_)) {
      return -1;
    }
    const std::size_t t = tile_of(col, row);
    const std::int32_t s = slot_of_tile_[t];
    if (s >= 0) return occ_[cell_of(s, col, row)];
    const IndexEntry& e = file_.entry(t);
    return e.kind == TileKind::kUniform ? static_cast<std::int8_t>(e.uniform_value) : std::int8_t{-1};
  }
  /// Is the tile holding (col, row) answered exactly (resident or uniform)?
  [[nodiscard]] bool exact(int col, int row) const noexcept;

 private:
  [[nodiscard]] std::size_t tile_of(int col, int row) const noexcept {
    return static_cast<std::size_t>(row >> kTileShift) * tiles_x_ + static_cast<std::size_t>(col >> kTileShift);
  }
  [[nodiscard]] static std::size_t local_of(int col, int row) noexcept {
    return (static_cast<std::size_t>(row & (kTileCells - 1)) << kTileShift) +
           static_cast<std::size_t>(col & (kTileCells - 1));
  }
  [[nodiscard]] static std::size_t cell_of(std::int32_t slot, int col, int row) noexcept {
    return static_cast<std::size_t>(slot) * kTileCellCount +
           (static_cast<std::size_t>(row & (kTileCells - 1)) << kTileShift) +
           static_cast<std::size_t>(col & (kTileCells - 1));
  }

  /// Marks the wanted tiles of `centres` (want_[0..n)); returns n.
  std::size_t plan(std::span<const Point2> centres, double radius_m, PrefetchStats& st) noexcept;
  void loader_main() noexcept;

  AgrimapFile file_;
  LoadMode mode_{LoadMode::kInline};
  int width_{0};
  int height_{0};
  std::size_t tiles_x_{0};
  Pose2 origin_{};
  Pose2 grid_T_world_{};
  std::uint16_t sat_{0};
  std::vector<std::int8_t> occ_;         ///< slots * kTileCellCount
  std::vector<std::uint16_t> keys_;      ///< slots * kTileCellCount
  std::vector<std::int32_t> slot_of_tile_;  ///< -1: not resident
  /// Per tile, its keys: the slot's when resident, else saturated_tile_.
  std::vector<const std::uint16_t*> key_tile_;
  std::vector<std::uint16_t> saturated_tile_;
  std::vector<std::uint32_t> wanted_at_;    ///< epoch a tile was last wanted
  /// Tiles that failed their checksum or decoding: never retried (the file
  /// does not change), counted once. Written under mutex_ in kThread mode.
  std::vector<std::uint8_t> bad_;
  std::vector<std::int64_t> slot_tile_;     ///< tile held by each slot, -1 free
  std::vector<std::uint32_t> want_;         ///< this call's wanted tiles (capacity slots)
  std::vector<std::int32_t> free_;          ///< free slots (capacity slots)
  std::vector<std::uint8_t> packed_;
  TileDecoder decoder_;
  std::uint32_t epoch_{0};
  TileStoreTotals totals_{};

  // kThread: slot states and the request, guarded by mutex_.
  enum class SlotState : std::uint8_t { kFree, kLoading, kReady, kLive, kFailed };
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::vector<SlotState> state_;       ///< per slot
  std::vector<std::int32_t> held_;     ///< per tile: slot holding it in any state, -1 none
  std::vector<std::uint32_t> request_;  ///< the wanted tiles (capacity slots)
  std::size_t request_n_{0};
  std::uint64_t request_seq_{0};
  bool request_pending_{false};  ///< estimator side: a request not yet handed over
  std::size_t pending_n_{0};
  bool dirty_{false};  ///< a new request or freed slots for the loader
  bool loader_busy_{false};
  bool stop_{false};
  std::vector<std::uint32_t> loader_want_;  ///< loader's copy of the request
  std::thread loader_;
};

}  // namespace agriloc::mapstore
