#include "agriloc/config/config.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace agriloc::config {
namespace {

/// The ConfigError message of loading `yaml` (as file "t.yaml"), "" if it loads.
std::string error_of(const std::string& yaml) {
  try {
    (void)load_config_text(yaml, "t.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(ConfigLoad, EmptyFileAndEmptySectionsGiveDefaults) {
  EXPECT_EQ(dump_config(load_config_text("", "t.yaml")), dump_config(Config{}));
  EXPECT_EQ(dump_config(load_config_text("# only a comment\n", "t.yaml")), dump_config(Config{}));
  EXPECT_EQ(dump_config(load_config_text("amcl:\nndt: {}\n", "t.yaml")), dump_config(Config{}));
}

TEST(ConfigLoad, ReadsEveryKindOfValue) {
  const Config c = load_config_text(
      "amcl:\n"
      "  alpha1: 0.35\n"
      "  max_particles: 5000\n"
      "  laser_model_type: beam\n"
      "  do_beamskip: true\n"
      "daemon:\n"
      "  initial_pose: [1.5, -2, 0.25]\n"
      "  state_file: /tmp/pose.yaml\n"
      "can:\n"
      "  device_ids: [1, 2, 3, 4]\n"
      "dds:\n"
      "  ros_namespace:\n"
      "map:\n"
      "  yaml: \"/maps/site 1/map.yaml\"\n",
      "t.yaml");
  EXPECT_DOUBLE_EQ(c.amcl.alpha1, 0.35);
  EXPECT_DOUBLE_EQ(c.amcl.alpha2, 0.2);  // untouched: default
  EXPECT_EQ(c.amcl.max_particles, 5000);
  EXPECT_EQ(c.amcl.laser_model_type, amcl::LaserModel::kBeam);
  EXPECT_TRUE(c.amcl.do_beamskip);
  EXPECT_DOUBLE_EQ(c.daemon.initial_pose[0], 1.5);
  EXPECT_DOUBLE_EQ(c.daemon.initial_pose[1], -2.0);
  EXPECT_EQ(c.daemon.state_file, "/tmp/pose.yaml");
  EXPECT_EQ(c.can.device_ids[3], 4);
  EXPECT_EQ(c.dds.ros_namespace, "");
  EXPECT_EQ(c.map.yaml, "/maps/site 1/map.yaml");
}

TEST(ConfigLoad, YamlNumberSpellings) {
  const Config c = load_config_text("amcl:\n  alpha1: .5\n  alpha2: 5.\n  alpha3: +0.25\n  alpha4: 1e-1\n"
                                    "  max_particles: +3000\n  min_particles: 0100\n", "t.yaml");
  EXPECT_DOUBLE_EQ(c.amcl.alpha1, 0.5);
  EXPECT_DOUBLE_EQ(c.amcl.alpha2, 5.0);
  EXPECT_DOUBLE_EQ(c.amcl.alpha3, 0.25);
  EXPECT_DOUBLE_EQ(c.amcl.alpha4, 0.1);
  EXPECT_EQ(c.amcl.max_particles, 3000);
  EXPECT_EQ(c.amcl.min_particles, 100);  // decimal, not octal
  EXPECT_EQ(error_of("amcl:\n  max_particles: 0x10\n"),
            "t.yaml:2: key 'amcl.max_particles': expected an integer, got '0x10'");
  EXPECT_EQ(error_of("amcl:\n  alpha1: 1_0\n"), "t.yaml:2: key 'amcl.alpha1': expected a number, got '1_0'");
}

TEST(ConfigLoad, AnchorsCommentsAndCrlf) {
  const Config c = load_config_text("# site config\r\namcl:\r\n  alpha1: &a 0.3 # shared\r\n  alpha2: *a\r\n", "t.yaml");
  EXPECT_DOUBLE_EQ(c.amcl.alpha1, 0.3);
  EXPECT_DOUBLE_EQ(c.amcl.alpha2, 0.3);
}

TEST(ConfigErrors, OutOfRangeNamesFileLineKeyRangeAndHelp) {
  EXPECT_EQ(error_of("amcl:\n  alpha1: 12\n"),
            "t.yaml:2: key 'amcl.alpha1': value 12 out of range [0, 10] (rotation noise from rotation)");
  EXPECT_EQ(error_of("\n\nscip:\n  port: 70000\n"),
            "t.yaml:4: key 'scip.port': value 70000 out of range [1, 65535] (sensor TCP port)");
  EXPECT_EQ(error_of("amcl:\n  pf_err: 0\n"),
            "t.yaml:2: key 'amcl.pf_err': value 0 out of range [1e-06, 1] "
            "(KLD bound: maximum error between true and estimated distribution)");
  EXPECT_EQ(error_of("amcl:\n  seed: 99999999999999999999\n"),
            "t.yaml:2: key 'amcl.seed': value 99999999999999999999 out of range [0, 9223372036854775807] "
            "(random seed (deterministic replay))");
}

TEST(ConfigErrors, NanAndInfinityAreRejected) {
  EXPECT_EQ(error_of("ndt:\n  step_size: .nan\n"),
            "t.yaml:2: key 'ndt.step_size': value .nan is not a finite number "
            "(maximum step per Newton iteration [m, rad])");
  EXPECT_EQ(error_of("ndt:\n  step_size: -.inf\n"),
            "t.yaml:2: key 'ndt.step_size': value -.inf is not a finite number "
            "(maximum step per Newton iteration [m, rad])");
  EXPECT_EQ(error_of("ndt:\n  step_size: 1e999\n"),
            "t.yaml:2: key 'ndt.step_size': expected a number, got '1e999'");
  EXPECT_EQ(error_of("ndt:\n  step_size: nan\n"),
            "t.yaml:2: key 'ndt.step_size': value nan is not a finite number "
            "(maximum step per Newton iteration [m, rad])");
}

TEST(ConfigErrors, WrongTypes) {
  EXPECT_EQ(error_of("amcl:\n  alpha1: fast\n"), "t.yaml:2: key 'amcl.alpha1': expected a number, got 'fast'");
  EXPECT_EQ(error_of("amcl:\n  alpha1: \"0.2\"\n"),
            "t.yaml:2: key 'amcl.alpha1': expected a number, got a quoted string");
  EXPECT_EQ(error_of("amcl:\n  alpha1: [1, 2]\n"), "t.yaml:2: key 'amcl.alpha1': expected a number, got a list");
  EXPECT_EQ(error_of("amcl:\n  alpha1:\n"), "t.yaml:2: key 'amcl.alpha1': expected a number, got nothing");
  EXPECT_EQ(error_of("amcl:\n  max_particles: 2000.5\n"),
            "t.yaml:2: key 'amcl.max_particles': value 2000.5 is not an integer (maximum particle count)");
  EXPECT_EQ(error_of("amcl:\n  max_particles: lots\n"),
            "t.yaml:2: key 'amcl.max_particles': expected an integer, got 'lots'");
  EXPECT_EQ(error_of("amcl:\n  do_beamskip: yes\n"),
            "t.yaml:2: key 'amcl.do_beamskip': expected true or false, got 'yes'");
  EXPECT_EQ(error_of("amcl:\n  do_beamskip: 1\n"),
            "t.yaml:2: key 'amcl.do_beamskip': expected true or false, got '1'");
  EXPECT_EQ(error_of("dds:\n  ros_namespace: {a: 1}\n"),
            "t.yaml:2: key 'dds.ros_namespace': expected a string, got a map");
  EXPECT_EQ(error_of("amcl: 3\n"), "t.yaml:1: key 'amcl': expected a map of parameters, got a scalar");
  EXPECT_EQ(error_of("- amcl\n"),
            "t.yaml:1: the configuration must be a map of sections (laser, amcl, ndt, ...), got a list");
}

TEST(ConfigErrors, ChoicesSuggestTheNearest) {
  EXPECT_EQ(error_of("amcl:\n  laser_model_type: likelyhood_field\n"),
            "t.yaml:2: key 'amcl.laser_model_type': value 'likelyhood_field' is not one of "
            "[likelihood_field, beam, likelihood_field_prob] (did you mean 'likelihood_field'?) (sensor model)");
  EXPECT_EQ(error_of("localizer:\n  mode: amcl_ndt\n"),
            "t.yaml:2: key 'localizer.mode': value 'amcl_ndt' is not one of [amcl, amcl-ndt] "
            "(did you mean 'amcl-ndt'?) (estimator pipeline)");
}

TEST(ConfigErrors, ListLengthAndElements) {
  EXPECT_EQ(error_of("daemon:\n  initial_pose: [1, 2]\n"),
            "t.yaml:2: key 'daemon.initial_pose': expected a list of 3 numbers, got 2 items");
  EXPECT_EQ(error_of("daemon:\n  initial_pose: 1\n"),
            "t.yaml:2: key 'daemon.initial_pose': expected a list of 3 numbers, got a scalar");
  EXPECT_EQ(error_of("daemon:\n  initial_pose:\n    - 1\n    - x\n    - 3\n"),
            "t.yaml:4: key 'daemon.initial_pose[1]': expected a number, got 'x'");
  EXPECT_EQ(error_of("can:\n  joint_directions: [1, 1, -2, -1]\n"),
            "t.yaml:2: key 'can.joint_directions[2]': value -2 out of range [-1, 1] (sign of each wheel's joint)");
}

TEST(ConfigErrors, UnknownKeysAndSectionsSuggestTheNearestName) {
  EXPECT_EQ(error_of("amcl:\n  alpha1: 0.2\n  alpah2: 0.1\n"),
            "t.yaml:3: unknown key 'amcl.alpah2' (did you mean 'alpha2'?)");
  EXPECT_EQ(error_of("amcl:\n  min_particle: 100\n"),
            "t.yaml:2: unknown key 'amcl.min_particle' (did you mean 'min_particles'?)");
  EXPECT_EQ(error_of("amlc:\n  alpha1: 0.2\n"), "t.yaml:1: unknown section 'amlc' (did you mean 'amcl'?)");
  EXPECT_EQ(error_of("ndt:\n  resolution: 1.0\n"),
            "t.yaml:2: unknown key 'ndt.resolution' (did you mean 'resolution_m'?)");
}

TEST(ConfigErrors, DuplicateKeys) {
  EXPECT_EQ(error_of("amcl:\n  alpha1: 0.2\n  alpha1: 0.3\n"),
            "t.yaml:3: key 'amcl.alpha1': duplicate key (first given at line 2)");
}

TEST(ConfigErrors, CrossFieldRules) {
  EXPECT_EQ(error_of("amcl:\n  max_particles: 100\n  min_particles: 500\n"),
            "t.yaml:3: key 'amcl.min_particles': min_particles must not exceed max_particles "
            "(min_particles 500, max_particles 100)");
  EXPECT_EQ(error_of("amcl:\n  max_particles: 100\n"),
            "t.yaml:2: key 'amcl.max_particles': min_particles must not exceed max_particles "
            "(min_particles 500, max_particles 100)");
  EXPECT_EQ(error_of("scip:\n  start_step: 900\n  end_step: 100\n"),
            "t.yaml:2: key 'scip.start_step': start_step must not exceed end_step (start_step 900, end_step 100)");
  EXPECT_EQ(error_of("scip:\n  reconnect_min_s: 20\n  reconnect_max_s: 10\n"),
            "t.yaml:2: key 'scip.reconnect_min_s': reconnect_min_s must not exceed reconnect_max_s "
            "(reconnect_min_s 20, reconnect_max_s 10)");
  EXPECT_EQ(error_of("amcl:\n  z_hit: 0\n  z_rand: 0\n"),
            "t.yaml:2: key 'amcl.z_hit': z_hit + z_rand must be > 0 for the likelihood-field models "
            "(z_hit 0, z_rand 0)");
  EXPECT_EQ(error_of("amcl:\n  laser_model_type: beam\n  z_hit: 0\n  z_rand: 0\n"), "");
  EXPECT_EQ(error_of("amcl:\n  laser_min_range: 10\n  laser_max_range: 5\n"),
            "t.yaml:2: key 'amcl.laser_min_range': laser_min_range must be below laser_max_range when both are set "
            "(laser_min_range 10, laser_max_range 5)");
  EXPECT_EQ(error_of("laser:\n  angle_min_rad: 1\n  angle_max_rad: -1\n"),
            "t.yaml:2: key 'laser.angle_min_rad': angle_min_rad must be below angle_max_rad "
            "(angle_min_rad 1, angle_max_rad -1)");
  EXPECT_EQ(error_of("laser:\n  range_max_m: 5\n  range_min_m: 6\n"),
            "t.yaml:3: key 'laser.range_min_m': range_min_m must be below range_max_m (range_min_m 6, range_max_m 5)");
}

// What the constructors used to find only at run time (after the map was
// loaded) is a configuration error now, with the file and line.
TEST(ConfigErrors, RulesTheConstructorsAssert) {
  EXPECT_EQ(error_of("ndt:\n  overlap_grids: 3\n"),
            "t.yaml:2: key 'ndt.overlap_grids': overlap_grids must be 1, 2 or 4 (overlap_grids 3)");
  EXPECT_EQ(error_of("ndt:\n  overlap_grids: 2\n"), "");
  EXPECT_EQ(error_of("daemon:\n  scan_source: log\n  odom_source: candump\n"),
            "t.yaml:2: key 'daemon.scan_source': daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log) "
            "(daemon.scan_source log, daemon.replay_log '')");
  EXPECT_EQ(error_of("daemon:\n  scan_source: log\n  replay_log: run.clf\n"),
            "t.yaml:2: key 'daemon.scan_source': daemon.scan_source 'log' needs odometry from a log too "
            "(daemon.odom_source 'candump' or can.source 'replay'): logged scans and live wheels share no clock "
            "(daemon.scan_source log, daemon.odom_source can, can.source socket)");
}

// One pass reports every problem of the file, ordered by line, each with its
// file, line, key and allowed range; a key that failed does not also fail the
// rules over it.
TEST(ConfigErrors, EveryProblemOfAFileInOnePass) {
  const std::string yaml =
      "amcl:\n"
      "  alpha1: 12\n"                   // 2: range
      "  max_particles: lots\n"          // 3: type (and no min/max rule on top)
      "  laser_model_type: sonar\n"      // 4: choice
      "ndt:\n"
      "  overlap_grids: 3\n"             // 6: rule
      "  resolutoin_m: 1.0\n"            // 7: unknown key, near name
      "  step_size: .nan\n"              // 8: not finite
      "nonsense_section:\n"              // 9: unknown section, no near name
      "  x: 1\n"
      "scip:\n"
      "  start_step: 900\n"              // 12: rule
      "  end_step: 100\n";
  try {
    (void)load_config_text(yaml, "t.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    const std::vector<std::string> expected = {
        "t.yaml:2: key 'amcl.alpha1': value 12 out of range [0, 10] (rotation noise from rotation)",
        "t.yaml:3: key 'amcl.max_particles': expected an integer, got 'lots'",
        "t.yaml:4: key 'amcl.laser_model_type': value 'sonar' is not one of [likelihood_field, beam, "
        "likelihood_field_prob] (sensor model)",
        "t.yaml:6: key 'ndt.overlap_grids': overlap_grids must be 1, 2 or 4 (overlap_grids 3)",
        "t.yaml:7: unknown key 'ndt.resolutoin_m' (did you mean 'resolution_m'?)",
        "t.yaml:8: key 'ndt.step_size': value .nan is not a finite number (maximum step per Newton iteration [m, rad])",
        "t.yaml:9: unknown section 'nonsense_section'",
        "t.yaml:12: key 'scip.start_step': start_step must not exceed end_step (start_step 900, end_step 100)",
    };
    EXPECT_EQ(e.problems(), expected);
    std::string joined;
    for (const auto& p : expected) joined += (joined.empty() ? "" : "\n") + p;
    EXPECT_EQ(std::string(e.what()), joined);
  }
}

// Internal constants live in an advanced: subsection; the old place is an
// error that names the new one.
TEST(ConfigErrors, InternalConstantsMovedToAdvanced) {
  EXPECT_EQ(error_of("localizer:\n  search:\n    drop_nats: 30\n"),
            "t.yaml:3: key 'localizer.search.drop_nats' is now 'localizer.search.advanced.drop_nats' (an internal "
            "constant: move it there, or leave it out to keep the measured default)");
  EXPECT_EQ(error_of("localizer:\n  cluster_sigmas: 2\n"),
            "t.yaml:2: key 'localizer.cluster_sigmas' is now 'localizer.advanced.cluster_sigmas' (an internal "
            "constant: move it there, or leave it out to keep the measured default)");
  const Config c = load_config_text("localizer:\n  search:\n    advanced:\n      drop_nats: 30\n", "t.yaml");
  EXPECT_DOUBLE_EQ(c.localizer.search.drop_nats, 30.0);
  const auto keys = config_keys();
  const auto advanced = std::count_if(keys.begin(), keys.end(),
                                      [](const std::string& k) { return k.find(".advanced.") != std::string::npos; });
  EXPECT_EQ(advanced, 16);
  // The keys a site tunes stay where they were.
  EXPECT_NE(std::find(keys.begin(), keys.end(), "localizer.search.decide_nats"), keys.end());
  EXPECT_NE(std::find(keys.begin(), keys.end(), "localizer.max_correction_m"), keys.end());
}

TEST(ConfigErrors, SuggestionsOnlyWithinASmallEditDistance) {
  EXPECT_EQ(max_suggestion_distance("alpha"), 2u);
  EXPECT_EQ(max_suggestion_distance("update_min_distance"), 6u);
  EXPECT_EQ(nearest_name("alpah1", {"alpha1", "alpha2"}), "alpha1");
  EXPECT_EQ(nearest_name("zzz", {"alpha1", "alpha2"}), "");
  EXPECT_EQ(error_of("amcl:\n  qqqqqqqq: 1\n"), "t.yaml:2: unknown key 'amcl.qqqqqqqq'");
  EXPECT_EQ(error_of("localizer:\n  mode: particle\n"),
            "t.yaml:2: key 'localizer.mode': value 'particle' is not one of [amcl, amcl-ndt] (estimator pipeline)");
}

TEST(ConfigErrors, SyntaxErrorsAndMissingFiles) {
  EXPECT_EQ(error_of("amcl:\n  alpha1: [0.2\n"), "t.yaml:3: YAML syntax error: end of sequence flow not found");
  EXPECT_EQ(error_of("amcl:\n alpha1: 1\n  alpha2: 2\n"),
            "t.yaml:3: YAML syntax error: illegal map value");
  try {
    (void)load_config("/nonexistent/agriloc.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/agriloc.yaml: cannot open: No such file or directory");
  }
  EXPECT_THROW((void)load_config("/tmp"), ConfigError);
  EXPECT_EQ(error_of(std::string(100, '[')),
            "t.yaml:1: nesting deeper than 32 levels (not an agriloc configuration)");
}

TEST(ConfigValidate, ProgrammaticConfigs) {
  Config c;
  EXPECT_NO_THROW(validate(c));
  c.amcl.alpha3 = -1.0;
  try {
    validate(c);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "config: key 'amcl.alpha3': value -1 out of range [0, 10] (translation noise from translation)");
  }
  c = Config{};
  c.daemon.initial_pose_std[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(validate(c), ConfigError);
  c = Config{};
  c.localizer.mode = static_cast<localizer::Mode>(7);  // no such mode
  EXPECT_THROW(validate(c), ConfigError);
  c = Config{};
  c.amcl.min_particles = 5000;
  try {
    validate(c);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "config: key 'amcl.min_particles': min_particles must not exceed max_particles "
                 "(min_particles 5000, max_particles 2000)");
  }
}

// Every numeric key with its range, as the params structs state them.
struct NumericKey {
  std::string section;
  std::string key;
  bool integer{false};
  double min{0.0};
  double max{0.0};
};

class RangeLister final : public ParamVisitor {
 public:
  std::vector<NumericKey> keys;
  void begin_section(std::string_view name) override { path_.emplace_back(name); }
  void end_section() override { path_.pop_back(); }
  void real(std::string_view k, double&, double min, double max, std::string_view) override {
    keys.push_back({section(), std::string(k), false, min, max});
  }
  void integer(std::string_view k, std::int64_t&, std::int64_t min, std::int64_t max, std::string_view) override {
    keys.push_back({section(), std::string(k), true, static_cast<double>(min), static_cast<double>(max)});
  }
  void boolean(std::string_view, bool&, std::string_view) override {}
  void choice_index(std::string_view, std::size_t&, std::span<const std::string_view>, std::string_view) override {}
  void text(std::string_view, std::string&, std::string_view) override {}
  void real_list(std::string_view, std::span<double>, double, double, std::string_view) override {}
  void integer_list(std::string_view, std::span<std::int64_t>, std::int64_t, std::int64_t,
                    std::string_view) override {}
  void rule(bool, std::initializer_list<std::string_view>, std::string_view) override {}

 private:
  std::string section() const {
    std::string s;
    for (const auto& p : path_) s += (s.empty() ? "" : ".") + p;
    return s;
  }
  std::vector<std::string> path_;
};

/// A YAML file setting one key (nested sections as nested maps).
std::string one_key(const NumericKey& k, const std::string& value) {
  std::string out;
  std::string indent;
  std::size_t from = 0;
  while (true) {
    const std::size_t dot = k.section.find('.', from);
    out += indent + k.section.substr(from, dot == std::string::npos ? std::string::npos : dot - from) + ":\n";
    indent += "  ";
    if (dot == std::string::npos) break;
    from = dot + 1;
  }
  return out + indent + k.key + ": " + value + "\n";
}

std::string number_text(double v, bool integer) {
  if (integer) return std::to_string(static_cast<long long>(v));
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Every numeric key at both ends of its range loads (or fails a named rule,
// never an assertion later), and just outside its range fails naming that key,
// the file and the range. Fixed values, no randomness.
TEST(ConfigNegative, EveryNumericKeyAtAndBeyondItsRange) {
  Config defaults;
  RangeLister lister;
  defaults.visit(lister);
  ASSERT_GT(lister.keys.size(), 100u);
  int rule_rejections = 0;
  for (const auto& k : lister.keys) {
    SCOPED_TRACE(k.section + "." + k.key);
    if (k.integer && k.max - k.min > 1e15) continue;  // a full int64 range (seed): not exact in a double
    const std::string full = k.section + "." + k.key;
    for (const double v : {k.min, k.max}) {
      try {
        Config c = load_config_text(one_key(k, number_text(v, k.integer)), "t.yaml");
        assert_params(c.laser, "laser");  // aborts (fails the test binary) if the layers disagree
        assert_params(c.amcl, "amcl");
        assert_params(c.ndt, "ndt");
        assert_params(c.localizer, "localizer");
        assert_params(c.scip, "scip");
        EXPECT_NO_THROW(validate(c));
      } catch (const ConfigError& e) {
        ++rule_rejections;  // a cross-field rule with the other keys at their defaults
        EXPECT_NE(std::string(e.what()).find("must"), std::string::npos) << e.what();
      }
    }
    const double span = std::max(1.0, k.max - k.min);
    const std::string range = k.integer ? "[" + number_text(k.min, true) + ", " + number_text(k.max, true) + "]" : "";
    for (const double v : {k.min - span, k.max + span}) {
      const std::string err = error_of(one_key(k, number_text(v, k.integer)));
      EXPECT_NE(err.find("key '" + full + "': value"), std::string::npos) << err;
      EXPECT_NE(err.find("out of range"), std::string::npos) << err;
      if (!range.empty()) {
        EXPECT_NE(err.find(range), std::string::npos) << err;
      }
      EXPECT_EQ(err.rfind("t.yaml:", 0), 0u) << err;
    }
    const std::string quoted = error_of(one_key(k, "\"1\""));
    EXPECT_NE(quoted.find("key '" + full + "': expected a"), std::string::npos) << quoted;
  }
  EXPECT_LT(rule_rejections, 20);  // the rules are the exception, not the rule
}

TEST(ConfigDump, RoundTripsExactlyIncludingNonDefaults) {
  Config c;
  c.amcl.alpha1 = 0.1 + 0.2;  // 0.30000000000000004: must survive exactly
  c.amcl.max_particles = 12345;
  c.amcl.do_beamskip = true;
  c.daemon.initial_pose = {1e-7, -3.5, 3.0};
  c.dds.ros_namespace = "robot \"1\"\\x";
  c.map.yaml = "/maps/a b.yaml";
  c.scip.serial = "";
  const Config back = load_config_text(dump_config(c), "dump.yaml");
  EXPECT_EQ(back.amcl.alpha1, c.amcl.alpha1);
  EXPECT_EQ(back.daemon.initial_pose[0], 1e-7);
  EXPECT_EQ(back.dds.ros_namespace, c.dds.ros_namespace);
  EXPECT_EQ(dump_config(back), dump_config(c));
}

TEST(ConfigDump, EveryKeyIsDocumented) {
  const std::string dump = dump_config(Config{});
  const auto keys = config_keys();
  ASSERT_GT(keys.size(), 50u);
  EXPECT_EQ(keys.front(), "laser.base_T_laser");
  for (const auto& k : keys) {
    // Nested sections indent two spaces per level: a.b.c -> "\n    c: ".
    const std::size_t depth = static_cast<std::size_t>(std::count(k.begin(), k.end(), '.'));
    const std::string leaf = k.substr(k.rfind('.') + 1);
    std::string needle(2 * depth + 1, ' ');
    needle[0] = '\n';
    needle.append(leaf).append(": ");
    EXPECT_NE(dump.find(needle), std::string::npos) << k;
  }
  EXPECT_NE(dump.find("config/cyclonedds-lo.xml"), std::string::npos);
  EXPECT_NE(dump.find("/etc/agriloc/map.yaml"), std::string::npos);
}

TEST(ConfigNames, EditDistanceAndNearest) {
  EXPECT_EQ(edit_distance("", ""), 0u);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("alpah1", "alpha1"), 2u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(nearest_name("z_hti", {"z_hit", "z_max", "z_rand"}), "z_hit");
  EXPECT_EQ(nearest_name("x", {}), "");
}

// config/agriloc.yaml must load as exactly the compiled defaults and list
// every parameter, so the file and the structs cannot drift apart. After adding
// or renaming a parameter, regenerate it:
//   agriloc config --print-defaults > config/agriloc.yaml
TEST(ConfigFile, ShippedFileIsExactlyTheCompiledDefaults) {
  const std::string path = AGRILOC_SOURCE_DIR "/config/agriloc.yaml";
  const Config loaded = load_config(path);
  // Both dumps have the same lines (same structs); list only the values that differ.
  std::istringstream got(dump_config(loaded));
  std::istringstream want(dump_config(Config{}));
  std::string g;
  std::string w;
  std::string differing;
  while (std::getline(want, w) && std::getline(got, g)) {
    if (g != w) differing += "\n  file: " + g + "\n  code: " + w;
  }
  EXPECT_EQ(differing, "") << "config/agriloc.yaml differs from the compiled defaults; run "
                              "'agriloc config --print-defaults > config/agriloc.yaml'";
  const std::string text = read_text(path);
  std::string section;
  for (const auto& key : config_keys()) {
    const std::string s = key.substr(0, key.find('.'));
    const std::size_t depth = static_cast<std::size_t>(std::count(key.begin(), key.end(), '.'));
    const std::string leaf = key.substr(key.rfind('.') + 1);
    std::string needle(2 * depth + 1, ' ');
    needle[0] = '\n';
    needle.append(leaf).append(": ");
    const auto at = text.find("\n" + s + ":\n");
    ASSERT_NE(at, std::string::npos) << "section " << s << " missing from config/agriloc.yaml";
    const auto next = text.find("\n\n", at + 1);
    // A nested section (blank line, then "  name:") continues its parent.
    auto end = next;
    while (end != std::string::npos && text.compare(end + 2, 2, "  ") == 0) end = text.find("\n\n", end + 1);
    EXPECT_TRUE(text.substr(at, end - at).find(needle) != std::string::npos)
        << key << " missing from config/agriloc.yaml: run 'agriloc config --print-defaults > config/agriloc.yaml'";
  }
  EXPECT_EQ(loaded.map.yaml, "/etc/agriloc/map.yaml");
}

}  // namespace
}  // namespace agriloc::config
