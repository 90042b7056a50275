#include "agriloc/amcl/kld.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

namespace agriloc::amcl {
namespace {

TEST(AmclKld, NormalQuantileKnownValues) {
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-12);
  EXPECT_NEAR(normal_quantile(0.99), 2.3263478740408408, 1e-9);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-9);
  EXPECT_NEAR(normal_quantile(0.01), -2.3263478740408408, 1e-9);
  EXPECT_TRUE(std::isnan(normal_quantile(1.0)));
}

TEST(AmclKld, BoundMatchesHandComputedValues) {
  // k = 2: (1/(2*0.05)) * (1 - 2/9 + sqrt(2/9) * 2.3263)^3 = 10 * 1.8744^3... computed by hand:
  //   b = 0.2222, sqrt(b) = 0.4714, x = 1 - 0.2222 + 0.4714 * 2.32635 = 1.87441, x^3 = 6.58556 -> 65.86 -> 66
  EXPECT_EQ(kld_sample_count(2, 0.05, 2.3263478740408408), 66);
  // k = 10: b = 2/81 = 0.024691, x = 1 - 0.024691 + 0.157135 * 2.32635 = 1.340853,
  //   x^3 = 2.410689, n = 9/0.1 * 2.410689 = 216.96 -> 217
  EXPECT_EQ(kld_sample_count(10, 0.05, 2.3263478740408408), 217);
  // k = 100, pf_err 0.01: b = 2/891, x = 1 - 0.0022447 + 0.0473779 * 2.32635 = 1.1079738,
  //   x^3 = 1.3601525, n = 99/0.02 * 1.3601525 = 6732.75 -> 6733
  EXPECT_EQ(kld_sample_count(100, 0.01, 2.3263478740408408), 6733);
  EXPECT_EQ(kld_sample_count(1, 0.05, 2.33), 0);
  EXPECT_EQ(kld_sample_count(0, 0.05, 2.33), 0);
  // Monotone in k.
  std::int64_t prev = 0;
  for (int k = 2; k < 2000; k += 7) {
    const std::int64_t n = kld_sample_count(k, 0.05, 2.33);
    EXPECT_GT(n, prev);
    prev = n;
  }
}

TEST(AmclKld, BinsAreHalfMetreAndTenDegreesWithYawWrapped) {
  const KldBin a = kld_bin({0.49, -0.01, 0.0});
  EXPECT_EQ(a.ix, 0);
  EXPECT_EQ(a.iy, -1);
  EXPECT_EQ(a.iyaw, 18);  // (0 + pi) / 10 deg = 18
  const KldBin b = kld_bin({0.51, 0.0, std::numbers::pi});
  EXPECT_EQ(b.ix, 1);
  EXPECT_EQ(b.iyaw, 0);  // +pi wraps onto the -pi bin
  EXPECT_EQ(kld_bin({0.0, 0.0, -std::numbers::pi + 1e-9}).iyaw, 0);
  EXPECT_EQ(kld_bin({0.0, 0.0, std::numbers::pi - 1e-9}).iyaw, kKldYawBins - 1);
  EXPECT_NE(kld_key(a), kld_key(b));
  EXPECT_EQ(kld_key(kld_bin({0.1, 0.2, 0.01})), kld_key(kld_bin({0.2, 0.1, 0.02})));
}

TEST(AmclKld, HistogramCountsDistinctBinsWithoutGrowing) {
  KldHistogram h(128);
  const std::size_t cap = h.capacity();
  std::set<std::uint64_t> ref;
  for (int i = 0; i < 300; ++i) {
    const KldBin b{i % 7 - 3, (i * 13) % 5 - 2, i % 3};
    ref.insert(kld_key(b));
    const std::int32_t s = h.insert(kld_key(b));
    ASSERT_NE(s, KldHistogram::kNone);
    EXPECT_EQ(h.find(kld_key(b)), s);
  }
  EXPECT_EQ(h.size(), ref.size());
  EXPECT_EQ(h.find(kld_key({100, 100, 0})), KldHistogram::kNone);
  h.clear();
  EXPECT_EQ(h.size(), 0U);
  EXPECT_EQ(h.find(*ref.begin()), KldHistogram::kNone);
  EXPECT_EQ(h.capacity(), cap);
  // Full: refuses instead of growing.
  for (int i = 0; i < 128; ++i) ASSERT_NE(h.insert(static_cast<std::uint64_t>(i)), KldHistogram::kNone);
  EXPECT_EQ(h.insert(12345U), KldHistogram::kNone);
  EXPECT_NE(h.insert(5U), KldHistogram::kNone);  // existing keys still found
}

}  // namespace
}  // namespace agriloc::amcl
