// The libusb descriptor walk on hand-built configuration descriptors (no
// Hokuyo is attached to the build machine), plus a smoke test of enumeration
// and hotplug registration.
#include <gtest/gtest.h>
#include <libusb-1.0/libusb.h>

#include <array>

#include "agriloc/scip/usb_transport.hpp"

namespace agriloc::scip {
namespace {

libusb_endpoint_descriptor ep(std::uint8_t addr, std::uint8_t type, std::uint16_t mp = 64) {
  libusb_endpoint_descriptor e{};
  e.bLength = LIBUSB_DT_ENDPOINT_SIZE;
  e.bDescriptorType = LIBUSB_DT_ENDPOINT;
  e.bEndpointAddress = addr;
  e.bmAttributes = type;
  e.wMaxPacketSize = mp;
  return e;
}

libusb_interface_descriptor itf(std::uint8_t number, std::uint8_t cls, const libusb_endpoint_descriptor* eps,
                                std::uint8_t n) {
  libusb_interface_descriptor d{};
  d.bLength = LIBUSB_DT_INTERFACE_SIZE;
  d.bDescriptorType = LIBUSB_DT_INTERFACE;
  d.bInterfaceNumber = number;
  d.bInterfaceClass = cls;
  d.bNumEndpoints = n;
  d.endpoint = eps;
  return d;
}

TEST(ScipUsb, FindsCdcDataInterfaceAndBulkEndpoints) {
  // The standard CDC-ACM layout the spec guesses for the UTM-30LX.
  const std::array<libusb_endpoint_descriptor, 1> comm_eps{ep(0x83, LIBUSB_TRANSFER_TYPE_INTERRUPT, 16)};
  const std::array<libusb_endpoint_descriptor, 2> data_eps{ep(0x02, LIBUSB_TRANSFER_TYPE_BULK),
                                                            ep(0x81, LIBUSB_TRANSFER_TYPE_BULK, 64)};
  const std::array<libusb_interface_descriptor, 1> alt0{itf(0, 0x02, comm_eps.data(), 1)};
  const std::array<libusb_interface_descriptor, 1> alt1{itf(1, 0x0A, data_eps.data(), 2)};
  const std::array<libusb_interface, 2> itfs{libusb_interface{alt0.data(), 1}, libusb_interface{alt1.data(), 1}};
  libusb_config_descriptor cfg{};
  cfg.bNumInterfaces = 2;
  cfg.interface = itfs.data();
  const auto r = find_cdc_endpoints(cfg);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->comm_interface, 0);
  EXPECT_EQ(r->data_interface, 1);
  EXPECT_EQ(r->bulk_in, 0x81);
  EXPECT_EQ(r->bulk_out, 0x02);
  EXPECT_EQ(r->in_max_packet, 64);
}

TEST(ScipUsb, PrefersDataClassOverOtherBulkInterfaces) {
  // A vendor interface with bulk endpoints first, then the CDC data interface.
  const std::array<libusb_endpoint_descriptor, 2> vendor_eps{ep(0x84, LIBUSB_TRANSFER_TYPE_BULK),
                                                              ep(0x05, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_endpoint_descriptor, 3> data_eps{ep(0x86, LIBUSB_TRANSFER_TYPE_INTERRUPT),
                                                            ep(0x82, LIBUSB_TRANSFER_TYPE_BULK, 512),
                                                            ep(0x01, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_interface_descriptor, 1> a{itf(0, 0xFF, vendor_eps.data(), 2)};
  const std::array<libusb_interface_descriptor, 1> b{itf(3, 0x0A, data_eps.data(), 3)};
  const std::array<libusb_interface, 2> itfs{libusb_interface{a.data(), 1}, libusb_interface{b.data(), 1}};
  libusb_config_descriptor cfg{};
  cfg.bNumInterfaces = 2;
  cfg.interface = itfs.data();
  const auto r = find_cdc_endpoints(cfg);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->comm_interface, -1);
  EXPECT_EQ(r->data_interface, 3);
  EXPECT_EQ(r->bulk_in, 0x82);
  EXPECT_EQ(r->bulk_out, 0x01);
  EXPECT_EQ(r->in_max_packet, 512);
}

TEST(ScipUsb, FallsBackToVendorBulkAndRejectsMissingEndpoints) {
  const std::array<libusb_endpoint_descriptor, 2> vendor_eps{ep(0x81, LIBUSB_TRANSFER_TYPE_BULK),
                                                              ep(0x01, LIBUSB_TRANSFER_TYPE_BULK)};
  const std::array<libusb_interface_descriptor, 1> a{itf(2, 0xFF, vendor_eps.data(), 2)};
  const std::array<libusb_interface, 1> itfs{libusb_interface{a.data(), 1}};
  libusb_config_descriptor cfg{};
  cfg.bNumInterfaces = 1;
  cfg.interface = itfs.data();
  const auto r = find_cdc_endpoints(cfg);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->data_interface, 2);
  // Only an IN endpoint (and an interrupt OUT): no usable data interface.
  const std::array<libusb_endpoint_descriptor, 2> half{ep(0x81, LIBUSB_TRANSFER_TYPE_BULK),
                                                        ep(0x01, LIBUSB_TRANSFER_TYPE_INTERRUPT)};
  const std::array<libusb_interface_descriptor, 1> c{itf(0, 0x0A, half.data(), 2)};
  const std::array<libusb_interface, 1> itfs2{libusb_interface{c.data(), 1}};
  cfg.interface = itfs2.data();
  const auto none = find_cdc_endpoints(cfg);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error(), Error::kNotFound);
}

TEST(ScipUsb, ErrorMapping) {
  EXPECT_EQ(error_from_libusb(LIBUSB_ERROR_NO_DEVICE), Error::kDisconnected);
  EXPECT_EQ(error_from_libusb(LIBUSB_ERROR_BUSY), Error::kBusy);
  EXPECT_EQ(error_from_libusb(LIBUSB_ERROR_TIMEOUT), Error::kTimeout);
  EXPECT_EQ(error_from_libusb(LIBUSB_ERROR_ACCESS), Error::kPermission);
}

// Smoke test only: there is no Hokuyo (and no /dev/bus/usb) here.
TEST(ScipUsb, SmokeNoDeviceAttached) {
  EXPECT_EQ(count_usb_sensors(), 0);
  const auto t = open_usb(0);
  ASSERT_FALSE(t);
  EXPECT_TRUE(t.error() == Error::kNotFound || t.error() == Error::kIo) << to_string(t.error());
  UsbHotplug hp;
  const auto s = hp.start();
  if (s) {
    hp.poll();
    EXPECT_FALSE(hp.take_arrival());
  } else {
    EXPECT_TRUE(s.error() == Error::kUnsupported || s.error() == Error::kIo);
  }
}

}  // namespace
}  // namespace agriloc::scip
