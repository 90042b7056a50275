#pragma once
// In-process replay of a simulated (or recorded) run through the real daemon:
// the SCIP fake serves DIR/run.clf over loopback TCP (or a pty), the candump
// replay paces DIR/can.log by its recorded stamps, and agrilocd's threads,
// driver, queues, merger and estimator run exactly as on the robot. The
// trajectory goes to a TUM file; run_replay() returns when the log has ended
// and every scan has been processed. Used by `agriloc replay-daemon` and the
// end-to-end tests.
//
// Directory layout (as `agriloc sim --out DIR` writes it): map.yaml (+ its
// image), run.clf (laser), can.log (candump -l of the Lynx feedback),
// optionally gt.tum (ground truth; its first pose is the default initial pose).

#include <array>
#include <optional>
#include <string>

#include "agriloc/config/config.hpp"
#include "agriloc/daemon/daemon.hpp"
#include "agriloc/scip/fake.hpp"

namespace agriloc::daemon {

struct ReplayOptions {
  std::string dir;                                   ///< simulation directory
  std::string out_tum;                               ///< estimated trajectory ("" = none)
  std::optional<std::array<double, 3>> initial_pose; ///< default: first pose of gt.tum, else config
  double speed{1.0};                                 ///< replay speed (fake and candump)
  std::optional<config::Config> config;              ///< base configuration (default: compiled defaults)
  bool use_pty{false};                               ///< serve the fake over a pty instead of TCP
  bool dds{false};                                   ///< publish over DDS (loopback profile)
  /// The daemon reads run.clf itself (scan_source log) instead of the SCIP
  /// fake serving it; with `fast` both logs are unpaced (as fast as the
  /// estimator takes them, nothing dropped; `speed` is then unused).
  bool scan_from_log{false};
  bool fast{false};                                  ///< implies scan_from_log
  /// Persist the pose here (save_pose_rate_hz from the base config, 2 Hz if
  /// that is 0) and resume from it when valid (initialize_at_saved_pose);
  /// "" = no state file (the default: a replay starts at its initial pose).
  std::string state_file;
  scip::FakeFaults faults{};                         ///< faults injected by the fake (tests)
  DaemonHooks hooks{};
};

/// Start-up errors (missing files, bad map) throw std::runtime_error.
DaemonReport run_replay(const ReplayOptions& options);

/// The configuration run_replay() hands to the daemon (for inspection / agrilocd files).
config::Config replay_config(const ReplayOptions& options, const std::string& scip_host, int scip_port,
                             const std::string& tty_device);

}  // namespace agriloc::daemon
