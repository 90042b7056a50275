#pragma once
// Printing APE/RPE results in the layout of the paper's Table III:
//
//   Result [m]      APE AMCL  APE AMCL+NDT    RPE AMCL  RPE AMCL+NDT
//   Max               0.7000        1.1200      4.9400        4.8000
//   Mean ...  Median ...  Min ...  RMSE ...  SSE ...  Std ...
//
// With one estimate the columns are just "APE" and "RPE". A header line states
// the definitions used (alignment, delta, number of pairs). Pure functions
// returning text; offline code, allocates freely.

#include <string>
#include <vector>

#include "agriloc/eval/metrics.hpp"

namespace agriloc::eval {

struct LabelledResult {
  std::string label;  ///< e.g. "AMCL"; may be empty for a single estimate
  const EvalResult* result{nullptr};
};

/// Table III layout for one or more results (columns: APE of each, then RPE
/// of each), values with `decimals` decimals.
[[nodiscard]] std::string format_table(const std::vector<LabelledResult>& results, int decimals = 4);

/// The AMCL vs AMCL+NDT comparison of the paper (four columns).
[[nodiscard]] std::string compare_table(const EvalResult& a, const EvalResult& b,
                                        const std::string& label_a = "AMCL",
                                        const std::string& label_b = "AMCL+NDT", int decimals = 4);

/// Machine-readable: {"results":[{"label":..,"ape":{"max":..,...},"rpe":{...},
/// "pairs":{..},"options":{..}}]} with full double precision.
[[nodiscard]] std::string format_json(const std::vector<LabelledResult>& results);

}  // namespace agriloc::eval
