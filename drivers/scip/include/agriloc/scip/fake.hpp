#pragma once
// A SCIP 2.0 Hokuyo UTM-30LX in software, for tests, replay and third-party
// clients (spec 1.7 - 1.9).
//
// FakeHokuyo is the pure device logic (bytes in, bytes out, time passed in):
// it answers SCIP2.0 (0E, as a native SCIP 2.0 sensor does), VV, PP, II, BM,
// QT, RS, RB, TM0/1/2, SS, HS, CR, GD/GS/GE and MD/MS/ME with the real
// sensor's identity strings, echo rules (the echo is the command as received,
// terminators LF, CR or CRLF stripped), checksums, and status codes for
// malformed commands (0C short, 0D long, 0E unknown, 0G/0H string) and bad
// parameters (01..07, 04 range, 05 end < start, 10 laser off for GD).
// Scans come from a ScanProvider at 40 Hz x speed while MD/ME streams; each
// frame leaves when its last step has been "measured" and carries the sensor
// time of step 0. Faults (FakeFaults) are injected on a deterministic
// schedule so tests can check every recovery path.
//
// FakeMode::kUrgSim imitates a third-party simulator: SCIP2.0 -> 0E, no
// GD/GS/GE and no TM (0E), CR is not stripped (echo "BM\r" and 0D).
//
// FakeServer puts a FakeHokuyo behind a TCP listener (one client at a time,
// sequential sessions) or a pseudo-terminal (posix_openpt; the slave path is
// published as a symlink). It runs on its own thread (start()/stop()) or in
// the caller's (run()). Start-up allocates; the serving loop does not.
//
// Thread rules: FakeHokuyo is single-threaded; FakeServer owns it while
// running. Counters are read after stop().

#include <array>
#include <atomic>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <thread>

#include "agriloc/core/time.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/scip/types.hpp"

namespace agriloc::scip {

/// One full UTM-30LX scan (steps 0..1080) in sensor units.
struct FakeScan {
  std::array<std::uint32_t, kMaxSteps> range_mm{};  ///< raw values: error codes 1..5 allowed
  std::array<std::uint32_t, kMaxSteps> intensity{};
  std::int64_t tag{0};  ///< the provider's name for this scan (e.g. its log stamp), handed back in sent()
};

/// Where the fake's scans come from (a CARMEN log, a synthetic pattern).
class ScanProvider {
 public:
  virtual ~ScanProvider() = default;
  /// Fill the next scan; false when there are no more (end of log).
  virtual bool next(FakeScan& out) noexcept = 0;
  /// Start again from the first scan (for --loop).
  virtual void rewind() noexcept = 0;
  /// A frame carrying the scan tagged `tag` goes out now with SCIP time
  /// stamp `sensor_ms` (24-bit). Called once per frame the fake writes, in
  /// order, before its bytes can reach the client; scans fetched but never
  /// sent (stalls, skip factors, a full output buffer) are not reported.
  virtual void sent(std::int64_t tag, std::uint32_t sensor_ms) noexcept {
    (void)tag;
    (void)sensor_ms;
  }
};

/// A deterministic pattern: range(k, i) depends on the scan index k and step
/// i only, with error codes 1 and 2 sprinkled at fixed steps; `scans` = 0
/// means endless. A scan's tag is k.
class SyntheticScans final : public ScanProvider {
 public:
  explicit SyntheticScans(std::uint64_t scans = 0) noexcept : limit_(scans) {}
  bool next(FakeScan& out) noexcept override;
  void rewind() noexcept override { k_ = 0; }
  [[nodiscard]] static std::uint32_t range_at(std::uint64_t k, int step) noexcept;
  [[nodiscard]] static std::uint32_t intensity_at(std::uint64_t k, int step) noexcept;

