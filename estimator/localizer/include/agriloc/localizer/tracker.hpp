#pragma once
// The tracker of the AMCL+NDT loop: where the NDT guess of the next scan comes
// from, as an explicit state machine.
//
//   kSeeking  -- lock() -->   kLocked     a registration was accepted
//   kLocked   -- bridge() --> kBridging   rejected or skipped: odometry carries the pose
//   kBridging -- bridge() --> kBridging   up to max_bridged scans in a row
//   kBridging -- lock() -->   kLocked
//   any       -- drop() -->   kSeeking    tracking left AMCL's belief, or too many
//                                         rejections: the next guess is AMCL's
//   kLocked / kBridging -- coast() --> same state: no registration was due, the
//                                         tracked pose moves with odometry
//
// While not kSeeking the guess is the tracked pose moved by the odometry since
// it (at()). Trivially copyable, no allocation; not thread-safe.

#include <cstdint>

#include "agriloc/core/se2.hpp"

namespace agriloc::localizer {

enum class TrackState : std::uint8_t { kSeeking, kLocked, kBridging };

class Tracker {
 public:
  [[nodiscard]] TrackState state() const noexcept { return state_; }
  [[nodiscard]] bool tracking() const noexcept { return state_ != TrackState::kSeeking; }
  /// Consecutive bridged scans (kBridging only; 0 otherwise).
  [[nodiscard]] std::int64_t bridged() const noexcept { return bridged_; }
  /// A rejected or skipped registration may bridge: tracking, the guess was
  /// the tracked pose (not a re-seed), and fewer than `max_bridged` in a row.
  [[nodiscard]] bool can_bridge(bool reseed, std::int64_t max_bridged) const noexcept {
    return tracking() && !reseed && bridged_ < max_bridged;
  }
  /// The tracked pose moved by the odometry from its reference to `odom_T_base`.
  [[nodiscard]] Pose2 at(const Pose2& odom_T_base) const noexcept {
    return map_T_base_ * odom_T_base_.between(odom_T_base);
  }
  /// The odometry pose the tracked pose refers to.
  [[nodiscard]] const Pose2& odom_reference() const noexcept { return odom_T_base_; }

  /// Accepted registration at map_T_base, odometry odom_T_base.
  void lock(const Pose2& map_T_base, const Pose2& odom_T_base) noexcept {
    state_ = TrackState::kLocked;
    bridged_ = 0;
    set(map_T_base, odom_T_base);
  }
  /// Rejected or skipped registration (can_bridge() held): carry the guess.
  void bridge(const Pose2& guess, const Pose2& odom_T_base) noexcept {
    state_ = TrackState::kBridging;
    ++bridged_;
    set(guess, odom_T_base);
  }
  /// No registration due: carry the guess in the current state.
  void coast(const Pose2& guess, const Pose2& odom_T_base) noexcept { set(guess, odom_T_base); }
  /// Stop tracking: the next guess comes from AMCL.
  void drop() noexcept {
    state_ = TrackState::kSeeking;
    bridged_ = 0;
  }

 private:
  void set(const Pose2& map_T_base, const Pose2& odom_T_base) noexcept {
    map_T_base_ = map_T_base;
    odom_T_base_ = odom_T_base;
  }

  TrackState state_{TrackState::kSeeking};
  std::int64_t bridged_{0};
  Pose2 map_T_base_{};
  Pose2 odom_T_base_{};
};

}  // namespace agriloc::localizer
