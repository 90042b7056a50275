#include "pose_recorder.hpp"

#include <cstring>
#include <exception>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::daemon {

using runtime::LogLevel;

PoseRecorder::PoseRecorder(const runtime::RuntimeParams& d) {
  if (!d.trajectory_tum.empty())
    tum_ = std::make_unique<io::TumWriter>(d.trajectory_tum, "agrilocd trajectory (map_T_base)");
  if (d.save_pose_rate_hz > 0.0 && !d.state_file.empty())
    state_writer_ = std::make_unique<runtime::StateFileWriter>(d.state_file);
  save_period_ns_ = d.save_pose_rate_hz > 0.0 ? seconds_to_ns(1.0 / d.save_pose_rate_hz) : 0;
}

void PoseRecorder::start(std::int64_t now_ns) noexcept {
  next_save_ns_ = save_period_ns_ > 0 ? now_ns + save_period_ns_ : INT64_MAX;
}

void PoseRecorder::take(const PoseMsg& pm) noexcept {
  if (tum_) {
    try {
      tum_->write(pm.estimate.stamp_ns, pm.estimate.map_T_base);
      ++poses_;
    } catch (const std::exception& e) {
      runtime::log(LogLevel::kErr, "trajectory: %s", e.what());
      tum_.reset();
    }
  }
  last_pose_ = pm;
  if (pm.estimate.state == LocalizationState::kTracking) {
    have_good_pose_ = true;
    last_good_pose_ = pm;
    last_good_wall_ns_ = runtime::wall_ns();
  }
}

void PoseRecorder::drain(PoseRecordQueue& q) noexcept {
  PoseMsg pm;
  while (q.try_pop(pm)) take(pm);
}

void PoseRecorder::save_if_due(std::int64_t now_ns) noexcept {
  if (!state_writer_ || !have_good_pose_ || now_ns < next_save_ns_) return;
  if (save()) ++state_writes_;
  next_save_ns_ = now_ns + save_period_ns_;
}

void PoseRecorder::finish(PoseRecordQueue& q) {
  drain(q);
  if (tum_) tum_->close();
  if (state_writer_ && have_good_pose_ && save()) ++state_writes_;
}

bool PoseRecorder::save() noexcept {
  runtime::SavedPose sp;
  sp.stamp_ns = last_good_pose_.estimate.stamp_ns;
  sp.good_wall_ns = last_good_wall_ns_;
  sp.written_wall_ns = runtime::wall_ns();
  sp.map_T_base = last_good_pose_.estimate.map_T_base;
  sp.cov = last_good_pose_.estimate.cov;
  if (const int e = state_writer_->write(sp); e != 0) {
    runtime::log(LogLevel::kWarning, "state file %s not written: %s", state_writer_->path().c_str(), std::strerror(e));
    return false;
  }
  return true;
}

void PoseRecorder::fill(DaemonReport& r) const noexcept {
  r.poses_written = poses_;
  r.state_file_writes = state_writes_;
}

}  // namespace agriloc::daemon
