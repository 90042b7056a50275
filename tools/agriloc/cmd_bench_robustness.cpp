// agriloc bench-robustness: the field-robustness table over seeds and conditions.
//
// For each condition and seed, bench::run_one() simulates a run, localises
// and scores it (tools/bench/include/agriloc/bench/robustness.hpp has the
// definitions); this command runs the jobs and prints the table.
// Runs are independent and deterministic (fixed seeds); --jobs runs several
// at once.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "agriloc/bench/robustness.hpp"
#include "agriloc/config/config.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

using bench::Condition;
using bench::RunResult;

struct Job {
  const Condition* condition{nullptr};
  std::uint64_t seed{0};
  RunResult result{};
  std::string error;
};

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string fmt(double v, const char* f = "%.3f") {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

void usage() {
  std::puts(
      "usage: agriloc bench-robustness [--seeds N] [--first-seed S] [--minutes M] [--jobs J]\n"
      "                                [--conditions a,b,...] [--config FILE] [--mode amcl|amcl-ndt]\n"
      "                                [--kidnap-time T] [--markdown OUT.md] [--json OUT.json]\n"
      "                                [--trace OUT.csv]\n"
      "Simulates each field condition for N seeds (default 10, minutes 2), localises, and prints\n"
      "convergence rate, time/distance to converge or recover, APE RMSE after convergence and the\n"
      "false-confidence rate. Conditions: baseline clutter dynamic map-change slip drop-scans kidnap\n"
      "global global-perfect (default: all). --trace writes a per-scan CSV of the first run only.");
}

}  // namespace

