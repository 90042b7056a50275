// Fuzz the evaluator: two TUM texts (split at the first 0x00 byte, or in the
// middle) with options from the first byte. Bad input may only end in
// io::IoError (parser) or std::invalid_argument (evaluation); anything else,
// a crash or a non-finite statistic of finite poses is a bug. Some inputs
// are also plotted.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "agriloc/eval/metrics.hpp"
#include "agriloc/eval/plot.hpp"
#include "agriloc/eval/report.hpp"
#include "agriloc/io/tum.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::uint8_t flags = data[0];
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  std::size_t cut = text.find('\0');
  if (cut == std::string_view::npos) cut = text.size() / 2;
  std::vector<agriloc::io::TumPose> ref;
  std::vector<agriloc::io::TumPose> est;
  try {
    ref = agriloc::io::parse_tum(text.substr(0, cut), "ref");
    est = agriloc::io::parse_tum(text.substr(std::min(cut + 1, text.size())), "est");
  } catch (const agriloc::io::IoError&) {
    return 0;
  }
  agriloc::eval::EvalOptions o;
  o.align = (flags & 1U) != 0;
  o.delta_unit = (flags & 2U) != 0 ? agriloc::eval::DeltaUnit::kMeters : agriloc::eval::DeltaUnit::kFrames;
  o.delta = 1.0 + static_cast<double>((flags >> 2) & 3U);
  o.max_diff_s = (flags & 16U) != 0 ? 1e9 : 0.01;
  try {
    const agriloc::eval::EvalResult r = agriloc::eval::evaluate(ref, est, o);
    const std::string table = agriloc::eval::format_table({{"x", &r}});
    bool finite = true;
    for (const auto& p : ref) finite = finite && std::abs(p.x) < 1e100 && std::abs(p.y) < 1e100 && std::abs(p.z) < 1e100;
    for (const auto& p : est) finite = finite && std::abs(p.x) < 1e100 && std::abs(p.y) < 1e100 && std::abs(p.z) < 1e100;
    if (finite && (!std::isfinite(r.ape.stats.rmse) || !std::isfinite(r.rpe.stats.rmse))) std::abort();
    if (table.empty()) std::abort();
    if ((flags & 32U) != 0 && agriloc::eval::plot_svg({{"x", &r}}, {}).find("</svg>") == std::string::npos) {
      std::abort();
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
