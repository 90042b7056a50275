#include "agriloc/amcl/amcl.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "agriloc/amcl/fast_math.hpp"
#include "agriloc/amcl/kld.hpp"
#include "agriloc/amcl/nav2_models.hpp"
#include "agriloc/amcl/rng.hpp"

namespace agriloc::amcl {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr std::int8_t kFreeMax = 25;       // cells in [0, 25) are free (nav2 free_thresh 0.25)
constexpr double kLostWeightRatio = 0.1;
constexpr double kLlFastAlpha = 0.2;   // lost detector: fast EMA rate per sensor update (~5 updates)
constexpr double kLlSlowAlpha = 0.02;  // lost detector: slow reference rate (~50 updates)   // w_fast / w_slow below this: the scans are not explained
constexpr int kKldIterations = 12;         // fixed-point iterations of the KLD particle count
constexpr double kMinCovVariance = 1e-9;   // regularisation of init / injection covariances
constexpr double kMinTransForHeadingM = 0.01;

enum class SensorModel : std::uint8_t { kLikelihoodField, kBeam };
enum class MotionModel : std::uint8_t { kDifferential, kOmni };

/// Wrap an angle that is at most a few turns off (cheaper than fmod).
double wrap(double a) noexcept {
  if (a > kPi) a -= kTwoPi;
  if (a <= -kPi) a += kTwoPi;
  if (a > kPi || a <= -kPi) a = normalize_angle(a);
  return a;
}

bool finite_pose(const Pose2& p) noexcept {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

struct Chol3 {
  std::array<double, 6> l{};  // l00, l10, l11, l20, l21, l22
};

Chol3 cholesky(const Cov3& c_in) noexcept {
  Cov3 c = c_in;
  for (auto& v : c) {
    if (!std::isfinite(v)) v = 0.0;
  }
  const double c00 = c[0];
  const double c10 = 0.5 * (c[1] + c[3]);
  const double c11 = c[4];
  const double c20 = 0.5 * (c[2] + c[6]);
  const double c21 = 0.5 * (c[5] + c[7]);
  const double c22 = c[8];
  Chol3 r;
  const double l00 = std::sqrt(std::max(c00, kMinCovVariance));
  const double l10 = c10 / l00;
  const double l11 = std::sqrt(std::max(c11 - l10 * l10, kMinCovVariance));
  const double l20 = c20 / l00;
  const double l21 = (c21 - l20 * l10) / l11;
  const double l22 = std::sqrt(std::max(c22 - l20 * l20 - l21 * l21, kMinCovVariance));
  r.l = {l00, l10, l11, l20, l21, l22};
  return r;
}

Pose2 sample_gaussian(Rng& rng, const Pose2& mean, const Chol3& ch) noexcept {
  const double n0 = rng.normal();
  const double n1 = rng.normal();
  const double n2 = rng.normal();
  const auto& l = ch.l;
  return {mean.x + l[0] * n0, mean.y + l[1] * n0 + l[2] * n1,
          wrap(mean.yaw + l[3] * n0 + l[4] * n1 + l[5] * n2)};
}

struct BinStats {
  KldBin bin{};
  double w{0.0};
  double sx{0.0};
  double sy{0.0};
  double sc{0.0};
  double ss{0.0};
  std::int32_t parent{0};
  std::int32_t count{0};
};

struct ClusterAcc {
  double w{0.0};
  double sx{0.0};
  double sy{0.0};
  double sc{0.0};
  double ss{0.0};
};

}  // namespace

class AmclImpl {
 public:
  AmclImpl(const OccupancyGrid& map, const AmclParams& p, const LaserParams& laser);

  void init_gaussian(const Pose2& mean, const Cov3& cov) noexcept;
  void init_global() noexcept;
  void reset_after_init(bool global) noexcept;
  bool update(const OdometrySample& odom, const LaserScan& scan, bool force) noexcept;
  bool update_due(const OdometrySample& odom) const noexcept;
  void update_odometry(const OdometrySample& odom) noexcept;
  void recompute_estimate() noexcept;
  void inject_gaussian(const Pose2& mean, const Cov3& cov, double fraction) noexcept;

  std::span<Particle> particles() noexcept { return {buf_[cur_].data(), n_}; }

  // Geometry of the map only: its cells live on in the likelihood field's key
  // table (and the free runs), so no 1 B/cell copy of the grid is kept.
  struct MapGeometry {
    int width_cells{0};
    int height_cells{0};
    double resolution_m{1.0};
    Pose2 origin_pose{};
    [[nodiscard]] int width() const noexcept { return width_cells; }
    [[nodiscard]] double resolution() const noexcept { return resolution_m; }
    [[nodiscard]] const Pose2& origin() const noexcept { return origin_pose; }
    [[nodiscard]] bool in_bounds(int col, int row) const noexcept {
      return col >= 0 && row >= 0 && col < width_cells && row < height_cells;
    }
    void world_to_cell(Point2 p, int& col, int& row) const noexcept {
      const Point2 local = origin_pose.inverse() * p;
      col = static_cast<int>(std::floor(local.x / resolution_m));
      row = static_cast<int>(std::floor(local.y / resolution_m));
    }
  };
  MapGeometry map_;
  AmclParams p_;
  LaserParams laser_;
  LikelihoodField field_;
  AmclEstimate est_{};
  AmclStats stats_{};
  bool initialized_{false};
  bool force_{false};
  Pose2 odom_ref_{};  ///< odom_T_base at the last filter update (particles' frame)
  std::size_t limit_n_{0};  ///< run-time cap (set_particle_limit), 0 = none
  ParallelRunner* parallel_{nullptr};  ///< set_parallel; nullptr = this thread only

 private:
  // Pipeline steps.
  void propagate(const OdometryDelta& d) noexcept;
  int prepare_beams(const LaserScan& scan) noexcept;
  int prepare_beams_nav2(const LaserScan& scan) noexcept;  ///< semantics nav2 (nav2_models.hpp)
  void store_beam(int j, int i, double r, const LaserScan& scan) noexcept;
  void reweight_likelihood_field(int m) noexcept;
  void score_particles(std::size_t first, std::size_t last, std::size_t beams) noexcept;
  void to_grid_frame(std::size_t first, std::size_t last) noexcept;
  void reweight_beam_model(int m) noexcept;
  void normalize(int beams_for_tempering) noexcept;
  void compute_estimate() noexcept;
  void resample() noexcept;
  [[nodiscard]] std::size_t kld_target() const noexcept;
  [[nodiscard]] Pose2 random_free_pose() noexcept;
  [[nodiscard]] double ray_cast(const Pose2& map_T_laser_ray, double range_max) const noexcept;
  std::int32_t find_root(std::int32_t s) noexcept;
  void propagate_estimate() noexcept;
  void ensure_trig() noexcept;  ///< fill cos_yaw_/sin_yaw_ for the current set if stale