int cmd_bench_robustness(int argc, char** argv) {
  cli::Cli cli("agriloc bench-robustness", argc, argv);
  if (cli.help()) {
    usage();
    return 0;
  }
  const auto seeds = cli.integer("--seeds", 10);
  const auto first_seed = cli.integer("--first-seed", 1);
  const double minutes = cli.real("--minutes", 2.0);
  const auto jobs_n = cli.integer("--jobs", static_cast<std::int64_t>(std::max(1u, std::thread::hardware_concurrency())));
  const double kidnap_time = cli.real("--kidnap-time", 50.0);
  const auto only = cli.optional("--conditions");
  const auto config_path = cli.optional("--config");
  const auto mode = cli.optional("--mode");
  const auto markdown = cli.optional("--markdown");
  const auto json = cli.optional("--json");
  const auto trace_path = cli.optional("--trace");
  cli.finish();
  if (seeds < 1 || seeds > 1000) throw cli::CliError("agriloc bench-robustness: --seeds must be in [1, 1000]");
  if (minutes <= 0.0 || minutes > 60.0) throw cli::CliError("agriloc bench-robustness: --minutes must be in (0, 60]");
  if (jobs_n < 1 || jobs_n > 64) throw cli::CliError("agriloc bench-robustness: --jobs must be in [1, 64]");
  if (kidnap_time <= 0.0 || kidnap_time >= minutes * 60.0) {
    throw cli::CliError("agriloc bench-robustness: --kidnap-time must be inside the run");
  }

  config::Config cfg = config_path ? config::load_config(*config_path) : config::Config{};
  if (mode) {
    const auto m = parse_name<localizer::Mode>(*mode);
    if (!m) throw cli::CliError("agriloc bench-robustness: --mode must be amcl or amcl-ndt");
    cfg.localizer.mode = *m;
  }

  std::vector<Condition> conditions = bench::all_conditions(kidnap_time);
  if (only) {
    std::vector<Condition> picked;
    std::stringstream ss(*only);
    std::string name;
    while (std::getline(ss, name, ',')) {
      auto it = std::find_if(conditions.begin(), conditions.end(), [&](const Condition& c) { return c.name == name; });
      if (it == conditions.end()) throw cli::CliError("agriloc bench-robustness: unknown condition '" + name + "'");
      picked.push_back(*it);
    }
    conditions = std::move(picked);
  }

  std::vector<Job> jobs;
  for (const auto& c : conditions) {
    for (std::int64_t s = 0; s < seeds; ++s) {
      Job j;
      j.condition = &c;
      j.seed = static_cast<std::uint64_t>(first_seed + s);
      jobs.push_back(j);
    }
  }
  // --trace: per-scan CSV of the first job only (debugging a condition).
  std::FILE* trace = nullptr;
  if (trace_path) {
    trace = std::fopen(trace_path->c_str(), "w");
    if (trace == nullptr) throw std::runtime_error("cannot write " + *trace_path);
    std::fputs(bench::kTraceHeader, trace);
    jobs.resize(1);
  }
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex print_mu;
  auto worker = [&]() {
    for (std::size_t k = next++; k < jobs.size(); k = next++) {
      Job& j = jobs[k];
      try {
        j.result = bench::run_one(*j.condition, j.seed, minutes, cfg, trace);
      } catch (const std::exception& e) {
        j.error = e.what();
      }
      const std::size_t d = ++done;
      std::lock_guard<std::mutex> lock(print_mu);
      std::fprintf(stderr, "[%zu/%zu] %-15s seed %-4llu %s conv=%d t=%.1fs d=%.1fm rmse=%.3f fc=%lld%s\n", d,
                   jobs.size(), j.condition->name.c_str(), static_cast<unsigned long long>(j.seed),
                   j.error.empty() ? "" : j.error.c_str(), j.result.converged ? 1 : 0, j.result.converge_time_s,
                   j.result.converge_dist_m, j.result.ape_rmse_m,
                   static_cast<long long>(j.result.false_confident_scans),
                   j.condition->kidnap ? (j.result.detected ? " detected" : " NOT detected") : "");
    }
  };
  std::vector<std::thread> pool;
  for (std::int64_t t = 0; t < jobs_n; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (trace != nullptr) std::fclose(trace);

  std::ostringstream md;
  md << "| condition | runs | converged | diverged | time to converge/recover (median) "
        "| distance (median) | APE RMSE after convergence (mean / worst) | false confidence: runs (scans) "
        "| kidnap detected |\n";
  md << "|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream js;
  js << "{\"seeds\": " << seeds << ", \"minutes\": " << minutes << ", \"mode\": \"" << name_of(cfg.localizer.mode)
     << "\", \"conditions\": [";
  bool any_error = false;
  for (std::size_t ci = 0; ci < conditions.size(); ++ci) {
    const Condition& c = conditions[ci];
    int n = 0, conv = 0, div = 0, fc_runs = 0, det = 0;
    std::int64_t fc_scans = 0, scans = 0;
    std::vector<double> times, dists, rmses;
    for (const auto& j : jobs) {
      if (j.condition->name != c.name) continue;
      if (!j.error.empty()) {
        any_error = true;
        std::fprintf(stderr, "agriloc bench-robustness: %s seed %llu failed: %s\n", c.name.c_str(),
                     static_cast<unsigned long long>(j.seed), j.error.c_str());
        continue;
      }
      ++n;
      const RunResult& r = j.result;
      scans += r.scans;
      fc_scans += r.false_confident_scans;
      if (r.false_confident_scans > 0) ++fc_runs;
      if (r.detected) ++det;
      if (r.converged) {
        ++conv;
        times.push_back(r.converge_time_s);
        dists.push_back(r.converge_dist_m);
        rmses.push_back(r.ape_rmse_m);
        if (r.diverged) ++div;
      }
    }
    double mean_rmse = std::nan("");
    double worst_rmse = std::nan("");
    if (!rmses.empty()) {
      mean_rmse = 0.0;
      for (double v : rmses) mean_rmse += v;
      mean_rmse /= static_cast<double>(rmses.size());
      worst_rmse = *std::max_element(rmses.begin(), rmses.end());
    }
    const double fc_scan_rate = scans > 0 ? static_cast<double>(fc_scans) / static_cast<double>(scans) : 0.0;
    md << "| " << c.name << " | " << n << " | " << conv << "/" << n << " | " << div << "/" << conv << " | "
       << fmt(median(times), "%.1f s") << " | " << fmt(median(dists), "%.1f m") << " | "
       << fmt(mean_rmse) << " / " << fmt(worst_rmse) << " m | " << fc_runs << "/" << n << " ("
       << fmt(100.0 * fc_scan_rate, "%.2f %%") << ") | "
       << (c.kidnap ? std::to_string(det) + "/" + std::to_string(n) : std::string("-")) << " |\n";
    js << (ci ? ", " : "") << "{\"name\": \"" << c.name << "\", \"runs\": " << n << ", \"converged\": " << conv
       << ", \"diverged\": " << div << ", \"median_time_s\": " << fmt(median(times), "%.3f")
       << ", \"median_distance_m\": " << fmt(median(dists), "%.3f") << ", \"mean_ape_rmse_m\": "
       << fmt(mean_rmse, "%.4f") << ", \"worst_ape_rmse_m\": " << fmt(worst_rmse, "%.4f")
       << ", \"false_confident_runs\": " << fc_runs << ", \"false_confident_scan_rate\": " << fc_scan_rate
       << ", \"kidnap_detected\": " << det << "}";
  }
  js << "]}\n";
  std::printf("agriloc bench-robustness: %lld seeds x %zu conditions, %.1f min each, mode %s\n\n",
              static_cast<long long>(seeds), conditions.size(), minutes, name_of(cfg.localizer.mode).data());
  std::fputs(md.str().c_str(), stdout);
  for (const auto& c : conditions) std::printf("- %s: %s\n", c.name.c_str(), c.description.c_str());
  if (markdown) {
    std::ofstream f(*markdown);
    f << md.str();
    if (!f) throw std::runtime_error("cannot write " + *markdown);
  }
  if (json) {
    std::ofstream f(*json);
    f << js.str();
    if (!f) throw std::runtime_error("cannot write " + *json);
  }
  return any_error ? 1 : 0;
}

}  // namespace agriloc::tools
