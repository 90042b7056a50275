// agriloc replay end to end: a short simulated run replayed in both modes and
// evaluated with agriloc eval (accuracy bounds), byte-identical reruns, a
// start 3 m / 11 deg off, and usage / input errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "agriloc/io/tum.hpp"

namespace {

const std::string kBin = AGRILOC_BIN;
const std::string kTmp = AGRILOC_TEST_TMP;

int run(const std::string& args, std::string* output = nullptr) {
  const std::string log = kTmp + "/last_command.txt";
  const int status = std::system((kBin + " " + args + " > " + log + " 2>&1").c_str());
  if (output != nullptr) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    *output = ss.str();
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// `"section":{..."key":value` from agriloc eval --json.
double json_number(const std::string& json, const std::string& section, const std::string& key) {
  const std::size_t s = json.find("\"" + section + "\"");
  if (s == std::string::npos) return NAN;
  const std::size_t k = json.find("\"" + key + "\":", s);
  if (k == std::string::npos) return NAN;
  return std::strtod(json.c_str() + k + key.size() + 3, nullptr);
}

struct Metrics {
  double ape_rmse{NAN};
  double ape_max{NAN};
  double rpe_rmse{NAN};
};

Metrics evaluate(const std::string& gt, const std::string& est) {
  std::string out;
  EXPECT_EQ(run("eval --gt " + gt + " --est " + est + " --delta 1 --delta-unit m --json", &out), 0) << out;
  return {json_number(out, "ape", "rmse"), json_number(out, "ape", "max"), json_number(out, "rpe", "rmse")};
}

class ReplayE2e : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::filesystem::remove_all(kTmp);
    std::filesystem::create_directories(kTmp);
    std::string out;
    ASSERT_EQ(run("sim --out " + kTmp + "/sim --seed 5 --minutes 0.5", &out), 0) << out;
  }
  static std::string sim(const std::string& f) { return kTmp + "/sim/" + f; }
  static std::string replay_args(const std::string& mode, const std::string& out) {
    return "replay --map " + sim("map.yaml") + " --log " + sim("run.clf") + " --mode " + mode + " --out " + out;
  }
};

TEST_F(ReplayE2e, BothModesMeetTheAccuracyBounds) {
  const std::string amcl = kTmp + "/amcl.tum";
  const std::string fused = kTmp + "/amcl-ndt.tum";
  std::string out;
  ASSERT_EQ(run(replay_args("amcl", amcl), &out), 0) << out;
  ASSERT_EQ(run(replay_args("amcl-ndt", fused) + " --stats-json " + kTmp + "/stats.json", &out), 0) << out;
  EXPECT_NE(out.find("scans/s"), std::string::npos) << out;
  // One pose per scan, stamped with the scan stamps (= the ground truth stamps).
  const auto gt = agriloc::io::read_tum(sim("gt.tum"));
  const auto est = agriloc::io::read_tum(fused);
  ASSERT_EQ(est.size(), gt.size());
  for (std::size_t i = 0; i < gt.size(); i += 97) EXPECT_EQ(est[i].stamp_ns, gt[i].stamp_ns);
  const Metrics a = evaluate(sim("gt.tum"), amcl);
  const Metrics f = evaluate(sim("gt.tum"), fused);
  RecordProperty("amcl_ape_rmse", std::to_string(a.ape_rmse));
  RecordProperty("amcl_ndt_ape_rmse", std::to_string(f.ape_rmse));
  EXPECT_LT(a.ape_rmse, 0.3);  // AMCL alone works, loosely
  EXPECT_LT(f.ape_rmse, 0.03);
  EXPECT_LT(f.ape_max, 0.15);
  EXPECT_LT(f.rpe_rmse, 0.015);
  EXPECT_LT(f.ape_rmse, a.ape_rmse);
  EXPECT_LT(f.rpe_rmse, a.rpe_rmse);
  const std::string stats = slurp(kTmp + "/stats.json");
  EXPECT_NE(stats.find("\"mode\": \"amcl-ndt\""), std::string::npos) << stats;
}

TEST_F(ReplayE2e, SameInputSameBytes) {
  std::string out;
  ASSERT_EQ(run(replay_args("amcl-ndt", kTmp + "/det1.tum") + " --max-scans 400", &out), 0) << out;
  ASSERT_EQ(run(replay_args("amcl-ndt", kTmp + "/det2.tum") + " --max-scans 400", &out), 0) << out;
  const std::string a = slurp(kTmp + "/det1.tum");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, slurp(kTmp + "/det2.tum"));
  ASSERT_EQ(run(replay_args("amcl-ndt", kTmp + "/det3.tum") + " --max-scans 400 --seed 7", &out), 0) << out;
  EXPECT_EQ(agriloc::io::read_tum(kTmp + "/det3.tum").size(), 400u);
}

TEST_F(ReplayE2e, ConvergesFromThreeMetresElevenDegreesOff) {
  const auto gt = agriloc::io::read_tum(sim("gt.tum"));
  const agriloc::Pose2 p0 = gt.front().pose();
  char pose[128];
  std::snprintf(pose, sizeof pose, "%.4f,%.4f,%.4f", p0.x + 3.0 * std::cos(2.0), p0.y + 3.0 * std::sin(2.0),
                p0.yaw - 0.192);
  const std::string est = kTmp + "/offset.tum";
  std::string out;
  ASSERT_EQ(run(replay_args("amcl-ndt", est) + " --initial-pose " + pose + " --initial-std 2,2,0.3", &out), 0)
      << out;
  const auto e = agriloc::io::read_tum(est);
  ASSERT_EQ(e.size(), gt.size());
  // Converged within the first quarter of the run and stays there.
  double worst = 0.0;
  for (std::size_t i = e.size() / 4; i < e.size(); ++i) {
    worst = std::max(worst, std::hypot(e[i].x - gt[i].x, e[i].y - gt[i].y));
  }
  EXPECT_LT(worst, 0.15);
}

TEST_F(ReplayE2e, UsageAndInputErrors) {
  std::string out;
  EXPECT_EQ(run("replay --log x.clf --out y.tum", &out), 2);
  EXPECT_NE(out.find("--map"), std::string::npos) << out;
  EXPECT_EQ(run(replay_args("amcl-ndt", kTmp + "/x.tum") + " --mode ndt", &out), 2);
  EXPECT_EQ(run(replay_args("amcl", kTmp + "/x.tum") + " --global --initial-pose 1,2,3", &out), 2);
  EXPECT_EQ(run("replay --map " + sim("map.yaml") + " --log " + kTmp + "/missing.clf --out " + kTmp + "/x.tum", &out),
            1);
  EXPECT_NE(out.find("missing.clf"), std::string::npos) << out;
  EXPECT_EQ(run(replay_args("amcl", kTmp + "/x.tum") + " --fusion magic", &out), 2);
  EXPECT_NE(out.find("fusion"), std::string::npos) << out;
  // No scan processed: a start-up error naming the log, not a silent exit 1.
  EXPECT_EQ(run(replay_args("amcl", kTmp + "/x.tum") + " --max-scans 0 --quiet", &out), 1);
  EXPECT_NE(out.find("run.clf: no scan processed"), std::string::npos) << out;
}

}  // namespace
