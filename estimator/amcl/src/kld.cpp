#include "agriloc/amcl/kld.hpp"

#include "agriloc/amcl/fast_math.hpp"

#include <cmath>
#include <limits>

namespace agriloc::amcl {

double normal_quantile(double p) noexcept {
  if (!(p > 0.0) || !(p < 1.0)) return std::numeric_limits<double>::quiet_NaN();
  // Bisection on the CDF 0.5 * erfc(-z / sqrt 2): 200 halvings of [-40, 40] is exact to double.
  double lo = -40.0;
  double hi = 40.0;
  for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(-mid / std::numbers::sqrt2) < p) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

std::int64_t kld_sample_count(std::int64_t k, double pf_err, double z) noexcept {
  if (k <= 1) return 0;
  const auto km1 = static_cast<double>(k - 1);
  const double b = 2.0 / (9.0 * km1);
  const double x = 1.0 - b + std::sqrt(b) * z;
  return static_cast<std::int64_t>(std::ceil(km1 / (2.0 * pf_err) * x * x * x));
}

KldBin kld_bin(const Pose2& p) noexcept {
  KldBin b;
  b.ix = fast_floor(p.x * (1.0 / kKldBinXyM));
  b.iy = fast_floor(p.y * (1.0 / kKldBinXyM));
  std::int32_t iyaw = fast_floor((p.yaw + std::numbers::pi) * (1.0 / kKldBinYawRad));
  iyaw %= kKldYawBins;
  if (iyaw < 0) iyaw += kKldYawBins;
  b.iyaw = iyaw;
  return b;
}

std::uint64_t kld_key(const KldBin& b) noexcept {
  constexpr std::int64_t kOffset = std::int64_t{1} << 26;
  const auto ux = static_cast<std::uint64_t>(b.ix + kOffset) & 0x7FFFFFFULL;  // 27 bits
  const auto uy = static_cast<std::uint64_t>(b.iy + kOffset) & 0x7FFFFFFULL;
  const auto uyaw = static_cast<std::uint64_t>(b.iyaw) & 0x3FULL;  // 6 bits
  return (ux << 33U) | (uy << 6U) | uyaw;
}

namespace {
std::size_t hash_key(std::uint64_t k) noexcept {
  k ^= k >> 33U;
  k *= 0xFF51AFD7ED558CCDULL;
  k ^= k >> 33U;
  return static_cast<std::size_t>(k);
}
}  // namespace

KldHistogram::KldHistogram(std::size_t max_entries) : max_entries_(max_entries) {
  std::size_t cap = 64;
  while (cap < 2 * max_entries) cap *= 2;
  keys_.assign(cap, 0);
  generation_.assign(cap, 0);
  used_.reserve(max_entries);
  mask_ = cap - 1;
}

void KldHistogram::clear() noexcept {
  used_.clear();
  ++gen_;
  if (gen_ == 0) {  // wrapped: invalidate everything once every 2^32 clears
    for (auto& g : generation_) g = 0;
    gen_ = 1;
  }
}

std::int32_t KldHistogram::insert(std::uint64_t key) noexcept {
  if (keys_.empty()) return kNone;
  std::size_t i = hash_key(key) & mask_;
  for (;;) {
    if (generation_[i] != gen_) {
      if (used_.size() >= max_entries_) return kNone;
      generation_[i] = gen_;
      keys_[i] = key;
      used_.push_back(static_cast<std::int32_t>(i));
      return static_cast<std::int32_t>(i);
    }
    if (keys_[i] == key) return static_cast<std::int32_t>(i);
    i = (i + 1) & mask_;
  }
}

std::int32_t KldHistogram::find(std::uint64_t key) const noexcept {
  if (keys_.empty()) return kNone;
  std::size_t i = hash_key(key) & mask_;
  for (;;) {
    if (generation_[i] != gen_) return kNone;
    if (keys_[i] == key) return static_cast<std::int32_t>(i);
    i = (i + 1) & mask_;
  }
}

}  // namespace agriloc::amcl
