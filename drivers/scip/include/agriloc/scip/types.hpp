#pragma once
// Plain value types shared by the SCIP parser, session, driver and fake.
//
// Everything here is trivially copyable with fixed-size arrays: a ScipScan can
// be copied into a queue without touching the heap. Units are in the names
// (range_mm, timestamp_ms); raw values are exactly what the sensor sent.

#include <array>
#include <cstdint>
#include <type_traits>

#include <tl/expected.hpp>

namespace agriloc::scip {

/// The most steps a supported sensor reports (UTM-30LX: steps 0..1080).
inline constexpr int kMaxSteps = 1081;

/// Per-step classification of a raw range value (spec Table 4 for the UTM-30LX:
/// values below DMIN are error codes, not distances).
enum class StepCode : std::uint8_t {
  kValid = 0,             ///< DMIN <= range <= DMAX
  kNoObject = 1,          ///< code 1: no object in range
  kTooNear = 2,           ///< code 2: object too near
  kMeasurementError = 3,  ///< code 3: e.g. interference
  kOutOfRange = 4,        ///< code 4: out of range (near end)
  kOther = 5,             ///< code 5: other error
  kBelowMin = 6,          ///< 6 .. DMIN-1: not a listed code, closer than DMIN
  kAboveMax = 7,          ///< > DMAX
};

/// Classify one raw range value against the sensor's DMIN/DMAX [mm].
[[nodiscard]] constexpr StepCode classify_range(std::uint32_t range_mm, std::uint32_t dmin_mm,
                                                std::uint32_t dmax_mm) noexcept {
  if (range_mm >= dmin_mm) return range_mm > dmax_mm ? StepCode::kAboveMax : StepCode::kValid;
  if (range_mm >= 1 && range_mm <= 5) return static_cast<StepCode>(range_mm);
  return range_mm == 0 ? StepCode::kOther : StepCode::kBelowMin;
}

/// One decoded scan reply (MD/MS/ME continuous frame or GD/GS/GE single scan),
/// exactly as the sensor sent it. `count` entries of range_mm/codes (and of
/// intensity if has_intensity) are valid; step k covers sensor steps
/// start_step + k*cluster .. start_step + (k+1)*cluster - 1.
struct ScipScan {
  std::array<char, 2> command{};     ///< "MD", "ME", "MS", "GD", "GE", "GS"
  std::uint32_t timestamp_ms{0};     ///< raw 24-bit sensor time at step 0 [ms]
  std::uint16_t start_step{0};
  std::uint16_t end_step{0};
  std::uint16_t cluster{1};          ///< 1..99 (0 on the wire is reported as 1)
  std::uint8_t skip{0};              ///< MD interval: scans skipped between frames
  std::uint8_t remaining{0};         ///< MD: scans still to come (0 = unlimited or last)
  std::uint16_t count{0};            ///< number of values decoded
  bool has_intensity{false};
  std::array<std::uint32_t, kMaxSteps> range_mm{};
  std::array<std::uint32_t, kMaxSteps> intensity{};
  std::array<StepCode, kMaxSteps> codes{};
};
static_assert(std::is_trivially_copyable_v<ScipScan>);

/// Every failure of the SCIP stack, from the OS to the protocol. errno values
/// are mapped to these in exactly one place (error_from_errno).
enum class Error : std::uint8_t {
  kTimeout,          ///< no (complete) reply within the deadline
  kDisconnected,     ///< EOF, EIO, ENODEV, hang-up, USB device gone
  kBusy,             ///< another process holds the port (EBUSY, flock)
  kNotFound,         ///< no such device / host / sensor with that serial
  kPermission,       ///< EACCES / EPERM
  kIo,               ///< any other OS error
  kChecksum,         ///< a reply line failed its checksum
  kMalformed,        ///< garbage, wrong line structure, overlong or truncated line
  kStatus,           ///< the sensor answered with an error status
  kLaserOff,         ///< status 10: the laser is off (send BM)
  kUnexpectedReply,  ///< the echo did not match the command sent
  kUnsupported,      ///< the sensor does not implement the command (0E etc.)
  kInvalidArgument,  ///< a bad parameter given by the caller
  kPending,          ///< the caller's slice ended first; the operation goes on at the next call
};

[[nodiscard]] const char* to_string(Error e) noexcept;
/// The one errno -> Error mapping used by every transport.
[[nodiscard]] Error error_from_errno(int err) noexcept;

template <class T>
using Result = tl::expected<T, Error>;
using Status = tl::expected<void, Error>;

}  // namespace agriloc::scip
