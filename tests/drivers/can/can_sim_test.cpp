// Odometry from `agriloc sim`'s can.log against the sim's own ODOM lines
// (run.clf): the sim writes can.log with write_lynx_candump and integrates
// the same float32 wheel speeds, so both must agree closely.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "agriloc/can/can_odometry.hpp"
#include "agriloc/can/lynx_candump_writer.hpp"
#include "agriloc/can/replay_source.hpp"
#include "agriloc/io/carmen.hpp"
#include "agriloc/sim/simulator.hpp"

namespace agriloc::can {
namespace {

TEST(CanSim, CanLogOdometryMatchesSimOdom) {
  sim::SimOptions o;
  o.seed = 7;
  o.minutes = 1.0;
  const sim::SimRun run = sim::simulate(o);
  const auto dir = std::filesystem::temp_directory_path() / ("agriloc_can_sim_" + std::to_string(::getpid()));
  sim::write_run(run, dir.string());

  std::vector<OdometrySample> sim_odom;
  {
    io::CarmenReader reader((dir / "run.clf").string(), io::LogParams{});
    io::CarmenRecord rec;
    while (reader.next(rec)) {
      if (rec.kind != io::CarmenKind::kOdom) continue;
      OdometrySample s;
      s.stamp_ns = rec.stamp_ns;
      s.odom_T_base = rec.odom_pose;
      sim_odom.push_back(s);
    }
    EXPECT_TRUE(reader.diagnostics().empty());
  }
  ASSERT_GT(sim_odom.size(), 2000U);

  auto src = ReplaySource::open({(dir / "can.log").string(), "", false, 1.0});
  ASSERT_TRUE(src) << src.error();
  CanOdometry odo(std::move(*src), o.can);
  std::vector<OdometrySample> mine;
  OdometrySample s;
  while (!odo.finished()) {
    if (odo.poll(s, 0)) mine.push_back(s);
  }
  std::filesystem::remove_all(dir);
  EXPECT_EQ(mine.size() + 1, sim_odom.size());  // the first cycle only initialises
  EXPECT_EQ(odo.health().odometry.degraded_samples, 0U);
  EXPECT_EQ(odo.health().transport.malformed_lines, 0U);
  EXPECT_EQ(odo.health().decoder.count(FrameClass::kRejectedValue), 0U);

  // Compare relative motion from the first common stamp. The writer stamps
  // each wheel's frame a little after the sample (both sides 187.5 us on
  // average), so our integrated pose at t + 187.5 us is the sim's at t:
  // interpolate ours there.
  const StampNs lag_ns = lynx_mean_wheel_offset_ns(o.can);
  std::size_t j = 0;
  bool have_ref = false;
  Pose2 sim_ref;
  Pose2 mine_ref;
  double max_pos_err = 0.0;
  double max_yaw_err = 0.0;
  int compared = 0;
  for (const OdometrySample& ref : sim_odom) {
    const StampNs t = ref.stamp_ns + lag_ns;
    while (j + 1 < mine.size() && mine[j + 1].stamp_ns < t) ++j;
    if (j + 1 >= mine.size()) break;
    OdometrySample at;
    if (!interpolate_odometry(mine[j], mine[j + 1], t, at)) continue;
    if (!have_ref) {
      have_ref = true;
      sim_ref = ref.odom_T_base;
      mine_ref = at.odom_T_base;
      continue;
    }
    const Pose2 a = sim_ref.between(ref.odom_T_base);
    const Pose2 b = mine_ref.between(at.odom_T_base);
    max_pos_err = std::max(max_pos_err, std::hypot(a.x - b.x, a.y - b.y));
    max_yaw_err = std::max(max_yaw_err, std::abs(angle_diff(a.yaw, b.yaw)));
    ++compared;
  }
  EXPECT_GT(compared, 2000);
  RecordProperty("max_pos_err_m", std::to_string(max_pos_err));
  RecordProperty("max_yaw_err_rad", std::to_string(max_yaw_err));
  std::printf("over %d ODOM stamps (%.1f m driven): max position error %.2e m, max yaw error %.2e rad\n", compared,
              odo.odometry().distance_m(), max_pos_err, max_yaw_err);
  // Measured here: 9e-5 m and 5e-6 rad over 60 m (CARMEN text precision and
  // the sub-millisecond extrapolation at cycle boundaries).
  EXPECT_LT(max_pos_err, 5e-4);
  EXPECT_LT(max_yaw_err, 5e-5);
}

}  // namespace
}  // namespace agriloc::can
