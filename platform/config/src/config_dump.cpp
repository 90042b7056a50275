// The dumper (dump_config(), agriloc config --print-defaults) and the key lister.
#include "agriloc/config/config.hpp"

#include <map>

#include "config_detail.hpp"

namespace agriloc::config {

namespace {

using namespace detail;

// ---------------------------------------------------------------------------
// Dumper and key lister
// ---------------------------------------------------------------------------

std::string section_comment(std::string_view name) {
  if (name == "advanced") {
    return "Internal constants: defaults measured on the simulated plantation and MIT CSAIL; a site\n"
           "# should not need to change them.";
  }
  static const std::map<std::string_view, std::string_view> kNotes = {
      {"laser", "Laser scanner geometry. Defaults: Hokuyo UTM-30LX (1081 steps over 270 deg, 0.1..30 m, 40 Hz),\n"
                "# mounted at the base origin facing forward."},
      {"amcl", "AMCL particle filter. Names follow nav2_amcl, but with semantics agriloc (the default) several\n"
               "# mean agriloc's models: pf_z is a probability, laser_model_type likelihood_field is a normalised\n"
               "# log-likelihood sum, max_beams counts valid beams, the update trigger is the norm of the motion.\n"
               "# Set semantics nav2 for nav2_amcl's maths, or give agrilocd / agriloc replay the Nav2 params file\n"
               "# itself (docs/configuration.md, \"nav2 params files\"). Defaults: the paper's (section III.E:\n"
               "# alpha1..alpha4 = 0.2, update_min_d = 0.2 m, update_min_a = 0.5 rad), tuned or nav2_amcl's otherwise."},
      {"ndt", "2D NDT scan-to-map registration. Defaults: the paper's (section III.E: resolution 2.0 m,\n"
              "# step size 0.1, transformation epsilon 0.01, fitness-score threshold 2.0)."},
      {"localizer", "The AMCL+NDT loop."},
      {"scip", "Hokuyo driver (SCIP 2.0 over tty, TCP or USB)."},
      {"can", "Husky A300 wheel odometry over SocketCAN (Lynx motor drivers)."},
      {"daemon", "agrilocd runtime: input sources, deadlines, pose persistence, initial pose, threads."},
      {"dds", "ROS 2 publishing over Cyclone DDS. Cyclone itself is configured through CYCLONEDDS_URI:\n"
              "# config/cyclonedds-lo.xml (loopback only; development and tests) or\n"
              "# config/cyclonedds-robot.xml (the robot's network; installed with the package)."},
      {"map", "The map_server map (YAML + PGM, ROS conventions). On a robot the map lives at\n"
              "# /etc/agriloc/map.yaml with its image next to it."},
      {"log", "Replay of CARMEN logs (.clf)."},
  };
  const auto it = kNotes.find(name);
  return it == kNotes.end() ? std::string{} : std::string(it->second);
}

class DumpVisitor final : public ParamVisitor {
 public:
  std::string out;

  void begin_section(std::string_view name) override {
    const std::string note = section_comment(name);
    out += "\n";
    if (!note.empty()) out += indent() + "# " + note + "\n";
    out += indent() + std::string(name) + ":\n";
    ++depth_;
  }
  void end_section() override { --depth_; }
  void real(std::string_view key, double& v, double min, double max, std::string_view help) override {
    line(key, yaml_real(v), std::string(help) + "; range " + range_text(min, max));
  }
  void integer(std::string_view key, std::int64_t& v, std::int64_t min, std::int64_t max,
               std::string_view help) override {
    line(key, std::to_string(v), std::string(help) + "; range " + range_text(min, max));
  }
  void boolean(std::string_view key, bool& v, std::string_view help) override {
    line(key, v ? "true" : "false", std::string(help) + "; true or false");
  }
  void choice_index(std::string_view key, std::size_t& index, std::span<const std::string_view> allowed,
                    std::string_view help) override {
    line(key, yaml_string(allowed[index]), std::string(help) + "; one of " + join(allowed, ", "));
  }
  void text(std::string_view key, std::string& v, std::string_view help) override {
    line(key, yaml_string(v), std::string(help));
  }
  void real_list(std::string_view key, std::span<double> v, double min, double max, std::string_view help) override {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + yaml_real(v[i]);
    line(key, s + "]", std::string(help) + "; each in " + range_text(min, max));
  }
  void integer_list(std::string_view key, std::span<std::int64_t> v, std::int64_t min, std::int64_t max,
                    std::string_view help) override {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
    line(key, s + "]", std::string(help) + "; each in " + range_text(min, max));
  }
  void rule(bool, std::initializer_list<std::string_view>, std::string_view what) override {
    out += indent() + "# rule: " + std::string(what) + "\n";
  }

 private:
  [[nodiscard]] std::string indent() const { return std::string(static_cast<std::size_t>(2 * depth_), ' '); }
  void line(std::string_view key, const std::string& value, const std::string& help) {
    out += indent() + "# " + help + "\n";
    out += indent() + std::string(key) + ": " + value + "\n";
  }
  int depth_{0};
};

class KeyVisitor final : public ParamVisitor {
 public:
  std::vector<std::string> keys;
  void begin_section(std::string_view name) override { path_.emplace_back(name); }
  void end_section() override { path_.pop_back(); }
  void real(std::string_view k, double&, double, double, std::string_view) override { add(k); }
  void integer(std::string_view k, std::int64_t&, std::int64_t, std::int64_t, std::string_view) override { add(k); }
  void boolean(std::string_view k, bool&, std::string_view) override { add(k); }
  void choice_index(std::string_view k, std::size_t&, std::span<const std::string_view>, std::string_view) override {
    add(k);
  }
  void text(std::string_view k, std::string&, std::string_view) override { add(k); }
  void real_list(std::string_view k, std::span<double>, double, double, std::string_view) override { add(k); }
  void integer_list(std::string_view k, std::span<std::int64_t>, std::int64_t, std::int64_t,
                    std::string_view) override {
    add(k);
  }
  void rule(bool, std::initializer_list<std::string_view>, std::string_view) override {}

 private:
  void add(std::string_view k) { keys.push_back(key_path(path_, k)); }
  std::vector<std::string> path_;
};

}  // namespace

std::string dump_config(const Config& config) {
  Config copy = config;  // visit() takes mutable references; the dump only reads
  DumpVisitor v;
  v.out =
      "# agriloc configuration: every parameter, grouped by component, with its default.\n"
      "# Installed as /etc/agriloc/agriloc.yaml. Keys left out keep these defaults; unknown keys,\n"
      "# wrong types and out-of-range values are rejected with FILE:LINE and the allowed range.\n"
      "# Check a file:        agriloc config --check FILE\n"
      "# Regenerate this one: agriloc config --print-defaults > config/agriloc.yaml\n"
      "# Units are in the key names (_m, _s, _hz, _rad) or in the comment.\n";
  copy.visit(v);
  return v.out;
}

std::vector<std::string> config_keys() {
  Config c;
  KeyVisitor v;
  c.visit(v);
  return v.keys;
}

}  // namespace agriloc::config
