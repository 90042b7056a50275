#pragma once
// Time-ordered merger of scans and wheel odometry (the role cartographer's
// OrderedMultiQueue plays): the estimator thread feeds it whatever its input
// queues hold, in whatever order the threads happened to deliver it, and
// takes out scans strictly in stamp order, each paired with the odometry
// interpolated at the scan's stamp. Because the decision when a scan is ready
// depends only on stamps, never on a clock or on arrival order, a live run and
// a replay of the same data execute the same estimator calls in the same
// order.
//
// Rules:
//   * odometry must arrive in stamp order per source; a sample not newer than
//     the previous one is dropped and counted (odom_out_of_order);
//   * a scan not newer than the last scan released is dropped and counted
//     (scans_late); scans waiting are kept sorted (out-of-order arrivals are
//     inserted in place and counted as scans_reordered);
//   * the oldest waiting scan is released when odometry covers its stamp
//     (interpolated between the bracketing samples: linear in x, y and
//     covariance, shortest-arc in yaw), or, when odometry lags, once a newer
//     scan is `max_scan_wait_ns` younger (odometry late or lost: the pose is
//     extrapolated with the last twist for at most `max_extrapolation_ns`,
//     else held and flagged stale), or at flush() (end of a replay);
//   * bracketing samples farther apart than `max_odom_gap_ns` are flagged
//     stale (a CAN dropout), counted in odom_stale.
//   * more waiting scans than `scan_capacity`: the oldest is dropped, counted.
//
// Memory: both rings are allocated in the constructor; add_*() and next() are
// noexcept and never allocate. Thread contract: one thread (the estimator)
// owns a Merger; it is not thread-safe.

#include <cstddef>
#include <cstdint>
#include <memory>

#include "agriloc/core/types.hpp"

namespace agriloc::runtime {

struct MergerConfig {
  std::size_t odom_capacity{512};                  ///< odometry samples kept (10 s at 50 Hz)
  std::size_t scan_capacity{8};                    ///< scans waiting for odometry
  StampNs max_odom_gap_ns{200'000'000};            ///< wider brackets are a dropout
  StampNs max_extrapolation_ns{100'000'000};       ///< longest twist extrapolation
  StampNs max_scan_wait_ns{100'000'000};           ///< newest - oldest waiting scan
};

/// How the odometry of a merged input was obtained.
enum class OdomQuality : std::uint8_t {
  kInterpolated = 0,  ///< bracketed by samples at most max_odom_gap_ns apart
  kExtrapolated = 1,  ///< from the nearest sample and its twist, within max_extrapolation_ns
  kStale = 2,         ///< no usable odometry: last pose held (or identity if none yet)
};

struct MergedInput {
  const LaserScan* scan{nullptr};  ///< valid until the next call on the merger
  OdometrySample odom{};           ///< odom_T_base at scan->stamp_ns
  OdomQuality quality{OdomQuality::kStale};
};

struct MergerCounters {
  std::uint64_t odom_accepted{0};
  std::uint64_t odom_out_of_order{0};
  std::uint64_t scans_accepted{0};
  std::uint64_t scans_late{0};       ///< older than the last released scan: dropped
  std::uint64_t scans_reordered{0};  ///< arrived out of order, sorted in
  std::uint64_t scans_overflow{0};   ///< dropped because too many waited
  std::uint64_t scans_released{0};
  std::uint64_t odom_extrapolated{0};
  std::uint64_t odom_stale{0};
};

class Merger {
 public:
  explicit Merger(const MergerConfig& cfg);

  void add_odometry(const OdometrySample& s) noexcept;
  /// Copies the scan into the merger's own storage.
  void add_scan(const LaserScan& scan) noexcept;
  /// Release the next ready scan; false if none is ready.
  bool next(MergedInput& out) noexcept;
  /// From now on release waiting scans without waiting for odometry (end of
  /// input). Cleared by the next add_scan().
  void flush() noexcept { flushing_ = true; }

  [[nodiscard]] const MergerCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::size_t waiting_scans() const noexcept { return n_scans_; }
  [[nodiscard]] StampNs latest_odom_stamp() const noexcept;

  /// Odometry at time t from samples a (a.stamp <= t) and b (t <= b.stamp).
  [[nodiscard]] static OdometrySample interpolate(const OdometrySample& a, const OdometrySample& b,
                                                  StampNs t) noexcept;
  /// Odometry at time t from s and its twist (constant velocity arc).
  [[nodiscard]] static OdometrySample extrapolate(const OdometrySample& s, StampNs t) noexcept;

 private:
  const OdometrySample& odom_at(std::size_t i) const noexcept {  // 0 = oldest
    return odom_[(odom_head_ + i) % cfg_.odom_capacity];
  }
  OdomQuality odometry_for(StampNs t, OdometrySample& out) const noexcept;
  void prune_odometry(StampNs before) noexcept;

  MergerConfig cfg_;
  std::unique_ptr<OdometrySample[]> odom_;
  std::size_t odom_head_{0};
  std::size_t n_odom_{0};
  std::unique_ptr<LaserScan[]> scans_;   ///< storage
  std::unique_ptr<std::size_t[]> order_; ///< waiting scan storage indices, sorted by stamp
  std::size_t n_scans_{0};
  std::size_t released_slot_{0};         ///< storage slot of the last released scan
  bool has_released_{false};
  StampNs last_released_stamp_{0};
  bool flushing_{false};
  MergerCounters counters_{};
};

}  // namespace agriloc::runtime
