#include "agriloc/io/tum.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <numbers>

#include "test_util.hpp"

namespace agriloc::io {
namespace {

using test::io_error_of;
using test::TempDir;

TEST(Tum, ParsesCommentsBlankLinesTabsAndNormalisesQuaternion) {
  const auto poses = parse_tum("# header\n\n1.5 1 2 3 0 0 0 2\n  # indented comment\n2\t4 5 6 0 0 1 0\r\n", "t.tum");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].stamp_ns, 1'500'000'000);
  EXPECT_DOUBLE_EQ(poses[0].t_s, 1.5);
  EXPECT_DOUBLE_EQ(poses[0].z, 3.0);
  EXPECT_DOUBLE_EQ(poses[0].qw, 1.0);  // normalised from 2
  EXPECT_EQ(poses[0].line, 3);
  EXPECT_EQ(poses[1].line, 5);
  EXPECT_NEAR(std::abs(poses[1].pose().yaw), std::numbers::pi, 1e-12);
}

TEST(Tum, YawFromQuaternion) {
  const double yaw = 0.7;
  TumPose p = TumPose::from_pose2(0, {1.0, 2.0, yaw});
  EXPECT_NEAR(p.pose().yaw, yaw, 1e-15);
  EXPECT_DOUBLE_EQ(p.z, 0.0);
  EXPECT_DOUBLE_EQ(p.qx, 0.0);
  EXPECT_DOUBLE_EQ(p.qy, 0.0);
}

TEST(Tum, ErrorsNameFileAndLine) {
  EXPECT_EQ(io_error_of([] { (void)parse_tum("# c\n1 2 3 4 5 6 7\n", "a.tum"); }),
            "a.tum:2: expected 8 numbers 't x y z qx qy qz qw', got 7");
  EXPECT_EQ(io_error_of([] { (void)parse_tum("1 2 3 4 5 6 7 8 9\n", "a.tum"); }),
            "a.tum:1: expected 8 numbers 't x y z qx qy qz qw', got more");
  EXPECT_EQ(io_error_of([] { (void)parse_tum("1 2 3 4 0 0 x 1\n", "a.tum"); }),
            "a.tum:1: field qz: 'x' is not a finite number");
  EXPECT_EQ(io_error_of([] { (void)parse_tum("1 nan 3 4 0 0 0 1\n", "a.tum"); }),
            "a.tum:1: field x: 'nan' is not a finite number");
  EXPECT_EQ(io_error_of([] { (void)parse_tum("1 2 3 4 0 0 0 0\n", "a.tum"); }),
            "a.tum:1: quaternion has zero norm");
  EXPECT_EQ(io_error_of([] { (void)parse_tum("1e300 2 3 4 0 0 0 1\n", "a.tum"); }),
            "a.tum:1: timestamp '1e300' out of range");
  EXPECT_EQ(io_error_of([] { (void)read_tum("/nonexistent/x.tum"); }),
            "/nonexistent/x.tum: cannot open: No such file or directory");
  EXPECT_EQ(io_error_of([] { (void)read_tum("/tmp"); }), "/tmp: cannot open: is a directory");
}

TEST(Tum, StampParsingIsExact) {
  StampNs t = 0;
  ASSERT_TRUE(parse_stamp_ns("1134864629.895182", t));
  EXPECT_EQ(t, 1'134'864'629'895'182'000);
  ASSERT_TRUE(parse_stamp_ns("1700000000.123456789", t));
  EXPECT_EQ(t, 1'700'000'000'123'456'789);
  ASSERT_TRUE(parse_stamp_ns("0.9999999996", t));  // rounds half up at the 10th digit
  EXPECT_EQ(t, 1'000'000'000);
  ASSERT_TRUE(parse_stamp_ns("-0.5", t));
  EXPECT_EQ(t, -500'000'000);
  ASSERT_TRUE(parse_stamp_ns("12", t));
  EXPECT_EQ(t, 12'000'000'000);
  ASSERT_TRUE(parse_stamp_ns("1.5e3", t));
  EXPECT_EQ(t, 1'500'000'000'000);
  EXPECT_FALSE(parse_stamp_ns("", t));
  EXPECT_FALSE(parse_stamp_ns(".", t));
  EXPECT_FALSE(parse_stamp_ns("1.2.3", t));
  EXPECT_FALSE(parse_stamp_ns("99999999999", t));
  EXPECT_FALSE(parse_stamp_ns("inf", t));
  EXPECT_EQ(format_stamp(1'700'000'000'000'000'001), "1700000000.000000001");
  EXPECT_EQ(format_stamp(-1), "-0.000000001");
  EXPECT_EQ(format_stamp(0), "0.000000000");
}

TEST(Tum, WriterFormatAndRoundTrip) {
  TempDir dir;
  const std::string path = dir.file("est.tum");
  {
    TumWriter w(path, "agriloc test");
    w.write(StampNs{1'700'000'000'025'000'000}, Pose2{1.25, -2.5, 0.0});
    w.write(1.5, Pose2{0.1, 0.2, 3.0});
    w.close();
    EXPECT_EQ(w.poses_written(), 2u);
  }
  const std::string text = test::read_text(path);
  EXPECT_EQ(text.substr(0, text.find('\n', text.find('\n') + 1) + 1),
            "# agriloc test\n"
            "1700000000.025000000 1.250000000 -2.500000000 0.000000000 0.000000000 0.000000000 "
            "0.000000000 1.000000000\n");
  const auto back = read_tum(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].stamp_ns, 1'700'000'000'025'000'000);
  EXPECT_EQ(back[1].stamp_ns, 1'500'000'000);
  EXPECT_NEAR(back[1].pose().x, 0.1, 1e-9);
  EXPECT_NEAR(back[1].pose().yaw, 3.0, 1e-8);
}

// A child writes poses as fast as it can and is SIGKILLed mid-run (after it
// said, through a pipe, that it wrote 2000 poses): the file holds only whole
// lines and parses, with at least those 2000 poses, in order.
TEST(Tum, WriterKilledMidRunLeavesOnlyWholeLines) {
  TempDir dir;
  const std::string path = dir.file("killed.tum");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(ready[0]);
    TumWriter w(path, "killed mid-run");
    for (std::int64_t k = 0;; ++k) {
      w.write(1'000'000'000 + k * 25'000'000, Pose2{0.001 * static_cast<double>(k), -2.5, 0.25});
      if (k == 2000) (void)!::write(ready[1], "x", 1);
    }
  }
  ::close(ready[1]);
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);  // an event, not a sleep
  ::close(ready[0]);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  const std::string text = test::read_text(path);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  std::vector<TumPose> poses;
  ASSERT_NO_THROW(poses = read_tum(path));
  ASSERT_GT(poses.size(), 2000u);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    ASSERT_EQ(poses[k].stamp_ns, 1'000'000'000 + static_cast<StampNs>(k) * 25'000'000) << k;
    ASSERT_NEAR(poses[k].x, 0.001 * static_cast<double>(k), 1e-9) << k;
  }
}

TEST(Tum, WriterFailsOnUnwritablePath) {
  EXPECT_EQ(io_error_of([] { TumWriter w("/nonexistent/dir/x.tum"); }),
            "/nonexistent/dir/x.tum: cannot create: No such file or directory");
}

TEST(Tum, ReadsTheMitCsailGroundTruth) {
  const std::string path = AGRILOC_SHARED_DIR "/data/mit-csail/mit-csail.gt.tum";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  const auto poses = read_tum(path);
  ASSERT_GT(poses.size(), 100u);
  EXPECT_EQ(poses[0].stamp_ns, 1'134'864'642'914'187'000);
  EXPECT_NEAR(poses[0].x, 0.154, 1e-12);
}

}  // namespace
}  // namespace agriloc::io
