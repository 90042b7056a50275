// bench_global: the branch-and-bound global search on a paper-size plantation
// (126.75 m x 100.7 m at 0.05 m, 1.5 m trunks on a 9 m triangular grid with
// 0.3 m jitter, synthetic).
//
//   build/tests/estimator/global/bench_global --benchmark_repetitions=3
//
// BM_Build: search grids from the occupancy grid (start-up cost).
// BM_SearchGlobal: one whole-map, all-yaw search (global localisation, lost belief).
// BM_SearchWindow: a 3-sigma window of a 3 m / 0.26 rad initial pose (+-9 m, +-0.78 rad).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "agriloc/global/global_matcher.hpp"
#include "synthetic_world.hpp"

namespace agriloc::global {
namespace {

struct Fixture {
  testing::World world = testing::plantation(126.75, 100.7, 9.0, 0.75, 0.3, 7);
  OccupancyGrid grid = testing::rasterize(world, 0.05);
  Pose2 truth{61.3, 47.1, 0.7};
  LaserScan scan = testing::simulate_scan(world, truth, 1081, 1.5 * std::numbers::pi, 30.0, 0.01, 5);
};
GlobalMatcherParams params() {
  GlobalMatcherParams p;
  if (const char* r = std::getenv("AGRILOC_BENCH_GLOBAL_RES")) p.resolution_m = p.sigma_m = std::atof(r);
  return p;
}

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

void BM_Build(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    GlobalMatcher m(f.grid, params());
    benchmark::DoNotOptimize(m.levels());
  }
}
BENCHMARK(BM_Build)->Unit(benchmark::kMillisecond);

void BM_SearchGlobal(benchmark::State& state) {
  const Fixture& f = fixture();
  GlobalMatcher m(f.grid, params());
  m.set_scan(f.scan, Pose2{});
  std::int64_t nodes = 0;
  for (auto _ : state) {
    const SearchResult& r = m.search_global();
    nodes = r.nodes + r.top_nodes;
    benchmark::DoNotOptimize(r.count);
  }
  state.counters["nodes"] = static_cast<double>(nodes);
  state.counters["memory_MiB"] = static_cast<double>(m.memory_bytes()) / (1024.0 * 1024.0);
}
BENCHMARK(BM_SearchGlobal)->Unit(benchmark::kMillisecond);

void BM_SearchWindow(benchmark::State& state) {
  const Fixture& f = fixture();
  GlobalMatcher m(f.grid, params());
  m.set_scan(f.scan, Pose2{});
  const Pose2 guess{f.truth.x + 2.1, f.truth.y - 2.1, f.truth.yaw - 0.26};
  for (auto _ : state) {
    const SearchResult& r = m.search_window(guess, 9.0, 0.78);
    benchmark::DoNotOptimize(r.count);
  }
}
BENCHMARK(BM_SearchWindow)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace agriloc::global

BENCHMARK_MAIN();
