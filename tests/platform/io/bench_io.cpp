// bench_io: map loading at the paper's map size and CARMEN/TUM throughput.
// Not a test: run by hand (Release) and copy the figures into the README.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "agriloc/io/carmen.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"

namespace {

constexpr int kPaperWidth = 2535;   // 126.75 m at 0.05 m
constexpr int kPaperHeight = 2014;  // ~100 m at 0.05 m

std::filesystem::path bench_dir() {
  const auto d = std::filesystem::temp_directory_path() / "agriloc_bench_io";
  std::filesystem::create_directories(d);
  return d;
}

/// A plantation-like trinary map: free ground with round trunks on a grid.
const std::string& paper_map_yaml() {
  static const std::string path = [] {
    agriloc::OccupancyGrid g(kPaperWidth, kPaperHeight, 0.05, agriloc::Pose2{-5.0, -5.0, 0.0});
    for (int r = 0; r < kPaperHeight; ++r) {
      for (int c = 0; c < kPaperWidth; ++c) {
        const double x = std::fmod(c * 0.05, 9.0) - 4.5;
        const double y = std::fmod(r * 0.05, 7.8) - 3.9;
        const bool trunk = x * x + y * y < 0.75 * 0.75;
        const bool edge = r < 20 || c < 20;
        g.set(c, r, trunk ? agriloc::OccupancyGrid::kOccupied
                          : (edge ? agriloc::OccupancyGrid::kUnknown : agriloc::OccupancyGrid::kFree));
      }
    }
    agriloc::io::write_map(g, bench_dir().string(), "paper_map");
    return (bench_dir() / "paper_map.yaml").string();
  }();
  return path;
}

void BM_LoadPaperSizeMap(benchmark::State& state) {
  const std::string& yaml = paper_map_yaml();
  for (auto _ : state) {
    agriloc::OccupancyGrid g = agriloc::io::load_map(yaml, 100'000'000);
    benchmark::DoNotOptimize(g.data().data());
  }
  state.counters["cells"] = static_cast<double>(kPaperWidth) * kPaperHeight;
}
BENCHMARK(BM_LoadPaperSizeMap)->Unit(benchmark::kMillisecond);

void BM_WritePaperSizeMap(benchmark::State& state) {
  const agriloc::OccupancyGrid g = agriloc::io::load_map(paper_map_yaml(), 100'000'000);
  for (auto _ : state) agriloc::io::write_map(g, bench_dir().string(), "paper_map_out");
}
BENCHMARK(BM_WritePaperSizeMap)->Unit(benchmark::kMillisecond);

std::string utm_line() {
  agriloc::LaserScan s;
  s.angle_min_rad = -0.75 * std::numbers::pi;
  s.angle_increment_rad = 0.25 * std::numbers::pi / 180.0;
  s.range_max_m = 30.0;
  s.count = agriloc::kMaxBeams;
  for (int i = 0; i < s.count; ++i) s.ranges_m[static_cast<std::size_t>(i)] = 1.0f + 0.01f * static_cast<float>(i % 900);
  const auto path = (bench_dir() / "one.clf").string();
  {
    agriloc::io::CarmenWriter w(path);
    w.write_robotlaser1(s, {}, {}, 0.5, 0.0);
    w.close();
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  std::string line(20000, '\0');
  const std::size_t n = std::fread(line.data(), 1, line.size(), f);
  std::fclose(f);
  line.resize(n > 0 ? n - 1 : 0);
  return line;
}

void BM_ParseRobotLaser1Utm(benchmark::State& state) {
  const std::string line = utm_line();
  static agriloc::io::CarmenRecord rec;
  std::vector<std::string_view> tok;
  tok.reserve(4096);
  std::string reason;
  const agriloc::io::LogParams p;
  for (auto _ : state) {
    const auto r = agriloc::io::parse_carmen_line(line, p, rec, tok, reason);
    benchmark::DoNotOptimize(r);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(line.size()));
}
BENCHMARK(BM_ParseRobotLaser1Utm);

void BM_ReadMitCsailLog(benchmark::State& state) {
  const std::string path = AGRILOC_SHARED_DIR "/data/mit-csail/mit-csail.clf";
  if (!std::filesystem::exists(path)) {
    state.SkipWithError("mit-csail.clf not found");
    return;
  }
  static agriloc::io::CarmenRecord rec;
  for (auto _ : state) {
    agriloc::io::CarmenReader r(path, agriloc::io::LogParams{});
    std::int64_t n = 0;
    while (r.next(rec)) ++n;
    benchmark::DoNotOptimize(n);
  }
}
BENCHMARK(BM_ReadMitCsailLog)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
