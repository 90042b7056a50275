// bench_ndt: NDT map build for the paper-size map (2535 x 2014 cells at
// 0.05 m) and one registration of a 1081-beam UTM-30LX scan.
// Targets: build < 200 ms; one refinement with all valid points of a
// 1081-beam scan <= 0.15 ms.
#include <benchmark/benchmark.h>

#include <memory>

#include "agriloc/ndt/ndt_matcher.hpp"
#include "synthetic_world.hpp"

namespace {

using agriloc::Pose2;
using namespace agriloc::ndt;

const agriloc::testing::World& paper_world() {
  static const agriloc::testing::World w = agriloc::testing::plantation(126.75, 100.7);
  return w;
}
const agriloc::OccupancyGrid& paper_grid() {
  static const agriloc::OccupancyGrid g = agriloc::testing::rasterize(paper_world(), 0.05);
  return g;
}

void BM_NdtMapBuild(benchmark::State& state) {
  const agriloc::OccupancyGrid& g = paper_grid();
  NdtParams p;
  for (auto _ : state) {
    NdtMap map(g, p);
    benchmark::DoNotOptimize(map.cell_count());
  }
  state.counters["cells"] = static_cast<double>(NdtMap(g, p).cell_count());
  state.counters["grid_cells"] = static_cast<double>(g.data().size());
}
BENCHMARK(BM_NdtMapBuild)->Unit(benchmark::kMillisecond)->Iterations(5);

// arg 0: max_points (1081 = all valid points, no spacing filter); arg 1: start
// offset [mm]; arg 2: first level (0 = coarse to fine from AMCL's guess, 2 = the
// finest level only, as the localizer runs when tracking)
void BM_NdtAlign(benchmark::State& state) {
  NdtParams p;
  static const NdtMap map(paper_grid(), p);
  p.max_points = state.range(0);
  if (p.max_points >= 1081) p.min_point_spacing_m = 0.0;
  auto m = std::make_unique<NdtMatcher>(map, p);
  const Pose2 truth{61.1, 50.6, 0.3};
  const agriloc::LaserScan scan =
      agriloc::testing::simulate_scan(paper_world(), truth, 1081, 4.71238898, 30.0, 0.01);
  const double off = static_cast<double>(state.range(1)) * 1e-3;
  const Pose2 start{truth.x + off, truth.y - off, truth.yaw + off * 0.2};
  int points = 0;
  int iterations = 0;
  for (auto _ : state) {
    points = m->set_scan(scan, Pose2{});
    const NdtResult r = m->align(start, static_cast<int>(state.range(2)));
    iterations = r.iterations;
    benchmark::DoNotOptimize(r);
  }
  state.counters["points"] = points;
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_NdtAlign)
    ->Args({1081, 50, 0})
    ->Args({1081, 200, 0})
    ->Args({1081, 10, 2})
    ->Args({500, 50, 0})
    ->Args({500, 10, 2})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
