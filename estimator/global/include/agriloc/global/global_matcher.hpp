#pragma once
// Global scan-to-map search: branch-and-bound correlative scan matching
// (Olson 2009; the precomputed max-grids of Hess et al. 2016) over the whole
// map or a window, returning the best *distinct* candidate poses, not just one.
//
// Model. The map is resampled to a search grid of resolution_m; every search
// cell holds s(d) = 255 * exp(-d^2 / (2 sigma^2)) (uint8), d the distance from
// its centre to the nearest occupied cell. A pose scores the mean of s over
// the scan points (returns within max_range_m, thinned to min_point_spacing_m,
// at most max_points), in [0, 1]. Poses are discrete: the robot at a search
// cell centre, yaw on a grid whose step moves the farthest point by at most
// one cell.
//
// Search. Level h of the precomputed grids holds the maximum of s over the
// 2^h x 2^h block of cells above and to the right, so the score of a node
// (a 2^h x 2^h block of robot positions at one yaw) evaluated on level h is an
// upper bound of every pose in it. Nodes are expanded depth first, best child
// first; a node whose bound is below the acceptance threshold is pruned. The
// threshold is max(min_score, candidate_ratio * best so far, the worst
// candidate held when the list is full). Leaves whose robot cell is not free
// space are discarded. Distinct candidates (non-maximum suppression over
// separation_m / separation_rad) are kept, best first. The search is bounded
// by max_nodes evaluated nodes (SearchResult::complete says whether the tree
// was exhausted), so its worst-case time is fixed by configuration.
//
// Contract
// - The constructor builds the grids and allocates every buffer (throws
//   std::invalid_argument naming the parameter on a bad configuration);
//   set_scan(), the searches and score() are noexcept and allocation-free.
// - Deterministic (no randomness). Not thread-safe: one owner thread.
// - Memory: (levels + 1) bytes per search cell plus the top-level node list
//   (12 B per node); memory_bytes() reports it (paper-size map, defaults:
//   5.0 MiB). levels
//   is chosen so that the top level of a whole-map search has at most
//   max_top_nodes nodes.

#include <array>
#include <cstdint>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/se2.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/global/global_params.hpp"

namespace agriloc::global {

/// One candidate pose and its score (mean point score in [0, 1]).
struct Candidate {
  Pose2 map_T_base{};
  double score{0.0};
};

struct SearchResult {
  std::array<Candidate, kMaxCandidates> candidates{};  ///< best first
  int count{0};
  bool complete{true};        ///< false: max_nodes reached before the tree was exhausted
  bool saturated{false};      ///< more distinct candidates passed than the list holds
  std::int64_t nodes{0};      ///< bound evaluations below the top level (<= max_nodes)
  std::int64_t top_nodes{0};  ///< top-level bound evaluations (<= max_top_nodes for a whole-map search)
  int points{0};              ///< scan points used
  int angles{0};              ///< yaw steps searched
  double yaw_step_rad{0.0};
};

class GlobalMatcher {
 public:
  /// Builds the search grids of `map` (cells >= 65 are obstacles, 0..24 free).
  GlobalMatcher(const OccupancyGrid& map, const GlobalMatcherParams& p);
  ~GlobalMatcher();
  GlobalMatcher(const GlobalMatcher&) = delete;
  GlobalMatcher& operator=(const GlobalMatcher&) = delete;

  /// Select the scan points (base frame) for the following searches; returns
  /// their count. Invalid ranges (REP 117 inf/NaN) are skipped.
  int set_scan(const LaserScan& scan, const Pose2& base_T_laser) noexcept;

  /// Whole map, every yaw.
  const SearchResult& search_global() noexcept;
  /// Robot positions within half_xy_m (a square) of centre, yaw within
  /// half_yaw_rad of centre's (clamped to a full turn).
  const SearchResult& search_window(const Pose2& centre, double half_xy_m, double half_yaw_rad) noexcept;

  /// Incremental form of the same searches, for a caller with a time budget:
  /// begin_*() snapshots the current scan points and prepares the search;
  /// each step(node_budget) evaluates about node_budget more nodes (the
  /// top-level pass goes one yaw step at a time, the branch pass one top node
  /// at a time) and returns true once the search is finished and result() is
  /// valid. set_scan() and score() may be used in between (they work on the
  /// current scan, the search on its snapshot); starting another search
  /// abandons the running one. search_global() = begin_global() + step(all).
  void begin_global() noexcept;
  void begin_window(const Pose2& centre, double half_xy_m, double half_yaw_rad) noexcept;
  bool step(std::int64_t node_budget) noexcept;
  [[nodiscard]] bool searching() const noexcept { return running_; }