  SensorModel sensor_{SensorModel::kLikelihoodField};
  // semantics nav2: nav2_amcl's maths (nav2_models.hpp); the per-key tables
  // score_tab_ points to (pz^3 for likelihood_field, log pz for _prob).
  bool nav2_{false};
  nav2::MixtureParams nav2_mix_{};
  std::vector<float> nav2_pz3_, nav2_log_pz_;
  const float* score_tab_{nullptr};
  MotionModel motion_{MotionModel::kDifferential};
  Rng rng_;
  double kld_z_{0.0};
  std::size_t max_n_{0};
  std::size_t cap_n_{0};  ///< buffer size: max(max_particles, global_particles)
  std::size_t min_n_{0};
  double range_max_m_{30.0};
  Pose2 base_T_laser_{};

  std::array<std::vector<Particle>, 2> buf_{};
  int cur_{0};
  std::size_t n_{0};
  bool weights_uniform_{true};

  // SoA scratch for the sensor model (padded-grid frame, cell units).
  std::vector<float> gx_, gy_, gc_, gs_;
  std::vector<float> acc_, tmp_, skipped_acc_;
  std::vector<std::int32_t> bin_of_;
  std::vector<double> cos_yaw_, sin_yaw_;  // per particle of the current set
  bool trig_valid_{false};
  std::vector<std::uint32_t> order_;

  // Beams of the current scan (selected subset).
  std::vector<float> beam_bx_, beam_by_;   // base-frame endpoint / resolution [cells]
  std::vector<double> beam_range_m_;       // measured range (range_max for no return)
  std::vector<double> beam_angle_rad_;     // angle in the laser frame
  std::vector<int> eligible_;

  KldHistogram hist_;
  std::vector<BinStats> bins_;       // by hist slot
  std::vector<ClusterAcc> clusters_;  // by root slot
  // Free space as runs of consecutive free cells (row-major): run k starts at
  // cell free_run_first_[k] and holds free cells free_run_begin_[k] ..
  // free_run_begin_[k + 1] - 1 of the free-cell enumeration (8 B per run
  // instead of 4 B per free cell: 0.2 MB instead of 20 MB on the paper map).
  std::vector<std::int32_t> free_run_first_;
  std::vector<std::int32_t> free_run_begin_;  ///< size runs + 1; back() = free cell count

  Pose2 filter_pose_{};  ///< heaviest-cluster mean at odom_ref_
  Pose2 last_odom_{};
  bool have_odom_ref_{false};
  bool global_mode_{false};
  int updates_since_resample_{0};
  double w_slow_{0.0};
  double w_fast_{0.0};
  // Lost-belief detector (lost_ll_drop): EMAs of the mean log-likelihood per beam.
  bool ll_ref_valid_{false};
  double ll_fast_{0.0};
  double ll_slow_{0.0};
  std::int64_t ll_drop_updates_{0};
  void update_lost_detector() noexcept;
};

// ---------------------------------------------------------------- construction

namespace {
LikelihoodFieldParams field_params(const AmclParams& p, const LaserParams& laser) {
  LikelihoodFieldParams f;
  f.max_dist_m = p.laser_likelihood_max_dist;
  f.z_hit = p.z_hit;
  f.z_rand = p.z_rand;
  f.sigma_hit_m = p.sigma_hit;
  f.range_max_m = p.laser_max_range > 0.0 ? p.laser_max_range : laser.range_max_m;
  return f;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("amcl: " + what);
}
}  // namespace

AmclImpl::AmclImpl(const OccupancyGrid& map, const AmclParams& p, const LaserParams& laser)
    : map_{map.width(), map.height(), map.resolution(), map.origin()},
      p_(p),
      laser_(laser),
      rng_(static_cast<std::uint64_t>(p.seed)) {
  assert_params(p, "amcl");  // validated by the loader; the map is checked here
  assert_params(laser, "laser");
  require(!map.empty() && map.width() > 0 && map.height() > 0, "map is empty");
  require(map.resolution() > 0.0, "map resolution must be > 0");
  sensor_ = p.laser_model_type == LaserModel::kBeam ? SensorModel::kBeam : SensorModel::kLikelihoodField;
  motion_ = p.robot_model_type == RobotModel::kOmnidirectional ? MotionModel::kOmni : MotionModel::kDifferential;
  field_ = LikelihoodField(map, field_params(p, laser));
  nav2_ = p.semantics == Semantics::kNav2;
  kld_z_ = nav2_ ? p.pf_z : normal_quantile(p.pf_z);
  score_tab_ = field_.log_likelihood_of_key().data();
  if (nav2_) {
    nav2_mix_ = {p.z_hit, p.z_short, p.z_max, p.z_rand, p.sigma_hit, p.lambda_short,
                 p.laser_max_range > 0.0 ? std::min(p.laser_max_range, laser.range_max_m) : laser.range_max_m};
    const auto keys = field_.distance_of_key().size();
    nav2_pz3_.assign(keys, 0.0F);
    nav2_log_pz_.assign(keys, 0.0F);
    nav2::fill_key_tables(field_.distance_of_key(), nav2_mix_, nav2_pz3_, nav2_log_pz_);
    score_tab_ = p.laser_model_type == LaserModel::kLikelihoodField ? nav2_pz3_.data() : nav2_log_pz_.data();
  }
  max_n_ = static_cast<std::size_t>(p.max_particles);
  cap_n_ = std::max(max_n_, static_cast<std::size_t>(std::max<std::int64_t>(p.global_particles, 0)));
  min_n_ = static_cast<std::size_t>(p.min_particles);
  range_max_m_ = field_.params().range_max_m;
  base_T_laser_ = laser.base_T_laser_pose();

  for (auto& b : buf_) b.assign(cap_n_, Particle{});
  for (auto* v : {&gx_, &gy_, &gc_, &gs_, &acc_, &tmp_, &skipped_acc_}) v->assign(cap_n_, 0.0F);
  bin_of_.assign(cap_n_, 0);
  cos_yaw_.assign(cap_n_, 1.0);
  sin_yaw_.assign(cap_n_, 0.0);
  order_.assign(cap_n_, 0);
  const auto nb = static_cast<std::size_t>(kMaxBeams);
  beam_bx_.assign(nb, 0.0F);
  beam_by_.assign(nb, 0.0F);
  beam_range_m_.assign(nb, 0.0);
  beam_angle_rad_.assign(nb, 0.0);
  eligible_.assign(nb, 0);
  hist_ = KldHistogram(cap_n_);
  bins_.assign(hist_.capacity(), BinStats{});
  clusters_.assign(hist_.capacity(), ClusterAcc{});

  const auto& data = map.data();
  const auto is_free = [&data](std::size_t i) { return data[i] >= 0 && data[i] < kFreeMax; };
  std::size_t runs = 0;
  for (std::size_t i = 0; i < data.size(); ++i) runs += is_free(i) && (i == 0 || !is_free(i - 1)) ? 1U : 0U;
  free_run_first_.reserve(runs);
  free_run_begin_.reserve(runs + 1);
  std::int32_t free_count = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    if (!is_free(i)) continue;
    if (i == 0 || !is_free(i - 1)) {
      free_run_first_.push_back(static_cast<std::int32_t>(i));
      free_run_begin_.push_back(free_count);
    }
    ++free_count;
  }
  free_run_begin_.push_back(free_count);
  require(free_count > 0, "map has no free cell");
}

// -------------------------------------------------------------- initialisation

