#include "dds_source.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "agriloc/runtime/clock.hpp"
#include "agriloc/runtime/log.hpp"

namespace agriloc::daemon {
namespace {

using runtime::LogLevel;

bool ended_after_silence(const runtime::RuntimeParams& d, std::int64_t last_ns, std::int64_t now_ns) noexcept {
  return d.exit_at_end_of_input && last_ns != 0 && now_ns - last_ns > seconds_to_ns(d.end_of_input_timeout_s);
}

/// Logs once when an input falls silent and once when it is back.
class SilenceLog {
 public:
  SilenceLog(const char* what, double timeout_s) noexcept : what_(what), timeout_ns_(seconds_to_ns(timeout_s)) {}
  void got(const std::string& topic) noexcept {
    if (silent_) runtime::log(LogLevel::kNotice, "dds: %s on %s is back", what_, topic.c_str());
    silent_ = false;
  }
  void check(std::int64_t last_ns, std::int64_t now_ns, const std::string& topic, std::uint32_t publishers) noexcept {
    if (silent_ || now_ns - last_ns <= timeout_ns_) return;
    silent_ = true;
    runtime::log(LogLevel::kWarning, "dds: no %s on %s for %.1f s (%u publishers matched%s)", what_, topic.c_str(),
                 static_cast<double>(timeout_ns_) * 1e-9, publishers,
                 publishers == 0 ? ": is the driver running, on this ROS_DOMAIN_ID and namespace?" : "");
  }

