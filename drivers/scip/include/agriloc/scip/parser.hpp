#pragma once
// Pure, incremental SCIP 2.0 reply parser (spec 1.2 - 1.7).
//
// Bytes in, events out; no file descriptors, no clocks, no allocation. The
// input may be split anywhere (one byte at a time, mid-checksum, mid-value):
// the parser keeps a small line buffer and the partial value that straddles
// two data lines, and decodes straight into a caller-owned ScipScan.
//
// Reply grammar (sensor -> host):
//   echo LF  status(2)+sum LF  { payload-line LF }  LF
// where payload lines are, per command (taken from the echo):
//   MD/MS/ME (status 99) and GD/GS/GE (status 00): timestamp(4)+sum, then
//       data blocks of <= 64 chars + sum; ME/GE carry range(3)+intensity(3);
//   VV/PP/II: "KEY:value;sum" info lines (the sum with or without the ';');
//   TM1: time(4)+sum;  anything else: checked generic lines.
// A native SCIP 1.1 one-character status ("SCIP2.0\n0\n\n") is accepted.
//
// Faults: a bad checksum, a line longer than kMaxLine, garbage instead of an
// echo, a wrong number of values, or a data line after a short one end the
// reply with a kError event (error() says which, stats() counts it) and the
// parser skips to the next empty line (LF LF), which resyncs it to the next
// reply. A scan is reported only if every line of it passed its checksum and
// it holds exactly the number of values the echo asked for: a corrupt scan is
// never delivered. abort_reply() is for the session when a read timed out in
// the middle of a reply (counted as truncated).
//
// Thread rules: one parser per session, used by one thread.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "agriloc/scip/types.hpp"

namespace agriloc::scip {

enum class ParseEvent : std::uint8_t {
  kNone,   ///< all input consumed, reply not complete yet
  kReply,  ///< a complete non-scan reply (or a scan command's 00 ack): see reply()
  kScan,   ///< a complete, checksum-clean scan is in the bound ScipScan (and reply())
  kError,  ///< a malformed reply was dropped: see error(); resyncing at LF LF
};

enum class ParseError : std::uint8_t {
  kNone,
  kChecksum,   ///< a line's checksum did not match
  kOverlong,   ///< a line exceeded kMaxLine
  kGarbage,    ///< an echo line that is not a SCIP command
  kMalformed,  ///< wrong status/timestamp/data line shape, values out of range
  kTruncated,  ///< the reply ended early (fewer values than asked for, or abort_reply())
};

[[nodiscard]] const char* to_string(ParseError e) noexcept;

/// Longest line accepted (a data line is 65 chars, a long info line ~60).
inline constexpr std::size_t kMaxLine = 128;
inline constexpr std::size_t kMaxEcho = 48;  ///< 15 fixed + ';' + 16 string chars, with margin
inline constexpr std::size_t kMaxFields = 12;
inline constexpr std::size_t kMaxValue = 64;

/// One "KEY:value" info line of a VV/PP/II reply (value without ';' and sum).
struct InfoField {
  std::array<char, 5> key{};  ///< NUL-terminated, up to 4 chars
  std::array<char, kMaxValue> value{};
  std::uint8_t value_len{0};
  [[nodiscard]] std::string_view key_view() const noexcept { return {key.data()}; }
  [[nodiscard]] std::string_view value_view() const noexcept { return {value.data(), value_len}; }
};

/// The envelope of the last reply: echo, status and (VV/PP/II/TM1) payload.
struct Reply {
  std::array<char, kMaxEcho> echo{};
  std::uint8_t echo_len{0};
  std::array<char, 2> status{};  ///< "00", "99", "0E", ... ; legacy: {'0'..,'\0'}
  bool legacy_status{false};     ///< one-character SCIP 1.1 status
  std::array<InfoField, kMaxFields> fields{};
  std::uint8_t field_count{0};
  bool has_time{false};          ///< TM1: time_ms is valid
  std::uint32_t time_ms{0};