// The state every (re-)initialisation starts from, once the new set is drawn.
void AmclImpl::reset_after_init(bool global) noexcept {
  weights_uniform_ = true;
  trig_valid_ = false;
  global_mode_ = global;
  initialized_ = true;
  force_ = true;
  w_slow_ = 0.0;
  w_fast_ = 0.0;
  updates_since_resample_ = 0;
  ll_ref_valid_ = false;
  ll_drop_updates_ = 0;
  est_ = AmclEstimate{};
  odom_ref_ = last_odom_;
  compute_estimate();
}

void AmclImpl::init_gaussian(const Pose2& mean, const Cov3& cov) noexcept {
  const Chol3 ch = cholesky(cov);
  n_ = max_n_;
  auto& set = buf_[cur_];
  const double w = 1.0 / static_cast<double>(n_);
  for (std::size_t i = 0; i < n_; ++i) set[i] = {sample_gaussian(rng_, mean, ch), w};
  ++stats_.gaussian_inits;
  reset_after_init(false);
}

Pose2 AmclImpl::random_free_pose() noexcept {
  // The k-th free cell, uniformly: find its run by binary search.
  const auto k = static_cast<std::int32_t>(rng_.below(static_cast<std::uint64_t>(free_run_begin_.back())));
  const auto run = static_cast<std::size_t>(
      std::upper_bound(free_run_begin_.begin(), free_run_begin_.end(), k) - free_run_begin_.begin() - 1);
  const auto cell = static_cast<std::size_t>(free_run_first_[run] + (k - free_run_begin_[run]));
  const auto w = static_cast<std::size_t>(map_.width());
  const double res = map_.resolution();
  const Point2 local{(static_cast<double>(cell % w) + rng_.uniform()) * res,
                     (static_cast<double>(cell / w) + rng_.uniform()) * res};
  const Point2 pm = map_.origin() * local;
  return {pm.x, pm.y, rng_.uniform(-kPi, kPi)};
}

void AmclImpl::init_global() noexcept {
  n_ = cap_n_;  // global_particles if larger than max_particles, kept until kTracking
  auto& set = buf_[cur_];
  const double w = 1.0 / static_cast<double>(n_);
  for (std::size_t i = 0; i < n_; ++i) set[i] = {random_free_pose(), w};
  ++stats_.global_inits;
  reset_after_init(true);
}

// ---------------------------------------------------------------------- update

bool AmclImpl::update(const OdometrySample& odom, const LaserScan& scan, bool force) noexcept {
  if (!initialized_) return false;
  ++stats_.odometry_samples;
  last_odom_ = odom.odom_T_base;
  est_.stamp_ns = odom.stamp_ns;
  if (!have_odom_ref_) {
    odom_ref_ = odom.odom_T_base;
    have_odom_ref_ = true;
    force_ = true;
  }
  const OdometryDelta d = odometry_delta(odom_ref_, odom.odom_T_base);
  const bool moved = nav2_ ? nav2::update_due(odom_ref_, odom.odom_T_base, p_.update_min_d, p_.update_min_a)
                           : std::hypot(d.dx_m, d.dy_m) >= p_.update_min_d ||
                                 std::abs(d.dyaw_rad) >= p_.update_min_a;
  if (!(moved || force || force_)) {
    propagate_estimate();
    return false;
  }

  propagate(d);
  odom_ref_ = odom.odom_T_base;
  const int m = prepare_beams(scan);
  if (m < 2) {
    ++stats_.invalid_scans;
    force_ = true;  // keep the pending update for the next usable scan
    compute_estimate();
    return false;
  }
  if (sensor_ == SensorModel::kBeam) {
    reweight_beam_model(m);
  } else {
    reweight_likelihood_field(m);
  }
  normalize(est_.beams_used);
  update_lost_detector();
  compute_estimate();
  est_.last_filter_stamp_ns = scan.stamp_ns;
  ++est_.filter_updates;
  ++stats_.filter_updates;

  ++updates_since_resample_;
  est_.resampled = false;
  est_.injected = 0;
  const bool interval_due = updates_since_resample_ >= p_.resample_interval;
  const bool ess_low = !p_.selective_resampling ||
                       est_.effective_sample_size < p_.resample_ess_fraction * static_cast<double>(n_);
  if (interval_due && ess_low) {
    resample();
    updates_since_resample_ = 0;
  }
  est_.particle_count = static_cast<int>(n_);
  force_ = false;
  return true;
}

bool AmclImpl::update_due(const OdometrySample& odom) const noexcept {
  if (!initialized_) return false;
  if (!have_odom_ref_ || force_) return true;
  if (nav2_) return nav2::update_due(odom_ref_, odom.odom_T_base, p_.update_min_d, p_.update_min_a);
  const OdometryDelta d = odometry_delta(odom_ref_, odom.odom_T_base);
  return std::hypot(d.dx_m, d.dy_m) >= p_.update_min_d || std::abs(d.dyaw_rad) >= p_.update_min_a;
}

void AmclImpl::update_odometry(const OdometrySample& odom) noexcept {
  ++stats_.odometry_samples;
  last_odom_ = odom.odom_T_base;
  if (!have_odom_ref_) {
    odom_ref_ = odom.odom_T_base;
    have_odom_ref_ = true;
  }
  if (!initialized_) return;
  est_.stamp_ns = odom.stamp_ns;
  propagate_estimate();
}

void AmclImpl::propagate_estimate() noexcept {
  est_.map_T_base = filter_pose_ * odom_ref_.between(last_odom_);
}

// ------------------------------------------------------------------ propagate

void AmclImpl::propagate(const OdometryDelta& d) noexcept {
  auto& set = buf_[cur_];
  if (motion_ == MotionModel::kDifferential) {
    const MotionNoise nz = differential_noise(d, p_);
    for (std::size_t i = 0; i < n_; ++i) {
      Pose2& q = set[i].pose;
      const double r1 = d.rot1_rad - rng_.normal(nz.rot1);
      const double t = d.trans_m - rng_.normal(nz.trans);
      const double r2 = d.rot2_rad - rng_.normal(nz.rot2);
      const double h = q.yaw + r1;
      double sh = 0.0;
      double ch = 0.0;
      fast_sincos(h, sh, ch);
      q.x += t * ch;
      q.y += t * sh;
      q.yaw = wrap(h + r2);
      fast_sincos(q.yaw, sin_yaw_[i], cos_yaw_[i]);
    }
    trig_valid_ = true;
    return;
  }
  // Omnidirectional: translate along the bearing of the motion with strafe noise.
  const double t = std::hypot(d.dx_m, d.dy_m);
  const double rot = d.dyaw_rad;
  const double t2 = t * t;
  const double r2 = rot * rot;
  const double s_trans = std::sqrt(p_.alpha3 * t2 + p_.alpha1 * r2);
  const double s_rot = std::sqrt(p_.alpha4 * r2 + p_.alpha2 * t2);
  const double s_strafe = std::sqrt(p_.alpha1 * r2 + p_.alpha5 * t2);
  const double bearing = t < kMinTransForHeadingM ? 0.0 : std::atan2(d.dy_m, d.dx_m);
  for (std::size_t i = 0; i < n_; ++i) {
    Pose2& q = set[i].pose;
    const double b = q.yaw + bearing;
    const double th = t + rng_.normal(s_trans);
    const double st = rng_.normal(s_strafe);
    double sb = 0.0;
    double cb = 0.0;
    fast_sincos(b, sb, cb);
    q.x += th * cb - st * sb;
    q.y += th * sb + st * cb;
    q.yaw = wrap(q.yaw + rot + rng_.normal(s_rot));
    fast_sincos(q.yaw, sin_yaw_[i], cos_yaw_[i]);
  }
  trig_valid_ = true;
}

