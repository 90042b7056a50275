#pragma once
// TUM RGB-D trajectory files, as read and written by evo:
//
//   # comment lines start with '#'
//   t x y z qx qy qz qw
//
// one pose per line, fields separated by spaces (tabs accepted on input), t in
// seconds, position in metres, orientation as a unit quaternion (Hamilton,
// scalar last). agriloc's trajectories are planar: the writer puts z = 0 and a
// pure-yaw quaternion; the reader keeps the full SE(3) values for evaluation
// and also derives the planar pose (yaw of the quaternion).
//
// Thread rules: none shared; a TumWriter is used by one thread.

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "agriloc/core/se2.hpp"
#include "agriloc/core/time.hpp"
#include "agriloc/io/io_error.hpp"

namespace agriloc::io {

/// One line of a TUM file.
struct TumPose {
  double t_s{0.0};      ///< stamp as written [s]
  StampNs stamp_ns{0};  ///< the same stamp parsed exactly from the decimal text [ns]
  double x{0.0};        ///< [m]
  double y{0.0};        ///< [m]
  double z{0.0};        ///< [m]
  double qx{0.0};
  double qy{0.0};
  double qz{0.0};
  double qw{1.0};
  int line{0};  ///< 1-based line in the source file (0 if not read from a file)

  /// The planar pose: (x, y, yaw of the quaternion). Roll and pitch are ignored.
  [[nodiscard]] Pose2 pose() const noexcept;
  /// A planar pose as a TUM pose: z = 0, q = (0, 0, sin(yaw/2), cos(yaw/2)).
  [[nodiscard]] static TumPose from_pose2(StampNs stamp_ns, const Pose2& p) noexcept;
};

/// Read a whole TUM file. Strict: blank lines and '#' comments are skipped;
/// every other line must hold exactly 8 finite numbers and a non-zero
/// quaternion (normalised on read). IoError "FILE:LINE: reason" otherwise, or
/// "FILE: cannot open ..." if the file cannot be read.
[[nodiscard]] std::vector<TumPose> read_tum(const std::string& path);

/// The same parser over text already in memory; `source` names it in errors.
[[nodiscard]] std::vector<TumPose> parse_tum(std::string_view text, const std::string& source);

/// Writes a TUM file line by line:
///   "%d.%09d x y z qx qy qz qw"   (stamp exact to the nanosecond)
/// with x, y, z and the quaternion printed with 9 decimals, single spaces,
/// '\n' line ends. Every line goes to the file in one write(2) as soon as it
/// is written (no user-space buffer), so a process killed at any moment
/// (SIGKILL, power loss after the kernel wrote back) leaves only whole lines:
/// at most the pose being written is lost. Errors (cannot create, disk full)
/// throw IoError naming the file, at construction or at close().
class TumWriter {
 public:
  /// Creates or truncates `path`. An optional header line is written as "# header".
  explicit TumWriter(const std::string& path, const std::string& header = "");
  ~TumWriter();
  TumWriter(const TumWriter&) = delete;
  TumWriter& operator=(const TumWriter&) = delete;

  /// One planar pose: z = 0 and a pure-yaw quaternion.
  void write(StampNs stamp_ns, const Pose2& map_T_base);
  /// One pose stamped in seconds (rounded to the nanosecond).
  void write(double t_s, const Pose2& map_T_base);
  /// A full TUM pose (uses pose.stamp_ns).
  void write(const TumPose& pose);
  /// Flush and close; throws IoError if any write failed. Idempotent.
  void close();
  [[nodiscard]] std::size_t poses_written() const noexcept { return count_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
  int fd_{-1};
  std::size_t count_{0};
  bool failed_{false};
};

/// Format a stamp as "SECONDS.NNNNNNNNN" (exact; negative stamps get a '-').
[[nodiscard]] std::string format_stamp(StampNs stamp_ns);

/// Parse a decimal stamp in seconds ("1134864629.895182", "12", "-0.5", "1e3")
/// exactly into nanoseconds (plain decimals are converted digit by digit,
/// fractional digits beyond 9 are rounded half up; exponent forms go through
/// double). Returns false if the text is not a finite number or overflows.
[[nodiscard]] bool parse_stamp_ns(std::string_view text, StampNs& out) noexcept;

}  // namespace agriloc::io
