#pragma once
// Pose persistence: the last good pose and covariance, so a restarted daemon
// resumes where it was (nav2 amcl's save_pose_rate / initialize_at_saved_pose).
//
// File format (plain text, YAML-compatible, ~500 bytes):
//
//   # agriloc pose state (written atomically by agrilocd)
//   version: 2
//   stamp_ns: 1700000000123456789          # stamp of the pose (sensor time)
//   good_wall_ns: 1700000000150000000      # CLOCK_REALTIME when the pose was last good (age check)
//   written_wall_ns: 1700000000200000000   # CLOCK_REALTIME when the file was written
//   map_hash: 0123456789abcdef             # map_hash() of the map the pose belongs to (0: unknown)
//   x: 12.5
//   y: -3.25
//   yaw: 1.5707963
//   cov: [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.002]   # row-major 3x3 over x, y, yaw
//   checksum: 1a2b3c4d                     # CRC-32 of every byte before this line
//
// The file only ever holds a pose that was good (the daemon writes the last
// tracked pose, with the wall time at which it was tracked, never `now` while
// lost), so its age is the age of that knowledge. Version 1 files (no
// good_wall_ns, no map_hash) are still read: good_wall_ns = written_wall_ns,
// map_hash = 0.
//
// On resume (resolve_start_pose with the map) the saved pose must belong to
// this map (same map_hash unless the file's is 0), lie inside its bounds, on a
// known cell, at least kObstacleClearanceM from any occupied cell, and be at
// most saved_pose_max_age_s old (and not from the future, beyond
// kMaxFutureAgeS of clock skew). A configured initial_pose that is
// non-finite, off the map or inside an obstacle is a start-up error (so
// `agrilocd --check` fails with one clear line).
//
// Writing is atomic and durable: write `<path>.tmp`, fsync it, rename over
// `<path>`, fsync the directory. A crash or power cut at any moment leaves
// either the previous complete file or the new complete file, never a mix.
// Loading validates everything (version, every key exactly once, finite
// numbers, covariance symmetric with a non-negative diagonal, checksum, no
// trailing data) and rejects a corrupt or partial file with a message naming
// the file, the line and the problem.
//
// Threads: StateFileWriter::write() runs on the supervisor (main) thread,
// never on a real-time thread; it is noexcept and does not allocate (paths
// are prepared in the constructor, text goes to a stack buffer).

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/runtime/runtime_params.hpp"

namespace agriloc::runtime {

struct SavedPose {
  StampNs stamp_ns{0};
  StampNs good_wall_ns{0};     ///< when the pose was last good (CLOCK_REALTIME); 0: written_wall_ns
  StampNs written_wall_ns{0};  ///< when the file was written
  std::uint64_t map_hash{0};   ///< map_hash() of its map; 0 = unknown (version 1 file)
  Pose2 map_T_base{};
  Cov3 cov{};
};

enum class StateFileErrc : std::uint8_t {
  kMissing,  ///< no file (first start): not an error worth a warning
  kIo,       ///< could not be read
  kCorrupt,  ///< parse / validation / checksum failure
  kTooOld,   ///< valid but older than saved_pose_max_age_s
};

struct StateFileError {
  StateFileErrc code{StateFileErrc::kCorrupt};
  std::string message;  ///< "<file>:<line>: <problem>"
};

/// The text written for `pose` (what StateFileWriter writes). Returns the
/// length, or 0 if `out` is too small. noexcept, no allocation.
std::size_t format_state(const SavedPose& pose, char* out, std::size_t out_size) noexcept;

/// Parse and validate state-file text; `source` names it in messages.
/// Pure function (fuzzed). Start-up only (allocates the message).
tl::expected<SavedPose, StateFileError> parse_state(std::string_view text, std::string_view source);

/// Read and parse `path`.
tl::expected<SavedPose, StateFileError> load_state_file(const std::string& path);

/// CRC-32 (IEEE 802.3, reflected, as zlib's crc32) of `data`.
[[nodiscard]] std::uint32_t crc32(std::string_view data) noexcept;

class StateFileWriter {
 public:
  /// Prepares the paths (allocates). Does not touch the file system.
  explicit StateFileWriter(std::string path);

  /// Atomically replace the file with `pose`. Returns 0 or the errno of the
  /// failing step (the previous file is then intact).
  int write(const SavedPose& pose) noexcept;
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
  std::string tmp_path_;
  std::string dir_path_;
};

/// Closest an occupied cell may be to a plausible robot pose [m] (the
/// Husky's half width is 0.34 m; 0.15 m leaves room for map noise).
inline constexpr double kObstacleClearanceM = 0.15;
/// Saved poses stamped up to this far in the future are accepted (clock skew).
inline constexpr double kMaxFutureAgeS = 60.0;

/// FNV-1a 64 over the grid's size, resolution, origin and every cell: two
/// maps with the same hash are the same map for a saved pose.
[[nodiscard]] std::uint64_t map_hash(const OccupancyGrid& map) noexcept;

enum class PoseOnMap : std::uint8_t {
  kOk,
  kNotFinite,   ///< NaN or infinity in x, y or yaw
  kOffMap,      ///< outside the grid
  kUnknown,     ///< on an unknown (-1) cell
  kInObstacle,  ///< an occupied cell within kObstacleClearanceM
};
[[nodiscard]] const char* to_string(PoseOnMap v) noexcept;

/// Where `map_T_base` lies on `map`. noexcept, no allocation.
[[nodiscard]] PoseOnMap check_pose_on_map(const OccupancyGrid& map, const Pose2& map_T_base) noexcept;

/// Where the estimator starts.
enum class StartPoseSource : std::uint8_t { kSaved, kConfigured, kGlobal };

struct StartPose {
  StartPoseSource source{StartPoseSource::kConfigured};
  Pose2 map_T_base{};
  Cov3 cov{};
  std::string reason;  ///< one line for the log
};

/// Decide the start pose: the saved pose if initialize_at_saved_pose and the
/// file is valid and at most saved_pose_max_age_s old (by written_wall_ns
/// against now_wall_ns); else global localisation if configured; else the
/// configured initial_pose with initial_pose_std. Start-up only.
StartPose resolve_start_pose(const RuntimeParams& p, std::int64_t now_wall_ns);

/// The same, checked against `map` (see the file comment): a saved pose that
/// fails is not resumed (the reason says why); a configured initial_pose
/// that fails throws std::runtime_error naming daemon.initial_pose, the
/// figures and the map bounds (unless global_localization, which ignores it).
StartPose resolve_start_pose(const RuntimeParams& p, std::int64_t now_wall_ns, const OccupancyGrid& map);

}  // namespace agriloc::runtime
