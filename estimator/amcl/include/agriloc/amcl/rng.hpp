#pragma once
// Small, fast, seeded random numbers for the particle filter.
//
// - Rng: xoshiro256** (Blackman & Vigna), state seeded by splitmix64 from one
//   64-bit seed. Period 2^256 - 1; never reads std::random_device.
// - Uniform doubles in [0, 1) from the top 53 bits.
// - Standard normals by the ziggurat method (Marsaglia & Tsang, 256 layers)
//   with an exact tail, ~3 ns each; tables are built once in the constructor.
//
// Everything is noexcept and allocation-free; an Rng is owned by one thread.

#include <array>
#include <cstdint>

namespace agriloc::amcl {

/// splitmix64 step: returns the next output and advances `state`.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  state += 0x9E3779B97F4A7C15ULL;
  std::uint64_t z = state;
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

class Rng {
 public:
  static constexpr int kLayers = 256;

  explicit Rng(std::uint64_t seed = 0) noexcept;
  /// Restart the sequence from `seed` (same sequence as a fresh Rng(seed)).
  void reseed(std::uint64_t seed) noexcept;

  /// Next raw 64-bit output.
  [[nodiscard]] std::uint64_t next_u64() noexcept {
    const std::uint64_t result = rotl(s_[1] * 5U, 7) * 9U;
    const std::uint64_t t = s_[1] << 17U;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  [[nodiscard]] double uniform() noexcept {
    return static_cast<double>(next_u64() >> 11U) * 0x1.0p-53;
  }
  /// Uniform in [a, b).
  [[nodiscard]] double uniform(double a, double b) noexcept { return a + (b - a) * uniform(); }
  /// Uniform integer in [0, n) for 1 <= n < 2^53 (bias < n / 2^53).
  [[nodiscard]] std::uint64_t below(std::uint64_t n) noexcept {
    const auto k = static_cast<std::uint64_t>(uniform() * static_cast<double>(n));
    return k < n ? k : n - 1;
  }
  /// Standard normal N(0, 1).
  [[nodiscard]] double normal() noexcept;
  /// N(0, sigma^2).
  [[nodiscard]] double normal(double sigma) noexcept { return sigma * normal(); }

 private:
  [[nodiscard]] static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << static_cast<unsigned>(k)) | (x >> static_cast<unsigned>(64 - k));
  }
  double normal_slow(int layer, double x) noexcept;

  std::array<std::uint64_t, 4> s_{};
  // Ziggurat: x_[i] layer right edges (x_[0] the virtual base width), f_[i] = exp(-x_[i]^2 / 2).
  std::array<double, kLayers + 1> x_{};
  std::array<double, kLayers + 1> f_{};
};

}  // namespace agriloc::amcl
