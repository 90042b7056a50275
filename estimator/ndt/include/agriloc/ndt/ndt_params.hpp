#pragma once
// 2D NDT scan-to-map registration parameters. Defaults are the paper's (§III.E).
// Owner: estimator/ndt (issue 4). Keep visit() in sync with the fields.

#include <cstdint>

#include "agriloc/core/params.hpp"

namespace agriloc::ndt {

struct NdtParams {
  double resolution_m{2.0};              ///< NDT cell size
  double step_size{0.1};                 ///< maximum Newton step [m / rad]
  double transformation_epsilon{0.01};   ///< convergence on the step norm
  double fitness_score_threshold{2.0};   ///< accept when fitness score below this
  std::int64_t max_iterations{30};
  std::int64_t max_points{500};          ///< scan points used per registration

  void visit(ParamVisitor& v) {
    v.real("resolution_m", resolution_m, 0.1, 20.0, "NDT cell size [m]");
    v.real("step_size", step_size, 1e-4, 10.0, "maximum step per Newton iteration [m, rad]");
    v.real("transformation_epsilon", transformation_epsilon, 1e-9, 1.0,
           "stop when the step is smaller than this");
    v.real("fitness_score_threshold", fitness_score_threshold, 0.0, 1000.0,
           "accept the registration when the fitness score is below this [m^2]");
    v.integer("max_iterations", max_iterations, 1, 1000, "Newton iteration cap");
    v.integer("max_points", max_points, 10, 1081, "scan points used per registration");
  }
};

}  // namespace agriloc::ndt