 private:
  std::uint64_t limit_;
  std::uint64_t k_{0};
};

/// Resample any agriloc::LaserScan (e.g. a CARMEN FLASER / ROBOTLASER1 record)
/// onto the UTM-30LX's 1081 steps: step s (angle (s - 540) * 0.25 deg) takes
/// the nearest beam within half a beam spacing. Steps outside the scan's fan
/// and +inf / > 60 m readings become code 1 (no object), -inf and readings
/// below 23 mm code 2 (too near), NaN code 3 (measurement error). Intensities
/// are copied (clipped to 18 bits) or 0.
void laser_scan_to_fake(const LaserScan& in, FakeScan& out) noexcept;

/// Serves LaserScans from a caller-filled, fixed list (tests, small logs);
/// a scan's tag is its stamp_ns.
class ScanListProvider final : public ScanProvider {
 public:
  explicit ScanListProvider(std::span<const LaserScan> scans) noexcept : scans_(scans) {}
  bool next(FakeScan& out) noexcept override {
    if (i_ >= scans_.size()) return false;
    laser_scan_to_fake(scans_[i_], out);
    out.tag = scans_[i_++].stamp_ns;
    return true;
  }
  void rewind() noexcept override { i_ = 0; }

 private:
  std::span<const LaserScan> scans_;
  std::size_t i_{0};
};

enum class FakeMode : std::uint8_t { kUtm30lx, kUrgSim };

/// Fault schedule: "every N" counts delivered frames (1-based); 0 = never.
struct FakeFaults {
  int checksum_every{0};    ///< corrupt one data character of the frame
  int garbage_every{0};     ///< a line of binary garbage before the frame
  int truncate_every{0};    ///< send only the first half of the frame
  int overlong_every{0};    ///< a 300-char line before the frame
  int stall_every{0};       ///< after the frame, send nothing for stall_ms
  int stall_ms{1500};
  int disconnect_every{0};  ///< after the frame, drop the client (TCP close / new pty)
  int status_every{0};      ///< instead of the frame, the echo with status 50 (hardware) and stop
  int laser_off_every{0};   ///< instead of the frame, the echo with status 10 and laser off
  int bm_fail_count{0};     ///< the first N BM commands answer 01 (laser malfunction)
  int burst{0};             ///< frames leave in bursts of N, as from a fake that runs late (0, 1 = on time)
};

/// Parse "checksum=10,garbage=7,stall=50,stall_ms=2000,disconnect=100,burst=4,..."
/// (keys as the fields without _every). Returns false and sets `error` on an
/// unknown key or bad number.
[[nodiscard]] bool parse_fault_spec(std::string_view spec, FakeFaults& out, std::string& error);

struct FakeConfig {
  FakeMode mode{FakeMode::kUtm30lx};
  double speed{1.0};                   ///< scan rate multiplier (1 = 40 Hz)
  std::string serial{"H0902680"};
  std::string firmware{"1.20.02(16/Jul./2013)"};
  std::string model{"UTM-30LX"};       ///< PP MODL (GUESS for the USB unit)
  bool info_sum_with_semicolon{false};  ///< checksum VV/PP/II lines including the ';'
  bool ethernet{false};                ///< SS answers 0F as on the -EW
  double clock_drift_ppm{0.0};         ///< sensor clock rate error
  std::uint32_t clock_start_ms{0};     ///< sensor clock at creation (test the 24-bit wrap)
  bool loop{false};                    ///< rewind the provider at its end
  FakeFaults faults{};
};

/// Counters of what the fake did (for tests and the CLI).
struct FakeStats {
  std::uint64_t commands{0};
  std::uint64_t frames{0};           ///< scan frames sent (MD/ME/GD...)
  std::uint64_t frames_dropped{0};   ///< output buffer full or stalled
  std::uint64_t faults_injected{0};
  std::uint64_t sessions{0};         ///< clients served
  std::uint64_t bad_commands{0};     ///< answered with an error status
};

class FakeHokuyo {
 public:
  /// `provider` must outlive the fake. `now_ns` is any monotonic clock.
  FakeHokuyo(FakeConfig cfg, ScanProvider& provider, StampNs now_ns) noexcept;

  /// Bytes from the client.
  void on_input(const std::uint8_t* data, std::size_t size, StampNs now_ns) noexcept;
  /// Advance time: emit scan frames that are due.
  void tick(StampNs now_ns) noexcept;
  /// A new client connected / the client went away (stops any stream).
  void on_session_start() noexcept;
  void on_session_end() noexcept;

