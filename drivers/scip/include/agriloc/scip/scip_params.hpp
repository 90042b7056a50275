#pragma once
// Hokuyo SCIP 2.0 driver parameters. Owner: drivers/scip (issue 5). Keep visit() in sync.
// transport tty: `device` (or, with `serial` set, every /dev/ttyACM* is probed with VV);
// transport tcp: `host`:`port`; transport usb: libusb, first Hokuyo or the one with `serial`.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "agriloc/core/params.hpp"

namespace agriloc::scip {

/// scip.transport: how the sensor is connected.
enum class TransportKind : std::uint8_t { kTty = 0, kTcp = 1, kUsb = 2 };
constexpr std::array<std::string_view, 3> enum_names(TransportKind) { return {"tty", "tcp", "usb"}; }

struct ScipParams {
  TransportKind transport{TransportKind::kTcp};
  std::string device{"/dev/ttyACM0"};  ///< tty path
  std::string host{"192.168.0.10"};    ///< UTM-30LX-EW default
  std::int64_t port{10940};
  std::string serial{""};              ///< choose the sensor by VV SERI instead of a path
  std::int64_t start_step{0};
  std::int64_t end_step{1080};
  std::int64_t cluster{1};
  bool intensity{false};               ///< ME instead of MD
  double timeout_s{1.0};
  std::int64_t skip{0};                ///< MD interval: scans skipped between frames
  std::int64_t tm_samples{5};          ///< TM1 round trips for the clock offset at connect (0 = none)
  double reconnect_min_s{0.1};         ///< first reconnect delay, doubled per failure
  double reconnect_max_s{5.0};         ///< reconnect delay cap

  void visit(ParamVisitor& v) {
    v.choice("transport", transport, "how the sensor is connected");
    v.text("device", device, "serial device for transport tty");
    v.text("host", host, "sensor address for transport tcp");
    v.integer("port", port, 1, 65535, "sensor TCP port");
    v.text("serial", serial, "select the sensor by serial number (VV SERI); empty = any");
    v.integer("start_step", start_step, 0, 1080, "first step of the scan");
    v.integer("end_step", end_step, 0, 1080, "last step of the scan");
    v.integer("cluster", cluster, 1, 99, "steps merged per reported beam");
    v.boolean("intensity", intensity, "request intensities (ME)");
    v.real("timeout_s", timeout_s, 0.05, 60.0, "reply timeout and no-scan timeout [s]");
    v.integer("skip", skip, 0, 9, "scans skipped between delivered scans (MD interval)");
    v.integer("tm_samples", tm_samples, 0, 100, "TM1 round trips to measure the clock offset (0 = none)");
    v.real("reconnect_min_s", reconnect_min_s, 0.01, 60.0, "first reconnect delay [s], doubled per failure");
    v.real("reconnect_max_s", reconnect_max_s, 0.01, 600.0, "reconnect delay cap [s]");
    v.rule(start_step <= end_step, {"start_step", "end_step"}, "start_step must not exceed end_step");
    v.rule(reconnect_min_s <= reconnect_max_s, {"reconnect_min_s", "reconnect_max_s"},
           "reconnect_min_s must not exceed reconnect_max_s");
  }
};

}  // namespace agriloc::scip
