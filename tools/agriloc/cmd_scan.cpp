// agriloc scan: connect to a Hokuyo over SCIP 2.0 and print its identity and a
// live summary of its scans, once a second: the first thing to run on the robot.
//
//   agriloc scan (--tcp HOST:PORT | --dev PATH | --usb [SERIAL]) [--serial S]
//       [--intensity] [--count N] [--seconds S] [--timeout S]
//
// Exit: 0 if at least one scan arrived (and --count was reached if given),
// 1 otherwise, 2 on a usage error.

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "agriloc/scip/driver.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_scan_signal(int /*sig*/) { g_stop.store(true); }

constexpr int kPollMs = 100;
constexpr auto kReportPeriod = std::chrono::seconds(1);

void usage() {
  std::printf(
      "usage: agriloc scan (--tcp HOST:PORT | --dev PATH | --usb [SERIAL]) [--serial S] [--intensity]\n"
      "                    [--count N] [--seconds S] [--timeout S]\n"
      "  --tcp HOST:PORT  UTM-30LX-EW over Ethernet (the sensor's default is 192.168.0.10:10940)\n"
      "  --dev PATH       USB CDC-ACM tty, e.g. /dev/ttyACM0 (locked exclusively)\n"
      "  --usb [SERIAL]   raw USB through libusb (VID 15d1 PID 0000), optionally the sensor with SERIAL\n"
      "  --serial S       with --dev: probe every /dev/ttyACM* and use the sensor whose VV SERI is S\n"
      "  --intensity      request intensities (ME instead of MD)\n"
      "  --count N        stop after N scans\n"
      "  --seconds S      stop after S seconds\n"
      "  --timeout S      reply / no-scan timeout (default 1 s)\n");
}

struct Sink final : scip::LogSink {
  void log(scip::LogLevel level, const char* m) noexcept override {
    static const char* const kNames[] = {"debug", "info", "warning", "error"};
    std::fprintf(stderr, "[%s] %s\n", kNames[static_cast<int>(level)], m);
  }
};

void print_identity(const scip::SensorIdentity& id) {
  std::printf("sensor:   %s (%s)\n", id.product.c_str(), id.vendor.c_str());
  std::printf("model:    %s  serial %s  firmware %s  protocol %s\n", id.model.c_str(), id.serial.c_str(),
              id.firmware.c_str(), id.protocol.c_str());
  std::printf("geometry: steps %u..%u, front %u, %u steps/rev, %.4f deg/step, %.1f..%.1f deg\n", id.amin, id.amax,
              id.afrt, id.ares, id.angle_increment_rad() * 180.0 / M_PI, id.step_angle_rad(id.amin) * 180.0 / M_PI,
              id.step_angle_rad(id.amax) * 180.0 / M_PI);
  std::printf("range:    %.3f..%.1f m, %u rpm (%.1f ms/scan, %.2f us/step)\n", id.dmin_mm * 1e-3, id.dmax_mm * 1e-3,
              id.scan_rpm, id.scan_period_s() * 1e3, id.step_time_s() * 1e6);
  if (!id.sensor_state.view().empty()) std::printf("state:    %s, laser %s\n", id.sensor_state.c_str(), id.laser_state.c_str());
  std::fflush(stdout);
}

}  // namespace

