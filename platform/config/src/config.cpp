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
  // DDS inputs: no input read back from agriloc's own output, no live topic mixed with a log.
  const bool scan_dds = daemon.scan_source == ScanSource::kDds;
  const bool odom_dds = daemon.odom_source == OdomSource::kDdsOdom || daemon.odom_source == OdomSource::kDdsTf;
  const bool odom_log = daemon.odom_source == OdomSource::kCandump ||
                        (daemon.odom_source == OdomSource::kCan && can.source == can::SourceKind::kReplay);
  v.rule(!(scan_dds && dds.enabled && dds.publish_scan && dds.scan_topic == "scan"),
         {"daemon.scan_source", "dds.publish_scan", "dds.scan_topic"},
         "daemon.scan_source 'dds' reads rt/scan, which dds.publish_scan would write every scan back onto: set "
         "dds.publish_scan: false (the driver already publishes it)");
  v.rule(!(odom_dds && dds.enabled && dds.publish_odom),
         {"daemon.odom_source", "dds.publish_odom"},
         "daemon.odom_source 'dds_odom' / 'dds_tf' reads the robot's own odometry, which dds.publish_odom would "
         "publish a second time (rt/odom and odom->base_link on rt/tf): set dds.publish_odom: false");
  v.rule(scan_dds || !dds.laser_frame_id.empty(), {"dds.laser_frame_id", "daemon.scan_source"},
         "dds.laser_frame_id may be empty (the frame of the first scan) only with daemon.scan_source 'dds'");
  v.rule(!(scan_dds && odom_log), {"daemon.scan_source", "daemon.odom_source", "can.source"},
         "daemon.scan_source 'dds' needs live odometry (daemon.odom_source can with can.source socket, dds_odom "
         "or dds_tf): DDS scans and a logged odometry share no clock");
  v.rule(!(odom_dds && scan_from_log), {"daemon.scan_source", "daemon.odom_source"},
         "daemon.odom_source 'dds_odom' / 'dds_tf' needs live scans (daemon.scan_source scip or dds): a logged "
         "scan and DDS odometry share no clock");
}

}  // namespace agriloc::config
