#include "agriloc/runtime/merger.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "alloc_counter.hpp"

namespace agriloc::runtime {
namespace {

constexpr StampNs kMs = 1'000'000;

OdometrySample odom(StampNs t, double x, double yaw = 0.0, double vx = 1.0) {
  OdometrySample s;
  s.stamp_ns = t;
  s.odom_T_base = {x, 0.0, yaw};
  s.vx_mps = vx;
  s.pose_cov[0] = x;
  return s;
}

LaserScan scan(StampNs t, std::uint32_t seq) {
  LaserScan s;
  s.stamp_ns = t;
  s.sequence = seq;
  s.count = 1;
  return s;
}

TEST(Merger, WaitsForOdometryThenInterpolates) {
  Merger m(MergerConfig{});
  MergedInput out;
  m.add_odometry(odom(0, 0.0));
  m.add_scan(scan(25 * kMs, 1));
  EXPECT_FALSE(m.next(out));  // odometry does not cover 25 ms yet
  m.add_odometry(odom(20 * kMs, 0.02));
  EXPECT_FALSE(m.next(out));
  m.add_odometry(odom(40 * kMs, 0.04));
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 1u);
  EXPECT_EQ(out.quality, OdomQuality::kInterpolated);
  EXPECT_EQ(out.odom.stamp_ns, 25 * kMs);
  EXPECT_NEAR(out.odom.odom_T_base.x, 0.025, 1e-12);
  EXPECT_NEAR(out.odom.pose_cov[0], 0.025, 1e-12);
  EXPECT_FALSE(m.next(out));
}

TEST(Merger, YawInterpolatesAcrossPi) {
  const auto a = odom(0, 0.0, 3.0);
  const auto b = odom(10, 0.0, -3.0);  // +0.283 rad through pi
  const auto r = Merger::interpolate(a, b, 5);
  EXPECT_NEAR(std::abs(r.odom_T_base.yaw), std::numbers::pi, 1e-9);
}

TEST(Merger, OutOfOrderOdometryDroppedAndCounted) {
  Merger m(MergerConfig{});
  m.add_odometry(odom(20 * kMs, 0.02));
  m.add_odometry(odom(10 * kMs, 0.01));
  m.add_odometry(odom(20 * kMs, 0.02));
  EXPECT_EQ(m.counters().odom_out_of_order, 2u);
  EXPECT_EQ(m.counters().odom_accepted, 1u);
}

TEST(Merger, ReleasesScansInStampOrderAndDropsLateOnes) {
  Merger m(MergerConfig{});
  MergedInput out;
  m.add_scan(scan(50 * kMs, 2));
  m.add_scan(scan(25 * kMs, 1));  // arrived out of order: sorted in
  EXPECT_EQ(m.counters().scans_reordered, 1u);
  for (StampNs t = 0; t <= 60 * kMs; t += 20 * kMs) m.add_odometry(odom(t, 0.0));
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 1u);
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 2u);
  m.add_scan(scan(40 * kMs, 3));  // older than the last released scan
  EXPECT_EQ(m.counters().scans_late, 1u);
  EXPECT_FALSE(m.next(out));
}

TEST(Merger, LostOdometryReleasesAfterWaitAndFlagsStale) {
  MergerConfig cfg;
  cfg.max_scan_wait_ns = 100 * kMs;
  cfg.max_extrapolation_ns = 30 * kMs;
  Merger m(cfg);
  MergedInput out;
  m.add_odometry(odom(0, 0.0, 0.0, 1.0));
  m.add_scan(scan(25 * kMs, 1));
  EXPECT_FALSE(m.next(out));
  for (std::uint32_t i = 2; i <= 5; ++i) m.add_scan(scan(static_cast<StampNs>(i) * 25 * kMs, i));
  // 125 - 25 = 100 ms of scans waited: the oldest goes with extrapolated odometry.
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 1u);
  EXPECT_EQ(out.quality, OdomQuality::kExtrapolated);
  EXPECT_NEAR(out.odom.odom_T_base.x, 0.025, 1e-9);
  EXPECT_FALSE(m.next(out));  // 125 - 50 < 100 ms
  m.add_scan(scan(150 * kMs, 6));
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 2u);
  EXPECT_EQ(out.quality, OdomQuality::kStale);  // 50 ms after the last sample > 30 ms
  EXPECT_TRUE(out.odom.degraded);
  EXPECT_NEAR(out.odom.odom_T_base.x, 0.0, 1e-12);  // held, not extrapolated
  EXPECT_EQ(m.counters().odom_stale, 1u);
  EXPECT_EQ(m.counters().odom_extrapolated, 1u);
}