void AmclImpl::ensure_trig() noexcept {
  if (trig_valid_) return;
  const auto& set = buf_[cur_];
  for (std::size_t i = 0; i < n_; ++i) fast_sincos(set[i].pose.yaw, sin_yaw_[i], cos_yaw_[i]);
  trig_valid_ = true;
}

// ------------------------------------------------------------------- reweight

int AmclImpl::prepare_beams(const LaserScan& scan) noexcept {
  if (nav2_) return prepare_beams_nav2(scan);
  const double rmin = p_.laser_min_range >= 0.0
                          ? p_.laser_min_range
                          : (scan.range_min_m > 0.0 ? scan.range_min_m : laser_.range_min_m);
  const double rmax = p_.laser_max_range > 0.0
                          ? p_.laser_max_range
                          : (scan.range_max_m > 0.0 ? scan.range_max_m : laser_.range_max_m);
  const int count = std::clamp(scan.count, 0, kMaxBeams);
  const bool beam_model = sensor_ == SensorModel::kBeam;
  int ne = 0;
  for (int i = 0; i < count; ++i) {
    const float r = scan.ranges_m[static_cast<std::size_t>(i)];
    const bool valid = std::isfinite(r) && r >= rmin && r < rmax;
    const bool no_return = beam_model && (r == std::numeric_limits<float>::infinity() ||
                                          (std::isfinite(r) && r >= rmax));
    if (valid || no_return) eligible_[static_cast<std::size_t>(ne++)] = i;
  }
  const int m = std::min(ne, static_cast<int>(p_.max_beams));
  est_.beams_used = 0;
  est_.beams_skipped = 0;
  if (m < 2) return m;
  const double inv_res = 1.0 / map_.resolution();
  for (int j = 0; j < m; ++j) {
    // Evenly spaced over the eligible beams (first and last included).
    const int e = m == ne ? j
                          : static_cast<int>((static_cast<std::int64_t>(j) * (ne - 1)) / (m - 1));
    const int i = eligible_[static_cast<std::size_t>(e)];
    const auto ju = static_cast<std::size_t>(j);
    double r = scan.ranges_m[static_cast<std::size_t>(i)];
    if (!std::isfinite(r) || r >= rmax) r = rmax;
    const double a = scan.angle(i);
    const Point2 pb = base_T_laser_ * Point2{r * std::cos(a), r * std::sin(a)};
    beam_bx_[ju] = static_cast<float>(pb.x * inv_res);
    beam_by_[ju] = static_cast<float>(pb.y * inv_res);
    beam_range_m_[ju] = r;
    beam_angle_rad_[ju] = a;
  }
  est_.beams_used = m;
  return m;
}

// Beam j of the prepared set: scan beam i at range r (laser frame -> base frame, cells).
void AmclImpl::store_beam(int j, int i, double r, const LaserScan& scan) noexcept {
  const auto ju = static_cast<std::size_t>(j);
  const double inv_res = 1.0 / map_.resolution();
  const double a = scan.angle(i);
  const Point2 pb = base_T_laser_ * Point2{r * std::cos(a), r * std::sin(a)};
  beam_bx_[ju] = static_cast<float>(pb.x * inv_res);
  beam_by_[ju] = static_cast<float>(pb.y * inv_res);
  beam_range_m_[ju] = r;
  beam_angle_rad_[ju] = a;
}

// nav2's beam selection: every step-th beam of the whole scan; readings at or
// below range_min count as range_max; NaN skipped; the likelihood-field models
// skip range_max readings, the beam model keeps them (its z_max part).
int AmclImpl::prepare_beams_nav2(const LaserScan& scan) noexcept {
  const double scan_max = scan.range_max_m > 0.0 ? scan.range_max_m : laser_.range_max_m;
  const double scan_min = scan.range_min_m > 0.0 ? scan.range_min_m : laser_.range_min_m;
  const double rmax = p_.laser_max_range > 0.0 ? std::min(scan_max, p_.laser_max_range) : scan_max;
  const double rmin = p_.laser_min_range > 0.0 ? std::max(scan_min, p_.laser_min_range) : scan_min;
  const int count = std::clamp(scan.count, 0, kMaxBeams);
  const int step = nav2::beam_step(count, p_.max_beams);
  const bool beam_model = sensor_ == SensorModel::kBeam;
  if (beam_model) nav2_mix_.range_max_m = rmax;  // the beam model's z_max / z_rand use this scan's
  int m = 0;
  for (int i = 0; i < count; i += step) {
    const double raw = scan.ranges_m[static_cast<std::size_t>(i)];
    if (std::isnan(raw)) continue;
    const double r = nav2::effective_range(raw, rmin, rmax);
    if (beam_model ? !(r <= rmax) : !(r < rmax)) continue;
    store_beam(m++, i, r, scan);
  }
  est_.beams_used = m;
  est_.beams_skipped = 0;
  return m;
}

// The likelihood-field log weight of particles [first, last) over the mu
// prepared beams, into acc_ (log p per cell = ll_of_key[key[cell]]: a 2-byte
// gather from the map-size key table, then a hit in the few-KB per-key table,
// L1 resident). Particle-outer: the endpoint cell indices of all
// beams of one particle are computed in a branch-free, vectorisable loop
// (floor in float is exact: indices < 2^24), then gathered and summed. Reads
// the per-scan tables only and writes acc_[first, last): safe to run for
// disjoint ranges on several threads, and the result of a particle does not
// depend on the split.
void AmclImpl::score_particles(std::size_t first, std::size_t last, std::size_t mu) noexcept {
  const std::uint16_t* __restrict keys = field_.key_table().data();
  const float* __restrict tab = score_tab_;  // semantics nav2: pz^3 or log pz per key
  const auto pwf = static_cast<float>(field_.padded_width());
  const auto xmax = static_cast<float>(field_.padded_width() - 1);
  const auto ymax = static_cast<float>(field_.padded_height() - 1);
  const float* __restrict px = gx_.data();
  const float* __restrict py = gy_.data();
  const float* __restrict pc = gc_.data();
  const float* __restrict ps = gs_.data();
  const float* __restrict bxs = beam_bx_.data();
  const float* __restrict bys = beam_by_.data();
  float* __restrict acc = acc_.data();
  std::int32_t idx[kMaxBeams];  // per call: threads never share it
  for (std::size_t i = first; i < last; ++i) {
    const float x0 = px[i];
    const float y0 = py[i];
    const float c = pc[i];
    const float s = ps[i];
    for (std::size_t j = 0; j < mu; ++j) {
      const float x = std::min(std::max(x0 + c * bxs[j] - s * bys[j], 0.0F), xmax);
      const float y = std::min(std::max(y0 + s * bxs[j] + c * bys[j], 0.0F), ymax);
      const auto fx = static_cast<float>(static_cast<std::int32_t>(x));
      const auto fy = static_cast<float>(static_cast<std::int32_t>(y));
      idx[j] = static_cast<std::int32_t>(fy * pwf + fx);
    }
    // Four partial sums break the add-latency chain (no -ffast-math needed).
    float s0 = 0.0F;
    float s1 = 0.0F;
    float s2 = 0.0F;
    float s3 = 0.0F;
    std::size_t j = 0;
    for (; j + 4 <= mu; j += 4) {
      s0 += tab[keys[idx[j]]];
      s1 += tab[keys[idx[j + 1]]];
      s2 += tab[keys[idx[j + 2]]];
      s3 += tab[keys[idx[j + 3]]];
    }
    for (; j < mu; ++j) s0 += tab[keys[idx[j]]];
    acc[i] = (s0 + s1) + (s2 + s3);
  }
}

