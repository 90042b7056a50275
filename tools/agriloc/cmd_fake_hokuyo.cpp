// agriloc fake-hokuyo: a SCIP 2.0 Hokuyo UTM-30LX in software, serving the
// scans of a CARMEN log (FLASER / ROBOTLASER1 / RAWLASER) over TCP or a
// pseudo-terminal at 40 Hz (or --speed times faster). See
// drivers/scip/include/agriloc/scip/fake.hpp for what it answers.
//
//   agriloc fake-hokuyo --log RUN.clf (--tcp HOST:PORT | --pty LINK) [--speed X]
//       [--faults SPEC] [--loop] [--serial S] [--mode utm|urg-sim] [--seconds S]
//
// Exit: 0 when the log ended (or --seconds passed, or SIGINT/SIGTERM),
// 1 on a runtime failure, 2 on a usage error.

#include <atomic>
#include <chrono>
#include <csignal>
#include <exception>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "agriloc/io/carmen.hpp"
#include "agriloc/scip/fake.hpp"
#include "agriloc/scip/session.hpp"
#include "cli.hpp"
#include "commands.hpp"

namespace agriloc::tools {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_fake_signal(int /*sig*/) { g_stop.store(true); }

void usage() {
  std::printf(
      "usage: agriloc fake-hokuyo (--log RUN.clf | --synthetic N) (--tcp HOST:PORT | --pty LINK)\n"
      "                           [--speed X] [--faults SPEC] [--loop] [--serial S]\n"
      "                           [--mode utm|urg-sim] [--seconds S]\n"
      "  --log RUN.clf    serve the laser records of a CARMEN log, one per scan\n"
      "  --synthetic N    serve N synthetic scans instead (0 = endless)\n"
      "  --tcp HOST:PORT  listen on a numeric IPv4 address (use 127.0.0.1), one client at a time\n"
      "  --pty LINK       create a pseudo-terminal and a symlink LINK to its slave\n"
      "  --speed X        scan rate multiplier (1 = 40 Hz, the real UTM-30LX)\n"
      "  --faults SPEC    inject faults every N frames, e.g. checksum=50,garbage=70,stall=400,\n"
      "                   stall_ms=1500,disconnect=1000,truncate=90,overlong=110,status=500,\n"
      "                   laser_off=600,bm_fail=2\n"
      "  --loop           start the log again at its end (default: exit when it ends)\n"
      "  --serial S       VV SERI to report (default H0902680)\n"
      "  --mode M         utm (default) or urg-sim (no GD, no TM, CR not stripped)\n"
      "  --seconds S      stop after S seconds\n");
}

/// Laser records of a CARMEN log, resampled onto the UTM-30LX's steps.
class CarmenScanProvider final : public scip::ScanProvider {
 public:
  /// Throws io::IoError naming the file if it cannot be opened.
  CarmenScanProvider(std::string path, io::LogParams params)
      : path_(std::move(path)), params_(params), reader_(std::make_unique<io::CarmenReader>(path_, params_)) {}
  bool next(scip::FakeScan& out) noexcept override {
    while (reader_->next(record_)) {
      if (!record_.is_laser()) continue;
      scip::laser_scan_to_fake(record_.scan, out);
      ++served_;
      return true;
    }
    return false;
  }
  /// For --loop. The file was readable at start; if it vanished since, keep the exhausted reader (the log ends).
  void rewind() noexcept override {
    try {
      reader_ = std::make_unique<io::CarmenReader>(path_, params_);
    } catch (const std::exception&) {
    }
  }
  [[nodiscard]] long served() const noexcept { return served_; }

 private:
  std::string path_;
  io::LogParams params_;
  std::unique_ptr<io::CarmenReader> reader_;
  io::CarmenRecord record_;
  long served_{0};
};

}  // namespace