TEST(Merger, GapBetweenSamplesIsStale) {
  MergerConfig cfg;
  cfg.max_odom_gap_ns = 100 * kMs;
  Merger m(cfg);
  MergedInput out;
  m.add_odometry(odom(0, 0.0));
  m.add_odometry(odom(500 * kMs, 0.5));
  m.add_scan(scan(250 * kMs, 1));
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.quality, OdomQuality::kStale);
  EXPECT_TRUE(out.odom.degraded);
}

TEST(Merger, FlushReleasesEverything) {
  Merger m(MergerConfig{});
  MergedInput out;
  m.add_scan(scan(25 * kMs, 1));
  m.add_scan(scan(50 * kMs, 2));
  EXPECT_FALSE(m.next(out));
  m.flush();
  ASSERT_TRUE(m.next(out));
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 2u);
  EXPECT_FALSE(m.next(out));
}

TEST(Merger, OverflowDropsOldestWaitingScan) {
  MergerConfig cfg;
  cfg.scan_capacity = 3;
  cfg.max_scan_wait_ns = 10'000 * kMs;
  Merger m(cfg);
  for (std::uint32_t i = 1; i <= 5; ++i) m.add_scan(scan(static_cast<StampNs>(i) * 25 * kMs, i));
  EXPECT_EQ(m.counters().scans_overflow, 2u);
  m.add_odometry(odom(0, 0.0));
  m.add_odometry(odom(1000 * kMs, 1.0));
  MergedInput out;
  ASSERT_TRUE(m.next(out));
  EXPECT_EQ(out.scan->sequence, 3u);
}

// The heart of "live and replay run the same code": whatever interleaving the
// two input threads produce, the released sequence (scan, odometry) is the same.
TEST(Merger, OutputIndependentOfArrivalInterleaving) {
  std::vector<OdometrySample> odoms;
  std::vector<LaserScan> scans;
  for (int i = 0; i < 500; ++i) odoms.push_back(odom(static_cast<StampNs>(i) * 20 * kMs, 0.02 * i, 0.001 * i));
  for (int i = 1; i < 390; ++i) scans.push_back(scan(static_cast<StampNs>(i) * 25 * kMs + 3 * kMs, static_cast<std::uint32_t>(i)));

  auto run = [&](unsigned seed) {
    std::mt19937 rng(seed);
    Merger m(MergerConfig{});
    std::vector<std::pair<std::uint32_t, double>> released;
    std::size_t io = 0;
    std::size_t is = 0;
    MergedInput out;
    while (io < odoms.size() || is < scans.size()) {
      // Deliver a random burst from one source (bounded lag: odometry at most 60 ms behind).
      const bool take_odom = is == scans.size() ||
                             (io < odoms.size() && (rng() % 2 == 0 || odoms[io].stamp_ns + 60 * kMs < scans[is].stamp_ns));
      if (take_odom) m.add_odometry(odoms[io++]);
      else m.add_scan(scans[is++]);
      while (m.next(out)) released.emplace_back(out.scan->sequence, out.odom.odom_T_base.x);
    }
    m.flush();
    while (m.next(out)) released.emplace_back(out.scan->sequence, out.odom.odom_T_base.x);
    EXPECT_EQ(m.counters().scans_late, 0u);
    return released;
  };
  const auto ref = run(1);
  ASSERT_EQ(ref.size(), scans.size());
  for (unsigned seed = 2; seed < 12; ++seed) EXPECT_EQ(run(seed), ref) << "seed " << seed;
}

TEST(Merger, NoAllocationOnHotPath) {
  Merger m(MergerConfig{});
  LaserScan s;
  MergedInput out;
  test::AllocCounter c;
  for (int i = 0; i < 2000; ++i) {
    m.add_odometry(odom(static_cast<StampNs>(i) * 20 * kMs, 0.0));
    if (i % 2 == 0) {
      s.stamp_ns = static_cast<StampNs>(i) * 20 * kMs - 5 * kMs;
      m.add_scan(s);
    }
    while (m.next(out)) {
    }
  }
  EXPECT_EQ(c.thread_allocations(), 0u);
}

}  // namespace
}  // namespace agriloc::runtime
