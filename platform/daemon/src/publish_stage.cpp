#include "publish_stage.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;

constexpr std::int64_t kPublishIdleWaitNs = 10 * kMs;       ///< doorbell wait (also polls /initialpose)
constexpr std::int64_t kDiagnosticsPeriodNs = 1'000 * kMs;  ///< diagnostics + check_matches period

/// Diagnostics observability from the NDT translation information: the weak
/// axis relative to the strong one (1 = isotropic, 0 = unconstrained along the
/// row); the strong axis is 1 when NDT produced information, else both are 0.
void set_observability(dds::LocalizationDiagnostics& d, const PoseMsg& pm) noexcept {
  d.observability_along = 0.0F;
  d.observability_across = 0.0F;
  if (!pm.ndt_ran || !(pm.eig_cross > 0.0) || !std::isfinite(pm.eig_along)) return;
  d.observability_along = static_cast<float>(std::clamp(pm.eig_along / pm.eig_cross, 0.0, 1.0));
  d.observability_across = 1.0F;
}

}  // namespace

class PublishStage::Log final : public dds::LogSink {
 public:
  void log(dds::LogLevel level, const char* message) noexcept override {
    const LogLevel l = level == dds::LogLevel::kError ? LogLevel::kErr
                       : level == dds::LogLevel::kWarn ? LogLevel::kWarning
                                                       : LogLevel::kInfo;
    runtime::log(l, "dds: %s", message);
  }
};

PublishStage::PublishStage(const config::Config& cfg, const dds::MapBounds& bounds, PublishInbox& in,
                           EstimatorInbox& estimator, const InputCounters& inputs, const EstimatorStatus& status,
                           const RunControl& run, std::span<const dds_entity_t> input_readers)
    : cfg_(cfg), in_(in), estimator_(estimator), inputs_(inputs), status_(status), run_(run),
      log_(std::make_unique<Log>()) {
  if (!cfg.dds.enabled) return;
  auto p = dds::Publisher::create(cfg.dds, bounds, static_cast<std::size_t>(cfg.amcl.max_particles), log_.get(),
                                  input_readers);
  if (!p) throw std::runtime_error("dds: " + p.error());
  pub_ = std::move(*p);
}

PublishStage::~PublishStage() = default;

void PublishStage::run(runtime::Heartbeat& h) noexcept {
  PoseMsg pm;
  std::unique_ptr<LaserScan> sc = std::make_unique<LaserScan>();
  OdometrySample od;
  dds::InitialPoseRequest req;
  std::array<dds::Command, dds::kMaxCommandsPerPoll> commands{};
  PoseMsg last{};
  bool have_pose = false;
  diag_t0_ = runtime::monotonic_ns();
  diag_scans0_ = inputs_.scans_received.load();
  diag_odom0_ = inputs_.odom_received.load();
  h.mark_started();
  while (!run_.stop.load(std::memory_order_relaxed)) {
    const std::uint32_t seen = in_.bell.value();
    bool work = false;
    while (in_.poses.try_pop(pm)) {
      if (pub_) pub_->publish_pose(pm.estimate, pm.odom_T_base);
      const std::int64_t done = runtime::monotonic_ns();
      stage_publish_.add(done - pm.queued_ns);
      end_to_end_.add(done - pm.received_ns);
      last = pm;
      have_pose = true;
      work = true;
    }
    CloudSlot& cloud = in_.cloud;
    if (cloud.full.load(std::memory_order_acquire)) {
      if (pub_ && pub_->publish_particle_cloud(cloud.stamp_ns, std::span<const dds::WeightedPose>(
                                                                   cloud.particles.get(), cloud.count)))
        ++clouds_published_;
      cloud.full.store(false, std::memory_order_release);
      work = true;
    }
    const std::int64_t now = runtime::monotonic_ns();
    if (pub_ && now - diag_t0_ >= kDiagnosticsPeriodNs) publish_diagnostics(now, have_pose ? &last : nullptr);
    while (in_.scans.try_pop(*sc)) {
      if (pub_) pub_->publish_scan(*sc);
      work = true;
    }
    while (in_.odometry.try_pop(od)) {
      if (pub_) pub_->publish_odometry(od);
      work = true;
    }
    if (pub_) {
      while (pub_->poll_initial_pose(req)) {
        if (!estimator_.reinit.try_push(dds::Command{dds::CommandKind::kSetPose, req}))
          runtime::log(LogLevel::kWarning, "initial pose dropped: command queue full");
        estimator_.bell.ring();
      }
      pub_->tick(runtime::monotonic_ns());  // bond heartbeat (managed lifecycle)
      const std::size_t nc = pub_->poll_services(commands);
      for (std::size_t i = 0; i < nc; ++i) {
        if (!estimator_.reinit.try_push(commands[i]))
          runtime::log(LogLevel::kWarning, "service command dropped: command queue full");
        estimator_.bell.ring();
      }
    }
    h.beat();
    if (!work) in_.bell.wait(seen, kPublishIdleWaitNs);
  }
  h.mark_finished();
}

