#pragma once
// CanSource: wheel odometry from the Husky's Lynx motor drivers on the "can"
// thread: can::CanOdometry over SocketCAN (can.source socket, listen only)
// or a candump -l log (can.source replay, or daemon.odom_source candump with
// daemon.candump_log), paced by its recorded stamps at replay_speed when
// can.replay_realtime. Each sample goes to the OdomOutlet; in an unpaced log
// replay it first waits in the Lockstep. A replayed log that has ended is
// ended(); a live bus never is.
//
// Thread rules and allocation: see source.hpp (the driver polls with a
// kCanPollMs timeout and allocates nothing after opening).

#include <atomic>
#include <memory>

#include "agriloc/can/can_odometry.hpp"
#include "agriloc/config/config.hpp"
#include "lockstep.hpp"
#include "source.hpp"

namespace agriloc::daemon {

class CanSource final : public Source {
 public:
  /// Start-up: opens the bus or the log (throws std::runtime_error "can: ...").
  CanSource(const config::Config& cfg, OdomOutlet& out, Lockstep* lockstep, const RunControl& run);
  ~CanSource() override;
  [[nodiscard]] runtime::ThreadId thread() const noexcept override { return runtime::ThreadId::kCan; }
  void run(runtime::Heartbeat& h) noexcept override;
  void fill(DaemonReport& r) const override;
  [[nodiscard]] bool ended(std::int64_t) const noexcept override { return finished_.load(); }

 private:
  OdomOutlet& out_;
  Lockstep* lockstep_;
  const RunControl& run_;
  std::unique_ptr<can::CanOdometry> can_;
  std::atomic<bool> finished_{false};
  bool live_{false};              ///< SocketCAN: stamps checked against the monotonic clock
  runtime::StampGuard stamps_{};
};

}  // namespace agriloc::daemon
