#pragma once
// Scripted CanSocketOps for tests: a queue of receive events (frames with
// kernel stamp and drop counter, errno values, timeouts), a switchable
// interface, a manual monotonic clock advanced by sleep_ms().

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <sys/socket.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <deque>
#include <vector>

#include "agriloc/can/lynx_protocol.hpp"
#include "agriloc/can/socketcan_source.hpp"

namespace agriloc::can::fake {

struct Event {
  enum Kind { kFrame, kErrno, kTimeout } kind{kFrame};
  can_frame frame{};
  StampNs stamp_ns{0};
  std::uint32_t drops{0};
  int err{0};
  ssize_t size{CAN_MTU};
  bool with_stamp{true};
};

struct SockOpt {
  int level{0};
  int name{0};
  std::size_t size{0};
  std::array<unsigned char, 256> bytes{};  // fixed: recording must not allocate (AllocCounter tests)
};

class FakeOps final : public CanSocketOps {
 public:
  FakeOps() {
    opts.reserve(256);
    bound_ifindex.reserve(64);
  }

  int socket_errno{0};
  bool iface_present{true};
  unsigned int ifindex{7};
  std::deque<Event> events;
  std::vector<SockOpt> opts;
  std::vector<int> bound_ifindex;
  int sockets{0};
  int closes{0};
  StampNs mono_ns{1'000'000'000};
  StampNs realtime_now_ns{42};

  int socket(int domain, int type, int protocol) noexcept override {
    EXPECT_EQ(domain, PF_CAN);
    EXPECT_EQ(type, SOCK_RAW);
    EXPECT_EQ(protocol, CAN_RAW);
    if (socket_errno != 0) {
      errno = socket_errno;
      return -1;
    }
    return 10 + sockets++;
  }
  int setsockopt(int, int level, int name, const void* v, socklen_t len) noexcept override {
    SockOpt o;
    o.level = level;
    o.name = name;
    o.size = len < o.bytes.size() ? len : o.bytes.size();
    std::memcpy(o.bytes.data(), v, o.size);
    opts.push_back(o);
    return 0;
  }
  unsigned int if_nametoindex(const char* name) noexcept override {
    EXPECT_STREQ(name, "vcan0");
    if (!iface_present) {
      errno = ENODEV;
      return 0;
    }
    return ifindex;
  }
  int bind(int, const sockaddr* a, socklen_t len) noexcept override {
    EXPECT_EQ(len, sizeof(sockaddr_can));
    sockaddr_can addr{};
    std::memcpy(&addr, a, sizeof addr);
    EXPECT_EQ(addr.can_family, AF_CAN);
    bound_ifindex.push_back(addr.can_ifindex);
    return 0;
  }
  int poll_in(int, int) noexcept override {
    if (events.empty()) return 0;
    if (events.front().kind == Event::kTimeout) {
      events.pop_front();
      return 0;
    }
    return 1;
  }
  ssize_t recvmsg(int, msghdr* msg, int) noexcept override {
    const Event e = events.front();
    events.pop_front();
    if (e.kind == Event::kErrno) {
      errno = e.err;
      return -1;
    }
    std::memcpy(msg->msg_iov[0].iov_base, &e.frame, sizeof e.frame);
    cmsghdr* c = CMSG_FIRSTHDR(msg);
    std::size_t used = 0;
    if (e.with_stamp) {
      const timespec ts{static_cast<time_t>(e.stamp_ns / kNsPerSecond), static_cast<long>(e.stamp_ns % kNsPerSecond)};
      c->cmsg_level = SOL_SOCKET;
      c->cmsg_type = SCM_TIMESTAMPNS;
      c->cmsg_len = CMSG_LEN(sizeof ts);
      std::memcpy(CMSG_DATA(c), &ts, sizeof ts);
      used += CMSG_SPACE(sizeof ts);
      c = CMSG_NXTHDR(msg, c);
    }
    c->cmsg_level = SOL_SOCKET;
    c->cmsg_type = SO_RXQ_OVFL;
    c->cmsg_len = CMSG_LEN(sizeof e.drops);
    std::memcpy(CMSG_DATA(c), &e.drops, sizeof e.drops);
    used += CMSG_SPACE(sizeof e.drops);
    msg->msg_controllen = used;
    return e.size;
  }
  int close(int) noexcept override {
    ++closes;
    return 0;
  }
  StampNs realtime_ns() noexcept override { return realtime_now_ns; }
  StampNs monotonic_ns() noexcept override { return mono_ns; }
  void sleep_ms(int ms) noexcept override { mono_ns += static_cast<StampNs>(ms) * 1'000'000; }

  const SockOpt* find(int level, int name) const {
    for (const auto& o : opts) {
      if (o.level == level && o.name == name) return &o;
    }
    return nullptr;
  }
};

inline Event feedback_event(StampNs stamp_ns, std::uint32_t drops = 0, std::uint32_t device = 101,
                            float radps = 3.25F) {
  Event e;
  e.frame.can_id = lynx::make_id(lynx::kApiFeedback, device) | CAN_EFF_FLAG;
  e.frame.len = 5;
  e.frame.data[0] = 2;
  lynx::store_le_f32(radps, &e.frame.data[1]);
  e.stamp_ns = stamp_ns;
  e.drops = drops;
  return e;
}

inline Event errno_event(int err) {
  Event e;
  e.kind = Event::kErrno;
  e.err = err;
  return e;
}

}  // namespace agriloc::can::fake