// Particles [first, last) in the padded grid frame (cell units; +1 for the
// padding): rotate by -origin.yaw about the origin, using the cached particle
// trig. Writes gx_..gs_ and clears acc_ for those particles only.
void AmclImpl::to_grid_frame(std::size_t first, std::size_t last) noexcept {
  const Pose2& o = map_.origin();
  const double co = std::cos(o.yaw);
  const double so = std::sin(o.yaw);
  const double inv_res = 1.0 / map_.resolution();
  const auto& set = buf_[cur_];
  for (std::size_t i = first; i < last; ++i) {
    const Pose2& q = set[i].pose;
    acc_[i] = 0.0F;
    if (!finite_pose(q)) {
      gx_[i] = gy_[i] = gc_[i] = gs_[i] = 0.0F;
      continue;
    }
    const double dx = q.x - o.x;
    const double dy = q.y - o.y;
    gx_[i] = static_cast<float>((co * dx + so * dy) * inv_res + 1.0);
    gy_[i] = static_cast<float>((-so * dx + co * dy) * inv_res + 1.0);
    gc_[i] = static_cast<float>(cos_yaw_[i] * co + sin_yaw_[i] * so);
    gs_[i] = static_cast<float>(sin_yaw_[i] * co - cos_yaw_[i] * so);
  }
}

void AmclImpl::reweight_likelihood_field(int m) noexcept {
  ensure_trig();
  const auto n = n_;
  // Beam skipping (nav2's likelihood_field_prob idea) only once converged;
  // semantics nav2: always, and only with likelihood_field_prob, as nav2.
  const bool skip = nav2_ ? p_.do_beamskip && p_.laser_model_type == LaserModel::kLikelihoodFieldProb
                          : p_.do_beamskip && est_.state == LocalizationState::kTracking;
  if (!skip) {
    const auto mu = static_cast<std::size_t>(m);
    if (parallel_ != nullptr && n >= Amcl::kParallelMinParticles) {
      struct Ctx {
        AmclImpl* self;
        std::size_t m;
      } ctx{this, mu};
      parallel_->run((n + Amcl::kParallelChunk - 1) / Amcl::kParallelChunk,
                     [](void* c, std::size_t chunk) noexcept {
                       auto* x = static_cast<Ctx*>(c);
                       const std::size_t b = chunk * Amcl::kParallelChunk;
                       const std::size_t e = std::min(b + Amcl::kParallelChunk, x->self->n_);
                       x->self->to_grid_frame(b, e);
                       x->self->score_particles(b, e, x->m);
                     },
                     &ctx);
    } else {
      to_grid_frame(0, n);
      score_particles(0, n, mu);
    }
    if (nav2_ && p_.laser_model_type == LaserModel::kLikelihoodField) {
      for (std::size_t i = 0; i < n; ++i) acc_[i] = std::log1p(acc_[i]);  // p = 1 + sum pz^3
    }
    return;
  }
  to_grid_frame(0, n);

  // Beam-outer: count per beam how many particles explain it.
  const std::uint16_t* __restrict keys = field_.key_table().data();
  const float* __restrict tab = score_tab_;
  const float* __restrict dist = field_.distance_of_key().data();
  const auto skip_dist = static_cast<float>(p_.beam_skip_distance);
  const int pw = field_.padded_width();
  const auto xmax = static_cast<float>(field_.padded_width() - 1);
  const auto ymax = static_cast<float>(field_.padded_height() - 1);
  const float* __restrict px = gx_.data();
  const float* __restrict py = gy_.data();
  const float* __restrict pc = gc_.data();
  const float* __restrict ps = gs_.data();
  const float hit_ll = field_.log_likelihood_of_distance(p_.beam_skip_distance);
  const auto min_hits = static_cast<std::size_t>(p_.beam_skip_threshold * static_cast<double>(n));
  float* __restrict acc = acc_.data();
  float* __restrict tmp = tmp_.data();
  float* __restrict sk = skipped_acc_.data();
  for (std::size_t i = 0; i < n; ++i) sk[i] = 0.0F;
  int skipped = 0;
  for (int j = 0; j < m; ++j) {
    const float bx = beam_bx_[static_cast<std::size_t>(j)];
    const float by = beam_by_[static_cast<std::size_t>(j)];
    std::size_t hits = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const float x = std::min(std::max(px[i] + pc[i] * bx - ps[i] * by, 0.0F), xmax);
      const float y = std::min(std::max(py[i] + ps[i] * bx + pc[i] * by, 0.0F), ymax);
      const std::uint16_t key = keys[static_cast<int>(y) * pw + static_cast<int>(x)];
      const float ll = tab[key];
      tmp[i] = ll;
      hits += (nav2_ ? dist[key] < skip_dist : ll >= hit_ll) ? 1U : 0U;
    }
    const bool use = nav2_ ? nav2::beam_explained(hits, n, p_.beam_skip_threshold) : hits >= min_hits;
    float* dst = use ? acc : sk;
    if (!use) ++skipped;
    for (std::size_t i = 0; i < n; ++i) dst[i] += tmp[i];
  }
  if (nav2_ ? nav2::beam_skip_fallback(skipped, m, p_.beam_skip_error_threshold)
            : static_cast<double>(skipped) > p_.beam_skip_error_threshold * static_cast<double>(m)) {
    for (std::size_t i = 0; i < n; ++i) acc[i] += sk[i];  // too many unexplained: use every beam
    skipped = 0;
  }
  est_.beams_skipped = skipped;
  est_.beams_used = m - skipped;
}

double AmclImpl::ray_cast(const Pose2& ray, double range_max) const noexcept {
  // Sphere tracing on the distance map: step by the distance to the nearest
  // obstacle (minus a cell for safety), at least half a cell.
  const double res = map_.resolution();
  const double c = std::cos(ray.yaw);
  const double s = std::sin(ray.yaw);
  double t = 0.0;
  while (t < range_max) {
    int col = 0;
    int row = 0;
    map_.world_to_cell({ray.x + c * t, ray.y + s * t}, col, row);
    if (!map_.in_bounds(col, row)) return range_max;
    const double dist = field_.distance_m(col, row);
    if (dist < 0.5 * res) return t;
    t += std::max(dist - res, 0.5 * res);
  }
  return range_max;
}

