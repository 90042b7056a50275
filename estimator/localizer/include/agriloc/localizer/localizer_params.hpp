#pragma once
// The AMCL+NDT loop. Owner: estimator/localizer (issue 4). Keep visit() in sync.

#include <string>

#include "agriloc/core/params.hpp"

namespace agriloc::localizer {

struct LocalizerParams {
  std::string mode{"amcl-ndt"};  ///< "amcl" or "amcl-ndt"

  void visit(ParamVisitor& v) {
    v.choice("mode", mode, {"amcl", "amcl-ndt"}, "estimator pipeline");
  }
};

}  // namespace agriloc::localizer
