// agriloc can: decode Husky A300 Lynx CAN frames (live SocketCAN or a
// candump -l log) into wheel speeds and odometry, print them with the health
// counters, optionally write the integrated pose as a TUM trajectory.
#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "agriloc/can/can_odometry.hpp"
#include "agriloc/can/replay_source.hpp"
#include "agriloc/can/socketcan_source.hpp"
#include "agriloc/io/tum.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

constexpr const char* kUsage = R"(usage: agriloc can (--iface IFACE | --log FILE) [options]

Decodes the Husky A300's Lynx motor-driver frames (29-bit ids (api<<7)|device,
devices 101-104) into wheel speeds and skid-steer odometry, and prints one
status line per --print-period of frame time plus a summary at the end.
Live mode only listens: nothing is ever sent on the motor bus.

sources (exactly one):
  --iface IFACE        SocketCAN interface (A300: vcan0, the slcan bridge); Ctrl-C stops
  --log FILE           candump -l log (candump -l vcan0), replayed as fast as possible
options:
  --realtime           with --log: pace the replay by the log's stamps
  --speed X            with --realtime: replay speed factor (default 1.0)
  --log-iface NAME     with --log: only frames of this interface (default: all)
  --tum OUT.tum        write the odometry pose (odom_T_base), one line per feedback cycle
  --print-period S     seconds of frame time between status lines (default 1.0; 0 = every cycle)
  --duration S         stop after S seconds of frame time (default: end of log / forever)
  --quiet              no status lines, only the summary
  --wheel-radius M     (default 0.1625)   --separation M (default 0.562)
  --multiplier K       (default 1.75)     --rate-hz HZ   (default 50, sets the stale timeout)
  --max-wheel-speed R  reject and count faster wheel speeds [rad/s] (default 20)
  --devices A,B,C,D    Lynx ids of rear-left, front-left, front-right, rear-right (default 101,102,103,104)
exit status: 0 ok, 1 open/runtime failure, 2 usage error
)";

std::atomic<bool> g_stop{false};
void on_can_signal(int) { g_stop.store(true); }

void print_status(const can::CanOdometry& odo, const OdometrySample& s) {
  const can::CanHealth h = odo.health();
  char stale[5] = "----";
  for (int w = 0; w < 4; ++w) {
    if ((h.stale_mask >> w) & 1U) stale[w] = "lLrR"[w];
  }
  std::printf("%.3f  wheels[rad/s] RL %+7.3f FL %+7.3f FR %+7.3f RR %+7.3f | x %+9.3f y %+9.3f yaw %+7.4f "
              "v %+6.3f w %+6.3f sd(x,y,yaw) %.3f %.3f %.4f | frames %" PRIu64 " drops %" PRIu64 " stale %s%s%s\n",
              ns_to_seconds(s.stamp_ns), odo.decoder().wheel(0).velocity_radps, odo.decoder().wheel(1).velocity_radps,
              odo.decoder().wheel(2).velocity_radps, odo.decoder().wheel(3).velocity_radps, s.odom_T_base.x,
              s.odom_T_base.y, s.odom_T_base.yaw, s.vx_mps, s.wz_radps, std::sqrt(s.pose_cov[0]),
              std::sqrt(s.pose_cov[4]), std::sqrt(s.pose_cov[8]), h.transport.frames, h.transport.kernel_drops, stale,
              s.degraded ? " DEGRADED" : "", h.estopped ? " ESTOP" : "");
}

