// bench_can: per-frame costs of the CAN odometry path (not a ctest test).
#include <benchmark/benchmark.h>

#include <sstream>
#include <string>
#include <vector>

#include "agriloc/can/candump_log.hpp"
#include "agriloc/can/lynx_candump_writer.hpp"
#include "agriloc/can/lynx_decoder.hpp"
#include "agriloc/can/wheel_odometry.hpp"

namespace {

using namespace agriloc;
using namespace agriloc::can;

std::vector<std::string> sample_lines(int cycles) {
  std::vector<WheelSpeedSample> s(static_cast<std::size_t>(cycles));
  for (int k = 0; k < cycles; ++k) {
    auto& w = s[static_cast<std::size_t>(k)];
    w.stamp_ns = 1'700'000'000LL * kNsPerSecond + k * 20'000'000LL;
    for (int i = 0; i < 4; ++i) w.wheel_radps[i] = 5.0 + 0.01 * k + 0.5 * i;
  }
  std::ostringstream out;
  write_lynx_candump(out, s, CanParams{});
  std::vector<std::string> lines;
  std::istringstream in(out.str());
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

void BM_ParseCandumpLine(benchmark::State& state) {
  const auto lines = sample_lines(1000);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(parse_candump_line(lines[i]));
    i = (i + 1) % lines.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ParseCandumpLine);

void BM_DecodeLynxFrame(benchmark::State& state) {
  const auto lines = sample_lines(1000);
  std::vector<CanFrame> frames;
  for (const auto& l : lines) frames.push_back(parse_candump_line(l).frame);
  LynxDecoder dec{CanParams{}};
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(dec.feed(frames[i]));
    i = (i + 1) % frames.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeLynxFrame);

// Decoder + odometry on a continuous stream of velocity frames (one sample per 4 frames).
void BM_DecodeAndIntegrate(benchmark::State& state) {
  const CanParams p;
  LynxDecoder dec(p);
  WheelOdometry odo(p);
  CanFrame f;
  f.can_id = kCanEffFlag;
  f.len = 5;
  f.data[0] = lynx::kFeedbackVelocity;
  StampNs t = 1'700'000'000LL * kNsPerSecond;
  int w = 0;
  OdometrySample s;
  for (auto _ : state) {
    f.can_id = lynx::make_id(lynx::kApiFeedback, static_cast<std::uint32_t>(p.device_ids[static_cast<std::size_t>(w)])) |
               kCanEffFlag;
    lynx::store_le_f32(6.0F, &f.data[1]);
    f.stamp_ns = t + w * 125'000;
    const LynxMessage m = dec.feed(f);
    benchmark::DoNotOptimize(odo.add_velocity(m.wheel, m.stamp_ns, m.velocity_radps, s));
    if (++w == 4) {
      w = 0;
      t += 20'000'000;
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DecodeAndIntegrate);

}  // namespace

BENCHMARK_MAIN();
