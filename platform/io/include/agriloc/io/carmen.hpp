#pragma once
// CARMEN log files (.clf): reading and writing.
//
// One message per line, space separated, ending with the triplet
// "ipc_timestamp hostname logger_timestamp". Supported messages:
//
//   ODOM x y theta tv rv accel                                     ts host ts
//   FLASER n r_1..r_n x y theta odom_x odom_y odom_theta          ts host ts
//   RAWLASER1..4 laser_type start_angle fov angular_res max_range accuracy
//       remission_mode n r_1..r_n m rem_1..rem_m                   ts host ts
//   ROBOTLASER1 laser_type start_angle fov angular_res max_range accuracy
//       remission_mode n r_1..r_n m rem_1..rem_m laser_x laser_y laser_theta
//       robot_x robot_y robot_theta tv rv forward_safety side_safety turn_axis
//                                                                  ts host ts
//   TRUEPOS true_x true_y true_theta odom_x odom_y odom_theta     ts host ts
//   IMU accel_x accel_y accel_z q0 q1 q2 q3 mag_x mag_y mag_z
//       gyro_x gyro_y gyro_z                                       ts host ts
//       (CARMEN's xsens record: specific force [m/s^2] and angular rate
//       [rad/s] in the body frame, orientation quaternion with q0 the
//       scalar part; the magnetic field is read and ignored)
//   PARAM name value [ts host ts]
//   # comment
//
// Units: metres, radians, m/s, rad/s, seconds. A record's stamp is the IPC
// timestamp (first of the triplet), parsed exactly to the nanosecond.
//
// Laser readings become an agriloc::LaserScan (REP 117): readings >= the
// maximum range are +inf ("no return"); negative readings are NaN. FLASER
// lines carry no geometry; their 180 deg fan is reconstructed as
//   LogParams::flaser_angles kGmapping: angle_i = -0.5 * res * n + i * res
//   LogParams::flaser_angles kCarmen:     angle_i = -pi/2 + i * res
// with res = 1 deg for n = 180/181, 0.5 deg for n = 360/361 (as GMapping's
// CARMEN reader), pi / n otherwise; their maximum range is
// LogParams::flaser_max_range_m. More than kMaxBeams readings (or remissions)
// is an error for that line.
//
// Bad input never throws out of next(): a malformed line is skipped and
// recorded as a diagnostic "FILE:LINE: reason"; unknown message types
// (SYNC, ROBOTLASER0, RLASER, ...) are skipped and counted.
//
// Thread rules: a reader or writer belongs to one thread. next() reuses the
// caller's record and the reader's buffers (sized at construction for lines up
// to 64 KiB): once the record's strings have their size (first records), it
// does not allocate, except to store a diagnostic or a new unknown type name
// (tests/platform/io/carmen_alloc_test.cpp checks this).

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/time.hpp"
#include "agriloc/core/types.hpp"
#include "agriloc/io/io_error.hpp"
#include "agriloc/io/io_params.hpp"

namespace agriloc::io {

enum class CarmenKind : std::uint8_t {
  kOdom,
  kFlaser,
  kRawLaser,     ///< RAWLASER1..4 (laser_id tells which)
  kRobotLaser1,
  kTruePos,
  kParam,
  kImu,
};

/// Name of the message ("ODOM", "FLASER", ...; RAWLASER without its number).
[[nodiscard]] std::string_view to_string(CarmenKind k) noexcept;

/// One parsed message. Fields not carried by a kind keep their defaults.
struct CarmenRecord {
  CarmenKind kind{CarmenKind::kOdom};
  int line{0};                ///< 1-based line in the file
  StampNs stamp_ns{0};        ///< IPC timestamp [ns] (0 for PARAM without one)
  double logger_stamp_s{0.0}; ///< logger timestamp (third of the triplet) [s]
  std::string host;           ///< host name of the triplet

  // ODOM: odom_pose, tv/rv, accel.  FLASER: laser_pose (x y theta) and
  // odom_pose (odom_x odom_y odom_theta).  ROBOTLASER1: laser_pose, odom_pose
  // (robot_pose), tv/rv.  TRUEPOS: true_pose and odom_pose.
  Pose2 odom_pose{};
  Pose2 laser_pose{};
  Pose2 true_pose{};
  double tv_mps{0.0};
  double rv_radps{0.0};
  double accel_mps2{0.0};

