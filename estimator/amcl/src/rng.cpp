#include "agriloc/amcl/rng.hpp"

#include <cmath>

namespace agriloc::amcl {
namespace {
// Marsaglia & Tsang's 256-layer ziggurat for f(x) = exp(-x^2 / 2):
// right edge of the base layer and the common layer area.
constexpr double kR = 3.6541528853610088;
constexpr double kV = 4.92867323399e-3;
}  // namespace

Rng::Rng(std::uint64_t seed) noexcept {
  reseed(seed);
  x_[0] = kV / std::exp(-0.5 * kR * kR);
  x_[1] = kR;
  f_[0] = 0.0;
  f_[1] = std::exp(-0.5 * kR * kR);
  for (int i = 1; i < kLayers - 1; ++i) {
    const auto k = static_cast<std::size_t>(i);
    f_[k + 1] = f_[k] + kV / x_[k];
    x_[k + 1] = std::sqrt(-2.0 * std::log(f_[k + 1]));
  }
  x_[kLayers] = 0.0;
  f_[kLayers] = 1.0;
}

void Rng::reseed(std::uint64_t seed) noexcept {
  std::uint64_t sm = seed;
  for (auto& w : s_) w = splitmix64(sm);
}

double Rng::normal() noexcept {
  for (;;) {
    const std::uint64_t bits = next_u64();
    const auto layer = static_cast<int>(bits & 0xFFU);
    // 53 bits -> u in [-1, 1).
    const double u = static_cast<double>(bits >> 11U) * 0x1.0p-52 - 1.0;
    const auto k = static_cast<std::size_t>(layer);
    const double z = u * x_[k];
    if (std::abs(z) < x_[k + 1]) return z;
    const double r = normal_slow(layer, z);
    if (!std::isnan(r)) return r;
  }
}

double Rng::normal_slow(int layer, double z) noexcept {
  if (layer == 0) {
    // Exact tail beyond kR (Marsaglia 1964).
    for (;;) {
      const double a = -std::log(1.0 - uniform()) / kR;
      const double b = -std::log(1.0 - uniform());
      if (2.0 * b > a * a) return z < 0.0 ? -(kR + a) : kR + a;
    }
  }
  const auto k = static_cast<std::size_t>(layer);
  const double y = f_[k] + uniform() * (f_[k + 1] - f_[k]);
  if (y < std::exp(-0.5 * z * z)) return z;
  return std::nan("");
}

}  // namespace agriloc::amcl
