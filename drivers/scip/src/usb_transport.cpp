#include "agriloc/scip/usb_transport.hpp"

#include <libusb-1.0/libusb.h>

#include <cstdio>

namespace agriloc::scip {

namespace {

constexpr std::uint8_t kClassComm = 0x02;
constexpr std::uint8_t kClassData = 0x0A;
constexpr std::uint8_t kSetControlLineState = 0x22;
constexpr std::uint8_t kCdcRequestType = 0x21;  // host-to-device, class, interface
constexpr std::uint16_t kDtrRts = 0x03;
constexpr unsigned kControlTimeoutMs = 200;

class UsbTransport final : public Transport {
 public:
  UsbTransport(libusb_context* ctx, libusb_device_handle* h, CdcEndpoints ep, std::string name)
      : ctx_(ctx), h_(h), ep_(ep), name_(std::move(name)) {}
  ~UsbTransport() override { close(); }
  UsbTransport(const UsbTransport&) = delete;
  UsbTransport& operator=(const UsbTransport&) = delete;

  Result<std::size_t> read(std::span<std::uint8_t> buf, int timeout_ms) noexcept override {
    if (h_ == nullptr) return tl::unexpected(Error::kDisconnected);
    // Bulk IN reads must be whole packets, or the host sees an overflow.
    const std::size_t mp = ep_.in_max_packet == 0 ? 64 : ep_.in_max_packet;
    const std::size_t len = buf.size() / mp * mp;
    if (len == 0) return tl::unexpected(Error::kInvalidArgument);
    int got = 0;
    const int rc = libusb_bulk_transfer(h_, ep_.bulk_in, buf.data(), static_cast<int>(len), &got,
                                        static_cast<unsigned>(timeout_ms < 1 ? 1 : timeout_ms));
    if (got > 0) return static_cast<std::size_t>(got);
    if (rc == LIBUSB_ERROR_PIPE) (void)libusb_clear_halt(h_, ep_.bulk_in);
    return tl::unexpected(rc == 0 ? Error::kTimeout : error_from_libusb(rc));
  }

  Status write(std::span<const std::uint8_t> bytes) noexcept override {
    if (h_ == nullptr) return tl::unexpected(Error::kDisconnected);
    int sent = 0;
    // libusb takes a non-const buffer for both directions; OUT transfers do not write to it.
    const int rc = libusb_bulk_transfer(h_, ep_.bulk_out, const_cast<std::uint8_t*>(bytes.data()),
                                        static_cast<int>(bytes.size()), &sent, kWriteTimeoutMs);
    if (rc != 0) return tl::unexpected(error_from_libusb(rc));
    if (static_cast<std::size_t>(sent) != bytes.size()) return tl::unexpected(Error::kTimeout);
    return {};
  }

  void close() noexcept override {
    if (h_ != nullptr) {
      (void)libusb_release_interface(h_, ep_.data_interface);
      if (ep_.comm_interface >= 0) (void)libusb_release_interface(h_, ep_.comm_interface);
      libusb_close(h_);  // auto-detach re-attaches cdc_acm
      h_ = nullptr;
    }
    if (ctx_ != nullptr) {
      libusb_exit(ctx_);
      ctx_ = nullptr;
    }
  }

  void discard_input() noexcept override {
    std::uint8_t junk[512];
    while (read(junk, 1)) {
    }
  }

  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }

 private:
  libusb_context* ctx_;
  libusb_device_handle* h_;
  CdcEndpoints ep_;
  std::string name_;
};

bool is_hokuyo(libusb_device* d) noexcept {
  libusb_device_descriptor dd{};
  return libusb_get_device_descriptor(d, &dd) == 0 && dd.idVendor == kHokuyoVid && dd.idProduct == kHokuyoPid;
}

}  // namespace

Error error_from_libusb(int code) noexcept {
  switch (code) {
    case LIBUSB_ERROR_TIMEOUT: return Error::kTimeout;
    case LIBUSB_ERROR_NO_DEVICE:
    case LIBUSB_ERROR_PIPE: return Error::kDisconnected;
    case LIBUSB_ERROR_BUSY: return Error::kBusy;
    case LIBUSB_ERROR_ACCESS: return Error::kPermission;
    case LIBUSB_ERROR_NOT_FOUND: return Error::kNotFound;
    case LIBUSB_ERROR_NOT_SUPPORTED: return Error::kUnsupported;
    case LIBUSB_ERROR_INVALID_PARAM: return Error::kInvalidArgument;
    default: return Error::kIo;
  }
}

Result<CdcEndpoints> find_cdc_endpoints(const libusb_config_descriptor& cfg) noexcept {
  CdcEndpoints best{};
  bool found_data_class = false;
  for (int i = 0; i < cfg.bNumInterfaces; ++i) {
    const libusb_interface& itf = cfg.interface[i];
    for (int a = 0; a < itf.num_altsetting; ++a) {
      const libusb_interface_descriptor& d = itf.altsetting[a];
      if (d.bInterfaceClass == kClassComm && best.comm_interface < 0) best.comm_interface = d.bInterfaceNumber;
      std::uint8_t in = 0;
      std::uint8_t out = 0;
      std::uint16_t mp = 64;
      for (int e = 0; e < d.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = d.endpoint[e];
        if ((ep.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) != LIBUSB_TRANSFER_TYPE_BULK) continue;
        if ((ep.bEndpointAddress & LIBUSB_ENDPOINT_DIR_MASK) == LIBUSB_ENDPOINT_IN) {
          if (in == 0) {
            in = ep.bEndpointAddress;
            mp = ep.wMaxPacketSize;
          }
        } else if (out == 0) {
          out = ep.bEndpointAddress;
        }
      }
      if (in == 0 || out == 0) continue;
      const bool data_class = d.bInterfaceClass == kClassData;
      if (best.data_interface < 0 || (data_class && !found_data_class)) {
        best.data_interface = d.bInterfaceNumber;
        best.data_alt_setting = d.bAlternateSetting;
        best.bulk_in = in;
        best.bulk_out = out;
        best.in_max_packet = mp;
        found_data_class = data_class;
      }
    }
  }
  if (best.data_interface < 0) return tl::unexpected(Error::kNotFound);
  return best;
}

