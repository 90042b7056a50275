// bench_localizer: one whole AMCL+NDT cycle (filter update with 2000
// particles x 100 beams, NDT refinement, feedback). Target: <= 0.7 ms.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "agriloc/localizer/localizer.hpp"
#include "drive.hpp"

namespace {

using namespace agriloc;

void BM_LocalizerCycle(benchmark::State& state) {
  static const testing::World world = testing::plantation(126.75, 100.7);
  static const OccupancyGrid grid = testing::rasterize(world, 0.05);
  static const std::vector<testing::DriveStep> steps = testing::drive(world, {5.0, 53.6, 0.0}, 100);
  amcl::AmclParams ap;
  ap.min_particles = 2000;
  ap.max_particles = 2000;
  ap.max_beams = 100;
  ap.update_min_d = 0.0;  // a filter update on every scan
  ap.update_min_a = 0.0;
  localizer::LocalizerParams lp;
  lp.mode = state.range(0) != 0 ? localizer::Mode::kAmclNdt : localizer::Mode::kAmcl;
  auto loc = std::make_unique<localizer::Localizer>(grid, ap, ndt::NdtParams{}, lp, LaserParams{});
  loc->init_gaussian({5.0, 53.6, 0.0}, {0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.0025});
  std::size_t i = 0;
  std::uint64_t updates = 0;
  for (auto _ : state) {
    const localizer::LocalizerOutput& o = loc->process(steps[i].odom, steps[i].scan);
    updates += o.diag.filter_updated ? 1U : 0U;
    benchmark::DoNotOptimize(o);
    if (++i == steps.size()) {
      state.PauseTiming();
      i = 0;
      loc->init_gaussian({5.0, 53.6, 0.0}, {0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.0025});
      state.ResumeTiming();
    }
  }
  state.counters["particles"] = loc->output().diag.particle_count;
  state.counters["update_fraction"] =
      benchmark::Counter(static_cast<double>(updates), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_LocalizerCycle)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
