// agriloc echo: subscribe to one of agriloc's ROS 2 topics over Cyclone DDS and print one
// line per message (platform/dds/echo.hpp has the formats and reader QoS).
//
//   agriloc echo amcl_pose [--domain N] [--namespace NS] [--count N] [--timeout S] [--demo]
//
// --demo also starts an agriloc Publisher in this process that publishes a synthetic robot
// driving a circle (pose, tf, particles, scan, odom, diagnostics at 10 Hz) on the same domain
// and namespace: a check of the tool and of the DDS configuration without the daemon.
// Exit: 0 if --count messages arrived (or, without --count, at least one), 1 otherwise.

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <thread>
#include <vector>

#include "agriloc/dds/echo.hpp"
#include "agriloc/dds/publisher.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int /*sig*/) { g_stop.store(true); }

constexpr StampNs kDemoPeriodNs = 100'000'000;  // 10 Hz
constexpr double kDemoRadiusM = 5.0;
constexpr double kDemoSpeedMps = 0.5;
constexpr int kDemoParticles = 200;
constexpr int kDemoBeams = 1081;

void usage() {
  std::printf(
      "usage: agriloc echo TOPIC [--domain N] [--namespace NS] [--count N] [--timeout S] [--demo]\n"
      "  TOPIC        amcl_pose | tf | particle_cloud | diagnostics | scan | odom\n"
      "  --domain N   DDS domain id = ROS_DOMAIN_ID (default 0)\n"
      "  --namespace  ROS namespace of agrilocd (dds.ros_namespace), e.g. robot1\n"
      "  --count N    exit after N messages (default: run until Ctrl-C)\n"
      "  --timeout S  exit after S seconds\n"
      "  --demo       also publish synthetic data from this process (no daemon needed)\n"
      "Cyclone DDS reads its network configuration from CYCLONEDDS_URI\n"
      "(e.g. file:///etc/agriloc/cyclonedds-robot.xml).\n");
}

// Publishes a robot driving a circle of kDemoRadiusM around (10, 10) in a 20 m x 20 m map.
void run_demo(const dds::DdsParams& params) {
  auto pub = dds::Publisher::create(params, dds::MapBounds{0.0, 0.0, 20.0, 20.0}, kDemoParticles);
  if (!pub) {
    std::fprintf(stderr, "agriloc echo --demo: %s\n", pub.error().c_str());
    return;
  }
  std::vector<dds::WeightedPose> cloud(kDemoParticles);
  LaserScan scan;
  scan.count = kDemoBeams;
  scan.angle_min_rad = -0.75 * std::numbers::pi;
  scan.angle_increment_rad = 1.5 * std::numbers::pi / (kDemoBeams - 1);
  scan.range_min_m = 0.1;
  scan.range_max_m = 30.0;
  scan.scan_time_s = 0.025;
  for (int i = 0; i < kDemoBeams; ++i) scan.ranges_m[static_cast<std::size_t>(i)] = 4.0F + 0.001F * static_cast<float>(i);
  const auto t0 = std::chrono::system_clock::now();
  for (std::int64_t k = 0; !g_stop.load(); ++k) {
    const StampNs stamp = std::chrono::duration_cast<std::chrono::nanoseconds>(t0.time_since_epoch()).count() +
                          k * kDemoPeriodNs;
    const double a = kDemoSpeedMps / kDemoRadiusM * static_cast<double>(k) * 1e-9 * static_cast<double>(kDemoPeriodNs);
    PoseEstimate e;
    e.stamp_ns = stamp;
    e.map_T_base = {10.0 + kDemoRadiusM * std::cos(a), 10.0 + kDemoRadiusM * std::sin(a), normalize_angle(a + 0.5 * std::numbers::pi)};
    e.cov = {0.01, 0.0, 0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 0.0025};
    e.state = LocalizationState::kTracking;
    const Pose2 odom_T_base{0.9 * e.map_T_base.x, 0.9 * e.map_T_base.y, e.map_T_base.yaw};
    (*pub)->publish_pose(e, odom_T_base);
    for (int i = 0; i < kDemoParticles; ++i) {
      const double d = 0.05 * std::sin(0.7 * i);
      cloud[static_cast<std::size_t>(i)] = {{e.map_T_base.x + d, e.map_T_base.y - d, e.map_T_base.yaw}, 1.0 / kDemoParticles};
    }
    (*pub)->publish_particle_cloud(stamp, cloud);
    scan.stamp_ns = stamp;
    (*pub)->publish_scan(scan);
    OdometrySample o;
    o.stamp_ns = stamp;
    o.odom_T_base = odom_T_base;
    o.vx_mps = kDemoSpeedMps;
    o.wz_radps = kDemoSpeedMps / kDemoRadiusM;
    (*pub)->publish_odometry(o);
    dds::LocalizationDiagnostics d;
    d.stamp_ns = stamp;
    d.state = LocalizationState::kTracking;
    d.scan_rate_hz = 40.0F;
    d.odom_rate_hz = 50.0F;
    d.scans_processed = static_cast<std::uint32_t>(k);
    d.ndt_score = 0.9F;
    const auto aa = dds::along_across_std(e.cov, e.map_T_base.yaw);
    d.std_along_m = static_cast<float>(aa.along_m);
    d.std_across_m = static_cast<float>(aa.across_m);
    (*pub)->publish_diagnostics(d);
    dds::InitialPoseRequest req;
    (*pub)->poll_initial_pose(req);
    std::this_thread::sleep_for(std::chrono::nanoseconds(kDemoPeriodNs));
  }
}

}  // namespace

