#pragma once
// Field-robustness runs: simulate a condition (tools/sim), localise over it
// (estimator/localizer) and score every scan against the simulator's truth.
// `agriloc bench-robustness` prints these results as its table; the
// robustness tests assert bounds on the same RunResult.
//
// Definitions:
//   converged   the error stays below kConvergedErrorM for kSustainScans scans
//               in a row; the convergence time/distance is at the first of them
//               (tracking runs: from the start; kidnap: from the kidnap).
//   diverged    after convergence, the error exceeds kDivergedErrorM.
//   confident   the estimator reports kTracking with a translational std below
//               kConfidentStdM; "false confidence" = confident and more than
//               kWrongM wrong.
//   detected    (kidnap) the estimator leaves kTracking, or reports a std above
//               kConfidentStdM, within kDetectWindowS of the kidnap.
//   APE RMSE    over all scans after convergence (to the end, or for kidnap runs
//               after recovery), translation only, no alignment.
// Runs are deterministic for a seed; run_one() is thread-safe for distinct
// arguments (tools run several at once). Not for real-time use (allocates).

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "agriloc/config/config.hpp"
#include "agriloc/localizer/localizer.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::bench {

inline constexpr double kConvergedErrorM = 0.5;
inline constexpr int kSustainScans = 40;  // 1 s at 40 Hz
inline constexpr double kDivergedErrorM = 1.0;
inline constexpr double kConfidentStdM = 0.5;
inline constexpr double kWrongM = 1.0;
inline constexpr double kDetectWindowS = 10.0;

enum class Start : std::uint8_t { kTracking, kGlobal };

/// One field condition: a simulator scenario plus how the localiser starts.
struct Condition {
  std::string name;
  std::string description;
  Start start{Start::kTracking};
  sim::ScenarioOptions scenario{};
  bool kidnap{false};
};

/// The table's conditions (baseline, clutter, dynamic, map-change, slip,
/// drop-scans, kidnap at `kidnap_time_s`, global, global-perfect).
[[nodiscard]] std::vector<Condition> all_conditions(double kidnap_time_s);

/// The condition called `name` from all_conditions(); throws std::invalid_argument if unknown.
[[nodiscard]] Condition condition(const std::string& name, double kidnap_time_s);

struct RunResult {
  bool converged{false};
  bool diverged{false};
  double converge_time_s{0.0};
  double converge_dist_m{0.0};
  double ape_rmse_m{0.0};
  double ape_max_m{0.0};
  std::int64_t scans{0};
  std::int64_t false_confident_scans{0};
  bool detected{false};  ///< kidnap only
  double detect_delay_s{0.0};
  std::int64_t ambiguous_scans{0};
};

/// Called after every scan with the simulator's record and the localiser's output.
using ScanObserver = std::function<void(const sim::ScanRecord&, const localizer::LocalizerOutput&)>;

/// Simulate `cond` for `minutes` with `seed`, localise with `cfg`, score.
/// Tracking starts are drawn 0.5 m / 0.25 rad (1 sigma) off the truth from a
/// seed-local generator. `trace` (optional) receives one CSV line per scan
/// (header: kTraceHeader); `observer` (optional) sees every scan.
[[nodiscard]] RunResult run_one(const Condition& cond, std::uint64_t seed, double minutes,
                                const config::Config& cfg, std::FILE* trace = nullptr,
                                const ScanObserver& observer = {});

inline constexpr const char* kTraceHeader =
    "t_s,true_x,true_y,est_x,est_y,err_m,std_m,amcl_err_m,state,ll_per_beam,w_slow,w_fast,"
    "ndt_fitness,ndt_inliers,cluster_w,particles,ndt_accepted,clusters,second_w,dist_m,search_active,"
    "candidates,lead_nats,conclusive,best_score\n";

}  // namespace agriloc::bench
