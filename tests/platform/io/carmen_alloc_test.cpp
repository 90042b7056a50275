// CarmenReader::next() and parse_carmen_line() do not allocate in steady state
// (after the reader's buffers have grown to the longest line seen).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "agriloc/io/carmen.hpp"
#include "alloc_counter.hpp"
#include "test_util.hpp"

namespace agriloc::io {
namespace {

TEST(CarmenAlloc, SteadyStateReadingDoesNotAllocate) {
  test::TempDir dir;
  const std::string path = dir.file("run.clf");
  {
    CarmenWriter w(path, "sim");
    for (int k = 0; k < 200; ++k) {
      const StampNs t = StampNs{k} * 25'000'000;
      LaserScan s;
      s.stamp_ns = t;
      s.angle_min_rad = -0.75 * std::numbers::pi;
      s.angle_increment_rad = 0.25 * std::numbers::pi / 180.0;
      s.range_max_m = 30.0;
      s.count = kMaxBeams;
      for (int i = 0; i < kMaxBeams; ++i) s.ranges_m[static_cast<std::size_t>(i)] = 1.0f + 0.001f * static_cast<float>((i * k) % 20000);
      w.write_odom(t, Pose2{0.01 * k, 0.0, 0.0}, 0.4, 0.0);
      w.write_robotlaser1(s, Pose2{}, Pose2{0.01 * k, 0.0, 0.0}, 0.4, 0.0);
      w.write_truepos(t, Pose2{0.01 * k, 0.0, 0.0}, Pose2{});
    }
    w.close();
  }
  CarmenReader r(path, LogParams{});
  static CarmenRecord rec;
  // Warm up: the first lines size the record's strings and the line buffer.
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(r.next(rec));
  int n = 0;
  const agriloc::test::AllocCounter c;
  while (r.next(rec)) ++n;
  EXPECT_EQ(c.thread_allocations(), 0u);
  EXPECT_EQ(n, 600 - 6);
  EXPECT_TRUE(r.diagnostics().empty());
}

}  // namespace
}  // namespace agriloc::io
