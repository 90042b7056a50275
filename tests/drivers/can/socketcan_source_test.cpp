// SocketCAN transport: the state machine against scripted system calls (runs
// anywhere), plus a real-socket test that needs AF_CAN and a vcan0 interface.

#include "agriloc/can/socketcan_source.hpp"

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <vector>

#include "agriloc/can/lynx_protocol.hpp"
#include "fake_can_socket_ops.hpp"

namespace agriloc::can {
namespace {

using fake::errno_event;
using fake::Event;
using fake::FakeOps;
using fake::feedback_event;
using fake::SockOpt;

std::unique_ptr<SocketCanSource> open_fake(FakeOps& ops) {
  auto s = SocketCanSource::open(CanParams{}, ops);
  EXPECT_TRUE(s.has_value()) << (s ? "" : s.error());
  return s ? std::move(*s) : nullptr;
}

TEST(SocketCanSource, OpenInstallsFiltersStampsAndDropCounter) {
  FakeOps ops;
  auto src = open_fake(ops);
  ASSERT_TRUE(src);
  const SockOpt* f = ops.find(SOL_CAN_RAW, CAN_RAW_FILTER);
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->size, sizeof(can_filter) * kFilterCount);
  std::vector<can_filter> filters(kFilterCount);
  std::memcpy(filters.data(), f->bytes.data(), f->size);
  const std::uint32_t pinned = CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
  EXPECT_EQ(filters[0].can_id, 0x00380065U | CAN_EFF_FLAG);  // FEEDBACK 101
  EXPECT_EQ(filters[1].can_id, 0x003800E5U | CAN_EFF_FLAG);  // STATUS 101
  EXPECT_EQ(filters[2].can_id, 0x006000E5U | CAN_EFF_FLAG);  // PROTECTION_MOTOR_STATE 101
  EXPECT_EQ(filters[11].can_id, 0x006000E8U | CAN_EFF_FLAG);
  for (const can_filter& c : filters) EXPECT_EQ(c.can_mask, pinned);
  EXPECT_NE(ops.find(SOL_CAN_RAW, CAN_RAW_ERR_FILTER), nullptr);
  EXPECT_NE(ops.find(SOL_SOCKET, SO_TIMESTAMPNS), nullptr);
  EXPECT_NE(ops.find(SOL_SOCKET, SO_RXQ_OVFL), nullptr);
  EXPECT_EQ(ops.find(SOL_CAN_RAW, CAN_RAW_FD_FRAMES), nullptr);
  ASSERT_EQ(ops.bound_ifindex.size(), 1U);
  EXPECT_EQ(ops.bound_ifindex[0], 7);
  EXPECT_TRUE(src->health().link_up);
}

TEST(SocketCanSource, DeliversKernelStampAndCountsDrops) {
  FakeOps ops;
  auto src = open_fake(ops);
  ASSERT_TRUE(src);
  ops.events = {feedback_event(1'700'000'000'123'456'789LL, 0), feedback_event(1'700'000'000'143'456'789LL, 5)};
  CanFrame f;
  ASSERT_TRUE(src->read(f, 10));
  EXPECT_EQ(f.stamp_ns, 1'700'000'000'123'456'789LL);
  EXPECT_TRUE(f.extended());
  EXPECT_EQ(f.id(), 0x00380065U);
  EXPECT_EQ(f.len, 5);
  EXPECT_FLOAT_EQ(lynx::load_le_f32(&f.data[1]), 3.25F);
  ASSERT_TRUE(src->read(f, 10));
  EXPECT_EQ(src->health().kernel_drops, 5U);
  EXPECT_EQ(src->health().frames, 2U);
  const auto r = src->read(f, 10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), CanError::kTimeout);
}

TEST(SocketCanSource, MissingKernelStampFallsBackToHostClock) {
  FakeOps ops;
  auto src = open_fake(ops);
  ASSERT_TRUE(src);
  Event e = feedback_event(0);
  e.with_stamp = false;
  ops.events = {e};
  CanFrame f;
  ASSERT_TRUE(src->read(f, 10));
  EXPECT_EQ(f.stamp_ns, 42);
  EXPECT_EQ(src->health().missing_stamps, 1U);
}

TEST(SocketCanSource, LinkDownKeepsTheSocketAndResumes) {
  FakeOps ops;
  auto src = open_fake(ops);
  ASSERT_TRUE(src);
  ops.events = {errno_event(ENETDOWN), errno_event(ENETDOWN), feedback_event(5)};
  CanFrame f;
  auto r = src->read(f, 10);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), CanError::kLinkDown);
  EXPECT_FALSE(src->health().link_up);
  EXPECT_NE(std::strstr(src->last_diagnostic(), "vcan0: recvmsg: "), nullptr) << src->last_diagnostic();
  r = src->read(f, 10);
  EXPECT_EQ(r.error(), CanError::kLinkDown);
  EXPECT_EQ(src->health().link_down_events, 1U);  // one outage, two reads
  ASSERT_TRUE(src->read(f, 10));
  EXPECT_TRUE(src->health().link_up);
  EXPECT_EQ(ops.closes, 0);
  EXPECT_EQ(ops.sockets, 1);
}

