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
// validated, dumped and documented with no change here. visit() is the one
// place that states each parameter's type, range, allowed names and the
// rules across fields (ParamVisitor::rule); the rules across sections are at
// the end of Config::visit(). The constructors assert the same visit()
// (assert_params): a file this loader accepts never trips them.
//
// Rules: a missing section or key keeps its compiled default. Everything
// present is checked: unknown sections and keys (with the nearest valid name
// when it is a small edit away), duplicate keys, wrong types (numbers must be
// plain YAML numbers, not quoted strings; booleans are true/false),
// out-of-range values, NaN and infinities, wrong list lengths, unknown
// choices, rules. One pass finds every problem; ConfigError carries them all,
// ordered by line:
//
//   FILE:LINE: key 'amcl.alpha1': value 12 out of range [0, 10] (rotation noise from rotation)
//   FILE:LINE: key 'ndt.overlap_grids': overlap_grids must be 1, 2 or 4 (overlap_grids 3)
//
// Nothing here needs the map or a device.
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

/// Configuration problems; each message names the file, line and key. what()
/// is every problem, one a line, ordered by line.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& problem) : std::runtime_error(problem), problems_{problem} {}
  explicit ConfigError(std::vector<std::string> problems)
      : std::runtime_error(joined(problems)), problems_(std::move(problems)) {}
  /// The problems one by one (at least one).
  [[nodiscard]] const std::vector<std::string>& problems() const noexcept { return problems_; }

 private:
  static std::string joined(const std::vector<std::string>& problems) {
    std::string out;
    for (const auto& p : problems) out += (out.empty() ? "" : "\n") + p;
    return out;
  }
  std::vector<std::string> problems_;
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

  /// What the loader noticed without failing, one line each, for the caller
  /// to print (e.g. a nav2 params file: the node read, the blocks ignored).
  /// Not a parameter: not visited, not dumped.
  std::vector<std::string> notes{};

  /// Visits every section in file order (begin_section(name) ... end_section()).
  void visit(ParamVisitor& v);
};

/// The default location on a robot (installed by the Debian package / CMake install).
inline constexpr const char* kDefaultConfigPath = "/etc/agriloc/agriloc.yaml";

/// Load and validate a YAML file. ConfigError with every problem (see above),
/// including "FILE: cannot open: ..." and "FILE:LINE: YAML syntax error: ...".
///
/// A Nav2 params file (node blocks with ros__parameters) is read as nav2
/// reads it: the `nav2_node` block (also "/NAME" or "NS/NAME") holds
/// nav2_amcl's parameters, with nav2's names, value formats and defaults, and
/// sets amcl.semantics nav2; `/**` blocks apply their nav2_amcl parameters
/// under it; an `agriloc` block holds agriloc sections (as in agriloc.yaml)
/// for what nav2 has no name for; other nodes' blocks are ignored and named in
/// one Config::notes line. Messages name the nav2 keys
/// ("FILE:LINE: key 'amcl.ros__parameters.pf_err': ..."). The mapping is in
/// docs/configuration.md, "nav2 params files".
[[nodiscard]] Config load_config(const std::string& path, std::string_view nav2_node = "amcl");

/// The same over YAML text; `source` names it in messages.
[[nodiscard]] Config load_config_text(std::string_view yaml, const std::string& source,
                                      std::string_view nav2_node = "amcl");

/// Check a programmatically built Config: ranges, choices, NaN and every rule
/// of the visit() functions. Throws ConfigError "config: key '...': ..." with
/// every problem. `agriloc config --print-defaults` lists the rules ("# rule:").
void validate(Config& config);

/// The whole configuration as YAML, one commented line per parameter (help,
/// unit, allowed range), sections in file order. load_config_text(dump_config(c))
/// gives back exactly c. config/agriloc.yaml is dump_config(Config{}).
[[nodiscard]] std::string dump_config(const Config& config);

/// Every parameter as "section.key" (lists once, without indices), file order.
[[nodiscard]] std::vector<std::string> config_keys();

/// Levenshtein edit distance (insertions, deletions, substitutions).
[[nodiscard]] std::size_t edit_distance(std::string_view a, std::string_view b);
/// The candidate closest to `name` by edit distance (first on ties), if it is
/// within max_suggestion_distance(name); "" otherwise (no far-fetched "did you mean").
[[nodiscard]] std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates);
/// The largest edit distance nearest_name() suggests across: max(2, length / 3).
[[nodiscard]] std::size_t max_suggestion_distance(std::string_view name);

}  // namespace agriloc::config
