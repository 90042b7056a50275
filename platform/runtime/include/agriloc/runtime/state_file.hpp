#pragma once
// Pose persistence: the last good pose and covariance, so a restarted daemon
// resumes where it was (nav2 amcl's save_pose_rate / initialize_at_saved_pose).
//
// File format (plain text, YAML-compatible, ~400 bytes):
//
//   # agriloc pose state (written atomically by agrilocd)
//   version: 1
//   stamp_ns: 1700000000123456789          # stamp of the pose (sensor time)
//   written_wall_ns: 1700000000200000000   # CLOCK_REALTIME when written (age check)
//   x: 12.5
//   y: -3.25
//   yaw: 1.5707963
//   cov: [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.002]   # row-major 3x3 over x, y, yaw
//   checksum: 1a2b3c4d                     # CRC-32 of every byte before this line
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

#include "agriloc/core/types.hpp"
#include "agriloc/runtime/runtime_params.hpp"

namespace agriloc::runtime {

struct SavedPose {
  StampNs stamp_ns{0};
  StampNs written_wall_ns{0};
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

}  // namespace agriloc::runtime
