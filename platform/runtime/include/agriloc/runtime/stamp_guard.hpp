#pragma once
// StampGuard: one sensor's stamps checked against the monotonic clock.
//
// Every sample carries its acquisition stamp (CLOCK_REALTIME based: kernel
// CAN stamps, the SCIP clock filter) and the monotonic time it reached the
// host. Their difference, the offset, is constant up to jitter and slow
// drift. A sample whose offset moved by more than `tolerance_ns` is either
//   * an outlier (one bad stamp: a sensor glitch, a +10 s or +10^6 s field):
//     it is dropped and counted; the next good sample goes through as usual,
//     so one bad stamp costs exactly one sample, never seconds of data; or
//   * a clock jump (NTP step, a sensor clock reset): the next sample agrees
//     with the new offset, so the jump is confirmed on it (after one sample,
//     within one scan period) and the guard resynchronises.
// Stamps are rebased onto one continuous timeline: out = stamp - correction,
// where correction is the sum of confirmed jumps. Both sensors see a host
// clock step as the same jump and are rebased by the same amount, so the
// merger keeps pairing scans with odometry and drops nothing; a jump on one
// sensor only is corrected for that sensor (compared against the other
// sensor through the common monotonic clock).
//
// Pure, noexcept, no allocation; the caller passes both times, so tests drive
// time directly. One guard per sensor, owned by the thread that feeds it.

#include <cstdint>

#include "agriloc/core/types.hpp"

namespace agriloc::runtime {

enum class StampVerdict : std::uint8_t {
  kOk,       ///< offset within tolerance: `out` is the rebased stamp
  kOutlier,  ///< dropped (a jump candidate until the next sample says otherwise)
  kJump,     ///< a jump confirmed on this sample; resynchronised, `out` rebased
};
[[nodiscard]] const char* to_string(StampVerdict v) noexcept;

struct StampGuardCounters {
  std::uint64_t samples{0};
  std::uint64_t outliers{0};        ///< samples dropped
  std::uint64_t forward_jumps{0};
  std::uint64_t backward_jumps{0};
  StampNs last_jump_ns{0};          ///< signed size of the last confirmed jump
  StampNs largest_outlier_ns{0};    ///< signed offset error of the worst dropped sample
};

class StampGuard {
 public:
  /// Offsets moving by more than this are a jump or an outlier. 0.25 s is far
  /// above SCIP/CAN stamp jitter (ms) and below any clock step worth fixing.
  static constexpr StampNs kDefaultToleranceNs = 250'000'000;

  explicit StampGuard(StampNs tolerance_ns = kDefaultToleranceNs) noexcept
      : tolerance_ns_(tolerance_ns > 0 ? tolerance_ns : 1) {}

  /// Check one sample (stamp_ns as the sensor gave it, mono_ns when it
  /// arrived). kOk/kJump: `out` is the stamp to use; kOutlier: drop the sample.
  StampVerdict check(StampNs stamp_ns, StampNs mono_ns, StampNs& out) noexcept;

  [[nodiscard]] const StampGuardCounters& counters() const noexcept { return c_; }
  /// Total correction applied to stamps [ns] (sum of confirmed jumps).
  [[nodiscard]] StampNs correction_ns() const noexcept { return correction_ns_; }

 private:
  StampNs tolerance_ns_;
  bool started_{false};
  StampNs offset_ns_{0};     ///< current reference offset (stamp - mono)
  StampNs correction_ns_{0};
  bool candidate_{false};
  StampNs candidate_offset_ns_{0};
  StampGuardCounters c_{};
};

}  // namespace agriloc::runtime
