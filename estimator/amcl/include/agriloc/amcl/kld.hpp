#pragma once
// KLD-sampling support (Fox 2003): the sample-count bound, and the fixed-size
// histogram of particle poses over (x, y, yaw) bins that both KLD-sampling and
// clustering use.
//
// Bins are kKldBinXyM x kKldBinXyM x kKldBinYawRad (0.5 m x 0.5 m x 10 deg).
// The yaw bin index is taken modulo kKldYawBins, so the bins on either side of
// +-pi are neighbours (nav2 does not wrap them).
//
// The histogram is an open-addressing hash table (linear probing, power-of-two
// capacity >= 2x the largest particle count) allocated once; clear() is O(bins
// used), insert() and find() never allocate. Single-threaded.

#include <cstdint>
#include <numbers>
#include <vector>

#include "agriloc/core/se2.hpp"

namespace agriloc::amcl {

inline constexpr double kKldBinXyM = 0.5;
inline constexpr int kKldYawBins = 36;
inline constexpr double kKldBinYawRad = 2.0 * std::numbers::pi / kKldYawBins;

/// Upper standard-normal quantile: z such that P(Z <= z) = p, for p in (0, 1).
/// (pf_z is a probability, e.g. 0.99 -> z = 2.326; nav2 plugs 0.99 in as z.)
[[nodiscard]] double normal_quantile(double p) noexcept;

/// Fox's bound: the number of samples so that, with probability P(Z <= z),
/// the KL divergence between the sample-based and the true (binned) posterior
/// is below pf_err, given k occupied bins:
///   n = (k-1)/(2 pf_err) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3, rounded up.
/// Returns 0 for k <= 1 (the caller clamps to min_particles; nav2 returns
/// max_particles there, i.e. a fully converged filter would explode to max).
[[nodiscard]] std::int64_t kld_sample_count(std::int64_t k, double pf_err, double z) noexcept;

/// Integer bin coordinates of a pose.
struct KldBin {
  std::int32_t ix{0};
  std::int32_t iy{0};
  std::int32_t iyaw{0};  ///< in [0, kKldYawBins)
};
[[nodiscard]] KldBin kld_bin(const Pose2& p) noexcept;
/// Packed 64-bit key of a bin (injective for |ix|, |iy| < 2^26).
[[nodiscard]] std::uint64_t kld_key(const KldBin& b) noexcept;

class KldHistogram {
 public:
  static constexpr std::int32_t kNone = -1;

  KldHistogram() = default;
  /// Capacity for at least `max_entries` distinct bins (allocates).
  explicit KldHistogram(std::size_t max_entries);

  void clear() noexcept;
  /// Slot of `key`, inserting it if new. Returns kNone only if the table is full.
  std::int32_t insert(std::uint64_t key) noexcept;
  /// Slot of `key` or kNone.
  [[nodiscard]] std::int32_t find(std::uint64_t key) const noexcept;
  /// Number of distinct bins inserted since clear().
  [[nodiscard]] std::size_t size() const noexcept { return used_.size(); }
  /// Slots in insertion order (valid until clear()).
  [[nodiscard]] const std::vector<std::int32_t>& used_slots() const noexcept { return used_; }
  [[nodiscard]] std::uint64_t key_at(std::int32_t slot) const noexcept {
    return keys_[static_cast<std::size_t>(slot)];
  }
  [[nodiscard]] std::size_t capacity() const noexcept { return keys_.size(); }

 private:
  std::vector<std::uint64_t> keys_{};
  std::vector<std::uint32_t> generation_{};  ///< slot valid iff == gen_
  std::vector<std::int32_t> used_{};         ///< reserved to capacity: push_back never reallocates
  std::uint32_t gen_{1};
  std::size_t mask_{0};
  std::size_t max_entries_{0};
};

}  // namespace agriloc::amcl
