// Amcl::set_parallel: sharing the sensor update with a helper thread gives a
// bit-identical filter (same particles, weights and estimate after every
// update) to the single-threaded run, and allocates nothing.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "agriloc/amcl/amcl.hpp"
#include "agriloc/runtime/chunk_helper.hpp"
#include "alloc_counter.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

bool same_bits(const Particle& a, const Particle& b) {
  return std::memcmp(&a.pose, &b.pose, sizeof(a.pose)) == 0 && std::memcmp(&a.weight, &b.weight, sizeof(a.weight)) == 0;
}

TEST(AmclParallel, BitIdenticalToSerialAndAllocationFree) {
  const OccupancyGrid g = test::room_with_pillars();
  const LaserParams laser;
  AmclParams p;
  p.min_particles = 600;
  p.max_particles = 3000;  // KLD shrinks the set: chunk counts change over the run
  p.seed = 7;
  Amcl serial(g, p, laser);
  Amcl shared(g, p, laser);
  runtime::ChunkHelper helper;
  std::string err;
  std::string warning;
  ASSERT_TRUE(helper.start(runtime::kEstimatorHelperSpec, runtime::RuntimeParams{}, err, warning)) << err;
  shared.set_parallel(&helper);

  const Pose2 start{3.0, 4.0, 0.3};
  for (Amcl* f : {&serial, &shared}) {
    f->update_odometry(test::odom_at({}, 0));
    f->init_gaussian(start, test::diag_cov(0.5, 0.5, 0.2));
  }
  agriloc::test::AllocCounter alloc;
  std::size_t compared = 0;
  for (int k = 1; k <= 60; ++k) {
    // A curve through the room; the odometry drifts from the truth.
    const double t = 0.02 * k;
    const Pose2 truth{3.0 + 3.0 * t, 4.0 + 1.5 * std::sin(t), 0.3 + 0.4 * std::sin(t)};
    const Pose2 odom{truth.x * 1.02, truth.y * 0.99, truth.yaw};
    const LaserScan scan = test::simulate_scan(g, truth, laser);
    const auto stamp = static_cast<StampNs>(k) * 100'000'000;
    const bool a = serial.update(test::odom_at(odom, stamp), scan);
    const bool b = shared.update(test::odom_at(odom, stamp), scan);
    ASSERT_EQ(a, b) << "update " << k;
    const auto ps = serial.particles();
    const auto pp = shared.particles();
    ASSERT_EQ(ps.size(), pp.size()) << "update " << k;
    for (std::size_t i = 0; i < ps.size(); ++i) ASSERT_TRUE(same_bits(ps[i], pp[i])) << "update " << k << " particle " << i;
    const AmclEstimate& es = serial.estimate();
    const AmclEstimate& ep = shared.estimate();
    EXPECT_EQ(std::memcmp(&es.map_T_base, &ep.map_T_base, sizeof(es.map_T_base)), 0) << "update " << k;
    EXPECT_EQ(std::memcmp(es.cov.data(), ep.cov.data(), sizeof(es.cov)), 0) << "update " << k;
    compared += ps.size();
  }
  EXPECT_EQ(alloc.thread_allocations(), 0u);  // the simulated scans are built on the stack
  EXPECT_GT(helper.jobs(), 0u) << "the sensor update was never shared";
  EXPECT_GT(compared, 0u);
}

}  // namespace
}  // namespace agriloc::amcl