void AmclImpl::reweight_beam_model(int m) noexcept {
  const auto& set = buf_[cur_];
  const double sigma = p_.sigma_hit;
  const double gauss_norm = 1.0 / (std::sqrt(2.0 * kPi) * sigma);
  const double rmax = range_max_m_;
  for (std::size_t i = 0; i < n_; ++i) {
    const Pose2& q = set[i].pose;
    if (!finite_pose(q)) {
      acc_[i] = -1e30F;
      continue;
    }
    const Pose2 map_T_laser = q * base_T_laser_;
    if (nav2_) {  // nav2: p = 1 + sum pz^3 over its unnormalised mixture
      double cubes = 0.0;
      for (int j = 0; j < m; ++j) {
        const auto ju = static_cast<std::size_t>(j);
        const double zs = ray_cast({map_T_laser.x, map_T_laser.y, map_T_laser.yaw + beam_angle_rad_[ju]},
                                   nav2_mix_.range_max_m);
        const double pz = nav2::beam_pz(beam_range_m_[ju], zs, nav2_mix_);
        cubes += pz * pz * pz;
      }
      acc_[i] = static_cast<float>(std::log1p(cubes));
      continue;
    }
    double sum = 0.0;
    for (int j = 0; j < m; ++j) {
      const auto ju = static_cast<std::size_t>(j);
      const double z = beam_range_m_[ju];
      const double zs = ray_cast({map_T_laser.x, map_T_laser.y,
                                  map_T_laser.yaw + beam_angle_rad_[ju]}, rmax);
      double pz = 0.0;
      if (z < rmax) {
        const double dz = z - zs;
        pz += p_.z_hit * gauss_norm * std::exp(-0.5 * dz * dz / (sigma * sigma));
        pz += p_.z_rand / rmax;
        if (z < zs) {
          const double eta = 1.0 / (1.0 - std::exp(-p_.lambda_short * zs));
          pz += p_.z_short * eta * p_.lambda_short * std::exp(-p_.lambda_short * z);
        }
      } else {
        pz += p_.z_max;
      }
      sum += std::log(std::max(pz, 1e-300));
    }
    acc_[i] = static_cast<float>(sum);
  }
}

// ------------------------------------------------------------------ normalize

void AmclImpl::normalize(int beams) noexcept {
  auto& set = buf_[cur_];
  // Tempering policy: the configured effective beam count, or the broader
  // one while the set has not converged yet.
  const bool converged = std::max(est_.std_dev[0], est_.std_dev[1]) <= p_.tracking_max_std_m &&
                         est_.state != LocalizationState::kGlobal;
  const double eff = !converged && p_.unconverged_effective_beams > 0.0 ? p_.unconverged_effective_beams
                                                                        : p_.likelihood_effective_beams;
  const double scale = !nav2_ && eff > 0.0 && beams > 0 ? std::min(1.0, eff / static_cast<double>(beams)) : 1.0;
  // log w_i = log w_prev_i + scale * L_i, shifted by the maximum before exp.
  double lmax = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n_; ++i) {
    double lw = scale * static_cast<double>(acc_[i]);
    if (!weights_uniform_) {
      const double w = set[i].weight;
      lw = w > 0.0 && std::isfinite(w) ? lw + std::log(w) : -std::numeric_limits<double>::infinity();
    }
    set[i].weight = lw;  // temporarily the log weight
    lmax = std::max(lmax, lw);
  }
  if (!std::isfinite(lmax)) {  // every particle impossible: restart from uniform weights
    for (std::size_t i = 0; i < n_; ++i) set[i].weight = 1.0 / static_cast<double>(n_);
    weights_uniform_ = true;
    return;
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    const double w = std::exp(set[i].weight - lmax);
    set[i].weight = w;
    sum += w;
  }
  double sum_sq = 0.0;
  double mean_ll = 0.0;
  double max_ll = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n_; ++i) {
    const double w = set[i].weight / sum;
    set[i].weight = w;
    sum_sq += w * w;
    mean_ll += w * static_cast<double>(acc_[i]);
    max_ll = std::max(max_ll, static_cast<double>(acc_[i]));
  }
  // log of the mean (tempered) likelihood under the prior weights.
  double log_wavg = lmax + std::log(sum);
  if (weights_uniform_) log_wavg -= std::log(static_cast<double>(n_));
  const double b = static_cast<double>(std::max(beams, 1));
  est_.effective_sample_size = 1.0 / sum_sq;
  est_.mean_log_likelihood_per_beam = mean_ll / b;
  est_.max_log_likelihood_per_beam = max_ll / b;
  weights_uniform_ = false;

  // Augmented MCL: averages of the per-beam (geometric mean) likelihood.
  if (p_.recovery_alpha_slow > 0.0 && p_.recovery_alpha_fast > 0.0) {
    // nav2: w_avg = sum(w_prev p) / N; agriloc: the per-beam geometric mean.
    const double w_avg = nav2_ ? std::exp(log_wavg - std::log(static_cast<double>(n_)))
                               : std::exp(log_wavg / (scale * b));
    w_slow_ = w_slow_ == 0.0 ? w_avg : w_slow_ + p_.recovery_alpha_slow * (w_avg - w_slow_);
    w_fast_ = w_fast_ == 0.0 ? w_avg : w_fast_ + p_.recovery_alpha_fast * (w_avg - w_fast_);
  }
  est_.w_slow = w_slow_;
  est_.w_fast = w_fast_;
}

// ------------------------------------------------------------ lost detector

void AmclImpl::update_lost_detector() noexcept {
  if (p_.lost_ll_drop <= 0.0) return;
  const double ll = est_.mean_log_likelihood_per_beam;
  if (!ll_ref_valid_) {
    // The reference is taken once the filter tracks (a converging set has a
    // rising likelihood that must not count as a reference).
    if (est_.state != LocalizationState::kTracking) return;
    ll_fast_ = ll_slow_ = ll;
    ll_ref_valid_ = true;
    ll_drop_updates_ = 0;
    return;
  }
  ll_fast_ += kLlFastAlpha * (ll - ll_fast_);
  // Hysteresis: once lost, the fast average must come back within half the
  // drop (a wrong place that explains the scans a little better is not a recovery).
  const bool lost = ll_drop_updates_ >= p_.lost_updates;
  const double drop = lost ? 0.5 * p_.lost_ll_drop : p_.lost_ll_drop;
  if (ll_fast_ < ll_slow_ - drop) {
    ++ll_drop_updates_;  // the reference is frozen while the scans are not explained
  } else {
    ll_drop_updates_ = 0;
    ll_slow_ += kLlSlowAlpha * (ll - ll_slow_);
  }
}

// ------------------------------------------------------------------- estimate

std::int32_t AmclImpl::find_root(std::int32_t s) noexcept {
  std::int32_t r = s;
  while (bins_[static_cast<std::size_t>(r)].parent != r) r = bins_[static_cast<std::size_t>(r)].parent;
  while (bins_[static_cast<std::size_t>(s)].parent != r) {  // path compression
    const std::int32_t next = bins_[static_cast<std::size_t>(s)].parent;
    bins_[static_cast<std::size_t>(s)].parent = r;
    s = next;
  }
  return r;
}

