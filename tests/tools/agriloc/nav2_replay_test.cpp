// agriloc replay of the MIT CSAIL log (../shared/data) with a Nav2 params
// file: nav2_amcl's maths under nav2's names track the reference poses.
// Skips when the data set is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(AGRILOC_SHARED_DIR) + "/data/mit-csail";
const std::string kTmp = AGRILOC_TEST_TMP;
const std::string kNav2File = std::string(AGRILOC_SOURCE_DIR) + "/tests/tools/agriloc/mit-csail-nav2.yaml";

bool have_mit() { return fs::exists(kData + "/mit-csail.clf") && fs::exists(kData + "/mit-csail_map.yaml"); }

int run(const std::string& args, std::string* output) {
  const std::string cmd = std::string(AGRILOC_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  std::string out;
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = pclose(p);
  if (output != nullptr) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

double json_number(const std::string& json, const std::string& section, const std::string& key) {
  const std::size_t s = json.find("\"" + section + "\"");
  if (s == std::string::npos) return NAN;
  const std::size_t k = json.find("\"" + key + "\":", s);
  if (k == std::string::npos) return NAN;
  return std::strtod(json.c_str() + k + key.size() + 3, nullptr);
}

struct Ape {
  double mean{NAN};
  double max{NAN};
};

/// Replay from the first reference pose with `config`, then APE against the reference.
Ape replay(const std::string& config, const std::string& name) {
  fs::create_directories(kTmp);
  const std::string est = kTmp + "/" + name + ".tum";
  std::string out;
  EXPECT_EQ(run("replay --map " + kData + "/mit-csail_map.yaml --log " + kData + "/mit-csail.clf --start-at-gt " +
                    kData + "/mit-csail.gt.tum --config " + config + " --out " + est,
                &out),
            0)
      << out;
  EXPECT_NE(out.find("nav2 params file: read node 'amcl'"), std::string::npos) << out;
  EXPECT_EQ(run("eval --gt " + kData + "/mit-csail.gt.tum --est " + est + " --json", &out), 0) << out;
  return {json_number(out, "ape", "mean"), json_number(out, "ape", "max")};
}

TEST(Nav2Replay, BringupDefaultsTrackTheMitCsailLog) {
  if (!have_mit()) GTEST_SKIP() << "no MIT CSAIL data at " << kData;
  // nav2's likelihood_field (1 + sum pz^3, z_hit 0.5, sigma_hit 0.2) is a flat
  // model: it tracks, loosely (measured: mean 0.40-0.42 m, max 1.9-2.3 m over seeds).
  const Ape a = replay(kNav2File, "nav2-likelihood-field");
  RecordProperty("ape_mean", std::to_string(a.mean));
  EXPECT_LT(a.mean, 0.7);
  EXPECT_LT(a.max, 3.5);
}

TEST(Nav2Replay, LikelihoodFieldProbWithNdtTracksClosely) {
  if (!have_mit()) GTEST_SKIP() << "no MIT CSAIL data at " << kData;
  // The same file with nav2's product model and agriloc's NDT refinement added
  // in the agriloc block (measured: mean 0.03 m, max 0.38-0.51 m).
  fs::create_directories(kTmp);
  const std::string cfg = kTmp + "/mit-csail-nav2-prob.yaml";
  {
    std::ifstream in(kNav2File);
    std::ofstream o(cfg);
    std::string line;
    while (std::getline(in, line)) {
      if (line.find("laser_model_type:") != std::string::npos) line = "    laser_model_type: likelihood_field_prob";
      o << line << "\n";
    }
    o << "    localizer:\n      mode: amcl-ndt\n";  // inside the agriloc block (last in the file)
  }
  const Ape a = replay(cfg, "nav2-prob-ndt");
  RecordProperty("ape_mean", std::to_string(a.mean));
  EXPECT_LT(a.mean, 0.1);
  EXPECT_LT(a.max, 0.8);
}

TEST(Nav2ConfigCheck, ReportsOkWithNotesOrEveryProblem) {
  std::string out;
  EXPECT_EQ(run("config --check " + std::string(AGRILOC_SOURCE_DIR) + "/config/nav2_params.yaml", &out), 0) << out;
  EXPECT_NE(out.find("nav2_params.yaml: OK"), std::string::npos) << out;
  EXPECT_NE(out.find("note: "), std::string::npos) << out;
  EXPECT_NE(out.find("ignored the blocks of other nodes: bt_navigator"), std::string::npos) << out;

  fs::create_directories(kTmp);
  const std::string bad = kTmp + "/broken_nav2.yaml";
  std::ofstream(bad) << "amcl:\n  ros__parameters:\n    pf_err: 2\n    alpah1: 0.1\n    max_beams: many\n"
                        "map_server:\n  ros__parameters: {yaml_filename: m.yaml}\n";
  EXPECT_EQ(run("config --check " + bad, &out), 1) << out;
  EXPECT_NE(out.find("broken_nav2.yaml:3: key 'amcl.ros__parameters.pf_err'"), std::string::npos) << out;
  EXPECT_NE(out.find("broken_nav2.yaml:4: key 'amcl.ros__parameters.alpah1': not a nav2_amcl parameter (did you "
                     "mean 'alpha1'?)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("broken_nav2.yaml:5: key 'amcl.ros__parameters.max_beams'"), std::string::npos) << out;
  EXPECT_NE(out.find("broken_nav2.yaml: 3 problems"), std::string::npos) << out;
}

}  // namespace
