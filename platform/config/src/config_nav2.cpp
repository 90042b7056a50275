// Nav2 params files: the nav2_amcl block translated into agriloc sections.
#include "config_nav2.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <set>

namespace agriloc::config::detail {

namespace {

constexpr std::string_view kParams = "ros__parameters";
constexpr int kMaxNamespaceDepth = 4;

/// What a nav2_amcl parameter becomes.
enum class Kind : std::uint8_t {
  kCopy,        ///< same value, at `target`
  kRange,       ///< laser_{min,max}_range: <= 0 means the sensor's (agriloc: -1)
  kRate,        ///< save_pose_rate: < 0 disables (agriloc: 0)
  kRobotModel,  ///< plugin names -> differential / omnidirectional
  kTopic,       ///< copied when this build has the DDS input, noted otherwise
  kPose,        ///< initial_pose.{x, y, yaw} -> daemon.initial_pose[i]
  kPoseZ,       ///< initial_pose.z: a number, unused (2D)
  kInitFlag,    ///< set_initial_pose / always_reset_initial_pose -> daemon.initialize_at_saved_pose
  kNoEffect,    ///< accepted, noted once
};

struct Nav2Key {
  std::string_view name;
  Kind kind;
  std::string_view target;        ///< agriloc "section.key" ("" for kNoEffect / flags)
  std::string_view nav2_default;  ///< nav2_amcl's default, used when the file leaves it out
};

// nav2_amcl's parameters (amcl_node.cpp) with nav2's defaults. Every name a
// nav2 file may give; docs/configuration.md "nav2 params files" mirrors it.
constexpr std::array kKeys{
    Nav2Key{"alpha1", Kind::kCopy, "amcl.alpha1", "0.2"},
    Nav2Key{"alpha2", Kind::kCopy, "amcl.alpha2", "0.2"},
    Nav2Key{"alpha3", Kind::kCopy, "amcl.alpha3", "0.2"},
    Nav2Key{"alpha4", Kind::kCopy, "amcl.alpha4", "0.2"},
    Nav2Key{"alpha5", Kind::kCopy, "amcl.alpha5", "0.2"},
    Nav2Key{"base_frame_id", Kind::kCopy, "dds.base_frame_id", "base_footprint"},
    Nav2Key{"beam_skip_distance", Kind::kCopy, "amcl.beam_skip_distance", "0.5"},
    Nav2Key{"beam_skip_error_threshold", Kind::kCopy, "amcl.beam_skip_error_threshold", "0.9"},
    Nav2Key{"beam_skip_threshold", Kind::kCopy, "amcl.beam_skip_threshold", "0.3"},
    Nav2Key{"do_beamskip", Kind::kCopy, "amcl.do_beamskip", "false"},
    Nav2Key{"global_frame_id", Kind::kCopy, "dds.global_frame_id", "map"},
    Nav2Key{"lambda_short", Kind::kCopy, "amcl.lambda_short", "0.1"},
    Nav2Key{"laser_likelihood_max_dist", Kind::kCopy, "amcl.laser_likelihood_max_dist", "2.0"},
    Nav2Key{"laser_max_range", Kind::kRange, "amcl.laser_max_range", "100.0"},
    Nav2Key{"laser_min_range", Kind::kRange, "amcl.laser_min_range", "-1.0"},
    Nav2Key{"laser_model_type", Kind::kCopy, "amcl.laser_model_type", "likelihood_field"},
    Nav2Key{"max_beams", Kind::kCopy, "amcl.max_beams", "60"},
    Nav2Key{"max_particles", Kind::kCopy, "amcl.max_particles", "2000"},
    Nav2Key{"min_particles", Kind::kCopy, "amcl.min_particles", "500"},
    Nav2Key{"odom_frame_id", Kind::kCopy, "dds.odom_frame_id", "odom"},
    Nav2Key{"pf_err", Kind::kCopy, "amcl.pf_err", "0.05"},
    Nav2Key{"pf_z", Kind::kCopy, "amcl.pf_z", "0.99"},
    Nav2Key{"recovery_alpha_fast", Kind::kCopy, "amcl.recovery_alpha_fast", "0.0"},
    Nav2Key{"recovery_alpha_slow", Kind::kCopy, "amcl.recovery_alpha_slow", "0.0"},
    Nav2Key{"resample_interval", Kind::kCopy, "amcl.resample_interval", "1"},
    Nav2Key{"robot_model_type", Kind::kRobotModel, "amcl.robot_model_type", "nav2_amcl::DifferentialMotionModel"},
    Nav2Key{"save_pose_rate", Kind::kRate, "daemon.save_pose_rate_hz", "0.5"},
    Nav2Key{"sigma_hit", Kind::kCopy, "amcl.sigma_hit", "0.2"},
    Nav2Key{"tf_broadcast", Kind::kCopy, "dds.tf_broadcast", "true"},
    Nav2Key{"transform_tolerance", Kind::kCopy, "dds.transform_tolerance_s", "1.0"},
    Nav2Key{"update_min_a", Kind::kCopy, "amcl.update_min_a", "0.2"},
    Nav2Key{"update_min_d", Kind::kCopy, "amcl.update_min_d", "0.25"},
    Nav2Key{"z_hit", Kind::kCopy, "amcl.z_hit", "0.5"},
    Nav2Key{"z_max", Kind::kCopy, "amcl.z_max", "0.05"},
    Nav2Key{"z_rand", Kind::kCopy, "amcl.z_rand", "0.5"},
    Nav2Key{"z_short", Kind::kCopy, "amcl.z_short", "0.05"},
    Nav2Key{"scan_topic", Kind::kTopic, "dds.scan_topic", "scan"},
    Nav2Key{"map_topic", Kind::kTopic, "dds.map_topic", "map"},
    Nav2Key{"set_initial_pose", Kind::kInitFlag, "", "false"},
    Nav2Key{"always_reset_initial_pose", Kind::kInitFlag, "", "false"},
    Nav2Key{"initial_pose.x", Kind::kPose, "0", "0.0"},
    Nav2Key{"initial_pose.y", Kind::kPose, "1", "0.0"},
    Nav2Key{"initial_pose.z", Kind::kPoseZ, "", "0.0"},
    Nav2Key{"initial_pose.yaw", Kind::kPose, "2", "0.0"},
    Nav2Key{"first_map_only", Kind::kNoEffect, "", ""},
    Nav2Key{"use_sim_time", Kind::kNoEffect, "", ""},
    Nav2Key{"bond_disable_heartbeat_timeout", Kind::kNoEffect, "", ""},
    Nav2Key{"bond_heartbeat_period", Kind::kNoEffect, "", ""},
    Nav2Key{"introspection_mode", Kind::kNoEffect, "", ""},
    Nav2Key{"service_introspection_mode", Kind::kNoEffect, "", ""},
};

const Nav2Key* find_key(std::string_view name) {
  for (const auto& k : kKeys) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

bool has_params(const YAML::Node& n) { return n.IsMap() && n[std::string(kParams)].IsDefined(); }

/// One parameter of a node block, flattened to its dotted ROS name.
struct Param {
  std::string name;
  int line{0};
  YAML::Node value;
};

struct Block {
  std::string name;  ///< "amcl", "ns/amcl", "/**"
  int line{0};
  YAML::Node params;
};

class Translator {
 public:
  Translator(const std::string& source, std::string_view node) : source_(source), node_(node) {}

  Nav2Translation run(const YAML::Node& root) {
    out_.root = YAML::Node(YAML::NodeType::Map);
    out_.passthrough_prefix = "agriloc." + std::string(kParams) + ".";
    collect(root, "", 0);
    const Block* amcl = nullptr;
    const Block* agriloc = nullptr;
    std::vector<const Block*> wildcards;
    std::vector<std::string> others;
    for (const auto& b : blocks_) {
      const std::string_view n = b.name;
      if (is_node(n, node_)) {
        if (amcl != nullptr) {
          fault(b.line, "node block '" + b.name + "' given twice (first at line " + std::to_string(amcl->line) + ")");
        }
        amcl = &b;
      } else if (is_node(n, "agriloc")) {
        agriloc = &b;
      } else if (n == "/**" || n == "**") {
        wildcards.push_back(&b);
      } else {
        others.push_back(b.name);
      }
    }
    if (amcl == nullptr) {
      fault(0, "nav2 params file without a '" + std::string(node_) + ":' block with " + std::string(kParams) +
                   " (the nav2_amcl node agriloc replaces)");
      return std::move(out_);
    }
    // Wildcard blocks first: the node's own block overrides them; their
    // parameters that are not nav2_amcl's belong to other nodes.
    std::map<std::string, Param> params;
    for (const Block* w : wildcards) {
      for (auto& p : flatten(*w)) {
        if (find_key(p.name) != nullptr) params[p.name] = p;
      }
    }
    amcl_prefix_ = amcl->name + "." + std::string(kParams) + ".";
    for (auto& p : flatten(*amcl)) {
      if (find_key(p.name) == nullptr) {
        std::vector<std::string> names = nav2_amcl_names();
        const std::string near = nearest_name(p.name, names);
        fault(p.line, "key '" + amcl_prefix_ + shown(p.name) + "': not a nav2_amcl parameter" +
                          (near.empty() ? "" : " (did you mean '" + near + "'?)"));
        continue;
      }
      params[p.name] = p;
    }
    translate(params);
    // "robot1/amcl" (a namespace level or "/robot1/amcl"): the node runs in that namespace.
    std::string ns = amcl->name.substr(0, amcl->name.size() - node_.size());
    while (!ns.empty() && ns.front() == '/') ns.erase(0, 1);
    while (!ns.empty() && ns.back() == '/') ns.pop_back();
    if (!ns.empty()) put("dds.ros_namespace", YAML::Node(ns), amcl->line, "", false);
    if (agriloc != nullptr) merge_agriloc(*agriloc);

    std::string note = source_ + ": nav2 params file: read node '" + amcl->name + "' with nav2_amcl's semantics";
    if (!wildcards.empty()) note += " (and the '/**' block)";
    if (agriloc != nullptr) note += ", agriloc sections from 'agriloc'";
    if (!others.empty()) {
      std::string list;
      for (const auto& o : others) list += (list.empty() ? "" : ", ") + shown(o);
      note += "; ignored the blocks of other nodes: " + list;
    }
    out_.notes.insert(out_.notes.begin(), note);
    return std::move(out_);
  }

 private:
  static bool is_node(std::string_view name, std::string_view node) {
    if (name == node) return true;
    if (name.size() > node.size() && name.substr(name.size() - node.size()) == node &&
        name[name.size() - node.size() - 1] == '/') {
      return true;  // "/amcl", "ns/amcl"
    }
    return false;
  }

  void fault(int line, const std::string& what) { out_.faults.push_back({line, location(source_, line) + ": " + what}); }

  /// Node blocks, through namespace levels ("ns: {amcl: {ros__parameters: ...}}").
  void collect(const YAML::Node& map, const std::string& ns, int depth) {
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (!it->first.IsScalar()) {
        fault(line_of(it->first), "node names must be plain names");
        continue;
      }
      const std::string name = ns.empty() ? it->first.Scalar() : ns + "/" + it->first.Scalar();
      const YAML::Node v = it->second;  // a copy: it-> yields a temporary
      if (has_params(v)) {
        blocks_.push_back({name, line_of(it->first), v[std::string(kParams)]});
        for (auto jt = v.begin(); jt != v.end(); ++jt) {
          if (jt->first.IsScalar() && jt->first.Scalar() != kParams) {
            fault(line_of(jt->first), "key '" + shown(name) + "." + shown(jt->first.Scalar()) +
                                          "': a node block holds only " + std::string(kParams));
          }
        }
      } else if (v.IsMap() && depth < kMaxNamespaceDepth) {
        collect(v, name, depth + 1);
      } else {
        fault(line_of(it->first), "'" + shown(name) + "' is not a node block (NODE: " + std::string(kParams) +
                                      ": {...}) in a nav2 params file");
      }
    }
  }

  /// The parameters of a block with nested maps flattened to dotted names, as ROS 2 reads them.
  std::vector<Param> flatten(const Block& b) {
    std::vector<Param> out;
    if (b.params.IsNull()) return out;
    if (!b.params.IsMap()) {
      fault(line_of(b.params), "key '" + shown(b.name) + "." + std::string(kParams) + "': expected a map of parameters");
      return out;
    }
    std::set<std::string> seen;
    flatten_into(b.params, "", b, out, seen, 0);
    return out;
  }

  void flatten_into(const YAML::Node& map, const std::string& prefix, const Block& b, std::vector<Param>& out,
                    std::set<std::string>& seen, int depth) {
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (!it->first.IsScalar()) {
        fault(line_of(it->first), "key in '" + shown(b.name) + "." + std::string(kParams) + "': keys must be plain names");
        continue;
      }
      const std::string name = prefix + it->first.Scalar();
      if (it->second.IsMap() && depth < kMaxNamespaceDepth) {
        flatten_into(it->second, name + ".", b, out, seen, depth + 1);
        continue;
      }
      if (!seen.insert(name).second) {
        fault(line_of(it->first), "key '" + shown(b.name) + "." + std::string(kParams) + "." + shown(name) +
                                      "': given twice");
        continue;
      }
      out.push_back({name, line_of(it->first), it->second});
    }
  }