int cmd_fake_hokuyo(int argc, char** argv) {
  cli::Cli cli("agriloc fake-hokuyo", argc, argv);
  if (cli.help()) {
    usage();
    return 0;
  }
  const auto log = cli.optional("--log");
  const auto synthetic = cli.optional("--synthetic");
  const auto tcp = cli.optional("--tcp");
  const auto pty = cli.optional("--pty");
  scip::FakeConfig cfg;
  cfg.speed = cli.real("--speed", 1.0);
  const std::string faults = cli.string("--faults", "");
  cfg.loop = cli.flag("--loop");
  cfg.serial = cli.string("--serial", cfg.serial);
  const std::string mode = cli.string("--mode", "utm");
  const double seconds = cli.real("--seconds", 0.0);
  cli.finish();
  if (log.has_value() == synthetic.has_value()) throw cli::CliError("give exactly one of --log and --synthetic");
  if (tcp.has_value() == pty.has_value()) throw cli::CliError("give exactly one of --tcp HOST:PORT and --pty LINK");
  if (!(cfg.speed > 0.0) || cfg.speed > 1000.0) throw cli::CliError("--speed must be in (0, 1000]");
  if (seconds < 0.0) throw cli::CliError("--seconds must be >= 0");
  if (mode == "urg-sim") {
    cfg.mode = scip::FakeMode::kUrgSim;
  } else if (mode != "utm") {
    throw cli::CliError("--mode must be utm or urg-sim, not '" + mode + "'");
  }
  std::string err;
  if (!scip::parse_fault_spec(faults, cfg.faults, err)) throw cli::CliError(err);
  scip::FakeServerConfig scfg;
  if (tcp) {
    const auto colon = tcp->rfind(':');
    if (colon == std::string::npos) throw cli::CliError("--tcp wants HOST:PORT, got '" + *tcp + "'");
    scfg.transport = scip::FakeTransport::kTcp;
    scfg.host = tcp->substr(0, colon);
    const auto port = cli::parse_integer(tcp->substr(colon + 1), "--tcp port");
    if (port < 0 || port > 65535) throw cli::CliError("--tcp port must be 0..65535");
    scfg.port = static_cast<int>(port);
  } else {
    scfg.transport = scip::FakeTransport::kPty;
    scfg.pty_link = *pty;
  }
  scfg.exit_at_log_end = true;

  std::unique_ptr<scip::ScanProvider> provider;
  if (log) {
    provider = std::make_unique<CarmenScanProvider>(*log, io::LogParams{});  // throws IoError naming the file
  } else {
    const auto n = cli::parse_integer(*synthetic, "--synthetic");
    if (n < 0) throw cli::CliError("--synthetic must be >= 0");
    provider = std::make_unique<scip::SyntheticScans>(static_cast<std::uint64_t>(n));
  }
  scip::FakeHokuyo fake(cfg, *provider, scip::monotonic_now_ns());
  scip::FakeServer server(fake, scfg);
  if (!server.open(err)) {
    std::fprintf(stderr, "agriloc fake-hokuyo: %s\n", err.c_str());
    return 1;
  }
  std::signal(SIGINT, on_fake_signal);
  std::signal(SIGTERM, on_fake_signal);
  std::signal(SIGPIPE, SIG_IGN);
  if (tcp) {
    std::fprintf(stderr, "agriloc fake-hokuyo: UTM-30LX %s listening on %s:%d at %.0f Hz\n", cfg.serial.c_str(),
                 scfg.host.c_str(), server.port(), 40.0 * cfg.speed);
  } else {
    std::fprintf(stderr, "agriloc fake-hokuyo: UTM-30LX %s on %s at %.0f Hz\n", cfg.serial.c_str(),
                 server.device_path().c_str(), 40.0 * cfg.speed);
  }
  std::fflush(stderr);
  std::thread timer;
  if (seconds > 0.0) {
    timer = std::thread([seconds] {
      const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
      while (!g_stop.load() && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      g_stop.store(true);
    });
  }
  server.run(g_stop);
  g_stop.store(true);
  if (timer.joinable()) timer.join();
  const auto& st = fake.stats();
  std::fprintf(stderr,
               "agriloc fake-hokuyo: %s; %llu sessions, %llu commands (%llu refused), %llu frames sent, "
               "%llu dropped, %llu faults injected\n",
               fake.log_ended() ? "log ended" : "stopped", static_cast<unsigned long long>(st.sessions),
               static_cast<unsigned long long>(st.commands), static_cast<unsigned long long>(st.bad_commands),
               static_cast<unsigned long long>(st.frames), static_cast<unsigned long long>(st.frames_dropped),
               static_cast<unsigned long long>(st.faults_injected));
  return 0;
}

}  // namespace agriloc::tools
