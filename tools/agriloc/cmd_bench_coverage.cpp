// agriloc bench-coverage: is the published covariance calibrated?
//
// Two inputs: a covariance sidecar written by `agriloc replay --cov-out`
// against a reference trajectory (any log: simulator worlds, MIT CSAIL), or
// the field conditions of bench-robustness simulated and localised in
// process. Definitions in tools/bench/include/agriloc/bench/coverage.hpp.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "agriloc/bench/coverage.hpp"
#include "agriloc/bench/robustness.hpp"
#include "agriloc/config/config.hpp"
#include "agriloc/io/tum.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc bench-coverage --gt GT.tum --cov EST.cov [options]
       agriloc bench-coverage --conditions a,b,... [--seeds N] [options]

Scores the published covariance against the truth: mean NEES (2 when
calibrated), the share of scans whose true position lies inside the published
95 % and 99 % ellipses, yaw inside its 95 % interval, the median published
position std and the RMSE. Calibrated: 95 % coverage in [0.90, 0.98], 99 %
coverage >= 0.97, median std <= 3 x RMSE (the verdict column).

file mode:
  --gt FILE          reference trajectory (TUM)
  --cov FILE         covariance sidecar from `agriloc replay --cov-out`
  --max-diff S       association tolerance [s] (default 0.01)
  --first-s S        only scans within S seconds of the first one (default: all)
  --skip-s S         ignore the first S seconds (default 0)
  --ref-std M        the reference's own position error std per axis [m]
                     (default 0: exact); added to the published covariance
                     when scoring a reference that is not the truth
simulated mode (the bench-robustness conditions, ideal world):
  --conditions LIST  e.g. baseline,clutter,slip,kidnap,global-perfect
  --seeds N          seeds 1..N (default 3), --first-seed S
  --minutes M        per run (default 2)
  --kidnap-time T    kidnap at T s (default 60)
common:
  --config FILE      agriloc.yaml (default: built-in defaults)
  --label NAME       row label (file mode; default the sidecar's name)
  --markdown         print a Markdown table row set
)";

void print_header(bool md) {
  if (md) {
    std::puts("| run | scans | NEES | in 95 % | in 99 % | yaw in 95 % | median std [m] | RMSE [m] | max err [m] | calibrated |");
    std::puts("|---|---|---|---|---|---|---|---|---|---|");
  } else {
    std::printf("%-28s %7s %8s %8s %8s %8s %10s %9s %9s %s\n", "run", "scans", "NEES", "in95", "in99", "yaw95",
                "med_std_m", "rmse_m", "max_m", "calibrated");
  }
}

void print_row(const std::string& label, const bench::CoverageResult& r, bool md) {
  const char* verdict = r.calibrated() ? "yes" : "NO";
  if (md) {
    std::printf("| %s | %lld | %.2f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s |\n", label.c_str(),
                static_cast<long long>(r.scans), r.nees_mean, r.in95, r.in99, r.yaw_in95, r.median_std_m, r.rmse_m,
                r.max_err_m, verdict);
  } else {
    std::printf("%-28s %7lld %8.2f %8.3f %8.3f %8.3f %10.3f %9.3f %9.3f %s\n", label.c_str(),
                static_cast<long long>(r.scans), r.nees_mean, r.in95, r.in99, r.yaw_in95, r.median_std_m, r.rmse_m,
                r.max_err_m, verdict);
  }
}

}  // namespace

