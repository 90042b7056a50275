#pragma once
// The agriloc configuration: one YAML file, one section per component.
//
//   laser:     LaserParams                  (estimator/core)
//   amcl:      amcl::AmclParams             (estimator/amcl; nav2_amcl names)
//   ndt:       ndt::NdtParams               (estimator/ndt)
//   localizer: localizer::LocalizerParams   (estimator/localizer)
//   scip:      scip::ScipParams             (drivers/scip)
//   can:       can::CanParams               (drivers/can)
//   daemon:    runtime::RuntimeParams       (platform/runtime)
//   dds:       dds::DdsParams               (platform/dds)
//   map:       io::MapParams                (platform/io)
//   log:       io::LogParams                (platform/io)
//
// The loader knows no field names: it walks each component's visit() (see
// agriloc/core/params.hpp), so a field added to a *_params.hpp is accepted,
// validated, dumped and documented with no change here. Only the cross-field
// checks in validate() name fields.
//
// Rules: a missing section or key keeps its compiled default. Everything
// present is checked: unknown sections and keys (with the nearest valid name),
// duplicate keys, wrong types (numbers must be plain YAML numbers, not quoted
// strings; booleans are true/false), out-of-range values, NaN and infinities,
// wrong list lengths, unknown choices, cross-field constraints. The first
// problem throws ConfigError:
//
//   FILE:LINE: key 'amcl.alpha1': value 12 out of range [0, 10] (rotation noise from rotation)
//
// All of this runs at start-up (allocates, throws); nothing here is real-time.
// Thread rules: none (pure functions over values).

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/amcl/amcl_params.hpp"
#include "agriloc/can/can_params.hpp"
#include "agriloc/core/laser_params.hpp"
#include "agriloc/core/params.hpp"
#include "agriloc/dds/dds_params.hpp"
#include "agriloc/io/io_params.hpp"
#include "agriloc/localizer/localizer_params.hpp"
#include "agriloc/ndt/ndt_params.hpp"
#include "agriloc/runtime/runtime_params.hpp"
#include "agriloc/scip/scip_params.hpp"

namespace agriloc::config {

/// Any configuration problem; the message names the file, line and key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Every parameter of agriloc, defaults = compiled defaults of each struct.
struct Config {
  LaserParams laser{};
  amcl::AmclParams amcl{};
  ndt::NdtParams ndt{};
  localizer::LocalizerParams localizer{};
  scip::ScipParams scip{};
  can::CanParams can{};
  runtime::RuntimeParams daemon{};
  dds::DdsParams dds{};
  io::MapParams map{};
  io::LogParams log{};

  /// Visits every section in file order (begin_section(name) ... end_section()).
  void visit(ParamVisitor& v);
};

/// The default location on a robot (installed by the Debian package / CMake install).
inline constexpr const char* kDefaultConfigPath = "/etc/agriloc/agriloc.yaml";

/// Load and validate a YAML file. ConfigError on any problem (see above),
/// including "FILE: cannot open: ..." and "FILE:LINE: YAML syntax error: ...".
[[nodiscard]] Config load_config(const std::string& path);

/// The same over YAML text; `source` names it in messages.
[[nodiscard]] Config load_config_text(std::string_view yaml, const std::string& source);

/// Check a programmatically built Config: ranges, choices, NaN, and the
/// cross-field rules below. Throws ConfigError "config: key '...': ...".
/// Cross-field rules: amcl.min_particles <= amcl.max_particles;
/// amcl z weights of the chosen laser_model_type sum to > 0;
/// amcl.laser_min_range < amcl.laser_max_range when both are set (> 0);
/// scip.start_step <= scip.end_step; laser.angle_min_rad < laser.angle_max_rad;
/// laser.range_min_m < laser.range_max_m.
void validate(Config& config);

/// The whole configuration as YAML, one commented line per parameter (help,
/// unit, allowed range), sections in file order. load_config_text(dump_config(c))
/// gives back exactly c. config/agriloc.yaml is dump_config(Config{}).
[[nodiscard]] std::string dump_config(const Config& config);

/// Every parameter as "section.key" (lists once, without indices), file order.
[[nodiscard]] std::vector<std::string> config_keys();

/// Levenshtein edit distance (insertions, deletions, substitutions).
[[nodiscard]] std::size_t edit_distance(std::string_view a, std::string_view b);
/// The candidate closest to `name` by edit distance (first on ties); "" if none.
[[nodiscard]] std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates);

}  // namespace agriloc::config
