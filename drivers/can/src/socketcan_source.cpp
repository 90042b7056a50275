#include "agriloc/can/socketcan_source.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "agriloc/can/lynx_protocol.hpp"

namespace agriloc::can {
namespace {

static_assert(kCanEffFlag == CAN_EFF_FLAG && kCanRtrFlag == CAN_RTR_FLAG && kCanErrFlag == CAN_ERR_FLAG);
static_assert(sizeof(can_frame) == CAN_MTU && sizeof(canfd_frame) == CANFD_MTU);

constexpr can_err_mask_t kErrorClasses = CAN_ERR_TX_TIMEOUT | CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_PROT |
                                         CAN_ERR_TRX | CAN_ERR_ACK | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR |
                                         CAN_ERR_RESTARTED;

StampNs clock_ns(clockid_t id) noexcept {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
}

class LinuxOps final : public CanSocketOps {
 public:
  int socket(int d, int t, int p) noexcept override { return ::socket(d, t, p); }
  int setsockopt(int fd, int l, int n, const void* v, socklen_t len) noexcept override {
    return ::setsockopt(fd, l, n, v, len);
  }
  unsigned int if_nametoindex(const char* name) noexcept override { return ::if_nametoindex(name); }
  int bind(int fd, const sockaddr* a, socklen_t len) noexcept override { return ::bind(fd, a, len); }
  int poll_in(int fd, int timeout_ms) noexcept override {
    pollfd p{fd, POLLIN, 0};
    return ::poll(&p, 1, timeout_ms);
  }
  ssize_t recvmsg(int fd, msghdr* m, int flags) noexcept override { return ::recvmsg(fd, m, flags); }
  int close(int fd) noexcept override { return ::close(fd); }
  StampNs realtime_ns() noexcept override { return clock_ns(CLOCK_REALTIME); }
  StampNs monotonic_ns() noexcept override { return clock_ns(CLOCK_MONOTONIC); }
  void sleep_ms(int ms) noexcept override {
    if (ms <= 0) return;
    timespec ts{ms / 1000, static_cast<long>(ms % 1000) * 1'000'000L};
    while (::nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
  }
};

}  // namespace

CanSocketOps& linux_can_socket_ops() noexcept {
  static LinuxOps ops;
  return ops;
}

CanError classify_errno(int err) noexcept {
  switch (err) {
    case EAGAIN:
#if EWOULDBLOCK != EAGAIN
    case EWOULDBLOCK:
#endif
    case EINTR:
      return CanError::kTimeout;
    case ENETDOWN:
      return CanError::kLinkDown;
    case ENODEV:
    case ENXIO:
      return CanError::kNoDevice;
    case EAFNOSUPPORT:
    case EPROTONOSUPPORT:
      return CanError::kNotSupported;
    case EPERM:
    case EACCES:
      return CanError::kPermission;
    default:
      return CanError::kIo;
  }
}

const char* to_string(CanError e) noexcept {
  switch (e) {
    case CanError::kTimeout: return "timeout";
    case CanError::kEndOfLog: return "end of log";
    case CanError::kLinkDown: return "link down";
    case CanError::kNoDevice: return "no such device (re-binding)";
    case CanError::kNotSupported: return "AF_CAN not supported by this kernel";
    case CanError::kPermission: return "permission denied";
    case CanError::kBadFrame: return "bad frame size";
    case CanError::kFileOpen: return "cannot open log";
    case CanError::kMalformedLine: return "malformed log line";
    case CanError::kIo: return "I/O error";
  }
  return "unknown";
}

SocketCanSource::SocketCanSource(const CanParams& params, CanSocketOps& ops) noexcept : ops_(ops) {
  std::snprintf(iface_.data(), iface_.size(), "%s", params.iface.c_str());
  for (std::size_t w = 0; w < 4; ++w) {
    device_ids_[w] = static_cast<std::uint32_t>(params.device_ids[w]) & lynx::kDeviceMask;
  }
}

SocketCanSource::~SocketCanSource() { close_socket(); }

tl::expected<std::unique_ptr<SocketCanSource>, std::string> SocketCanSource::open(const CanParams& params,
                                                                                  CanSocketOps& ops) {
  if (params.iface.empty() || params.iface.size() >= IFNAMSIZ) {
    return tl::unexpected("can.iface '" + params.iface + "': interface names have 1.." +
                          std::to_string(IFNAMSIZ - 1) + " characters");
  }
  std::unique_ptr<SocketCanSource> s(new SocketCanSource(params, ops));
  if (auto r = s->open_socket(); !r) {
    std::string msg = s->diag_.data();
    if (r.error() == CanError::kNotSupported) msg += " (no AF_CAN in this kernel; needs the can, can_raw and vcan/slcan modules)";
    return tl::unexpected(msg);
  }
  return s;
}

CanError SocketCanSource::fail(const char* call, int err) noexcept {
  char buf[96];
  const char* text = ::strerror_r(err, buf, sizeof buf);
  std::snprintf(diag_.data(), diag_.size(), "%s: %s: %s", iface_.data(), call, text);
  return classify_errno(err);
}

void SocketCanSource::close_socket() noexcept {
  if (fd_ >= 0) ops_.close(fd_);
  fd_ = -1;
  ifindex_ = 0;
  health_.link_up = false;
}

tl::expected<void, CanError> SocketCanSource::open_socket() noexcept {
  close_socket();
  const int fd = ops_.socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return tl::unexpected(fail("socket(PF_CAN)", errno));
  fd_ = fd;
  const auto opt = [&](int level, int name, const void* v, socklen_t len, const char* what) {
    if (ops_.setsockopt(fd_, level, name, v, len) == 0) return true;
    (void)fail(what, errno);
    return false;
  };
  std::array<can_filter, kFilterCount> filters{};
  std::size_t k = 0;
  for (const std::uint32_t dev : device_ids_) {
    for (const std::uint32_t api : {lynx::kApiFeedback, lynx::kApiStatus, lynx::kApiProtectionMotorState}) {
      filters[k].can_id = lynx::make_id(api, dev) | CAN_EFF_FLAG;
      filters[k].can_mask = CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
      ++k;
    }
  }
  const can_err_mask_t err_mask = kErrorClasses;
  const int one = 1;
  const int rcvbuf = kSocketRcvBufBytes;
  const bool ok =
      opt(SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(), static_cast<socklen_t>(sizeof(can_filter) * filters.size()),
          "setsockopt CAN_RAW_FILTER") &&
      opt(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask, "setsockopt CAN_RAW_ERR_FILTER") &&
      opt(SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one, "setsockopt SO_TIMESTAMPNS") &&
      opt(SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one, "setsockopt SO_RXQ_OVFL");
  if (!ok) {
    const CanError e = classify_errno(errno);
    close_socket();
    return tl::unexpected(e);
  }
  (void)ops_.setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);  // best effort
  const unsigned int index = ops_.if_nametoindex(iface_.data());
  if (index == 0) {
    const int err = errno == 0 ? ENODEV : errno;
    const CanError e = fail("if_nametoindex", err);
    close_socket();
    return tl::unexpected(e == CanError::kIo ? CanError::kNoDevice : e);
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (ops_.bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const CanError e = fail("bind", errno);
    close_socket();
    return tl::unexpected(e);
  }
  ifindex_ = index;
  last_drop_counter_ = 0;
  health_.link_up = true;
  diag_[0] = '\0';
  return {};
}

tl::expected<void, CanError> SocketCanSource::read(CanFrame& out, int timeout_ms) noexcept {
  if (timeout_ms < 0) timeout_ms = 0;
  if (fd_ < 0) {
    const StampNs now = ops_.monotonic_ns();
    if (now >= next_reopen_mono_ns_) {
      ++health_.reopen_attempts;
      if (open_socket()) {
        ++health_.reopens;
        backoff_ms_ = kReopenBackoffInitialMs;
      } else {
        next_reopen_mono_ns_ = now + static_cast<StampNs>(backoff_ms_) * 1'000'000;
        backoff_ms_ = backoff_ms_ * 2 > kReopenBackoffMaxMs ? kReopenBackoffMaxMs : backoff_ms_ * 2;
      }
    }
    if (fd_ < 0) {
      const StampNs wait_ns = next_reopen_mono_ns_ - ops_.monotonic_ns();
      const int wait_ms = static_cast<int>(wait_ns / 1'000'000);
      ops_.sleep_ms(wait_ms < timeout_ms ? wait_ms : timeout_ms);
      return tl::unexpected(CanError::kNoDevice);
    }
  }

  const int ready = ops_.poll_in(fd_, timeout_ms);
  if (ready == 0) return tl::unexpected(CanError::kTimeout);
  if (ready < 0 && errno == EINTR) return tl::unexpected(CanError::kTimeout);

  canfd_frame raw{};
  iovec iov{&raw, sizeof raw};
  alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))> control{};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control.data();
  msg.msg_controllen = control.size();
  const ssize_t n = ready < 0 ? -1 : ops_.recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    const CanError e = fail("recvmsg", errno);
    switch (e) {
      case CanError::kTimeout:
        return tl::unexpected(e);
      case CanError::kLinkDown:
        if (health_.link_up) ++health_.link_down_events;
        health_.link_up = false;
        return tl::unexpected(e);
      case CanError::kNoDevice:
        close_socket();
        next_reopen_mono_ns_ = ops_.monotonic_ns() + static_cast<StampNs>(kReopenBackoffInitialMs) * 1'000'000;
        backoff_ms_ = kReopenBackoffInitialMs;
        return tl::unexpected(e);
      default:
        ++health_.io_errors;
        return tl::unexpected(e);
    }
  }
  if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
    ++health_.io_errors;
    std::snprintf(diag_.data(), diag_.size(), "%s: recvmsg: %zd bytes is neither CAN_MTU nor CANFD_MTU",
                  iface_.data(), n);
    return tl::unexpected(CanError::kBadFrame);
  }

  bool stamped = false;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      out.stamp_ns = static_cast<StampNs>(ts.tv_sec) * kNsPerSecond + ts.tv_nsec;
      stamped = true;
    } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      health_.kernel_drops += static_cast<std::uint32_t>(drops - last_drop_counter_);
      last_drop_counter_ = drops;
    }
  }
  if (!stamped) {
    out.stamp_ns = ops_.realtime_ns();
    ++health_.missing_stamps;
  }
  out.can_id = raw.can_id;
  out.fd = n == static_cast<ssize_t>(CANFD_MTU);
  const std::uint8_t max_len = out.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
  out.len = raw.len > max_len ? max_len : raw.len;
  out.fd_flags = out.fd ? static_cast<std::uint8_t>(raw.flags & (CANFD_BRS | CANFD_ESI)) : 0;
  std::memcpy(out.data.data(), raw.data, out.len);
  ++health_.frames;
  health_.link_up = true;
  return {};
}

}  // namespace agriloc::can