void PublishStage::publish_diagnostics(std::int64_t now, const PoseMsg* last) noexcept {
  dds::LocalizationDiagnostics& diag = diag_;
  const double dt = static_cast<double>(now - diag_t0_) * 1e-9;
  const std::uint64_t n_scans = inputs_.scans_received.load(std::memory_order_relaxed);
  const std::uint64_t n_odom = inputs_.odom_received.load(std::memory_order_relaxed);
  diag.scan_rate_hz = static_cast<float>(static_cast<double>(n_scans - diag_scans0_) / dt);
  diag.odom_rate_hz = static_cast<float>(static_cast<double>(n_odom - diag_odom0_) / dt);
  diag_t0_ = now;
  diag_scans0_ = n_scans;
  diag_odom0_ = n_odom;
  if (last != nullptr) {
    dds::set_pose_fields(diag, last->estimate);
    dds::set_candidates(diag, std::span(last->candidates.data(), static_cast<std::size_t>(last->candidate_count)),
                        last->search_active, last->search_lead_nats);
  } else {
    diag.stamp_ns = runtime::wall_ns();
    diag.state = LocalizationState::kUninitialized;
    dds::set_candidates(diag, std::span<const Pose2>{}, std::span<const double>{}, false, 0.0);
  }
  diag.scans_processed = static_cast<std::uint32_t>(status_.scans_processed.load(std::memory_order_relaxed));
  diag.scans_dropped = static_cast<std::uint32_t>(estimator_.scans.dropped() + estimator_.scans.rejected());
  diag.deadline_misses = static_cast<std::uint32_t>(status_.deadline_misses.load(std::memory_order_relaxed));
  diag.ndt_score = last != nullptr && last->ndt_ran ? static_cast<float>(last->ndt_inlier_fraction)
                                                    : std::numeric_limits<float>::quiet_NaN();
  set_observability(diag, last != nullptr ? *last : PoseMsg{});
  dds::InputHealth health;
  health.scan_age_s = static_cast<double>(now - inputs_.last_scan_ns.load(std::memory_order_relaxed)) * 1e-9;
  health.odom_age_s = static_cast<double>(now - inputs_.last_odom_ns.load(std::memory_order_relaxed)) * 1e-9;
  health.scan_stale = health.scan_age_s > cfg_.daemon.scan_timeout_s;
  health.odom_stale = health.odom_age_s > cfg_.daemon.odom_timeout_s ||
                      inputs_.last_odom_degraded.load(std::memory_order_relaxed);
  if (cfg_.dds.publish_diagnostics || cfg_.dds.publish_ros_diagnostics) {
    pub_->publish_diagnostics(diag, health);
    ++diagnostics_published_;
  }
  pub_->check_matches();
}

void PublishStage::fill(DaemonReport& r) const {
  r.stage_publish = stage_publish_.report();
  r.end_to_end = end_to_end_.report();
  r.particle_clouds_published = clouds_published_;
  r.diagnostics_published = diagnostics_published_;
}

}  // namespace agriloc::daemon