void AmclImpl::compute_estimate() noexcept {
  ensure_trig();
  const auto& set = buf_[cur_];
  hist_.clear();
  for (std::size_t i = 0; i < n_; ++i) {
    const Particle& q = set[i];
    const KldBin b = kld_bin(q.pose);
    const std::size_t before = hist_.size();
    const std::int32_t slot = hist_.insert(kld_key(b));
    BinStats& bs = bins_[static_cast<std::size_t>(slot)];
    if (hist_.size() != before) bs = BinStats{b, 0.0, 0.0, 0.0, 0.0, 0.0, slot, 0};
    bs.w += q.weight;
    bs.sx += q.weight * q.pose.x;
    bs.sy += q.weight * q.pose.y;
    bs.sc += q.weight * cos_yaw_[i];
    bs.ss += q.weight * sin_yaw_[i];
    ++bs.count;
    bin_of_[i] = slot;
  }
  // Connected bins (26-neighbourhood, yaw wrapped) form clusters: union-find
  // over half of the neighbour offsets covers every pair once.
  for (const std::int32_t s : hist_.used_slots()) {
    const KldBin b = bins_[static_cast<std::size_t>(s)].bin;
    for (int dx = 0; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dyaw = -1; dyaw <= 1; ++dyaw) {
          if (dx == 0 && (dy < 0 || (dy == 0 && dyaw <= 0))) continue;
          const KldBin nb{b.ix + dx, b.iy + dy, (b.iyaw + dyaw + kKldYawBins) % kKldYawBins};
          const std::int32_t t = hist_.find(kld_key(nb));
          if (t == KldHistogram::kNone) continue;
          const std::int32_t ra = find_root(s);
          const std::int32_t rb = find_root(t);
          if (ra != rb) bins_[static_cast<std::size_t>(std::max(ra, rb))].parent = std::min(ra, rb);
        }
      }
    }
  }
  for (const std::int32_t s : hist_.used_slots()) clusters_[static_cast<std::size_t>(s)] = ClusterAcc{};
  int cluster_count = 0;
  for (const std::int32_t s : hist_.used_slots()) {
    const std::int32_t r = find_root(s);
    if (r == s) ++cluster_count;
    const BinStats& bs = bins_[static_cast<std::size_t>(s)];
    ClusterAcc& c = clusters_[static_cast<std::size_t>(r)];
    c.w += bs.w;
    c.sx += bs.sx;
    c.sy += bs.sy;
    c.sc += bs.sc;
    c.ss += bs.ss;
  }
  std::int32_t best = KldHistogram::kNone;
  double best_w = -1.0;
  double second_w = 0.0;
  for (const std::int32_t s : hist_.used_slots()) {
    if (bins_[static_cast<std::size_t>(s)].parent != s) continue;
    const double w = clusters_[static_cast<std::size_t>(s)].w;
    if (w > best_w) {
      second_w = std::max(second_w, best_w);
      best_w = w;
      best = s;
    } else {
      second_w = std::max(second_w, w);
    }
  }
  if (best == KldHistogram::kNone) return;
  const ClusterAcc& c = clusters_[static_cast<std::size_t>(best)];
  Pose2 mean{};
  if (c.w > 0.0) {
    mean = {c.sx / c.w, c.sy / c.w, std::atan2(c.ss, c.sc)};
  } else {
    mean = set[0].pose;
  }
  // Covariance of the heaviest cluster only (yaw deviations wrapped about the circular mean).
  std::array<double, 6> m2{};  // xx xy xt yy yt tt
  for (std::size_t i = 0; i < n_; ++i) {
    if (find_root(bin_of_[i]) != best) continue;
    const Particle& q = set[i];
    const double dx = q.pose.x - mean.x;
    const double dy = q.pose.y - mean.y;
    const double dt = angle_diff(q.pose.yaw, mean.yaw);
    m2[0] += q.weight * dx * dx;
    m2[1] += q.weight * dx * dy;
    m2[2] += q.weight * dx * dt;
    m2[3] += q.weight * dy * dy;
    m2[4] += q.weight * dy * dt;
    m2[5] += q.weight * dt * dt;
  }
  const double inv_w = c.w > 0.0 ? 1.0 / c.w : 0.0;
  for (auto& v : m2) v *= inv_w;
  est_.cov = {m2[0], m2[1], m2[2], m2[1], m2[3], m2[4], m2[2], m2[4], m2[5]};
  est_.std_dev = {std::sqrt(m2[0]), std::sqrt(m2[3]), std::sqrt(m2[5])};
  est_.cluster_weight = std::max(best_w, 0.0);
  est_.second_cluster_weight = second_w;
  est_.cluster_count = cluster_count;
  est_.particle_count = static_cast<int>(n_);
  filter_pose_ = mean;
  propagate_estimate();

  // State.
  const bool recovery = p_.recovery_alpha_slow > 0.0 && p_.recovery_alpha_fast > 0.0;
  const bool ll_lost = p_.lost_ll_drop > 0.0 && ll_drop_updates_ >= p_.lost_updates;
  if (ll_lost || (recovery && w_slow_ > 0.0 && w_fast_ < kLostWeightRatio * w_slow_)) {
    est_.state = LocalizationState::kLost;
  } else if (global_mode_ && (est_.cluster_weight < p_.tracking_cluster_weight ||
                               std::max(est_.std_dev[0], est_.std_dev[1]) > p_.tracking_max_std_m ||
                               est_.filter_updates < static_cast<std::uint64_t>(p_.global_min_updates) ||
                               est_.mean_log_likelihood_per_beam < p_.global_min_ll_per_beam)) {
    est_.state = LocalizationState::kGlobal;
  } else if (second_w >= p_.ambiguous_cluster_weight) {
    est_.state = LocalizationState::kAmbiguous;
  } else {
    est_.state = LocalizationState::kTracking;
    global_mode_ = false;
  }
}

// ------------------------------------------------------------------- resample

std::size_t AmclImpl::kld_target() const noexcept {
  // Expected number of occupied bins after drawing N particles systematically
  // from the current weights, k(N) = sum_b min(1, N w_b); iterate N <- kld(k(N))
  // from max_particles down to the largest fixed point.
  // Global localisation: keep every particle (diversity) until the first kTracking.
  if (global_mode_ && !nav2_) return cap_n_;
  // A run-time cap may go below min_particles (the budget wins over quality).
  const std::size_t top = limit_n_ > 0 ? std::clamp<std::size_t>(limit_n_, 1, max_n_) : max_n_;
  const std::size_t lo = std::min(min_n_, top);
  std::size_t n = top;
  for (int it = 0; it < kKldIterations; ++it) {
    double k = 0.0;
    const auto nd = static_cast<double>(n);
    for (const std::int32_t s : hist_.used_slots()) {
      k += std::min(1.0, nd * bins_[static_cast<std::size_t>(s)].w);
    }
    const auto ki = static_cast<std::int64_t>(std::ceil(k - 1e-9));
    const std::int64_t bound = nav2_ ? nav2::kld_limit(ki, p_.pf_err, kld_z_, static_cast<std::int64_t>(lo),
                                                        static_cast<std::int64_t>(top))
                                     : kld_sample_count(ki, p_.pf_err, kld_z_);
    const auto want = static_cast<std::size_t>(std::max<std::int64_t>(bound, 0));
    const std::size_t next = std::clamp(want, lo, top);
    if (next >= n) break;
    n = next;
  }
  return n;
}