  /// Exact score of the current scan at a continuous pose (nearest cells), in [0, 1].
  [[nodiscard]] double score(const Pose2& map_T_base) const noexcept;

  [[nodiscard]] const SearchResult& result() const noexcept { return result_; }
  [[nodiscard]] int levels() const noexcept { return levels_; }
  [[nodiscard]] int grid_width() const noexcept { return w_; }
  [[nodiscard]] int grid_height() const noexcept { return h_; }
  [[nodiscard]] std::size_t memory_bytes() const noexcept;
  [[nodiscard]] const GlobalMatcherParams& params() const noexcept { return p_; }

 private:
  struct Node {  // 12 B: the top-level list is the largest search buffer
    std::uint32_t bound;
    std::int16_t x, y;
    std::uint16_t a;
  };
  enum class Phase : std::uint8_t { kTop, kBranch };
  // Construction, in order.
  /// Search grid occupancy (returned) and free_ from the map.
  [[nodiscard]] std::vector<std::uint8_t> coarsen(const OccupancyGrid& map);
  /// Tree depth, padding and which levels are stored.
  void choose_levels();
  /// Level 0 (score kernel) and the max-pooled levels above it into grids_.
  void build_levels(const std::vector<std::uint8_t>& occ);
  /// Per-search buffers at their largest size.
  void allocate_scratch();
  /// Nodes of a whole-map search at `level`.
  [[nodiscard]] std::int64_t top_count(int level) const noexcept;
  void begin_run(int x_lo, int x_hi, int y_lo, int y_hi, double yaw0, int n_angles, double step) noexcept;
  void finish() noexcept;
  void prepare_angles(double yaw0, int n_angles, double step) noexcept;
  [[nodiscard]] std::uint32_t bound(int level, int a, int x, int y) noexcept;
  void use_angle(int a) noexcept;  ///< fill dx_/dy_ for yaw step a (cached)
  void branch(int level, int a, int x, int y, std::uint32_t b) noexcept;
  void insert(int a, int x, int y, std::uint32_t s) noexcept;
  [[nodiscard]] std::uint32_t threshold() const noexcept;
  [[nodiscard]] Pose2 pose_of(int a, int x, int y) const noexcept;
  [[nodiscard]] double max_point_range() const noexcept;

  GlobalMatcherParams p_;
  double res_{0.1};
  Pose2 origin_{};
  int w_{0}, h_{0};      ///< search grid size [cells]
  int levels_{0};
  int pad_{0};           ///< low-side padding [cells] (0: blocks left of the grid clamp to column 0)
  int pw_{0}, ph_{0};    ///< padded size
  std::vector<std::uint8_t> grids_;  ///< stored levels, level-major
  std::array<int, 16> stored_level_{};  ///< level held by each stored plane
  std::array<int, 16> plane_of_{};      ///< per level: the stored plane bounding it
  std::array<int, 16> eff_level_{};     ///< per level: that plane's level
  int stored_planes_{0};
  std::vector<std::uint64_t> free_;  ///< w x h bits, 1 = free robot cell
  int max_angles_{0};

  // Per-search scratch.
  std::vector<float> px_, py_;            ///< selected points of the current scan, base frame [m]
  int n_points_{0};
  std::vector<float> qx_, qy_;            ///< the running search's snapshot of them
  int n_search_points_{0};
  bool running_{false};
  Phase phase_{Phase::kTop};
  int n_angles_{0};
  int next_angle_{0};
  std::size_t n_top_{0};
  std::size_t next_top_{0};
  std::vector<std::int32_t> dx_, dy_;     ///< point cell offsets at yaw step angle_ready_
  int angle_ready_{-1};
  std::vector<double> yaw_of_;            ///< per angle yaw in the grid frame
  std::vector<Node> top_;
  int x_lo_{0}, x_hi_{0}, y_lo_{0}, y_hi_{0};
  std::uint32_t min_sum_{0};
  SearchResult result_{};
  std::array<std::uint32_t, kMaxCandidates> cand_sum_{};
  std::array<std::int32_t, kMaxCandidates * 3> cand_cell_{};  ///< a, x, y per candidate
  int max_cand_{1};
};

}  // namespace agriloc::global
