// bench_scip: cost of parsing one full UTM-30LX MD / ME scan (target: MD <= 5 us).
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "agriloc/scip/encoder.hpp"
#include "agriloc/scip/parser.hpp"

namespace {

using agriloc::scip::ParseEvent;

std::string make_scan(bool intensity) {
  std::vector<std::uint32_t> r(1081);
  std::vector<std::uint32_t> in(1081);
  for (std::size_t i = 0; i < r.size(); ++i) {
    r[i] = static_cast<std::uint32_t>(500 + (i * 7919) % 29000);
    in[i] = static_cast<std::uint32_t>((i * 31) % 5000);
  }
  std::vector<char> buf(16384);
  agriloc::scip::ReplyWriter w(buf);
  w.line(intensity ? "ME0000108001000" : "MD0000108001000");
  w.status("99");
  w.time(123456);
  w.data(r, intensity ? std::span<const std::uint32_t>(in) : std::span<const std::uint32_t>(), 3);
  w.line("");
  return std::string(w.view());
}

void parse(benchmark::State& state, bool intensity) {
  const std::string s = make_scan(intensity);
  static agriloc::scip::ScipScan scan;
  agriloc::scip::ScipParser p(scan);
  for (auto _ : state) {
    const auto r = p.feed(s);
    if (r.event != ParseEvent::kScan || r.consumed != s.size()) state.SkipWithError("parse failed");
    benchmark::DoNotOptimize(scan.range_mm[1080]);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
}

void BM_ParseFullMdScan(benchmark::State& state) { parse(state, false); }
void BM_ParseFullMeScan(benchmark::State& state) { parse(state, true); }

}  // namespace

BENCHMARK(BM_ParseFullMdScan);
BENCHMARK(BM_ParseFullMeScan);
BENCHMARK_MAIN();