int cmd_scan(int argc, char** argv) {
  cli::Cli cli("agriloc scan", argc, argv);
  if (cli.help()) {
    usage();
    return 0;
  }
  const auto tcp = cli.optional("--tcp");
  const auto dev = cli.optional("--dev");
  const bool usb = cli.flag("--usb");
  scip::ScipParams p;
  p.serial = cli.string("--serial", "");
  p.intensity = cli.flag("--intensity");
  const auto count = cli.integer("--count", 0);
  const double seconds = cli.real("--seconds", 0.0);
  p.timeout_s = cli.real("--timeout", 1.0);
  auto pos = cli.positionals();
  cli.finish();
  if (static_cast<int>(tcp.has_value()) + static_cast<int>(dev.has_value()) + static_cast<int>(usb) != 1) {
    throw cli::CliError("give exactly one of --tcp HOST:PORT, --dev PATH, --usb [SERIAL]");
  }
  if (usb && pos.size() == 1) {
    p.serial = pos[0];
  } else if (!pos.empty()) {
    throw cli::CliError("unexpected argument '" + pos[0] + "'");
  }
  if (count < 0 || seconds < 0.0) throw cli::CliError("--count and --seconds must be >= 0");
  if (!(p.timeout_s >= 0.05 && p.timeout_s <= 60.0)) throw cli::CliError("--timeout must be in [0.05, 60] s");
  if (tcp) {
    const auto colon = tcp->rfind(':');
    if (colon == std::string::npos) throw cli::CliError("--tcp wants HOST:PORT, got '" + *tcp + "'");
    p.transport = scip::TransportKind::kTcp;
    p.host = tcp->substr(0, colon);
    p.port = cli::parse_integer(tcp->substr(colon + 1), "--tcp port");
    if (p.port < 1 || p.port > 65535) throw cli::CliError("--tcp port must be 1..65535");
  } else if (dev) {
    p.transport = scip::TransportKind::kTty;
    p.device = *dev;
  } else {
    p.transport = scip::TransportKind::kUsb;
  }
  std::signal(SIGINT, on_scan_signal);
  std::signal(SIGTERM, on_scan_signal);
  std::signal(SIGPIPE, SIG_IGN);
  Sink sink;
  scip::ScipDriver driver(p, &sink);
  auto out = std::make_unique<scip::DriverScan>();
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  bool identity_shown = false;
  long total = 0;
  long window = 0;
  long valid = 0;
  long beams = 0;
  float rmin = INFINITY;
  float rmax = 0.0f;
  StampNs last_stamp = 0;
  while (!g_stop.load()) {
    const auto now = std::chrono::steady_clock::now();
    if (seconds > 0.0 && now - start >= std::chrono::duration<double>(seconds)) break;
    if (count > 0 && total >= count) break;
    if (driver.poll(*out, kPollMs)) {
      if (!identity_shown) {
        print_identity(driver.identity());
        identity_shown = true;
      }
      ++total;
      ++window;
      const LaserScan& s = out->scan;
      beams += s.count;
      for (int i = 0; i < s.count; ++i) {
        const float r = s.ranges_m[static_cast<std::size_t>(i)];
        if (!std::isfinite(r)) continue;
        ++valid;
        rmin = std::min(rmin, r);
        rmax = std::max(rmax, r);
      }
      last_stamp = s.stamp_ns;
    }
    if (std::chrono::steady_clock::now() - last_report >= kReportPeriod) {
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_report).count();
      const scip::ScipHealth h = driver.health();
      std::printf("%6.1f Hz  valid %5.1f%% of %ld beams  range %.3f..%.3f m  stamp %.3f  | scans %llu timeouts %llu "
                  "checksum %llu garbage %llu truncated %llu status %llu silent %llu reconnects %llu busy %llu drift %+.1f ppm\n",
                  static_cast<double>(window) / dt, beams > 0 ? 100.0 * static_cast<double>(valid) / static_cast<double>(beams) : 0.0,
                  window > 0 ? beams / window : 0L, window > 0 ? static_cast<double>(rmin) : 0.0,
                  static_cast<double>(rmax), ns_to_seconds(last_stamp), static_cast<unsigned long long>(h.scans),
                  static_cast<unsigned long long>(h.timeouts), static_cast<unsigned long long>(h.checksum_errors),
                  static_cast<unsigned long long>(h.garbage_lines), static_cast<unsigned long long>(h.truncated),
                  static_cast<unsigned long long>(h.status_errors), static_cast<unsigned long long>(h.silences),
                  static_cast<unsigned long long>(h.connects > 0 ? h.connects - 1 : 0),
                  static_cast<unsigned long long>(h.port_busy), h.clock_drift_ppm);
      std::fflush(stdout);
      last_report = std::chrono::steady_clock::now();
      window = valid = beams = 0;
      rmin = INFINITY;
      rmax = 0.0f;
    }
  }
  driver.shutdown();
  const scip::ScipHealth h = driver.health();
  auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  std::printf("total: %ld scans, %llu faults (%llu timeouts, %llu silences, %llu disconnects, %llu connect failures, "
              "%llu port busy)\n",
              total, u(h.faults()), u(h.timeouts), u(h.silences), u(h.disconnects), u(h.connect_failures),
              u(h.port_busy));
  std::printf("skipped: %llu checksum errors, %llu garbage lines, %llu overlong lines, %llu truncated replies, "
              "%llu malformed replies, %llu error statuses (last %.2s), %llu laser off, %llu frames drained, "
              "%llu unexpected replies\n",
              u(h.checksum_errors), u(h.garbage_lines), u(h.overlong_lines), u(h.truncated), u(h.malformed),
              u(h.status_errors), h.last_status.data(), u(h.laser_off), u(h.drained_frames), u(h.unexpected_replies));
  if (total == 0) {
    std::fprintf(stderr, "agriloc scan: no scan received from %s\n",
                 tcp ? tcp->c_str() : dev ? dev->c_str() : "USB");
    return 1;
  }
  return (count > 0 && total < count) ? 1 : 0;
}

}  // namespace agriloc::tools