void print_summary(const can::CanOdometry& odo) {
  const can::CanHealth h = odo.health();
  std::printf("summary: %" PRIu64 " frames, %" PRIu64 " odometry samples (%" PRIu64 " degraded), %.3f m travelled\n",
              h.transport.frames, h.odometry.samples, h.odometry.degraded_samples, odo.odometry().distance_m());
  std::printf("  frame classes:");
  for (int c = 0; c < can::kFrameClassCount; ++c) {
    const auto n = h.decoder.by_class[static_cast<std::size_t>(c)];
    if (n != 0) std::printf(" %s=%" PRIu64, can::to_string(static_cast<can::FrameClass>(c)), n);
  }
  std::printf("\n  transport: kernel_drops=%" PRIu64 " malformed_lines=%" PRIu64 " skipped_lines=%" PRIu64
              " link_down=%" PRIu64 " reopens=%" PRIu64 "/%" PRIu64 " io_errors=%" PRIu64 "\n",
              h.transport.kernel_drops, h.transport.malformed_lines, h.transport.skipped_lines,
              h.transport.link_down_events, h.transport.reopens, h.transport.reopen_attempts, h.transport.io_errors);
  std::printf("  odometry: stale_events=%" PRIu64 " recoveries=%" PRIu64 " clamped=%" PRIu64 " zero_dt=%" PRIu64
              " backward=%" PRIu64 "\n",
              h.odometry.stale_events, h.odometry.recoveries, h.odometry.clamped_intervals, h.odometry.zero_intervals,
              h.odometry.backward_stamps);
  std::printf("  skipped: rejected_speeds=%" PRIu64 " (max %.1f rad/s, limit %.1f) rejected_values=%" PRIu64
              " malformed_frames=%" PRIu64 " malformed_lines=%" PRIu64 " silences=%" PRIu64
              " (longest gap %.3f s)\n",
              h.decoder.rejected_speeds, h.decoder.max_rejected_speed_radps, odo.decoder_limit_radps(),
              h.decoder.count(can::FrameClass::kRejectedValue), h.decoder.count(can::FrameClass::kMalformed),
              h.transport.malformed_lines, h.silences, ns_to_seconds(h.longest_silence_ns));
  for (int w = 0; w < 4; ++w) {
    const can::LynxWheelStatus& s = odo.decoder().wheel(w);
    if (!s.seen) {
      std::printf("  %-11s never seen\n", can::to_string(static_cast<can::Wheel>(w)));
      continue;
    }
    std::printf("  %-11s v %+7.3f rad/s  I %.2f A  U %.2f V  fw %u.%u.%u%s  temp motor/mcu/pcb %.1f/%.1f/%.1f C"
                "  flags status 0x%X warn 0x%X error 0x%X%s\n",
                can::to_string(static_cast<can::Wheel>(w)), s.velocity_radps, s.current_a, s.voltage_v,
                s.version >> 24, (s.version >> 16) & 0xFFU, (s.version >> 8) & 0xFFU,
                (s.version & 0xFFU) != 0 ? "-debug" : "", s.motor_temp_c, s.mcu_temp_c, s.pcb_temp_c,
                s.flags_status, s.flags_warning, s.flags_error, s.estopped() ? " ESTOPPED" : "");
  }
  if (odo.last_diagnostic()[0] != '\0') std::printf("  last problem: %s\n", odo.last_diagnostic());
}

}  // namespace

