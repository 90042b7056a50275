#pragma once
// Raw USB transport for the UTM-30LX through libusb (spec 1.1).
//
// The sensor enumerates as VID 0x15d1 PID 0x0000, a CDC-ACM device. Its
// endpoint numbers are not documented, so find_cdc_endpoints() walks the
// configuration descriptor: the data interface is the first interface of
// class 0x0A (CDC data) with one bulk IN and one bulk OUT endpoint (failing
// that, any interface with bulk IN + OUT), the control interface the first of
// class 0x02. open_usb() detaches cdc_acm from both interfaces, claims them
// (a claim held by another process fails with Error::kBusy), raises DTR/RTS
// with SET_CONTROL_LINE_STATE (harmless if the firmware ignores it) and
// returns a Transport with the same contract as the tty one.
//
// UsbHotplug registers libusb hotplug callbacks for the VID/PID so the
// driver can reconnect as soon as a sensor is plugged in instead of waiting
// out its backoff; poll() services libusb events without blocking.
//
// Limits here: no Hokuyo is attached to the build machine, so only the
// descriptor walk is unit-tested (on hand-built descriptors); open/hotplug are
// compiled and smoke-tested (no device -> kNotFound, hotplug registration).

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "agriloc/scip/transport.hpp"
#include "agriloc/scip/types.hpp"

struct libusb_config_descriptor;
struct libusb_context;

namespace agriloc::scip {

inline constexpr std::uint16_t kHokuyoVid = 0x15d1;
inline constexpr std::uint16_t kHokuyoPid = 0x0000;

struct CdcEndpoints {
  int comm_interface{-1};  ///< CDC control interface (class 0x02), -1 if none
  int data_interface{-1};
  int data_alt_setting{0};
  std::uint8_t bulk_in{0};   ///< endpoint address (bit 7 set)
  std::uint8_t bulk_out{0};
  std::uint16_t in_max_packet{64};
};

/// Find the CDC data interface and its bulk endpoints. kNotFound if there is
/// no interface with both a bulk IN and a bulk OUT endpoint.
[[nodiscard]] Result<CdcEndpoints> find_cdc_endpoints(const libusb_config_descriptor& cfg) noexcept;

/// The one libusb error -> Error mapping.
[[nodiscard]] Error error_from_libusb(int code) noexcept;

/// Number of attached devices with the Hokuyo VID/PID (0 if libusb is unusable).
[[nodiscard]] int count_usb_sensors() noexcept;
/// Open the `index`-th attached Hokuyo (in libusb enumeration order).
[[nodiscard]] Result<std::unique_ptr<Transport>> open_usb(int index);

class UsbHotplug {
 public:
  UsbHotplug() noexcept = default;
  ~UsbHotplug();
  UsbHotplug(const UsbHotplug&) = delete;
  UsbHotplug& operator=(const UsbHotplug&) = delete;

  /// Register arrive/leave callbacks. kUnsupported if libusb lacks hotplug
  /// on this platform, kIo if libusb cannot be initialised.
  Status start() noexcept;
  /// Service pending libusb events (non-blocking).
  void poll() noexcept;
  /// True once since the last call if a Hokuyo arrived.
  [[nodiscard]] bool take_arrival() noexcept { return arrived_.exchange(false); }
  [[nodiscard]] bool take_departure() noexcept { return left_.exchange(false); }
  [[nodiscard]] bool active() const noexcept { return ctx_ != nullptr; }

 private:
  static int callback(libusb_context* ctx, void* dev, int event, void* self) noexcept;
  libusb_context* ctx_{nullptr};
  int handle_{0};
  std::atomic<bool> arrived_{false};
  std::atomic<bool> left_{false};
};

}  // namespace agriloc::scip
