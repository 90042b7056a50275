#pragma once
// Deterministic random numbers for the simulator.
//
// SplitMix64 with explicit streams: every subsystem (world, odometry, laser,
// scenario) draws from its own stream derived from (seed, stream id), so a
// scenario option that consumes random numbers in one subsystem does not
// change the others (same seed, same world and trajectory, whatever the
// clutter level). The generator and the transforms below are fully specified
// here, so the output does not depend on the standard library's
// distributions. Not thread-safe: one Rng per thread.

#include <cmath>
#include <cstdint>
#include <numbers>

namespace agriloc::sim {

class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t stream) noexcept
      : state_(mix(seed * 0x9E3779B97F4A7C15ULL + mix(stream + 0x632BE59BD9B4E019ULL))) {}

  /// Next 64 random bits (SplitMix64).
  std::uint64_t next_u64() noexcept {
    state_ += 0x9E3779B97F4A7C15ULL;
    return mix(state_);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n) (n > 0).
  std::uint64_t below(std::uint64_t n) noexcept {
    return static_cast<std::uint64_t>(uniform() * static_cast<double>(n)) % n;
  }
  bool bernoulli(double p) noexcept { return uniform() < p; }
  /// Standard normal (Box-Muller, one value per call for simplicity of state).
  double normal() noexcept {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  double normal(double mean, double sd) noexcept { return mean + sd * normal(); }

 private:
  static std::uint64_t mix(std::uint64_t z) noexcept {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::uint64_t state_;
};

/// Stream ids (one per subsystem).
enum class Stream : std::uint64_t {
  kWorld = 1,
  kRoute = 2,
  kOdometry = 3,
  kLaser = 1000,  // + scan index: every scan has its own stream
  kMapChange = 4,
  kDynamic = 5,
  kSlip = 6,
  kDrop = 7,
  kKidnap = 8,
  kTerrain = 9,
  kPalm = 1ULL << 32,          // + palm index
  kYoungPalm = 2ULL << 32,     // + palm index
  kSurvey = 3ULL << 32,        // + palm index
  kClutterNow = 10,
  kClutterMap = 11,
  kSlam = 12,
  kImu = 13,
  kTiming = 14,
  kMixedPixel = 4ULL << 32,    // + scan index
  kSlamLaser = 5ULL << 32,     // + mapping scan index
};

[[nodiscard]] inline Rng make_rng(std::uint64_t seed, Stream s, std::uint64_t offset = 0) noexcept {
  return Rng(seed, static_cast<std::uint64_t>(s) + offset);
}

}  // namespace agriloc::sim