int count_usb_sensors() noexcept {
  libusb_context* ctx = nullptr;
  if (libusb_init(&ctx) != 0) return 0;
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  int count = 0;
  for (ssize_t i = 0; i < n; ++i) count += is_hokuyo(list[i]) ? 1 : 0;
  if (list != nullptr) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return count;
}

Result<std::unique_ptr<Transport>> open_usb(int index) {
  libusb_context* ctx = nullptr;
  if (const int rc = libusb_init(&ctx); rc != 0) return tl::unexpected(error_from_libusb(rc));
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  libusb_device* dev = nullptr;
  int seen = 0;
  for (ssize_t i = 0; i < n && dev == nullptr; ++i) {
    if (is_hokuyo(list[i]) && seen++ == index) dev = list[i];
  }
  auto fail = [&](Error e) -> Result<std::unique_ptr<Transport>> {
    if (list != nullptr) libusb_free_device_list(list, 1);
    libusb_exit(ctx);
    return tl::unexpected(e);
  };
  if (dev == nullptr) return fail(Error::kNotFound);
  libusb_config_descriptor* cfg = nullptr;
  if (const int rc = libusb_get_active_config_descriptor(dev, &cfg); rc != 0) return fail(error_from_libusb(rc));
  const auto ep = find_cdc_endpoints(*cfg);
  libusb_free_config_descriptor(cfg);
  if (!ep) return fail(ep.error());
  char name[48];
  std::snprintf(name, sizeof name, "usb %d-%d", libusb_get_bus_number(dev), libusb_get_device_address(dev));
  libusb_device_handle* h = nullptr;
  if (const int rc = libusb_open(dev, &h); rc != 0) return fail(error_from_libusb(rc));
  libusb_free_device_list(list, 1);
  list = nullptr;
  (void)libusb_set_auto_detach_kernel_driver(h, 1);
  for (const int itf : {ep->comm_interface, ep->data_interface}) {
    if (itf >= 0 && libusb_kernel_driver_active(h, itf) == 1) (void)libusb_detach_kernel_driver(h, itf);
  }
  if (ep->comm_interface >= 0) (void)libusb_claim_interface(h, ep->comm_interface);
  if (const int rc = libusb_claim_interface(h, ep->data_interface); rc != 0) {
    libusb_close(h);
    return fail(error_from_libusb(rc));
  }
  if (ep->data_alt_setting != 0) (void)libusb_set_interface_alt_setting(h, ep->data_interface, ep->data_alt_setting);
  if (ep->comm_interface >= 0) {
    (void)libusb_control_transfer(h, kCdcRequestType, kSetControlLineState,
                                  kDtrRts, static_cast<std::uint16_t>(ep->comm_interface), nullptr, 0,
                                  kControlTimeoutMs);
  }
  return std::unique_ptr<Transport>(std::make_unique<UsbTransport>(ctx, h, *ep, name));
}

UsbHotplug::~UsbHotplug() {
  if (ctx_ != nullptr) {
    libusb_hotplug_deregister_callback(ctx_, handle_);
    libusb_exit(ctx_);
  }
}

int UsbHotplug::callback(libusb_context* /*ctx*/, void* /*dev*/, int event, void* self) noexcept {
  auto* me = static_cast<UsbHotplug*>(self);
  if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) me->arrived_.store(true);
  if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT) me->left_.store(true);
  return 0;  // stay registered
}

Status UsbHotplug::start() noexcept {
  if (ctx_ != nullptr) return {};
  if (libusb_init(&ctx_) != 0) {
    ctx_ = nullptr;
    return tl::unexpected(Error::kIo);
  }
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) {
    libusb_exit(ctx_);
    ctx_ = nullptr;
    return tl::unexpected(Error::kUnsupported);
  }
  const int rc = libusb_hotplug_register_callback(
      ctx_, static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
      LIBUSB_HOTPLUG_NO_FLAGS, kHokuyoVid, kHokuyoPid, LIBUSB_HOTPLUG_MATCH_ANY,
      [](libusb_context* c, libusb_device* d, libusb_hotplug_event e, void* self) noexcept {
        return callback(c, d, static_cast<int>(e), self);
      },
      this, &handle_);
  if (rc != 0) {
    libusb_exit(ctx_);
    ctx_ = nullptr;
    return tl::unexpected(error_from_libusb(rc));
  }
  return {};
}

void UsbHotplug::poll() noexcept {
  if (ctx_ == nullptr) return;
  timeval zero{0, 0};
  (void)libusb_handle_events_timeout_completed(ctx_, &zero, nullptr);
}

}  // namespace agriloc::scip