int cmd_echo(int argc, char** argv) {
  cli::Cli cli("agriloc echo", argc, argv);
  if (cli.help()) {
    usage();
    return 0;
  }
  dds::EchoOptions o;
  o.domain_id = cli.integer("--domain", 0);
  o.ros_namespace = cli.string("--namespace", "");
  o.count = cli.integer("--count", 0);
  o.timeout_s = cli.real("--timeout", 0.0);
  const bool demo = cli.flag("--demo");
  const auto pos = cli.positionals();
  cli.finish();
  if (pos.size() != 1) throw cli::CliError("agriloc echo: expected exactly one TOPIC");
  const auto topic = dds::echo_topic_from_name(pos[0]);
  if (!topic) {
    throw cli::CliError("agriloc echo: unknown topic '" + pos[0] +
                        "' (amcl_pose, tf, particle_cloud, diagnostics, scan, odom)");
  }
  o.topic = *topic;
  if (o.domain_id < 0 || o.domain_id > 232) throw cli::CliError("agriloc echo: --domain must be in [0, 232]");
  if (o.count < 0) throw cli::CliError("agriloc echo: --count must be >= 0");
  if (o.timeout_s < 0.0) throw cli::CliError("agriloc echo: --timeout must be >= 0");

  if (std::getenv("CYCLONEDDS_URI") == nullptr) {
    std::fprintf(stderr,
                 "note: CYCLONEDDS_URI is not set; Cyclone uses its default network interface and multicast "
                 "(set it to config/cyclonedds-lo.xml or the robot's file)\n");
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::thread demo_thread;
  if (demo) {
    dds::DdsParams p;
    p.domain_id = o.domain_id;
    p.ros_namespace = o.ros_namespace;
    p.publish_odom = true;
    p.particle_cloud_rate_hz = 10.0;
    demo_thread = std::thread(run_demo, p);
  }
  auto n = dds::run_echo(o, stdout, stderr, &g_stop);
  g_stop.store(true);
  if (demo_thread.joinable()) demo_thread.join();
  if (!n) {
    std::fprintf(stderr, "agriloc echo: %s\n", n.error().c_str());
    return 1;
  }
  const bool ok = o.count > 0 ? *n >= o.count : *n > 0;
  if (!ok) {
    std::fprintf(stderr, "agriloc echo: received %lld message(s)%s\n", static_cast<long long>(*n),
                 o.count > 0 ? " (fewer than --count)" : "");
  }
  return ok ? 0 : 1;
}

}  // namespace agriloc::tools