int cmd_bench_coverage(int argc, char** argv) {
  cli::Cli cli("agriloc bench-coverage", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const auto gt_path = cli.optional("--gt");
  const auto cov_path = cli.optional("--cov");
  const double max_diff = cli.real("--max-diff", 0.01);
  const double first_s = cli.real("--first-s", -1.0);
  const double skip_s = cli.real("--skip-s", 0.0);
  const double ref_std = cli.real("--ref-std", 0.0);
  const auto conditions = cli.optional("--conditions");
  const std::int64_t seeds = cli.integer("--seeds", 3);
  const std::int64_t first_seed = cli.integer("--first-seed", 1);
  const double minutes = cli.real("--minutes", 2.0);
  const double kidnap_time = cli.real("--kidnap-time", 60.0);
  const auto config_path = cli.optional("--config");
  const auto label = cli.optional("--label");
  const bool md = cli.flag("--markdown");
  cli.finish();

  if (conditions.has_value() == (gt_path.has_value() || cov_path.has_value())) {
    throw cli::CliError("agriloc bench-coverage: give either --gt and --cov, or --conditions");
  }
  if (!conditions && !(gt_path && cov_path)) throw cli::CliError("agriloc bench-coverage: give both --gt and --cov");
  if (!(ref_std >= 0.0)) throw cli::CliError("agriloc bench-coverage: --ref-std must be >= 0");
  if (!(max_diff > 0.0)) throw cli::CliError("agriloc bench-coverage: --max-diff must be > 0");
  if (seeds < 1) throw cli::CliError("agriloc bench-coverage: --seeds must be >= 1");
  const config::Config cfg = config_path ? config::load_config(*config_path) : config::Config{};

  print_header(md);
  if (gt_path) {
    const std::vector<io::TumPose> gt = io::read_tum(*gt_path);
    const std::vector<bench::CovRecord> est = bench::read_cov_records(*cov_path);
    if (gt.empty() || est.empty()) throw std::runtime_error(*cov_path + " / " + *gt_path + ": no poses");
    bench::Coverage cov;
    const StampNs tol = static_cast<StampNs>(max_diff * 1e9);
    const StampNs t0 = est.front().stamp_ns;
    for (const bench::CovRecord& r : est) {
      const double since = 1e-9 * static_cast<double>(r.stamp_ns - t0);
      if (since < skip_s || (first_s >= 0.0 && since > first_s)) continue;
      if (r.state == LocalizationState::kUninitialized) continue;
      const auto it = std::lower_bound(gt.begin(), gt.end(), r.stamp_ns,
                                       [](const io::TumPose& p, StampNs s) { return p.stamp_ns < s; });
      const io::TumPose* best = nullptr;
      if (it != gt.end()) best = &*it;
      if (it != gt.begin() && (best == nullptr || r.stamp_ns - (it - 1)->stamp_ns < best->stamp_ns - r.stamp_ns)) {
        best = &*(it - 1);
      }
      if (best == nullptr || std::llabs(best->stamp_ns - r.stamp_ns) > tol) continue;
      Cov3 c = r.cov;
      c[0] += ref_std * ref_std;
      c[4] += ref_std * ref_std;
      cov.add(best->pose(), r.map_T_base, c);
    }
    if (cov.size() == 0) throw std::runtime_error(*cov_path + ": no scan within --max-diff of a reference pose");
    print_row(label.value_or(*cov_path), cov.result(), md);
    return 0;
  }

  std::vector<std::string> names;
  {
    std::string cur;
    for (char c : *conditions + ",") {
      if (c == ',') {
        if (!cur.empty()) names.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
  }
  bool all_ok = true;
  bench::Coverage total;
  for (const std::string& name : names) {
    const bench::Condition cond = bench::condition(name, kidnap_time);
    bench::Coverage per;
    for (std::int64_t s = first_seed; s < first_seed + seeds; ++s) {
      (void)bench::run_one(cond, static_cast<std::uint64_t>(s), minutes, cfg, nullptr,
                           [&](const sim::ScanRecord& rec, const localizer::LocalizerOutput& out) {
                             if (out.pose.estimate.state == LocalizationState::kUninitialized) return;
                             per.add(rec.map_T_base, out.pose.estimate.map_T_base, out.pose.estimate.cov);
                             total.add(rec.map_T_base, out.pose.estimate.map_T_base, out.pose.estimate.cov);
                           });
    }
    const bench::CoverageResult r = per.result();
    all_ok = all_ok && r.calibrated();
    print_row(name, r, md);
  }
  if (names.size() > 1) print_row("all", total.result(), md);
  return all_ok ? 0 : 1;
}

}  // namespace agriloc::tools
