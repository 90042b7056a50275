// agriloc map end to end: compile a simulated field, replay it from the
// .agrimap byte-identically to the YAML, refuse broken files with one line,
// and run the estate benchmark on a small estate.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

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

class MapE2e : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::filesystem::remove_all(kTmp);
    std::filesystem::create_directories(kTmp);
    std::string out;
    ASSERT_EQ(run("sim --out " + kTmp + "/sim --seed 3 --minutes 0.25", &out), 0) << out;
    ASSERT_EQ(run("map compile " + sim("map.yaml") + " " + kTmp + "/field.agrimap", &out), 0) << out;
  }
  static std::string sim(const std::string& f) { return kTmp + "/sim/" + f; }
};

TEST_F(MapE2e, ReplayFromTheCompiledMapIsByteIdentical) {
  std::string out;
  const std::string common = " --log " + sim("run.clf") + " --mode amcl-ndt --quiet --out ";
  ASSERT_EQ(run("replay --map " + sim("map.yaml") + common + kTmp + "/yaml.tum", &out), 0) << out;
  ASSERT_EQ(run("replay --map " + kTmp + "/field.agrimap" + common + kTmp + "/agrimap.tum", &out), 0) << out;
  const std::string a = slurp(kTmp + "/yaml.tum");
  EXPECT_GT(a.size(), 1000U);
  EXPECT_EQ(a, slurp(kTmp + "/agrimap.tum"));
}

TEST_F(MapE2e, InfoAndVerify) {
  std::string out;
  ASSERT_EQ(run("map info " + kTmp + "/field.agrimap", &out), 0) << out;
  EXPECT_NE(out.find("format version 1"), std::string::npos) << out;
  ASSERT_EQ(run("map verify " + kTmp + "/field.agrimap --source " + sim("map.yaml"), &out), 0) << out;
  EXPECT_NE(out.find("source matches"), std::string::npos) << out;
}

TEST_F(MapE2e, BrokenOrForeignFilesFailInOneLineNamingTheFile) {
  const std::string good = slurp(kTmp + "/field.agrimap");
  const std::string bad = kTmp + "/bad.agrimap";
  const auto expect_refused = [&](const std::string& args, const std::string& what) {
    std::string out;
    EXPECT_EQ(run(args, &out), 1) << out;
    EXPECT_NE(out.find(bad + ": "), std::string::npos) << out;
    EXPECT_NE(out.find(what), std::string::npos) << out;
    EXPECT_EQ(out.find('\n'), out.size() - 1) << out;  // exactly one line
  };
  const std::string replay = "replay --map " + bad + " --log " + sim("run.clf") + " --quiet --out " + kTmp + "/x.tum";
  std::ofstream(bad, std::ios::binary) << good.substr(0, good.size() / 2);
  expect_refused(replay, "truncated");
  std::string flipped = good;
  flipped[30] ^= 0x04;
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << flipped;
  expect_refused(replay, "header checksum");
  // Another source: a second simulated field.
  std::string out;
  ASSERT_EQ(run("sim --out " + kTmp + "/other --seed 4 --minutes 0.1", &out), 0) << out;
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << good;
  expect_refused("map verify " + bad + " --source " + kTmp + "/other/map.yaml", "another source");
}

TEST_F(MapE2e, EstateBenchmarkServesTheDenseValues) {
  std::string out;
  ASSERT_EQ(run("map estate --paper " + sim("map.yaml") + " --blocks 2x2 --out " + kTmp + "/estate", &out), 0) << out;
  for (const char* loader : {"thread", "inline"}) {
    ASSERT_EQ(run("map bench --map " + kTmp + "/estate/estate.yaml --paper " + sim("map.yaml") +
                      " --particles 50 --beams 20 --scans 40 --speed 5 --loader " + loader,
                  &out),
              0)
        << out;
    EXPECT_NE(out.find("identical scan scores (tiled, live run = dense): 40 of 40"), std::string::npos) << out;
    EXPECT_NE(out.find(" 0 faults"), std::string::npos) << out;
  }
  EXPECT_TRUE(std::filesystem::exists(kTmp + "/estate/estate.agrimap"));  // the cache next to the YAML
}

}  // namespace