  /// Bytes waiting to go to the client; consume_output() after writing them.
  [[nodiscard]] std::string_view output() const noexcept { return {out_.data(), out_len_}; }
  void consume_output(std::size_t n) noexcept;
  /// When tick() should next be called (a frame is due).
  [[nodiscard]] StampNs next_due_ns() const noexcept;
  /// A disconnect fault fired: the server should drop the client now.
  [[nodiscard]] bool take_disconnect_request() noexcept;
  [[nodiscard]] bool log_ended() const noexcept { return log_ended_; }
  [[nodiscard]] bool streaming() const noexcept { return streaming_; }
  [[nodiscard]] const FakeStats& stats() const noexcept { return stats_; }
  FakeStats& mutable_stats() noexcept { return stats_; }
  /// Sensor clock at `now_ns` (24-bit ms).
  [[nodiscard]] std::uint32_t sensor_ms(StampNs now_ns) const noexcept;

 private:
  void handle(std::string_view line, StampNs now_ns) noexcept;
  void reply_status(std::string_view echo, std::string_view code) noexcept;
  void emit_frame(StampNs scan_start_ns) noexcept;
  void write_scan(std::string_view echo, std::string_view status, std::uint32_t ts) noexcept;
  bool fetch_scan() noexcept;
  bool reserve(std::size_t n) noexcept;
  void raw(std::string_view s) noexcept;

  FakeConfig cfg_;
  ScanProvider* provider_;
  StampNs clock_base_ns_;
  std::uint32_t clock_base_ms_;
  FakeScan scan_{};
  bool have_scan_{false};
  bool log_ended_{false};
  // Command line assembly.
  std::array<char, 80> in_{};
  std::size_t in_len_{0};
  bool in_overflow_{false};
  bool last_cr_{false};
  // Device state.
  bool laser_on_{false};
  bool time_adjust_{false};
  bool high_sensitivity_{false};
  int bm_failures_left_{0};
  StampNs rb_first_ns_{-1};
  // Stream state.
  bool streaming_{false};
  std::array<char, 16> stream_echo_{};  ///< "MDsssseeeecci"
  std::array<char, 20> stream_string_{};
  std::size_t stream_string_len_{0};
  int stream_start_{0}, stream_end_{0}, stream_cluster_{1}, stream_skip_{0};
  int stream_width_{3};
  bool stream_intensity_{false};
  int stream_left_{0};  ///< frames still to send; -1 = unlimited
  StampNs stream_t0_ns_{0};
  std::int64_t scan_index_{0};  ///< next scan period of the stream
  StampNs stall_until_ns_{0};
  bool disconnect_request_{false};
  FakeStats stats_{};
  // Output.
  std::array<char, 65536> out_{};
  std::size_t out_len_{0};
};

enum class FakeTransport : std::uint8_t { kTcp, kPty };

struct FakeServerConfig {
  FakeTransport transport{FakeTransport::kTcp};
  std::string host{"127.0.0.1"};
  int port{0};               ///< 0 = an ephemeral port (see FakeServer::port())
  std::string pty_link{};    ///< symlink to create for the pty slave (empty: none)
  bool exit_at_log_end{false};
};

class FakeServer {
 public:
  FakeServer(FakeHokuyo& fake, FakeServerConfig cfg) noexcept : fake_(fake), cfg_(std::move(cfg)) {}
  ~FakeServer();
  FakeServer(const FakeServer&) = delete;
  FakeServer& operator=(const FakeServer&) = delete;

  /// Bind/listen or create the pty. Error names what failed in `error`.
  Status open(std::string& error);
  /// Serve until stop_flag is set or (exit_at_log_end) the log ended and the
  /// output drained.
  void run(const std::atomic<bool>& stop_flag) noexcept;
  /// open() + run() on a thread / stop and join.
  Status start(std::string& error);
  void stop() noexcept;

  [[nodiscard]] int port() const noexcept { return port_; }
  /// The pty slave ("/dev/pts/N"), or the symlink if one was requested.
  [[nodiscard]] std::string device_path() const;

 private:
  Status open_pty(std::string& error);
  void close_client() noexcept;

  FakeHokuyo& fake_;
  FakeServerConfig cfg_;
  int listen_fd_{-1};
  int client_fd_{-1};
  int pty_master_{-1};
  int pty_slave_{-1};
  std::string slave_path_;
  int port_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace agriloc::scip
