// The publish paths make no heap allocation of their own (operator new, counted by
// agriloc_test_alloc), and an honest measurement of what Cyclone itself mallocs per write:
// this binary interposes malloc/calloc/realloc (forwarding to glibc) to count C allocations
// made by libddsc on the calling thread. Domain 18.

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "agriloc/dds/publisher.hpp"
#include "alloc_counter.hpp"
#include "dds_test_util.hpp"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);

static __thread std::uint64_t t_mallocs = 0;  // NOLINT: POD TLS, safe inside malloc

void* malloc(std::size_t n) {
  ++t_mallocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) {
  ++t_mallocs;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) {
  ++t_mallocs;
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}

namespace agriloc::dds {
namespace {

constexpr std::int64_t kDomain = 18;
constexpr int kWarmup = 20;
constexpr int kIterations = 200;
constexpr std::size_t kParticles = 500;
constexpr StampNs kPeriodNs = 25'000'000;  // 40 Hz scans

struct Fixture {
  std::unique_ptr<Publisher> pub;
  std::vector<WeightedPose> cloud = std::vector<WeightedPose>(kParticles, WeightedPose{{1.0, 2.0, 0.1}, 1.0 / kParticles});
  LaserScan scan{};
  StampNs stamp{kNsPerSecond};
  // Search candidates (16, the estimator's maximum; 8 go on the wire).
  std::array<Pose2, 16> candidates{};
  std::array<double, 16> candidate_weights{};

  explicit Fixture(const std::string& ns) {
    DdsParams p;
    p.domain_id = kDomain;
    p.ros_namespace = ns;
    p.publish_odom = true;
    p.particle_cloud_rate_hz = 40.0;  // every iteration, to measure the cloud too
    auto r = Publisher::create(p, MapBounds{0, 0, 100, 100}, kParticles);
    if (r) pub = std::move(*r);
    scan.count = kMaxBeams;
    scan.angle_increment_rad = 0.004;
    scan.has_intensities = true;
    for (auto& v : scan.ranges_m) v = 5.0F;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      candidates[i] = {2.0 * static_cast<double>(i), 5.0, 0.1};
      candidate_weights[i] = 1.0 / 16.0;
    }
  }
  void iteration() {
    stamp += kPeriodNs;
    PoseEstimate e;
    e.stamp_ns = stamp;
    e.map_T_base = {10.0, 20.0, 0.5};
    e.state = LocalizationState::kTracking;
    e.cov = {0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.001};
    pub->publish_pose(e, Pose2{1.0, 1.0, 0.0});
    scan.stamp_ns = stamp;
    pub->publish_scan(scan);
    OdometrySample o;
    o.stamp_ns = stamp;
    pub->publish_odometry(o);
    pub->publish_particle_cloud(stamp, cloud);
    LocalizationDiagnostics d;
    d.stamp_ns = stamp;
    d.state = LocalizationState::kAmbiguous;
    set_candidates(d, candidates, candidate_weights, true, 2.5);  // the daemon's call, per diagnostics
    InputHealth in;
    in.scan_age_s = 0.02;
    in.odom_stale = true;  // the formatted-message branch of every status
    pub->publish_diagnostics(d, in);  // rt/agriloc/diagnostics and rt/diagnostics
    InitialPoseRequest req;
    pub->poll_initial_pose(req);
    std::array<Command, kMaxCommandsPerPoll> commands{};
    pub->poll_services(commands);
    pub->check_matches();
  }
};

void measure(Fixture& f, const char* label) {
  for (int i = 0; i < kWarmup; ++i) f.iteration();
  const agriloc::test::AllocCounter c;
  const std::uint64_t mallocs_before = t_mallocs;
  for (int i = 0; i < kIterations; ++i) f.iteration();
  const double mallocs_per_iteration = static_cast<double>(t_mallocs - mallocs_before) / kIterations;
  EXPECT_EQ(c.thread_allocations(), 0U) << label;
  // Informational (README): C mallocs inside dds_write per iteration of 7 writes
  // (amcl_pose, tf x2, scan, odom, particle_cloud, agriloc/diagnostics, diagnostics).
  std::printf("[ dds_alloc ] %s: %.1f Cyclone malloc/calloc/realloc calls per iteration (8 writes)\n", label,
              mallocs_per_iteration);
  ::testing::Test::RecordProperty(std::string("mallocs_per_iteration_") + label,
                                  std::to_string(mallocs_per_iteration));
  const PublisherStats s = f.pub->stats();
  EXPECT_EQ(s.write_errors + s.write_timeouts, 0U);
  EXPECT_EQ(s.amcl_pose_written, static_cast<std::uint64_t>(kWarmup + kIterations));
  EXPECT_EQ(s.particle_cloud_written, static_cast<std::uint64_t>(kWarmup + kIterations));
  EXPECT_EQ(s.ros_diagnostics_written, static_cast<std::uint64_t>(kWarmup + kIterations));
}

TEST(DdsAlloc, PublishPathsWithoutSubscribersAllocateNothingOfTheirOwn) {
  Fixture f(test::unique_ns("alloc_none"));
  ASSERT_TRUE(f.pub);
  measure(f, "no_subscriber");
}

TEST(DdsAlloc, PublishPathsWithLocalSubscribersAllocateNothingOfTheirOwn) {
  const std::string ns = test::unique_ns("alloc_subs");
  Fixture f(ns);
  ASSERT_TRUE(f.pub);
  std::vector<test::RmwReader> readers;
  for (Topic t : {Topic::kAmclPose, Topic::kTf, Topic::kScan, Topic::kOdom, Topic::kParticleCloud,
                  Topic::kDiagnostics}) {
    readers.push_back(test::make_reader(kDomain, ns, t, {false, false, 1}));
  }
  ASSERT_TRUE(test::wait_until([&] {
    for (const auto& r : readers) {
      if (test::reader_matches(r.reader) != 1) return false;
    }
    return true;
  }));
  measure(f, "local_subscribers");
}

}  // namespace
}  // namespace agriloc::dds