  /// root[section][key] = value, remembering the nav2 key's line and name.
  void put(std::string_view target, const YAML::Node& value, int line, const std::string& shown_as, bool given) {
    const auto dot = target.find('.');
    const std::string section(target.substr(0, dot));
    const std::string key(target.substr(dot + 1));
    out_.root[section][key] = value;
    const std::string path(target);
    if (line > 0) out_.lines[path] = line;
    if (!shown_as.empty()) out_.names[path] = shown_as;
    if (given) given_.insert(path);
  }

  static std::optional<double> plain_real(const YAML::Node& n) {
    double v = 0.0;
    if (!n.IsScalar() || n.Tag() == "!" || !parse_real(n.Scalar(), v)) return std::nullopt;
    return v;
  }

  std::optional<bool> flag(const Param& p) {
    if (p.value.IsScalar() && p.value.Tag() != "!") {
      const std::string& s = p.value.Scalar();
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
    }
    fault(p.line, "key '" + amcl_prefix_ + p.name + "': expected true or false");
    return std::nullopt;
  }

  void translate(const std::map<std::string, Param>& params) {
    const std::set<std::string> keys = [] {
      const auto all = config_keys();
      return std::set<std::string>(all.begin(), all.end());
    }();
    std::array<YAML::Node, 3> pose{YAML::Node("0.0"), YAML::Node("0.0"), YAML::Node("0.0")};
    int pose_line = 0;
    bool set_initial_pose = false;
    bool always_reset = false;
    int flag_line = 0;
    std::vector<std::string> no_effect;
    for (const auto& k : kKeys) {
      const auto it = params.find(std::string(k.name));
      const bool given = it != params.end();
      const Param p = given ? it->second : Param{std::string(k.name), 0, YAML::Node(std::string(k.nav2_default))};
      const std::string shown_as = amcl_prefix_ + std::string(k.name);
      switch (k.kind) {
        case Kind::kCopy: put(k.target, p.value, p.line, shown_as, given); break;
        case Kind::kRange: {
          const auto v = plain_real(p.value);
          put(k.target, v && *v <= 0.0 ? YAML::Node("-1.0") : p.value, p.line, shown_as, given);
          break;
        }
        case Kind::kRate: {
          const auto v = plain_real(p.value);
          put(k.target, v && *v < 0.0 ? YAML::Node("0.0") : p.value, p.line, shown_as, given);
          break;
        }
        case Kind::kRobotModel: {
          YAML::Node v = p.value;
          if (p.value.IsScalar()) {
            const std::string& s = p.value.Scalar();
            if (s == "nav2_amcl::DifferentialMotionModel" || s == "differential") {
              v = YAML::Node("differential");
            } else if (s == "nav2_amcl::OmniMotionModel" || s == "omnidirectional") {
              v = YAML::Node("omnidirectional");
            } else {
              const std::vector<std::string> models{"nav2_amcl::DifferentialMotionModel", "nav2_amcl::OmniMotionModel",
                                                    "differential", "omnidirectional"};
              const std::string near = nearest_name(s, models);
              fault(p.line, "key '" + shown_as + "': value '" + shown(s) +
                                "' is not one of [nav2_amcl::DifferentialMotionModel, nav2_amcl::OmniMotionModel, "
                                "differential, omnidirectional]" +
                                (near.empty() ? "" : " (did you mean '" + near + "'?)"));
              break;
            }
          }
          put(k.target, v, p.line, shown_as, given);
          break;
        }
        case Kind::kTopic:
          if (keys.count(std::string(k.target)) != 0) {
            put(k.target, p.value, p.line, shown_as, given);
          } else if (given) {
            no_effect.push_back(std::string(k.name) + " (no DDS input in this build)");
          }
          break;
        case Kind::kPose:
          pose[static_cast<std::size_t>(k.target[0] - '0')] = p.value;
          if (given) {
            pose_line = pose_line == 0 ? p.line : std::min(pose_line, p.line);
            out_.names["daemon.initial_pose[" + std::string(k.target) + "]"] = shown_as;
          }
          break;
        case Kind::kPoseZ:
          if (given && !plain_real(p.value)) fault(p.line, "key '" + shown_as + "': expected a number");
          break;
        case Kind::kInitFlag:
          if (given) {
            const auto f = flag(p);
            if (f) (k.name == "set_initial_pose" ? set_initial_pose : always_reset) = *f;
            flag_line = flag_line == 0 ? p.line : std::min(flag_line, p.line);
          }
          break;
        case Kind::kNoEffect:
          if (given) no_effect.push_back(std::string(k.name));
          break;
      }
    }
    YAML::Node list(YAML::NodeType::Sequence);
    for (const auto& n : pose) list.push_back(n);
    put("daemon.initial_pose", list, pose_line, amcl_prefix_ + "initial_pose", pose_line > 0);
    // nav2 starts from initial_pose with set_initial_pose; else (and with
    // always_reset_initial_pose) it never resumes a pose of an earlier run.
    put("daemon.initialize_at_saved_pose", YAML::Node(!set_initial_pose && !always_reset ? "true" : "false"),
        flag_line, amcl_prefix_ + "set_initial_pose", flag_line > 0);
    put("amcl.semantics", YAML::Node("nav2"), 0, "", false);
    put("amcl.lost_ll_drop", YAML::Node("0.0"), 0, "", false);  // nav2 has no lost-belief detector
    put("dds.node_name", YAML::Node(std::string(node_)), 0, "", false);
    // nav2_amcl's filter alone; the agriloc block may add NDT (localizer: {mode: amcl-ndt}).
    put("localizer.mode", YAML::Node("amcl"), 0, "", false);
    // nav2_amcl's inputs: scan_topic, odom -> base on tf, the map from map_topic
    // (the robot's drivers publish the scan, so agrilocd does not republish it).
    put("daemon.scan_source", YAML::Node("dds"), 0, "", false);
    put("daemon.odom_source", YAML::Node("dds_tf"), 0, "", false);
    put("dds.publish_scan", YAML::Node("false"), 0, "", false);
    put("dds.map_from_topic", YAML::Node("true"), 0, "", false);
    // As nav2_amcl: a lifecycle node that nav2's lifecycle manager brings up,
    // and the laser frame taken from the scans' header.
    put("dds.lifecycle", YAML::Node("managed"), 0, "", false);
    put("dds.laser_frame_id", YAML::Node(""), 0, "", false);
    if (!no_effect.empty()) {
      std::string list_text;
      for (const auto& n : no_effect) list_text += (list_text.empty() ? "" : ", ") + n;
      out_.notes.push_back(source_ + ": accepted without effect in agriloc: " + list_text);
    }
  }

