#pragma once
// Internal to agriloc_config: reading a Nav2 params file (node blocks with
// ros__parameters) as an agriloc configuration. The nav2_amcl block is
// translated into agriloc-form sections (YAML nodes, the user's value nodes
// kept so their lines stay right) that the ordinary loader then checks, so a
// nav2 file gets exactly the agriloc checks, all in one pass.
//
// The table of nav2 names (config_nav2.cpp) is the one place that says what
// each nav2_amcl parameter becomes; docs/configuration.md "nav2 params files"
// is written from it.

#include <yaml-cpp/yaml.h>

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "config_detail.hpp"

namespace agriloc::config::detail {

/// A nav2 params file: a map whose values include a map with ros__parameters.
[[nodiscard]] bool is_nav2_params(const YAML::Node& root);

struct Nav2Translation {
  YAML::Node root;                           ///< agriloc-form sections
  std::map<std::string, int> lines;          ///< agriloc key path -> line of the nav2 key
  std::map<std::string, std::string> names;  ///< agriloc key path -> name shown in messages
  std::string passthrough_prefix;            ///< shown before agriloc paths of the agriloc block
  std::vector<Fault> faults;                 ///< problems of the nav2 layer itself
  std::vector<std::string> notes;            ///< what was ignored or differs, once each
};

/// Translate the `node` block (and `/**` wildcard blocks) of a nav2 params
/// file; the `agriloc` node block, if any, holds agriloc-form sections.
[[nodiscard]] Nav2Translation translate_nav2(const YAML::Node& root, const std::string& source,
                                             std::string_view node);

/// nav2_amcl's parameter names (for suggestions and the docs test).
[[nodiscard]] std::vector<std::string> nav2_amcl_names();

}  // namespace agriloc::config::detail
