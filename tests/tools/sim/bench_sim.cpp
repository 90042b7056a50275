// bench_sim: cost of one 1081-beam UTM-30LX scan cast against the default
// plantation (target: well under 1 ms), and of a whole default run.
#include <benchmark/benchmark.h>

#include <vector>

#include "agriloc/sim/simulator.hpp"

namespace {

void BM_CastScan(benchmark::State& state) {
  agriloc::sim::SimOptions o;
  o.scenario.dynamic_objects = state.range(0);
  const agriloc::sim::World w = agriloc::sim::build_world(o);
  const agriloc::sim::TrunkIndex index(w.trunks, 3.0);
  std::vector<float> out(1081);
  double yaw = 0.0;
  for (auto _ : state) {
    // Mid-plantation pose in a lane, turning a little each iteration.
    agriloc::sim::cast_scan(w, index, o.laser, {60.0, w.lane_y_m[5], yaw}, 10.0, out.data(), nullptr);
    benchmark::DoNotOptimize(out.data());
    yaw += 0.01;
  }
  state.SetItemsProcessed(state.iterations() * 1081);
}
BENCHMARK(BM_CastScan)->Arg(0)->Arg(8)->Unit(benchmark::kMicrosecond);

void BM_SimulateOneMinute(benchmark::State& state) {
  agriloc::sim::SimOptions o;
  o.minutes = 1.0;
  for (auto _ : state) {
    const agriloc::sim::SimRun run = agriloc::sim::simulate(o);
    benchmark::DoNotOptimize(run.ranges_m.data());
  }
}
BENCHMARK(BM_SimulateOneMinute)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
