// The tracker's state machine: each named transition and the bridging limit.
#include "agriloc/localizer/tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace agriloc::localizer {
namespace {

TEST(Tracker, StartsSeekingAndLocksOnAnAcceptedRegistration) {
  Tracker t;
  EXPECT_EQ(t.state(), TrackState::kSeeking);
  EXPECT_FALSE(t.tracking());
  EXPECT_FALSE(t.can_bridge(false, 5));  // nothing to bridge from
  t.lock({1.0, 2.0, 0.5}, {10.0, 0.0, 0.0});
  EXPECT_EQ(t.state(), TrackState::kLocked);
  EXPECT_TRUE(t.tracking());
  // The tracked pose moves with the odometry since its reference.
  const Pose2 p = t.at({11.0, 0.0, 0.0});
  EXPECT_NEAR(p.x, 1.0 + std::cos(0.5), 1e-12);
  EXPECT_NEAR(p.y, 2.0 + std::sin(0.5), 1e-12);
  EXPECT_NEAR(p.yaw, 0.5, 1e-12);
}

TEST(Tracker, BridgesUpToTheLimitThenOnlyDropping) {
  Tracker t;
  t.lock({0.0, 0.0, 0.0}, {0.0, 0.0, 0.0});
  for (int i = 1; i <= 3; ++i) {
    ASSERT_TRUE(t.can_bridge(false, 3));
    t.bridge({0.1 * i, 0.0, 0.0}, {0.1 * i, 0.0, 0.0});
    EXPECT_EQ(t.state(), TrackState::kBridging);
    EXPECT_EQ(t.bridged(), i);
  }
  EXPECT_FALSE(t.can_bridge(false, 3));
  EXPECT_FALSE(t.can_bridge(true, 100));  // a re-seeded guess never bridges
  t.coast({0.4, 0.0, 0.0}, {0.4, 0.0, 0.0});  // no registration due: state kept
  EXPECT_EQ(t.state(), TrackState::kBridging);
  EXPECT_EQ(t.bridged(), 3);
  t.lock({0.5, 0.0, 0.0}, {0.5, 0.0, 0.0});  // an accepted registration ends the bridge
  EXPECT_EQ(t.state(), TrackState::kLocked);
  EXPECT_EQ(t.bridged(), 0);
  t.drop();
  EXPECT_EQ(t.state(), TrackState::kSeeking);
  EXPECT_EQ(t.bridged(), 0);
}

}  // namespace
}  // namespace agriloc::localizer