  /// The `agriloc` node block: agriloc-form sections, over the translation.
  void merge_agriloc(const Block& b) {
    if (b.params.IsNull()) return;
    if (!b.params.IsMap()) {
      fault(line_of(b.params), "key '" + shown(b.name) + "." + std::string(kParams) +
                                   "': expected a map of agriloc sections");
      return;
    }
    for (auto it = b.params.begin(); it != b.params.end(); ++it) {
      if (!it->first.IsScalar()) continue;  // the loader reports it
      const std::string section = it->first.Scalar();
      YAML::Node mine = out_.root[section];
      if (!mine.IsDefined() || !it->second.IsMap()) {
        out_.root[section] = it->second;
        out_.lines[section] = line_of(it->first);
        continue;
      }
      for (auto jt = it->second.begin(); jt != it->second.end(); ++jt) {
        if (!jt->first.IsScalar()) continue;
        const std::string path = section + "." + jt->first.Scalar();
        if (given_.count(path) != 0) {
          fault(line_of(jt->first), "key '" + out_.passthrough_prefix + shown(path) + "': also set by '" +
                                        out_.names[path] + "' (give it once)");
          continue;
        }
        mine[jt->first.Scalar()] = jt->second;
        out_.lines[path] = line_of(jt->first);
        out_.names.erase(path);
      }
    }
  }

  const std::string& source_;
  std::string_view node_;
  std::vector<Block> blocks_;
  std::string amcl_prefix_;
  std::set<std::string> given_;
  Nav2Translation out_;
};

}  // namespace

bool is_nav2_params(const YAML::Node& root) {
  if (!root.IsMap()) return false;
  for (auto it = root.begin(); it != root.end(); ++it) {
    const YAML::Node v = it->second;  // a copy: it-> yields a temporary
    if (has_params(v)) return true;
    if (!v.IsMap()) continue;
    for (auto jt = v.begin(); jt != v.end(); ++jt) {
      if (has_params(jt->second)) return true;  // one namespace level
    }
  }
  return false;
}

Nav2Translation translate_nav2(const YAML::Node& root, const std::string& source, std::string_view node) {
  return Translator(source, node).run(root);
}

std::vector<std::string> nav2_amcl_names() {
  std::vector<std::string> out;
  out.reserve(kKeys.size());
  for (const auto& k : kKeys) out.emplace_back(k.name);
  return out;
}

}  // namespace agriloc::config::detail
