// bench_dds: cost of the publish-thread calls (serialisation + Cyclone write path), with no
// subscriber and with one in-process rmw-like subscriber per topic. Domain 24, loopback.
#include <benchmark/benchmark.h>

#include <array>
#include <vector>

#include "agriloc/dds/publisher.hpp"
#include "dds_loopback.hpp"
#include "dds_test_util.hpp"

namespace agriloc::dds {
namespace {

const bool kDdsOnLoopback = agriloc::test::pin_dds_to_loopback();  // before any participant exists

constexpr std::int64_t kDomain = 24;
constexpr std::size_t kParticles = 2000;

struct Bench {
  std::unique_ptr<Publisher> pub;
  std::vector<test::RmwReader> readers;
  std::vector<WeightedPose> cloud = std::vector<WeightedPose>(kParticles, WeightedPose{{1.0, 2.0, 0.1}, 1.0 / kParticles});
  LaserScan scan{};
  StampNs stamp{0};

  Bench(const char* name, bool subscribed) {
    const std::string ns = test::unique_ns(name);
    DdsParams p;
    p.domain_id = kDomain;
    p.ros_namespace = ns;
    p.particle_cloud_rate_hz = 40.0;
    auto r = Publisher::create(p, MapBounds{0, 0, 100, 100}, kParticles);
    if (r) pub = std::move(*r);
    scan.count = kMaxBeams;
    scan.angle_increment_rad = 0.004;
    for (auto& v : scan.ranges_m) v = 5.0F;
    if (subscribed) {
      for (Topic t : {Topic::kAmclPose, Topic::kTf, Topic::kScan, Topic::kParticleCloud}) {
        readers.push_back(test::make_reader(kDomain, ns, t, {false, false, 1}));
      }
      test::wait_until([&] {
        for (const auto& rd : readers) {
          if (test::reader_matches(rd.reader) != 1) return false;
        }
        return true;
      });
    }
  }
};

void BM_PublishPose(benchmark::State& state) {
  Bench b("bench_pose", state.range(0) != 0);
  PoseEstimate e;
  e.map_T_base = {10.0, 20.0, 0.5};
  e.state = LocalizationState::kTracking;
  for (auto _ : state) {
    e.stamp_ns += 25'000'000;
    b.pub->publish_pose(e, Pose2{1.0, 1.0, 0.0});  // amcl_pose + tf
  }
}
BENCHMARK(BM_PublishPose)->Arg(0)->Arg(1)->ArgName("subscribed");

void BM_PublishScan1081(benchmark::State& state) {
  Bench b("bench_scan", state.range(0) != 0);
  for (auto _ : state) {
    b.scan.stamp_ns += 25'000'000;
    b.pub->publish_scan(b.scan);
  }
}
BENCHMARK(BM_PublishScan1081)->Arg(0)->Arg(1)->ArgName("subscribed");

void BM_PublishParticleCloud2000(benchmark::State& state) {
  Bench b("bench_cloud", state.range(0) != 0);
  for (auto _ : state) {
    b.stamp += 25'000'000;
    b.pub->publish_particle_cloud(b.stamp, b.cloud);
  }
}
BENCHMARK(BM_PublishParticleCloud2000)->Arg(0)->Arg(1)->ArgName("subscribed");

// The daemon's diagnostics tick while the search runs: 16 candidates -> 8 on the wire.
void BM_SetCandidates16(benchmark::State& state) {
  std::array<Pose2, 16> poses{};
  std::array<double, 16> weights{};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i] = {static_cast<double>(i), 3.0, 0.25};
    weights[i] = 1.0 / 16.0;
  }
  LocalizationDiagnostics d;
  for (auto _ : state) {
    set_candidates(d, poses, weights, true, 4.0);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_SetCandidates16);

void BM_PublishDiagnosticsWithCandidates(benchmark::State& state) {
  Bench b("bench_diag", false);
  std::array<Pose2, 8> poses{};
  std::array<double, 8> weights{};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i] = {static_cast<double>(i), 3.0, 0.25};
    weights[i] = 0.125;
  }
  LocalizationDiagnostics d;
  d.state = LocalizationState::kAmbiguous;
  set_candidates(d, poses, weights, true, 4.0);
  for (auto _ : state) {
    d.stamp_ns += 1'000'000'000;
    b.pub->publish_diagnostics(d);
  }
}
BENCHMARK(BM_PublishDiagnosticsWithCandidates);

void BM_PollInitialPoseEmpty(benchmark::State& state) {
  Bench b("bench_poll", false);
  InitialPoseRequest req;
  for (auto _ : state) benchmark::DoNotOptimize(b.pub->poll_initial_pose(req));
}
BENCHMARK(BM_PollInitialPoseEmpty);

}  // namespace
}  // namespace agriloc::dds

BENCHMARK_MAIN();