  // Laser kinds.
  LaserScan scan{};              ///< stamp_ns = record stamp, sequence = laser record counter
  int laser_id{0};               ///< 1..4 for RAWLASERn, 1 for ROBOTLASER1 and FLASER
  int laser_type{0};             ///< CARMEN laser type code
  double fov_rad{0.0};           ///< as written (RAWLASER/ROBOTLASER1) or pi (FLASER)
  double accuracy_m{0.0};
  int remission_mode{0};
  double forward_safety_m{0.0};  ///< ROBOTLASER1
  double side_safety_m{0.0};     ///< ROBOTLASER1
  double turn_axis_m{0.0};       ///< ROBOTLASER1

  // IMU.
  std::array<double, 3> imu_accel_mps2{};
  std::array<double, 4> imu_q_wxyz{1.0, 0.0, 0.0, 0.0};
  std::array<double, 3> imu_gyro_radps{};

  // PARAM.
  std::string param_name;
  std::string param_value;

  [[nodiscard]] bool is_laser() const noexcept {
    return kind == CarmenKind::kFlaser || kind == CarmenKind::kRawLaser ||
           kind == CarmenKind::kRobotLaser1;
  }
};

/// ODOM record -> odometry sample (pose, twist; zero covariance).
[[nodiscard]] OdometrySample to_odometry(const CarmenRecord& r) noexcept;

/// Outcome of parsing one line.
enum class LineResult : std::uint8_t {
  kRecord,     ///< `out` holds a record
  kSkip,       ///< blank or comment
  kUnknown,    ///< well-formed but unsupported message type (name in `reason`)
  kMalformed,  ///< `reason` says why
};

/// Why a line was skipped as malformed.
enum class CarmenSkip : std::uint8_t {
  kFieldCount,  ///< too few fields (a truncated line) or too many for its type
  kBadValue,    ///< a field that is not a finite number, or out of its range
  kNotCarmen,   ///< the line does not start with a message type (binary junk, a torn line)
  kTooLong,     ///< longer than CarmenReader::kMaxLineBytes
  kReadError,   ///< the file could not be read
};
inline constexpr std::size_t kCarmenSkipCount = 5;
[[nodiscard]] std::string_view to_string(CarmenSkip s) noexcept;

/// Pure line parser (no I/O): parses `line` (without its '\n') into `out`.
/// `tokens` is scratch space reused across calls. `reason` is set for
/// kUnknown / kMalformed. Never throws for any input except std::bad_alloc.
[[nodiscard]] LineResult parse_carmen_line(std::string_view line, const LogParams& params,
                                           CarmenRecord& out, std::vector<std::string_view>& tokens,
                                           std::string& reason);
/// The same, also telling why a kMalformed line was rejected.
[[nodiscard]] LineResult parse_carmen_line(std::string_view line, const LogParams& params,
                                           CarmenRecord& out, std::vector<std::string_view>& tokens,
                                           std::string& reason, CarmenSkip& cause);

/// A skipped line.
struct CarmenDiagnostic {
  int line{0};
  std::string reason;
};

struct CarmenStats {
  std::int64_t lines{0};       ///< lines read
  std::int64_t records{0};     ///< records returned
  std::int64_t comments{0};    ///< blank and '#' lines
  std::int64_t malformed{0};   ///< skipped as malformed (also in diagnostics, up to a cap)
  std::int64_t unknown{0};     ///< unknown message types skipped
  /// Malformed lines by cause (they sum to `malformed`).
  std::array<std::int64_t, kCarmenSkipCount> skipped{};
  std::int64_t malformed_lasers{0};  ///< malformed lines whose type is a laser message
  std::int64_t malformed_odom{0};    ///< malformed ODOM lines
  [[nodiscard]] std::int64_t skipped_by(CarmenSkip c) const noexcept {
    return skipped[static_cast<std::size_t>(c)];
  }
  /// One line: "12 malformed (field count 10, bad value 2; 11 laser, 1 ODOM), 3 unknown"
  /// or "none" (for the tools' reports).
  [[nodiscard]] std::string summary() const;
  std::int64_t odom{0};
  std::int64_t flaser{0};
  std::int64_t rawlaser{0};
  std::int64_t robotlaser1{0};
  std::int64_t truepos{0};
  std::int64_t param{0};
  std::int64_t imu{0};
};

/// Streaming reader. The constructor throws IoError if the file cannot be
/// opened; nothing after that throws (except std::bad_alloc).
class CarmenReader {
 public:
  /// Diagnostics kept (later ones are only counted in stats().malformed).
  static constexpr std::size_t kMaxDiagnostics = 1000;
  /// Lines longer than this are malformed (and skipped up to their newline).
  static constexpr std::size_t kMaxLineBytes = 1u << 20;