TEST(SocketCanSource, NoDeviceReResolvesAndRebindsWithBackoff) {
  FakeOps ops;
  auto src = open_fake(ops);
  ASSERT_TRUE(src);
  ops.events = {errno_event(ENODEV)};
  CanFrame f;
  auto r = src->read(f, 1000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), CanError::kNoDevice);
  EXPECT_EQ(ops.closes, 1);
  EXPECT_EQ(src->ifindex(), 0U);

  // The interface is gone for a while: attempts at +100, +200, +400, +800 ms ...
  ops.iface_present = false;
  const StampNs t0 = ops.mono_ns;
  while (ops.mono_ns - t0 < 3'100'000'000LL) {
    r = src->read(f, 1000);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error(), CanError::kNoDevice);
  }
  // 100+200+400+800+1600 = 3100 ms: 5 failed attempts, not one per read.
  EXPECT_EQ(src->health().reopen_attempts, 5U);
  EXPECT_EQ(src->health().reopens, 0U);
  EXPECT_NE(std::strstr(src->last_diagnostic(), "vcan0: if_nametoindex: "), nullptr) << src->last_diagnostic();

  // slcand re-created it with a new index.
  ops.iface_present = true;
  ops.ifindex = 12;
  ops.events = {feedback_event(77)};
  bool got = false;
  for (int i = 0; i < 10 && !got; ++i) got = src->read(f, 5000).has_value();
  ASSERT_TRUE(got);
  EXPECT_EQ(f.stamp_ns, 77);
  EXPECT_EQ(src->health().reopens, 1U);
  EXPECT_EQ(src->ifindex(), 12U);
  ASSERT_FALSE(ops.bound_ifindex.empty());
  EXPECT_EQ(ops.bound_ifindex.back(), 12);
}

TEST(SocketCanSource, RejectsOddReadSizes) {
  FakeOps ops;
  auto src = open_fake(ops);
  ASSERT_TRUE(src);
  Event e = feedback_event(1);
  e.size = 10;
  ops.events = {e, errno_event(EIO)};
  CanFrame f;
  auto r = src->read(f, 10);
  EXPECT_EQ(r.error(), CanError::kBadFrame);
  r = src->read(f, 10);
  EXPECT_EQ(r.error(), CanError::kIo);
  EXPECT_EQ(src->health().io_errors, 2U);
}

TEST(SocketCanSource, StartUpErrorsNameTheCallAndInterface) {
  FakeOps no_af;
  no_af.socket_errno = EAFNOSUPPORT;
  auto s = SocketCanSource::open(CanParams{}, no_af);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("vcan0: socket(PF_CAN): "), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("no AF_CAN"), std::string::npos) << s.error();

  FakeOps missing;
  missing.iface_present = false;
  s = SocketCanSource::open(CanParams{}, missing);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("vcan0: if_nametoindex: "), std::string::npos) << s.error();
  EXPECT_EQ(missing.closes, 1);

  CanParams long_name;
  long_name.iface = "a_much_too_long_interface_name";
  s = SocketCanSource::open(long_name, missing);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("can.iface"), std::string::npos);
}

TEST(SocketCanSource, ErrnoMapping) {
  EXPECT_EQ(classify_errno(EAGAIN), CanError::kTimeout);
  EXPECT_EQ(classify_errno(EINTR), CanError::kTimeout);
  EXPECT_EQ(classify_errno(ENETDOWN), CanError::kLinkDown);
  EXPECT_EQ(classify_errno(ENODEV), CanError::kNoDevice);
  EXPECT_EQ(classify_errno(EAFNOSUPPORT), CanError::kNotSupported);
  EXPECT_EQ(classify_errno(EACCES), CanError::kPermission);
  EXPECT_EQ(classify_errno(EIO), CanError::kIo);
}

// Real kernel: needs AF_CAN and a vcan0 (`ip link add vcan0 type vcan && ip link set vcan0 up`).
TEST(SocketCanSourceReal, ReceivesFilteredFramesWithKernelStamps) {
  const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (probe < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT || err == EPROTONOSUPPORT) {
      GTEST_SKIP() << "no AF_CAN in this kernel (needs vcan): socket(PF_CAN): " << std::strerror(err);
    }
    GTEST_SKIP() << "socket(PF_CAN) failed: " << std::strerror(err);
  }
  if (::if_nametoindex("vcan0") == 0) {
    ::close(probe);
    GTEST_SKIP() << "AF_CAN present but no vcan0 interface (ip link add vcan0 type vcan)";
  }
  auto src = SocketCanSource::open(CanParams{});
  ASSERT_TRUE(src) << src.error();
  // A test-only sender on the virtual bus (the transport itself never sends).
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex("vcan0"));
  ASSERT_EQ(::bind(probe, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << std::strerror(errno);
  can_frame demand{};
  demand.can_id = lynx::make_id(lynx::kApiVelocityDemand, 101) | CAN_EFF_FLAG;
  demand.len = 4;
  can_frame fb{};
  fb.can_id = lynx::make_id(lynx::kApiFeedback, 103) | CAN_EFF_FLAG;
  fb.len = 5;
  fb.data[0] = 2;
  lynx::store_le_f32(-1.5F, &fb.data[1]);
  ASSERT_EQ(::write(probe, &demand, sizeof demand), static_cast<ssize_t>(sizeof demand));
  ASSERT_EQ(::write(probe, &fb, sizeof fb), static_cast<ssize_t>(sizeof fb));
  CanFrame f;
  const auto r = (*src)->read(f, 500);
  ::close(probe);
  ASSERT_TRUE(r) << to_string(r.error()) << " " << (*src)->last_diagnostic();
  EXPECT_EQ(f.id(), lynx::make_id(lynx::kApiFeedback, 103));  // VELOCITY_DEMAND filtered by the kernel
  EXPECT_EQ((*src)->health().missing_stamps, 0U);
  EXPECT_LT(std::abs(f.stamp_ns - (*src)->now_ns()), 5 * kNsPerSecond);
}

}  // namespace
}  // namespace agriloc::can