void AmclImpl::resample() noexcept {
  const std::size_t target = kld_target();
  const bool recovery = p_.recovery_alpha_slow > 0.0 && p_.recovery_alpha_fast > 0.0;
  const double p_inject = recovery && w_slow_ > 0.0 ? std::max(0.0, 1.0 - w_fast_ / w_slow_) : 0.0;
  std::size_t n_inject = 0;
  if (p_inject > 0.0) {
    for (std::size_t j = 0; j < target; ++j) n_inject += rng_.uniform() < p_inject ? 1U : 0U;
  }
  const std::size_t n_sys = target - n_inject;
  const auto& src = buf_[cur_];
  auto& dst = buf_[1 - cur_];
  const double w_new = 1.0 / static_cast<double>(target);
  if (n_sys > 0) {
    // Systematic (low-variance) resampling: one uniform, a comb of n_sys teeth.
    const double step = 1.0 / static_cast<double>(n_sys);
    double u = rng_.uniform() * step;
    double c = src[0].weight;
    std::size_t i = 0;
    for (std::size_t j = 0; j < n_sys; ++j) {
      while (u > c && i + 1 < n_) c += src[++i].weight;
      dst[j] = {src[i].pose, w_new};
      u += step;
    }
  }
  for (std::size_t j = n_sys; j < target; ++j) dst[j] = {random_free_pose(), w_new};
  if (nav2_ && p_inject > 0.0) w_slow_ = w_fast_ = 0.0;  // nav2 resets the averages after injecting
  cur_ = 1 - cur_;
  n_ = target;
  weights_uniform_ = true;
  trig_valid_ = false;
  est_.resampled = true;
  est_.injected = static_cast<int>(n_inject);
  est_.particle_count = static_cast<int>(n_);
  ++stats_.resamples;
  stats_.injected_particles += n_inject;
}

// --------------------------------------------------------- external particle edits

void AmclImpl::recompute_estimate() noexcept {
  if (!initialized_) return;
  trig_valid_ = false;  // poses may have been edited
  auto& set = buf_[cur_];
  double sum = 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    Particle& q = set[i];
    if (!finite_pose(q.pose)) {
      q.pose = filter_pose_;
      q.weight = 0.0;
    }
    q.pose.yaw = normalize_angle(q.pose.yaw);
    if (!(q.weight > 0.0) || !std::isfinite(q.weight)) q.weight = 0.0;
    sum += q.weight;
  }
  const double inv = sum > 0.0 ? 1.0 / sum : 0.0;
  for (std::size_t i = 0; i < n_; ++i) {
    set[i].weight = sum > 0.0 ? set[i].weight * inv : 1.0 / static_cast<double>(n_);
  }
  weights_uniform_ = false;
  compute_estimate();
}

void AmclImpl::inject_gaussian(const Pose2& mean, const Cov3& cov, double fraction) noexcept {
  if (!initialized_ || n_ == 0) return;
  const double f = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
  const auto k = static_cast<std::size_t>(std::llround(f * static_cast<double>(n_)));
  if (k == 0) return;
  trig_valid_ = false;
  auto& set = buf_[cur_];
  for (std::size_t i = 0; i < n_; ++i) order_[i] = static_cast<std::uint32_t>(i);
  const auto first = order_.begin();
  const auto nth = first + static_cast<std::ptrdiff_t>(k);
  const auto last = first + static_cast<std::ptrdiff_t>(n_);
  if (k < n_) {
    std::nth_element(first, nth, last, [&set](std::uint32_t a, std::uint32_t b) {
      return set[a].weight < set[b].weight;
    });
  }
  double survivors = 0.0;
  for (auto it = nth; it != last; ++it) survivors += set[*it].weight;
  const Chol3 ch = cholesky(cov);
  const double w_inj = (k < n_ ? f : 1.0) / static_cast<double>(k);
  for (auto it = first; it != nth; ++it) set[*it] = {sample_gaussian(rng_, mean, ch), w_inj};
  if (k < n_) {
    const double scale = survivors > 0.0 ? (1.0 - f) / survivors : 0.0;
    const double flat = (1.0 - f) / static_cast<double>(n_ - k);
    for (auto it = nth; it != last; ++it) {
      set[*it].weight = survivors > 0.0 ? set[*it].weight * scale : flat;
    }
  }
  weights_uniform_ = false;
  compute_estimate();
}

// ------------------------------------------------------------------ Amcl facade

Amcl::Amcl(const OccupancyGrid& map, const AmclParams& p, const LaserParams& laser)
    : impl_(std::make_unique<AmclImpl>(map, p, laser)) {}
Amcl::~Amcl() = default;
Amcl::Amcl(Amcl&&) noexcept = default;
Amcl& Amcl::operator=(Amcl&&) noexcept = default;

void Amcl::init_gaussian(const Pose2& mean, const Cov3& cov) noexcept { impl_->init_gaussian(mean, cov); }
void Amcl::init_global() noexcept { impl_->init_global(); }
bool Amcl::initialized() const noexcept { return impl_->initialized_; }
bool Amcl::update(const OdometrySample& odom, const LaserScan& scan, bool force) noexcept {
  return impl_->update(odom, scan, force);
}
bool Amcl::update_due(const OdometrySample& odom) const noexcept { return impl_->update_due(odom); }
void Amcl::update_odometry(const OdometrySample& odom) noexcept { impl_->update_odometry(odom); }
void Amcl::request_update() noexcept { impl_->force_ = true; }
void Amcl::set_particle_limit(std::size_t limit) noexcept { impl_->limit_n_ = limit; }
void Amcl::set_parallel(ParallelRunner* runner) noexcept { impl_->parallel_ = runner; }
std::size_t Amcl::particle_limit() const noexcept { return impl_->limit_n_; }
const AmclEstimate& Amcl::estimate() const noexcept { return impl_->est_; }
const AmclStats& Amcl::stats() const noexcept { return impl_->stats_; }
std::span<Particle> Amcl::particles() noexcept { return impl_->particles(); }
std::span<const Particle> Amcl::particles() const noexcept { return impl_->particles(); }
Pose2 Amcl::particles_odom_T_base() const noexcept { return impl_->odom_ref_; }
void Amcl::recompute_estimate() noexcept { impl_->recompute_estimate(); }
void Amcl::inject_gaussian(const Pose2& mean, const Cov3& cov, double fraction) noexcept {
  impl_->inject_gaussian(mean, cov, fraction);
}
const LikelihoodField& Amcl::likelihood_field() const noexcept { return impl_->field_; }
const AmclParams& Amcl::params() const noexcept { return impl_->p_; }
const LaserParams& Amcl::laser_params() const noexcept { return impl_->laser_; }

}  // namespace agriloc::amcl
