#include "agriloc/config/config.hpp"

namespace agriloc::config {

void Config::visit(ParamVisitor& v) {
  const auto section = [&v](std::string_view name, auto& params) {
    ParamSection s(v, name);
    params.visit(v);
  };
  section("laser", laser);
  section("amcl", amcl);
  section("ndt", ndt);
  section("localizer", localizer);
  section("scip", scip);
  section("can", can);
  section("daemon", daemon);
  section("dds", dds);
  section("map", map);
  section("log", log);
  // Rules across sections (keys are full paths here).
  using runtime::OdomSource;
  using runtime::ScanSource;
  const bool scan_from_log = daemon.scan_source == ScanSource::kLog;
  v.rule(!scan_from_log || !daemon.replay_log.empty(), {"daemon.scan_source", "daemon.replay_log"},
         "daemon.scan_source 'log' needs daemon.replay_log (a CARMEN log)");
  v.rule(!scan_from_log || daemon.odom_source == OdomSource::kCandump || can.source == can::SourceKind::kReplay,
         {"daemon.scan_source", "daemon.odom_source", "can.source"},
         "daemon.scan_source 'log' needs odometry from a log too (daemon.odom_source 'candump' or can.source "
         "'replay'): logged scans and live wheels share no clock");
  v.rule(!scan_from_log || daemon.replay_realtime == can.replay_realtime,
         {"daemon.replay_realtime", "can.replay_realtime"},
         "daemon.replay_realtime must equal can.replay_realtime with daemon.scan_source 'log': both logs paced "
         "by their stamps, or both as fast as processed");
}

}  // namespace agriloc::config