 private:
  const char* what_;
  std::int64_t timeout_ns_;
  bool silent_{false};
};

}  // namespace

bool uses_dds_inputs(const config::Config& cfg) noexcept {
  const runtime::RuntimeParams& d = cfg.daemon;
  return d.scan_source == runtime::ScanSource::kDds || d.odom_source == runtime::OdomSource::kDdsOdom ||
         d.odom_source == runtime::OdomSource::kDdsTf || cfg.dds.map_from_topic;
}

std::unique_ptr<DdsInputSet> open_dds_inputs(config::Config& cfg) {
  if (!uses_dds_inputs(cfg)) return nullptr;
  const dds::DdsParams& p = cfg.dds;
  auto set = std::make_unique<DdsInputSet>();
  auto pp = dds::create_input_participant(p);
  if (!pp) throw std::runtime_error("dds: inputs: " + pp.error());
  set->participant = std::move(*pp);
  const dds_entity_t participant = set->participant.get();
  // Readers first, so the map and the mount arrive while the other one is awaited.
  if (cfg.daemon.scan_source == runtime::ScanSource::kDds) {
    auto r = dds::ScanReader::create(participant, p);
    if (!r) throw std::runtime_error(r.error());
    set->scan = std::move(*r);
  }
  if (cfg.daemon.odom_source == runtime::OdomSource::kDdsOdom || cfg.daemon.odom_source == runtime::OdomSource::kDdsTf) {
    auto r = dds::OdomReader::create(participant, p, cfg.daemon.odom_source == runtime::OdomSource::kDdsTf);
    if (!r) throw std::runtime_error(r.error());
    set->odom = std::move(*r);
  }
  if (p.map_from_topic) {
    runtime::log(LogLevel::kInfo, "dds: waiting up to %.1f s for the map on topic %s", p.input_wait_s,
                 p.map_topic.c_str());
    auto m = dds::receive_map(participant, p, p.input_wait_s, cfg.map.max_cells);
    if (!m) throw std::runtime_error(m.error());
    runtime::log(LogLevel::kInfo, "dds: map %d x %d cells at %.3f m from topic %s", m->width(), m->height(),
                 m->resolution(), p.map_topic.c_str());
    set->map = std::move(*m);
  }
  if (set->scan) {
    auto mount = set->scan->wait_for_mount(p.input_wait_s);
    if (!mount) throw std::runtime_error(mount.error());
    if (cfg.dds.laser_frame_id.empty()) {
      cfg.dds.laser_frame_id = set->scan->laser_frame();  // rt/scan republished, diagnostics
      runtime::log(LogLevel::kInfo, "dds: laser frame '%s' from the first scan", cfg.dds.laser_frame_id.c_str());
    }
    const Pose2& m = mount->base_T_laser;
    const auto& old = cfg.laser.base_T_laser;
    if (std::abs(old[0] - m.x) + std::abs(old[1] - m.y) + std::abs(angle_diff(old[2], m.yaw)) > 1e-9)
      runtime::log(LogLevel::kNotice,
                   "dds: laser mount %s -> %s from tf_static (x %.3f m, y %.3f m, yaw %.4f rad%s, tilt %.3f rad) "
                   "replaces laser.base_T_laser [%.3f, %.3f, %.4f]",
                   p.base_frame_id.c_str(), p.laser_frame_id.c_str(), m.x, m.y, m.yaw,
                   mount->upside_down ? ", upside down: beams mirrored" : "", mount->tilt_rad, old[0], old[1], old[2]);
    cfg.laser.base_T_laser = {m.x, m.y, m.yaw};
  }
  return set;
}

// ---- scans -------------------------------------------------------------------
DdsScanSource::DdsScanSource(const config::Config& cfg, ScanOutlet& out, dds::ScanReader& reader,
                             const RunControl& run)
    : d_(cfg.daemon), laser_frame_(cfg.dds.laser_frame_id), out_(out), reader_(reader), run_(run) {}

void DdsScanSource::run(runtime::Heartbeat& h) noexcept {
  SilenceLog silence("LaserScan", d_.scan_timeout_s);
  std::int64_t last = runtime::monotonic_ns();
  h.mark_started();
  while (!run_.stop.load(std::memory_order_relaxed)) {
    if (reader_.wait(kDdsWaitNs)) {
      while (reader_.take(msg_->scan)) {
        const std::int64_t now = runtime::monotonic_ns();
        msg_->received_ns = now;
        msg_->arrival_ns = now;
        out_.push(*msg_);
        last = now;
        last_ns_.store(now, std::memory_order_relaxed);
        silence.got(reader_.topic_name());
        h.beat();
      }
    }
    silence.check(last, runtime::monotonic_ns(), reader_.topic_name(), reader_.matched_writers());
    h.beat();
  }
  h.mark_finished();
}

bool DdsScanSource::ended(std::int64_t now_ns) const noexcept {
  return ended_after_silence(d_, last_ns_.load(std::memory_order_relaxed), now_ns);
}

void DdsScanSource::fill(DaemonReport& r) const {
  const dds::InputReaderStats& s = reader_.stats();
  char line[384];
  std::snprintf(line, sizeof line,
                "dds %s skipped: %llu undecodable, %llu not in frame '%s', %llu invalid (NaN angles, no beams); "
                "%llu later tf_static mounts differing from the one in use (not applied)\n",
                reader_.topic_name().c_str(), static_cast<unsigned long long>(s.undecodable.load()),
                static_cast<unsigned long long>(s.wrong_frame.load()), laser_frame_.c_str(),
                static_cast<unsigned long long>(s.invalid.load()),
                static_cast<unsigned long long>(s.mounts_changed.load()));
  r.input_skipped += line;
}

// ---- odometry ------------------------------------------------------------------
DdsOdomSource::DdsOdomSource(const config::Config& cfg, OdomOutlet& out, dds::OdomReader& reader,
                             const RunControl& run)
    : d_(cfg.daemon), out_(out), reader_(reader), run_(run) {}

void DdsOdomSource::run(runtime::Heartbeat& h) noexcept {
  SilenceLog silence("odometry", d_.odom_timeout_s);
  std::int64_t last = runtime::monotonic_ns();
  OdometrySample s;
  h.mark_started();
  while (!run_.stop.load(std::memory_order_relaxed)) {
    if (reader_.wait(kDdsWaitNs)) {
      while (reader_.take(s)) {
        out_.push(s);
        last = runtime::monotonic_ns();
        last_ns_.store(last, std::memory_order_relaxed);
        silence.got(reader_.topic_name());
      }
    }
    silence.check(last, runtime::monotonic_ns(), reader_.topic_name(), reader_.matched_writers());
    h.beat();
  }
  h.mark_finished();
}

bool DdsOdomSource::ended(std::int64_t now_ns) const noexcept {
  return ended_after_silence(d_, last_ns_.load(std::memory_order_relaxed), now_ns);
}

void DdsOdomSource::fill(DaemonReport& r) const {
  const dds::InputReaderStats& s = reader_.stats();
  char line[384];
  std::snprintf(line, sizeof line,
                "dds %s skipped: %llu undecodable, %llu in other frames, %llu invalid (NaN, stamps not increasing), "
                "%llu tf messages without odom -> base\n",
                reader_.topic_name().c_str(), static_cast<unsigned long long>(s.undecodable.load()),
                static_cast<unsigned long long>(s.wrong_frame.load()),
                static_cast<unsigned long long>(s.invalid.load()), static_cast<unsigned long long>(s.ignored.load()));
  r.input_skipped += line;
}

}  // namespace agriloc::daemon
