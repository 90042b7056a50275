#include "agriloc/amcl/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace agriloc::amcl {
namespace {

TEST(AmclRng, SameSeedSameSequenceDifferentSeedDifferent) {
  Rng a(7);
  Rng b(7);
  Rng c(8);
  int equal_c = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    equal_c += x == c.next_u64() ? 1 : 0;
  }
  EXPECT_EQ(equal_c, 0);
  a.reseed(7);
  Rng d(7);
  EXPECT_EQ(a.next_u64(), d.next_u64());
}

TEST(AmclRng, UniformMomentsAndRange) {
  Rng r(1);
  constexpr int kN = 200000;
  double sum = 0.0;
  double sum2 = 0.0;
  for (int i = 0; i < kN; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / kN;
  EXPECT_NEAR(mean, 0.5, 0.005);
  EXPECT_NEAR(sum2 / kN - mean * mean, 1.0 / 12.0, 0.002);
  for (int i = 0; i < 1000; ++i) EXPECT_LT(r.below(3), 3U);
}

TEST(AmclRng, ZigguratNormalMomentsAndTails) {
  Rng r(3);
  constexpr int kN = 1000000;
  double s1 = 0.0;
  double s2 = 0.0;
  double s3 = 0.0;
  double s4 = 0.0;
  int beyond2 = 0;
  int beyond37 = 0;
  for (int i = 0; i < kN; ++i) {
    const double z = r.normal();
    s1 += z;
    s2 += z * z;
    s3 += z * z * z;
    s4 += z * z * z * z;
    beyond2 += std::abs(z) > 2.0 ? 1 : 0;
    beyond37 += std::abs(z) > 3.7 ? 1 : 0;  // beyond the ziggurat base: exercises the tail
  }
  const double n = kN;
  EXPECT_NEAR(s1 / n, 0.0, 0.005);      // se 0.001
  EXPECT_NEAR(s2 / n, 1.0, 0.006);      // se 0.0014
  EXPECT_NEAR(s3 / n, 0.0, 0.015);      // se 0.0039
  EXPECT_NEAR(s4 / n, 3.0, 0.05);       // se 0.01
  EXPECT_NEAR(beyond2 / n, 0.0455, 0.001);   // 2 * (1 - Phi(2))
  EXPECT_NEAR(beyond37 / n, 2.156e-4, 0.6e-4);  // 2 * (1 - Phi(3.7)); se 1.5e-5
}

}  // namespace
}  // namespace agriloc::amcl
