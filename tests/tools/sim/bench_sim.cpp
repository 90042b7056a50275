// bench_sim: cost of one 1081-beam UTM-30LX scan cast against the default
// plantation (target: well under 1 ms), the same in 3D on the realistic world,
// and of a whole default run.
#include <benchmark/benchmark.h>

#include <cmath>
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

void BM_CastScanRealistic(benchmark::State& state) {
  // The realistic world: 3D rays against terrain, palms with frond bases and low obstacles.
  const agriloc::sim::SimOptions o = agriloc::sim::preset_options(agriloc::sim::WorldPreset::kRealistic, 1);
  const agriloc::sim::World w = agriloc::sim::build_world(o);
  const agriloc::sim::FieldIndex index(w.field, 3.0);
  std::vector<float> out(1081);
  double yaw = 0.0;
  std::uint64_t key = 0;
  for (auto _ : state) {
    const agriloc::Pose2 p{60.0, w.lane_y_m[5], yaw};
    const agriloc::sim::Attitude att = agriloc::sim::attitude_on(w.field.terrain, p, 0.512, 0.555);
    const agriloc::sim::Pose3 base = agriloc::sim::pose3_from_rpy(att.roll_rad, att.pitch_rad, yaw, {p.x, p.y, att.z_m});
    const agriloc::sim::Vec3 origin = base.apply({0.35, 0.0, 0.45});
    for (int i = 0; i < 1081; ++i) {
      const double a = -2.356194490192345 + i * 0.004363323129985824;
      out[static_cast<std::size_t>(i)] = static_cast<float>(
          index.cast(origin, base.rotate({std::cos(a), std::sin(a), 0.0}), 30.0, key++, nullptr));
    }
    benchmark::DoNotOptimize(out.data());
    yaw += 0.01;
  }
  state.SetItemsProcessed(state.iterations() * 1081);
}
BENCHMARK(BM_CastScanRealistic)->Unit(benchmark::kMicrosecond);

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