  CarmenReader(const std::string& path, const LogParams& params);
  /// The same with a chosen read size (tests use tiny sizes so that lines
  /// straddle reads at every offset). `read_chunk_bytes` >= 1.
  CarmenReader(const std::string& path, const LogParams& params, std::size_t read_chunk_bytes);
  ~CarmenReader();
  CarmenReader(const CarmenReader&) = delete;
  CarmenReader& operator=(const CarmenReader&) = delete;

  /// Next supported record; false at end of file (or on a read error, which
  /// is then reported as a diagnostic).
  bool next(CarmenRecord& out);

  [[nodiscard]] const std::vector<CarmenDiagnostic>& diagnostics() const noexcept { return diagnostics_; }
  /// "FILE:LINE: reason" of a diagnostic.
  [[nodiscard]] std::string format(const CarmenDiagnostic& d) const;
  [[nodiscard]] const CarmenStats& stats() const noexcept { return stats_; }
  /// Message type names skipped as unknown (each once, in order of appearance).
  [[nodiscard]] const std::vector<std::string>& unknown_types() const noexcept { return unknown_types_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  bool read_line(std::string_view& line);
  void add_diagnostic(int line, std::string reason, CarmenSkip cause);

  std::string path_;
  LogParams params_;
  std::FILE* file_{nullptr};
  std::vector<char> buf_;  ///< read buffer
  std::size_t buf_begin_{0};
  std::size_t buf_end_{0};
  bool eof_{false};
  std::string line_;       ///< current line when it spans buffer refills
  std::vector<std::string_view> tokens_;
  std::string reason_;
  std::uint32_t laser_sequence_{0};
  int line_no_{0};
  bool too_long_{false};   ///< the last line read exceeded kMaxLineBytes
  CarmenStats stats_{};
  std::vector<CarmenDiagnostic> diagnostics_;
  std::vector<std::string> unknown_types_;
};

/// Fields of ROBOTLASER1 that are not in a LaserScan.
struct RobotLaserMeta {
  int laser_type{0};            ///< CARMEN code (0 = SICK LMS; any int accepted)
  double accuracy_m{0.01};
  int remission_mode{0};
  double forward_safety_m{0.0};
  double side_safety_m{0.0};
  double turn_axis_m{1e6};
};

/// Writes a CARMEN log. Stamps are written exactly to the nanosecond; poses
/// with 6 decimals (1 um / 1 urad); ranges with 3 (1 mm). The logger
/// timestamp is the IPC stamp relative to the first message written. Ranges
/// +inf and NaN are written as the scan's range_max_m (no return), -inf as 0.
/// Errors throw IoError naming the file (at construction, or at close() for
/// write failures).
class CarmenWriter {
 public:
  explicit CarmenWriter(const std::string& path, std::string host = "agriloc");
  ~CarmenWriter();
  CarmenWriter(const CarmenWriter&) = delete;
  CarmenWriter& operator=(const CarmenWriter&) = delete;

  void write_comment(std::string_view text);  ///< "# text" (newlines become spaces)
  /// PARAM line; name and value must be non-empty and free of whitespace (IoError otherwise).
  void write_param(std::string_view name, std::string_view value, StampNs stamp_ns);
  void write_odom(StampNs stamp_ns, const Pose2& odom_T_base, double tv_mps, double rv_radps,
                  double accel_mps2 = 0.0);
  /// ROBOTLASER1 from a scan: start angle = angle_min, res = increment,
  /// fov = (count - 1) * res, max range = range_max_m; remissions if
  /// has_intensities. The stamp is scan.stamp_ns.
  void write_robotlaser1(const LaserScan& scan, const Pose2& laser_pose, const Pose2& robot_odom_pose,
                         double tv_mps, double rv_radps, const RobotLaserMeta& meta = {});
  void write_truepos(StampNs stamp_ns, const Pose2& true_pose, const Pose2& odom_pose);
  /// IMU record (magnetic field written as 0 0 0); values with 6 decimals.
  void write_imu(StampNs stamp_ns, const std::array<double, 3>& accel_mps2, const std::array<double, 4>& q_wxyz,
                 const std::array<double, 3>& gyro_radps);
  /// Flush and close; throws IoError if any write failed. Idempotent.
  void close();
  [[nodiscard]] std::size_t lines_written() const noexcept { return lines_; }

 private:
  void triplet(StampNs stamp_ns);
  void end_line();

  std::string path_;
  std::string host_;
  std::FILE* file_{nullptr};
  bool have_first_{false};
  StampNs first_stamp_ns_{0};
  std::size_t lines_{0};
  bool failed_{false};
  std::string line_;  ///< the line being built (reused)
};

}  // namespace agriloc::io