  [[nodiscard]] std::string_view echo_view() const noexcept { return {echo.data(), echo_len}; }
  [[nodiscard]] std::string_view status_view() const noexcept {
    return {status.data(), legacy_status ? 1u : 2u};
  }
  [[nodiscard]] bool ok() const noexcept { return !legacy_status && status[0] == '0' && status[1] == '0'; }
  /// Value of info field `key`, or an empty view.
  [[nodiscard]] std::string_view field(std::string_view key) const noexcept;
};

/// Counters since construction (never reset by resync).
struct ParserStats {
  std::uint64_t replies{0};
  std::uint64_t scans{0};
  std::uint64_t checksum_errors{0};
  std::uint64_t overlong_lines{0};
  std::uint64_t garbage_lines{0};
  std::uint64_t malformed{0};
  std::uint64_t truncated{0};
  std::uint64_t info_checksum_with_semicolon{0};  ///< info lines whose sum included the ';'
};

class ScipParser {
 public:
  /// Scans are decoded into `scan_out`, which must outlive the parser. Its
  /// contents are valid from a kScan event until the next feed() call.
  explicit ScipParser(ScipScan& scan_out) noexcept : scan_(&scan_out) {}

  struct FeedResult {
    std::size_t consumed{0};
    ParseEvent event{ParseEvent::kNone};
  };

  /// Consume bytes until one event occurs or the input is exhausted. Call
  /// again with the unconsumed rest (data + consumed) after an event.
  FeedResult feed(const std::uint8_t* data, std::size_t size) noexcept;
  FeedResult feed(std::string_view s) noexcept {
    return feed(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  }

  /// Drop a partially received reply (e.g. after a read timeout) and start
  /// afresh at an echo line. Counts as truncated if a reply was in progress.
  void abort_reply() noexcept;
  /// Forget everything in flight without counting (new connection).
  void reset() noexcept;

  /// DMIN/DMAX [mm] used to fill ScipScan::codes (defaults: UTM-30LX 23/60000).
  void set_range_limits(std::uint32_t dmin_mm, std::uint32_t dmax_mm) noexcept {
    dmin_mm_ = dmin_mm;
    dmax_mm_ = dmax_mm;
  }

  [[nodiscard]] const Reply& reply() const noexcept { return reply_; }
  [[nodiscard]] ParseError error() const noexcept { return error_; }
  [[nodiscard]] const ParserStats& stats() const noexcept { return stats_; }
  /// True while a reply is partially received.
  [[nodiscard]] bool in_reply() const noexcept { return stage_ != Stage::kEcho || line_len_ != 0; }

 private:
  enum class Stage : std::uint8_t { kEcho, kStatus, kInfo, kTimestamp, kData, kSkip };
  enum class Kind : std::uint8_t { kPlain, kScan, kInfo, kTime };

  ParseEvent on_line(const char* p, std::size_t n) noexcept;
  ParseEvent on_echo(const char* p, std::size_t n) noexcept;
  ParseEvent on_status(const char* p, std::size_t n) noexcept;
  ParseEvent on_info(const char* p, std::size_t n) noexcept;
  ParseEvent on_data(const char* p, std::size_t n) noexcept;
  ParseEvent fail(ParseError e, bool line_was_empty) noexcept;
  void store(std::uint32_t v) noexcept;

  ScipScan* scan_;
  Reply reply_{};
  ParserStats stats_{};
  ParseError error_{ParseError::kNone};
  Stage stage_{Stage::kEcho};
  Kind kind_{Kind::kPlain};
  bool skip_prev_lf_{false};
  std::array<char, kMaxLine> line_{};
  std::size_t line_len_{0};
  // Scan decoding state.
  int width_{3};               ///< chars per value
  std::uint16_t expected_{0};  ///< values the echo asked for
  std::uint32_t acc_{0};       ///< partial value straddling two data lines
  int acc_n_{0};
  bool intensity_field_{false};  ///< ME/GE: next value is the intensity
  bool short_line_seen_{false};  ///< a data line shorter than 64 chars ended the data
  std::uint32_t dmin_mm_{23};
  std::uint32_t dmax_mm_{60000};
};

}  // namespace agriloc::scip
