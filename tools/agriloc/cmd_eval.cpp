// agriloc eval: APE/RPE of TUM trajectories against ground truth, as evo 1.x.
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "agriloc/eval/metrics.hpp"
#include "agriloc/eval/plot.hpp"
#include "agriloc/eval/report.hpp"
#include "agriloc/io/map_loader.hpp"
#include "agriloc/io/tum.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc eval --gt GT.tum --est EST.tum [options]

APE and RPE (translation parts) of EST against the ground truth GT, with evo 1.x's
definitions: nearest-stamp association within --max-diff (iterating the shorter
trajectory), optional SE(3) Umeyama alignment of the estimate's positions, RPE on
consecutive pairs chosen on the estimate. Prints max, mean, median, min, rmse, sse,
std in the layout of Table III of the paper.

options:
  --gt FILE             reference trajectory (TUM)
  --est FILE            estimated trajectory (TUM)
  --est2 FILE           a second estimate: side-by-side comparison (e.g. AMCL vs AMCL+NDT)
  --labels A[,B]        column labels (default: the file names)
  --align               SE(3) Umeyama alignment (no scale), as evo's --align
  --delta D             RPE delta (default 1)
  --delta-unit f|m      RPE delta in frames (default, as evo) or metres of path
  --max-diff S          association tolerance [s] (default 0.01, as evo)
  --decimals N          decimals in the table (default 4)
  --json                machine-readable output instead of the table
  --plot OUT.svg        trajectories coloured by APE and RPE (paper Fig. 4/5)
  --map MAP.yaml        map_server map drawn under the plot
)";

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

}  // namespace

int cmd_eval(int argc, char** argv) {
  cli::Cli cli("agriloc eval", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const std::string gt_path = cli.required("--gt", "GT.tum");
  const std::string est_path = cli.required("--est", "EST.tum");
  const auto est2_path = cli.optional("--est2");
  const auto labels_opt = cli.optional("--labels");
  eval::EvalOptions o;
  o.align = cli.flag("--align");
  o.delta = cli.real("--delta", 1.0);
  const std::string unit = cli.string("--delta-unit", "f");
  if (unit != "f" && unit != "m") throw cli::CliError("agriloc eval: --delta-unit must be 'f' or 'm', got '" + unit + "'");
  o.delta_unit = unit == "m" ? eval::DeltaUnit::kMeters : eval::DeltaUnit::kFrames;
  o.max_diff_s = cli.real("--max-diff", 0.01);
  if (!(o.max_diff_s >= 0.0)) throw cli::CliError("agriloc eval: --max-diff must be >= 0");
  const std::int64_t decimals = cli.integer("--decimals", 4);
  if (decimals < 0 || decimals > 12) throw cli::CliError("agriloc eval: --decimals must be in [0, 12]");
  const bool json = cli.flag("--json");
  const auto plot_path = cli.optional("--plot");
  const auto map_path = cli.optional("--map");
  cli.finish();

  std::vector<std::string> paths{est_path};
  if (est2_path) paths.push_back(*est2_path);
  std::vector<std::string> labels;
  if (labels_opt) {
    labels = split(*labels_opt);
    if (labels.size() != paths.size()) {
      throw cli::CliError("agriloc eval: --labels needs " + std::to_string(paths.size()) + " comma-separated labels");
    }
  } else {
    for (const std::string& p : paths) labels.push_back(paths.size() == 1 ? "" : std::filesystem::path(p).stem().string());
  }

  const std::vector<io::TumPose> gt = io::read_tum(gt_path);
  std::vector<eval::EvalResult> results;
  for (const std::string& p : paths) {
    const std::vector<io::TumPose> est = io::read_tum(p);
    try {
      results.push_back(eval::evaluate(gt, est, o));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(gt_path + " vs " + p + ": " + e.what());
    }
  }
  std::vector<eval::LabelledResult> lr;
  for (std::size_t i = 0; i < results.size(); ++i) lr.push_back({labels[i], &results[i]});
  if (json) {
    std::fputs(eval::format_json(lr).c_str(), stdout);
  } else {
    std::fputs(eval::format_table(lr, static_cast<int>(decimals)).c_str(), stdout);
  }
  if (plot_path) {
    OccupancyGrid map;
    eval::PlotOptions po;
    if (map_path) {
      map = io::load_map(*map_path, 100'000'000);
      po.map = &map;
    }
    po.title = "agriloc eval: " + std::filesystem::path(gt_path).filename().string();
    eval::write_plot(*plot_path, lr, po);
    if (!json) std::printf("plot written to %s\n", plot_path->c_str());
  }
  return 0;
}

}  // namespace agriloc::tools
