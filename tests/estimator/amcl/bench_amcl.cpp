// bench_amcl: speed of the AMCL filter on a paper-size plantation map.
//
//   build-amcl/tests/estimator/amcl/bench_amcl --benchmark_repetitions=3
//
// The map is synthetic: 2535 x 2014 cells at 0.05 m (126.75 m x 100.7 m),
// palm trunks of 1.5 m diameter on a 9 m triangular grid, border walls.
// BM_FullUpdate/<particles>/<beams> times one complete filter update (motion +
// sensor + normalize + cluster estimate + systematic resample) with the
// particle count pinned (min = max); /1 as third argument shares the sensor
// update with the daemon's helper thread (runtime::ChunkHelper). The sensor model's marginal cost per
// particle-beam is the slope between the 100- and 400-beam runs.
#include <benchmark/benchmark.h>

#include <cmath>

#include "agriloc/amcl/amcl.hpp"
#include "agriloc/runtime/chunk_helper.hpp"
#include "test_world.hpp"

namespace agriloc::amcl {
namespace {

const OccupancyGrid& plantation() {
  static const OccupancyGrid g = [] {
    OccupancyGrid m(2535, 2014, 0.05, Pose2{0.0, 0.0, 0.0});
    for (auto& v : m.data()) v = OccupancyGrid::kFree;
    constexpr double kSpacing = 9.0;
    constexpr double kRadius = 0.75;
    const double row_step = kSpacing * std::sqrt(3.0) / 2.0;
    for (int r = 0; r < m.height(); ++r) {
      for (int c = 0; c < m.width(); ++c) {
        const Point2 p = m.cell_center(c, r);
        if (c == 0 || r == 0 || c == m.width() - 1 || r == m.height() - 1) {
          m.set(c, r, OccupancyGrid::kOccupied);
          continue;
        }
        const double row = std::round(p.y / row_step);
        const double shift = (static_cast<long>(row) % 2 == 0) ? 0.0 : kSpacing / 2.0;
        const double col = std::round((p.x - shift) / kSpacing);
        const double tx = col * kSpacing + shift;
        const double ty = row * row_step;
        if (std::hypot(p.x - tx, p.y - ty) <= kRadius) m.set(c, r, OccupancyGrid::kOccupied);
      }
    }
    return m;
  }();
  return g;
}

const LaserParams& laser() {
  static const LaserParams l = [] {
    LaserParams p;  // UTM-30LX defaults: 1081 beams, 270 deg, 30 m
    return p;
  }();
  return l;
}

// On the mid-line between trunk rows 6 and 7, heading (almost) along the row.
const Pose2 kTruth{58.5, 6.5 * 9.0 * std::sqrt(3.0) / 2.0, 0.1};

void BM_LikelihoodFieldBuild(benchmark::State& state) {
  const OccupancyGrid& g = plantation();
  LikelihoodFieldParams p;
  for (auto _ : state) {
    LikelihoodField f(g, p);
    benchmark::DoNotOptimize(f.key_table().data());
  }
  state.counters["cells"] = static_cast<double>(g.width()) * g.height();
}
BENCHMARK(BM_LikelihoodFieldBuild)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_FullUpdate(benchmark::State& state) {
  const OccupancyGrid& g = plantation();
  const auto particles = state.range(0);
  const auto beams = state.range(1);
  AmclParams p;
  p.min_particles = particles;
  p.max_particles = particles;
  p.max_beams = beams;
  p.recovery_alpha_slow = 0.001;  // augmented MCL on: its bookkeeping is part of the cost
  p.recovery_alpha_fast = 0.1;
  Amcl f(g, p, laser());
  // Third argument 1: the sensor update shared with a runtime::ChunkHelper
  // thread (the daemon's est-helper), as the daemon runs it.
  runtime::ChunkHelper helper;
  if (state.range(2) != 0) {
    std::string err;
    std::string warning;
    if (!helper.start(runtime::kEstimatorHelperSpec, runtime::RuntimeParams{}, err, warning)) {
      state.SkipWithError(err.c_str());
      return;
    }
    f.set_parallel(&helper);
  }
  const LaserScan scan = test::simulate_scan(g, kTruth, laser());
  f.update_odometry(test::odom_at({}));
  f.init_gaussian(kTruth, test::diag_cov(0.3, 0.3, 0.1));
  f.update(test::odom_at({}), scan, true);
  if (f.estimate().beams_used != beams) {
    state.SkipWithError("the simulated scan has too few valid beams");
    return;
  }
  // Alternate the odometry between two poses 0.25 m apart so every update
  // runs the motion model on a real delta.
  const OdometrySample o0 = test::odom_at({0.0, 0.0, 0.0});
  const OdometrySample o1 = test::odom_at({0.25, 0.0, 0.0});
  bool flip = false;
  for (auto _ : state) {
    flip = !flip;
    benchmark::DoNotOptimize(f.update(flip ? o1 : o0, scan, true));
  }
  state.counters["particle_beams"] = static_cast<double>(particles * beams);
  state.counters["ns_per_particle_beam_total"] = benchmark::Counter(
      static_cast<double>(particles * beams),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["particles_final"] = f.estimate().particle_count;
}
BENCHMARK(BM_FullUpdate)
    ->Args({2000, 100, 0})
    ->Args({2000, 400, 0})
    ->Args({10000, 100, 0})
    ->Args({10000, 400, 0})
    ->Args({2000, 100, 1})
    ->Args({5000, 100, 0})
    ->Args({5000, 100, 1})
    ->Args({10000, 100, 1})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace agriloc::amcl

BENCHMARK_MAIN();