int cmd_can(int argc, char** argv) {
  cli::Cli cli("agriloc can", argc, argv);
  if (cli.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const auto iface = cli.optional("--iface");
  const auto log = cli.optional("--log");
  const bool realtime = cli.flag("--realtime");
  const double speed = cli.real("--speed", 1.0);
  const auto log_iface = cli.optional("--log-iface");
  const auto tum_path = cli.optional("--tum");
  const double print_period_s = cli.real("--print-period", 1.0);
  const double duration_s = cli.real("--duration", 0.0);
  const bool quiet = cli.flag("--quiet");
  can::CanParams params;
  params.wheel_radius_m = cli.real("--wheel-radius", params.wheel_radius_m);
  params.wheel_separation_m = cli.real("--separation", params.wheel_separation_m);
  params.wheel_separation_multiplier = cli.real("--multiplier", params.wheel_separation_multiplier);
  params.feedback_rate_hz = cli.real("--rate-hz", params.feedback_rate_hz);
  params.max_wheel_speed_radps = cli.real("--max-wheel-speed", params.max_wheel_speed_radps);
  if (!(params.max_wheel_speed_radps > 0.0)) throw cli::CliError("agriloc can: --max-wheel-speed must be > 0");
  if (const auto d = cli.optional("--devices")) {
    std::size_t pos = 0;
    for (std::size_t w = 0; w < 4; ++w) {
      const std::size_t comma = d->find(',', pos);
      if ((w < 3) != (comma != std::string::npos)) throw cli::CliError("agriloc can: --devices needs 4 ids A,B,C,D");
      params.device_ids[w] = cli::parse_integer(d->substr(pos, comma - pos), "--devices");
      if (params.device_ids[w] < 0 || params.device_ids[w] > 127) {
        throw cli::CliError("agriloc can: --devices: ids are 0..127");
      }
      pos = comma + 1;
    }
  }
  cli.finish();
  if (iface.has_value() == log.has_value()) throw cli::CliError("agriloc can: give exactly one of --iface or --log");
  if ((realtime || log_iface) && !log) throw cli::CliError("agriloc can: --realtime and --log-iface need --log");
  if (!(speed > 0.0)) throw cli::CliError("agriloc can: --speed must be > 0");
  if (print_period_s < 0.0 || duration_s < 0.0) throw cli::CliError("agriloc can: periods must be >= 0");
  if (!(params.wheel_radius_m > 0.0 && params.wheel_separation_m > 0.0 && params.wheel_separation_multiplier > 0.0 &&
        params.feedback_rate_hz >= 1.0)) {
    throw cli::CliError("agriloc can: --wheel-radius, --separation, --multiplier must be > 0 and --rate-hz >= 1");
  }

  std::unique_ptr<can::FrameSource> source;
  if (iface) {
    params.iface = *iface;
    auto s = can::SocketCanSource::open(params);
    if (!s) {
      std::fprintf(stderr, "agriloc can: %s\n", s.error().c_str());
      return 1;
    }
    source = std::move(*s);
  } else {
    auto s = can::ReplaySource::open({*log, log_iface.value_or(""), realtime, speed});
    if (!s) {
      std::fprintf(stderr, "agriloc can: %s\n", s.error().c_str());
      return 1;
    }
    source = std::move(*s);
  }
  can::CanOdometry odo(std::move(source), params);
  std::optional<io::TumWriter> tum;
  if (tum_path) tum.emplace(*tum_path, "agriloc can odometry odom_T_base");

  std::signal(SIGINT, on_can_signal);
  std::signal(SIGTERM, on_can_signal);
  constexpr int kPollTimeoutMs = 100;
  const bool live = iface.has_value() || realtime;
  const StampNs print_period_ns = seconds_to_ns(print_period_s);
  std::optional<StampNs> first_ns;
  std::optional<StampNs> next_print_ns;
  std::uint64_t reported_malformed = 0;
  constexpr std::uint64_t kMaxReportedLines = 20;
  std::uint8_t last_error = 0;
  constexpr double kSilentReportS = 2.0;
  auto last_line = std::chrono::steady_clock::now();
  OdometrySample s;
  while (!g_stop.load() && !odo.finished()) {
    const bool got = odo.poll(s, live ? kPollTimeoutMs : 0);
    const can::CanHealth h = odo.health();
    if (h.transport.malformed_lines > reported_malformed) {
      if (reported_malformed < kMaxReportedLines) std::fprintf(stderr, "warning: %s\n", odo.last_diagnostic());
      reported_malformed = h.transport.malformed_lines;
    }
    if (h.last_error != last_error && h.last_error != 0) {
      std::fprintf(stderr, "warning: %s (%s)\n", can::to_string(static_cast<can::CanError>(h.last_error)),
                   odo.last_diagnostic());
    }
    last_error = h.last_error;
    if (!got) {
      // Live and silent: say so once per kSilentReportS instead of going quiet.
      const auto now = std::chrono::steady_clock::now();
      if (live && !quiet && now - last_line >= std::chrono::duration<double>(kSilentReportS)) {
        std::printf("no odometry for %.0f s: %" PRIu64 " frames, stale mask 0x%X%s%s\n", kSilentReportS,
                    h.transport.frames, h.stale_mask, odo.last_diagnostic()[0] != '\0' ? ", last problem: " : "",
                    odo.last_diagnostic());
        std::fflush(stdout);
        last_line = now;
      }
      continue;
    }
    last_line = std::chrono::steady_clock::now();
    if (!first_ns) first_ns = s.stamp_ns;
    if (tum) tum->write(s.stamp_ns, s.odom_T_base);
    if (!quiet && (!next_print_ns || s.stamp_ns >= *next_print_ns)) {
      print_status(odo, s);
      if (live) std::fflush(stdout);
      next_print_ns = s.stamp_ns + print_period_ns;
    }
    if (duration_s > 0.0 && s.stamp_ns - *first_ns >= seconds_to_ns(duration_s)) break;
  }
  if (reported_malformed > kMaxReportedLines) {
    std::fprintf(stderr, "warning: %" PRIu64 " malformed lines in total (first %" PRIu64 " shown)\n",
                 reported_malformed, kMaxReportedLines);
  }
  if (tum) tum->close();
  print_summary(odo);
  if (tum) std::printf("wrote %zu poses to %s\n", tum->poses_written(), tum_path->c_str());
  return 0;
}

}  // namespace agriloc::tools
