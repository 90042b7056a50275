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
            "t.yaml:3: key 'amcl.min_particles': min_particles (500) must not exceed max_particles (100)");
  EXPECT_EQ(error_of("amcl:\n  max_particles: 100\n"),
            "t.yaml:2: key 'amcl.max_particles': min_particles (500) must not exceed max_particles (100)");
  EXPECT_EQ(error_of("scip:\n  start_step: 900\n  end_step: 100\n"),
            "t.yaml:2: key 'scip.start_step': start_step (900) must not exceed end_step (100)");
  EXPECT_EQ(error_of("amcl:\n  z_hit: 0\n  z_rand: 0\n"),
            "t.yaml:2: key 'amcl.z_hit': z_hit + z_rand must be > 0 for laser_model_type likelihood_field");
  EXPECT_EQ(error_of("amcl:\n  laser_min_range: 10\n  laser_max_range: 5\n"),
            "t.yaml:2: key 'amcl.laser_min_range': laser_min_range (10) must be below laser_max_range (5)");
  EXPECT_EQ(error_of("laser:\n  angle_min_rad: 1\n  angle_max_rad: -1\n"),
            "t.yaml:2: key 'laser.angle_min_rad': angle_min_rad (1) must be below angle_max_rad (-1)");
  EXPECT_EQ(error_of("laser:\n  range_max_m: 5\n  range_min_m: 6\n"),
            "t.yaml:3: key 'laser.range_min_m': range_min_m (6) must be below range_max_m (5)");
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
    EXPECT_STREQ(e.what(), "config: key 'amcl.min_particles': min_particles (5000) must not exceed max_particles (2000)");
  }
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
