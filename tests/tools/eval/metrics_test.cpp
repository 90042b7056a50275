// APE / RPE against hand-computed values, following evo 1.x's definitions
// (see tools/eval/include/agriloc/eval/metrics.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "agriloc/eval/metrics.hpp"
#include "agriloc/eval/plot.hpp"
#include "agriloc/eval/report.hpp"

namespace agriloc::eval {
namespace {

io::TumPose pose(double t, double x, double y, double yaw_deg = 0.0, double z = 0.0) {
  const double h = yaw_deg * std::numbers::pi / 360.0;
  io::TumPose p;
  p.t_s = t;
  p.stamp_ns = seconds_to_ns(t);
  p.x = x;
  p.y = y;
  p.z = z;
  p.qz = std::sin(h);
  p.qw = std::cos(h);
  return p;
}

std::vector<io::TumPose> stamps(std::initializer_list<double> ts) {
  std::vector<io::TumPose> out;
  for (const double t : ts) out.push_back(pose(t, 0, 0));
  return out;
}

TEST(EvalAssociate, NearestWithinMaxDiffIteratingTheShorter) {
  // ref 5 poses, est 4: est is shorter and iterated.
  //   0.005 -> ref 0 (0.005 s), 1.02 -> none (0.02 > 0.01), 2.0 -> ref 2,
  //   3.009 -> ref 3 (0.009 s).
  const auto ref = stamps({0.0, 1.0, 2.0, 3.0, 4.0});
  const auto est = stamps({0.005, 1.02, 2.0, 3.009});
  const Association a = associate(ref, est);
  EXPECT_EQ(a.max_pairs, 4U);
  EXPECT_EQ(a.est, (std::vector<std::size_t>{0, 2, 3}));
  EXPECT_EQ(a.ref, (std::vector<std::size_t>{0, 2, 3}));
}

TEST(EvalAssociate, BoundaryIsDoubleArithmeticLikeNumpy) {
  // 1.01 - 1.0 = 0.010000000000000009 in doubles: > 0.01, so evo rejects it.
  const Association a = associate(stamps({0.0, 1.0, 2.0}), stamps({0.0, 1.01, 2.0}));
  EXPECT_EQ(a.ref, (std::vector<std::size_t>{0, 2}));
}

TEST(EvalAssociate, TiesTakeTheFirstIndexAndPosesCanBeReused) {
  // est shorter: 0.25 is equidistant from ref 0 and ref 1: argmin takes ref 0;
  // 0.75 likewise takes ref 1.
  const Association a = associate(stamps({0.0, 0.5, 1.0}), stamps({0.25, 0.75}), 0.3);
  EXPECT_EQ(a.ref, (std::vector<std::size_t>{0, 1}));
  // Two estimate stamps near the same reference stamp both take it.
  const Association b = associate(stamps({0.0, 1.0, 2.0}), stamps({0.001, 0.0015}));
  EXPECT_EQ(b.ref, (std::vector<std::size_t>{0, 0}));
  EXPECT_EQ(b.est, (std::vector<std::size_t>{0, 1}));
  // Same for an unsorted reference (linear argmin).
  const Association c = associate(stamps({1.0, 0.5, 0.0}), stamps({0.25, 0.75}), 0.3);
  EXPECT_EQ(c.ref, (std::vector<std::size_t>{1, 0}));
}

TEST(EvalAssociate, EqualLengthsIterateTheEstimateAndLongerEstimateIteratesTheReference) {
  // Equal lengths: evo iterates the second (estimate). est 0.3 -> ref 0.2 is
  // 0.1 away (> 0.06) so it is dropped; est 0.051 takes ref 0.1 (0.049).
  const Association a = associate(stamps({0.0, 0.1, 0.2}), stamps({0.049, 0.051, 0.3}), 0.06);
  EXPECT_EQ(a.est, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(a.ref, (std::vector<std::size_t>{0, 1}));
  // Longer estimate: iterate the reference; ref 0.0 and 0.1 both pick est
  // indices by nearest stamp.
  const Association b = associate(stamps({0.0, 0.1}), stamps({0.004, 0.05, 0.098, 0.2}));
  EXPECT_EQ(b.ref, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(b.est, (std::vector<std::size_t>{0, 2}));
  EXPECT_THROW((void)associate(stamps({0.0}), stamps({5.0})), std::invalid_argument);
}

TEST(EvalAssociate, SortedFastPathEqualsLinearArgmin) {
  // Random 40 Hz-ish stamps with duplicates and gaps; the association must be
  // exactly numpy's argmin rule, computed here by brute force.
  std::uint64_t x = 12345;
  const auto next = [&x]() {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(x >> 11) * 0x1.0p-53;
  };
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<io::TumPose> ref;
    std::vector<io::TumPose> est;
    double t = 1700000000.0;
    for (int i = 0; i < 300; ++i) {
      t += next() < 0.1 ? 0.0 : 0.025 * (next() < 0.05 ? 3.0 : 1.0);  // duplicates and gaps
      ref.push_back(pose(t, 0, 0));
      if (next() < 0.8) est.push_back(pose(t + (next() - 0.5) * 0.03, 0, 0));
    }
    const Association a = associate(ref, est);
    std::vector<std::size_t> want_ref;
    std::vector<std::size_t> want_est;
    for (std::size_t i = 0; i < est.size(); ++i) {  // est is shorter: iterate it
      std::size_t best = 0;
      for (std::size_t j = 1; j < ref.size(); ++j) {
        if (std::abs(ref[j].t_s - est[i].t_s) < std::abs(ref[best].t_s - est[i].t_s)) best = j;
      }
      if (std::abs(ref[best].t_s - est[i].t_s) <= 0.01) {
        want_est.push_back(i);
        want_ref.push_back(best);
      }
    }
    ASSERT_EQ(a.ref, want_ref) << trial;
    ASSERT_EQ(a.est, want_est) << trial;
  }
}

TEST(EvalStatistics, HandComputed) {
  // errors 0.3 0.4 0 1.2: max 1.2, min 0, mean 1.9/4 = 0.475,
  // median (0.3 + 0.4)/2 = 0.35, sse 0.09+0.16+0+1.44 = 1.69,
  // rmse sqrt(1.69/4) = 0.65, std: deviations -0.175 -0.075 -0.475 0.725,
  // squares sum 0.7875, /4 = 0.196875, std = sqrt(0.196875) = 0.44370598...
  const std::vector<double> e{0.3, 0.4, 0.0, 1.2};
  const Statistics s = statistics(e);
  EXPECT_DOUBLE_EQ(s.max, 1.2);
  EXPECT_DOUBLE_EQ(s.min, 0.0);
  EXPECT_NEAR(s.mean, 0.475, 1e-15);
  EXPECT_NEAR(s.median, 0.35, 1e-15);
  EXPECT_NEAR(s.sse, 1.69, 1e-15);
  EXPECT_NEAR(s.rmse, 0.65, 1e-15);
  EXPECT_NEAR(s.std, std::sqrt(0.196875), 1e-15);
  // Odd count: the middle value.
  EXPECT_DOUBLE_EQ(statistics(std::vector<double>{3.0, 1.0, 2.0}).median, 2.0);
  EXPECT_THROW((void)statistics(std::vector<double>{}), std::invalid_argument);
}

TEST(EvalApe, TranslationPartHandComputed) {
  // ref along x; est off by 0.3, -0.4, 0, 1.2 in y: the errors of the test above.
  std::vector<io::TumPose> ref{pose(0, 0, 0), pose(1, 1, 0), pose(2, 2, 0), pose(3, 3, 0)};
  std::vector<io::TumPose> est{pose(0, 0, 0.3, 40), pose(1, 1, -0.4), pose(2, 2, 0), pose(3, 3, 1.2, -90)};
  const EvalResult r = evaluate(ref, est, {});
  EXPECT_NEAR(r.ape.stats.rmse, 0.65, 1e-12);
  EXPECT_NEAR(r.ape.stats.mean, 0.475, 1e-12);
  EXPECT_NEAR(r.ape.stats.std, std::sqrt(0.196875), 1e-12);
  EXPECT_FALSE(r.alignment.has_value());
}

TEST(EvalAlign, RecoversAKnownRigidTransformExactly) {
  // est = T0 * ref with T0 = rotation 30 deg about z, translation (5, -2, 0).
  // Umeyama must find T0^-1: R = Rz(-30 deg), and every APE is ~0.
  const double a = 30.0 * std::numbers::pi / 180.0;
  std::vector<io::TumPose> ref;
  std::vector<io::TumPose> est;
  const double xs[] = {0, 4, 7, 3, -2, 1};
  const double ys[] = {0, 1, 5, 8, 4, -3};
  for (int i = 0; i < 6; ++i) {
    ref.push_back(pose(i, xs[i], ys[i], 10.0 * i));
    est.push_back(pose(i, std::cos(a) * xs[i] - std::sin(a) * ys[i] + 5.0,
                       std::sin(a) * xs[i] + std::cos(a) * ys[i] - 2.0, 10.0 * i + 30.0));
  }
  EvalOptions o;
  o.align = true;
  const EvalResult r = evaluate(ref, est, o);
  ASSERT_TRUE(r.alignment.has_value());
  EXPECT_NEAR(r.alignment->r(0, 0), std::cos(a), 1e-12);
  EXPECT_NEAR(r.alignment->r(0, 1), std::sin(a), 1e-12);
  EXPECT_NEAR(r.alignment->r(2, 2), 1.0, 1e-12);
  // t = -R^T t0 = -(Rz(-30) (5, -2)).
  EXPECT_NEAR(r.alignment->t(0), -(std::cos(a) * 5.0 + std::sin(a) * -2.0), 1e-12);
  EXPECT_NEAR(r.alignment->t(1), -(-std::sin(a) * 5.0 + std::cos(a) * -2.0), 1e-12);
  EXPECT_LT(r.ape.stats.max, 1e-12);
  // Without alignment the error is the displacement of the points.
  const EvalResult u = evaluate(ref, est, {});
  EXPECT_GT(u.ape.stats.min, 1.0);
  // RPE is invariant to the alignment: the same numbers either way.
  EXPECT_NEAR(u.rpe.stats.rmse, r.rpe.stats.rmse, 1e-12);
}

TEST(EvalAlign, ThreeDimensionalRotation) {
  // A general 3D rotation (axis (1,2,3), 50 deg) and translation, non-planar points.
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(50.0 * std::numbers::pi / 180.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t0(1.0, -3.0, 0.5);
  std::vector<Eigen::Vector3d> y{{0, 0, 0}, {1, 0, 0.5}, {0, 2, -1}, {3, 1, 2}, {-1, 4, 0}};
  std::vector<Eigen::Vector3d> x;
  for (const auto& p : y) x.push_back(rot * p + t0);
  const Alignment al = umeyama_alignment(x, y);
  EXPECT_LT((al.r - rot.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((al.t + rot.transpose() * t0).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(EvalAlign, PlanarMirrorIsFittedByAFlipLikeEvo) {
  // evo aligns in 3D: a 2D mirror image (y -> -y) of a planar trajectory is
  // matched exactly by a 180 deg rotation about the x axis (z -> -z = 0).
  std::vector<io::TumPose> ref{pose(0, 0, 0), pose(1, 3, 1), pose(2, 5, 4), pose(3, 1, 6)};
  std::vector<io::TumPose> est;
  for (const auto& p : ref) est.push_back(pose(p.t_s, p.x, -p.y));
  EvalOptions o;
  o.align = true;
  const EvalResult r = evaluate(ref, est, o);
  EXPECT_LT(r.ape.stats.max, 1e-12);
  EXPECT_NEAR(r.alignment->r(2, 2), -1.0, 1e-12);
  // Collinear points: degenerate covariance, as evo.
  std::vector<io::TumPose> line{pose(0, 0, 0), pose(1, 1, 0), pose(2, 2, 0)};
  EXPECT_THROW((void)evaluate(line, line, o), std::invalid_argument);
}

TEST(EvalRpe, FramesHandComputed) {
  // ref x = 0..4, est x = 0, 1.1, ..., 4.4: every 1-frame relative motion is
  // 1.1 instead of 1 -> error 0.1; with delta 2 frames ids 0, 2, 4 -> 0.2.
  std::vector<io::TumPose> ref;
  std::vector<io::TumPose> est;
  for (int i = 0; i < 5; ++i) {
    ref.push_back(pose(i, i, 0));
    est.push_back(pose(i, 1.1 * i, 0));
  }
  const EvalResult r1 = evaluate(ref, est, {});
  ASSERT_EQ(r1.rpe.errors.size(), 4U);
  for (const double e : r1.rpe.errors) EXPECT_NEAR(e, 0.1, 1e-12);
  EvalOptions o;
  o.delta = 2;
  const EvalResult r2 = evaluate(ref, est, o);
  ASSERT_EQ(r2.rpe.pairs.size(), 2U);
  EXPECT_EQ(r2.rpe.pairs[1], (std::pair<std::size_t, std::size_t>{2, 4}));
  EXPECT_NEAR(r2.rpe.stats.max, 0.2, 1e-12);
  o.delta = 1.5;
  EXPECT_THROW((void)evaluate(ref, est, o), std::invalid_argument);  // frames must be integer
}

TEST(EvalRpe, RotationEntersThroughTheRelativePoses) {
  // ref: (0,0,0 deg), (1,0,90 deg), (1,1,90 deg); est: (0,0,0), (1,0,0), (1,1,0).
  // Pair (0,1): both move (1,0) in the first frame -> 0.
  // Pair (1,2): ref moves (1,0) in its own frame (rotated 90 deg), est moves
  // (0,1): E translation = R_Qrel^T (t_P - t_Q) = (-1, 1) -> sqrt(2).
  std::vector<io::TumPose> ref{pose(0, 0, 0, 0), pose(1, 1, 0, 90), pose(2, 1, 1, 90)};
  std::vector<io::TumPose> est{pose(0, 0, 0, 0), pose(1, 1, 0, 0), pose(2, 1, 1, 0)};
  const EvalResult r = evaluate(ref, est, {});
  ASSERT_EQ(r.rpe.errors.size(), 2U);
  EXPECT_NEAR(r.rpe.errors[0], 0.0, 1e-12);
  EXPECT_NEAR(r.rpe.errors[1], std::sqrt(2.0), 1e-12);
}

TEST(EvalRpe, MetresChoosePairsOnTheEstimate) {
  // est steps 0.4 m: the path reaches >= 1 m at index 3 (1.2), restarts at 0,
  // reaches 1.2 again at index 6 -> ids [3, 6] (index 0 is not an id), one
  // pair (3, 6). ref steps 0.5 m: Q_rel = 1.5 m, P_rel = 1.2 m -> error 0.3.
  // (Pairs chosen on the reference would have been (2,4), (4,6).)
  std::vector<io::TumPose> ref;
  std::vector<io::TumPose> est;
  for (int i = 0; i < 8; ++i) {
    ref.push_back(pose(i, 0.5 * i, 0));
    est.push_back(pose(i, 0.4 * i, 0));
  }
  EvalOptions o;
  o.delta = 1.0;
  o.delta_unit = DeltaUnit::kMeters;
  const EvalResult r = evaluate(ref, est, o);
  ASSERT_EQ(r.rpe.pairs.size(), 1U);
  EXPECT_EQ(r.rpe.pairs[0], (std::pair<std::size_t, std::size_t>{3, 6}));
  EXPECT_NEAR(r.rpe.errors[0], 0.3, 1e-12);
  o.delta = 100.0;
  EXPECT_THROW((void)evaluate(ref, est, o), std::invalid_argument);  // no pairs
}

TEST(EvalEndToEnd, JitteredAndMissingStampsWithAConstantOffset) {
  // ref at 10 Hz for 10 s; est = ref shifted by (0.1, 0) with stamp jitter of
  // up to +-4 ms and every 7th pose missing: every APE is exactly 0.1 and the
  // RPE (1 frame) is 0 because the offset is constant.
  std::vector<io::TumPose> ref;
  std::vector<io::TumPose> est;
  for (int i = 0; i < 100; ++i) {
    const double t = 1700000000.0 + 0.1 * i;
    const double x = std::cos(0.05 * i) * 10.0;
    const double y = std::sin(0.05 * i) * 10.0;
    ref.push_back(pose(t, x, y, 2.86 * i));
    if (i % 7 == 3) continue;
    const double jitter = 0.004 * std::sin(1.7 * i);
    est.push_back(pose(t + jitter, x + 0.1, y, 2.86 * i));
  }
  const EvalResult r = evaluate(ref, est, {});
  EXPECT_EQ(r.association.ref.size(), est.size());
  EXPECT_NEAR(r.ape.stats.max, 0.1, 1e-9);
  EXPECT_NEAR(r.ape.stats.min, 0.1, 1e-9);
  EXPECT_NEAR(r.ape.stats.std, 0.0, 1e-9);
  EXPECT_LT(r.rpe.stats.max, 0.1 * 2 * std::sin(2 * 2.86 * std::numbers::pi / 360.0) + 1e-9);
}

TEST(EvalReport, TableThreeLayoutAndJson) {
  std::vector<io::TumPose> ref{pose(0, 0, 0), pose(1, 1, 0), pose(2, 2, 0), pose(3, 3, 0)};
  std::vector<io::TumPose> a{pose(0, 0, 0.3), pose(1, 1, -0.4), pose(2, 2, 0), pose(3, 3, 1.2)};
  std::vector<io::TumPose> b{pose(0, 0, 0.1), pose(1, 1, 0.1), pose(2, 2, 0.1), pose(3, 3, 0.1)};
  const EvalResult ra = evaluate(ref, a, {});
  const EvalResult rb = evaluate(ref, b, {});
  const std::string t = compare_table(ra, rb);
  EXPECT_NE(t.find("Result [m]"), std::string::npos);
  EXPECT_NE(t.find("APE AMCL+NDT"), std::string::npos);
  EXPECT_NE(t.find("RPE AMCL"), std::string::npos);
  // Row order of Table III, and the values: RMSE of AMCL APE 0.65, of the other 0.1.
  const auto pos_max = t.find("\nMax");
  const auto pos_std = t.find("\nStd");
  ASSERT_NE(pos_max, std::string::npos);
  EXPECT_LT(pos_max, t.find("\nMean"));
  EXPECT_LT(t.find("\nMin"), t.find("\nRMSE"));
  EXPECT_LT(t.find("\nSSE"), pos_std);
  const std::string rmse_row = t.substr(t.find("\nRMSE"), t.find('\n', t.find("\nRMSE") + 1) - t.find("\nRMSE"));
  EXPECT_NE(rmse_row.find("0.6500"), std::string::npos) << rmse_row;
  EXPECT_NE(rmse_row.find("0.1000"), std::string::npos) << rmse_row;
  const std::string j = format_json({{"AMCL", &ra}});
  EXPECT_NE(j.find("\"rmse\":0.65"), std::string::npos) << j;
  EXPECT_NE(j.find("\"label\":\"AMCL\""), std::string::npos);
}

TEST(EvalPlot, SelfContainedSvgWithMapAndColourBars) {
  std::vector<io::TumPose> ref;
  std::vector<io::TumPose> est;
  for (int i = 0; i < 50; ++i) {
    ref.push_back(pose(i, i, 0.1 * i));
    est.push_back(pose(i, i, 0.1 * i + 0.05 * std::sin(i)));
  }
  const EvalResult r = evaluate(ref, est, {});
  OccupancyGrid g(100, 40, 0.5, Pose2{});
  g.set(10, 10, OccupancyGrid::kOccupied);
  PlotOptions po;
  po.map = &g;
  const std::string svg = plot_svg({{"AMCL", &r}}, po);
  EXPECT_EQ(svg.rfind("<?xml", 0), 0U);
  EXPECT_NE(svg.find("data:image/bmp;base64,Qk"), std::string::npos);  // "BM"
  EXPECT_NE(svg.find("(a) APE AMCL"), std::string::npos);
  EXPECT_NE(svg.find("(b) RPE AMCL"), std::string::npos);
  EXPECT_NE(svg.find("url(#cbar)"), std::string::npos);
  EXPECT_GT(svg.find("</svg>"), svg.find("<polyline"));
}

// A TUM file with a huge coordinate: the APE of that pose is infinite, the
// colour scale's span too; the segment colour bins stay in range (a fuzzer
// found a NaN cast to int here) and the SVG is complete.
TEST(EvalPlot, InfiniteErrorsStillPlot) {
  std::vector<io::TumPose> ref;
  std::vector<io::TumPose> est;
  for (int i = 0; i < 10; ++i) {
    ref.push_back(pose(i, i, 0.0));
    est.push_back(pose(i, i, 0.01));
  }
  ref[4].x = -1.7e308;
  est[4].x = 1.7e308;
  const EvalResult r = evaluate(ref, est, {});
  ASSERT_TRUE(std::isinf(r.ape.stats.max));
  const std::string svg = plot_svg({{"huge", &r}}, {});
  EXPECT_NE(svg.find("(a) APE huge"), std::string::npos);
  EXPECT_GT(svg.find("</svg>"), svg.find("<polyline"));
}

}  // namespace
}  // namespace agriloc::eval
