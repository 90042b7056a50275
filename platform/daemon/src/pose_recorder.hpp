#pragma once
// PoseRecorder: what the daemon keeps of its poses on disk, on the main
// thread (the supervision): every pose from the PoseRecordQueue as a TUM line
// (daemon.trajectory_tum, map_T_base), and the last pose with state tracking
// in the state file (daemon.state_file at daemon.save_pose_rate_hz, with the
// wall time it was taken as good_wall_ns and map_hash 0 = unknown; once more
// on a clean stop so a restart resumes exactly where the robot stopped; a
// crash resumes from the last periodic write).
//
// Thread rules: main thread only. The constructor (start-up) opens the TUM
// file and throws std::runtime_error naming it. A TUM write error after that
// is logged and ends the trajectory; a state-file write error is logged and
// retried at the next period. Allocation: the writers' buffers at start-up
// (the TUM stream may allocate while writing: not a real-time thread).

#include <cstdint>
#include <memory>

#include "agriloc/daemon/report.hpp"
#include "agriloc/io/tum.hpp"
#include "agriloc/runtime/runtime_params.hpp"
#include "agriloc/runtime/state_file.hpp"
#include "links.hpp"

namespace agriloc::daemon {

class PoseRecorder {
 public:
  explicit PoseRecorder(const runtime::RuntimeParams& d);

  /// Supervision start (READY): the first periodic save is one period later.
  void start(std::int64_t now_ns) noexcept;
  /// Take every queued pose: TUM line, last pose, last good pose.
  void drain(PoseRecordQueue& q) noexcept;
  /// The periodic state-file write, when due and a good pose exists.
  void save_if_due(std::int64_t now_ns) noexcept;
  /// After the workers were joined: the last poses, the TUM file closed, the
  /// state file written once more.
  void finish(PoseRecordQueue& q);

  /// The newest pose taken (default-constructed before the first).
  [[nodiscard]] const PoseMsg& last_pose() const noexcept { return last_pose_; }
  /// poses_written, state_file_writes.
  void fill(DaemonReport& r) const noexcept;

 private:
  void take(const PoseMsg& pm) noexcept;
  bool save() noexcept;

  std::unique_ptr<io::TumWriter> tum_;
  std::unique_ptr<runtime::StateFileWriter> state_writer_;
  std::int64_t save_period_ns_{0};
  std::int64_t next_save_ns_{INT64_MAX};
  PoseMsg last_pose_{};
  PoseMsg last_good_pose_{};  ///< the last pose with state kTracking (what the state file keeps)
  bool have_good_pose_{false};
  StampNs last_good_wall_ns_{0};  ///< when it was taken (CLOCK_REALTIME): the file's good_wall_ns
  std::uint64_t poses_{0};
  std::uint64_t state_writes_{0};
};

}  // namespace agriloc::daemon
