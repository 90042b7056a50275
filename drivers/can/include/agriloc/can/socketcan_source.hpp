#pragma once
// SocketCAN transport (Linux CAN_RAW), listen only.
//
// Set-up (spec section 6):
//   socket(PF_CAN, SOCK_RAW, CAN_RAW); CAN_RAW_FILTER with one exact filter
//   per configured device for FEEDBACK, STATUS and PROTECTION_MOTOR_STATE
//   (29-bit, RTR excluded); CAN_RAW_ERR_FILTER for the bus-error classes;
//   SO_TIMESTAMPNS (kernel CLOCK_REALTIME receive stamps via SCM_TIMESTAMPNS);
//   SO_RXQ_OVFL (cumulative kernel drop counter per frame); bind to the
//   interface index resolved by name.
// Listen only: the class has no send path at all (the PC's lynx_motor_driver
// owns the motor bus; calibration and boot frames could harm the drivers).
//
// Faults while running:
//   ENETDOWN  link down: the socket stays bound, read() returns kLinkDown
//             and keeps waiting on it; frames resume when the link is up.
//   ENODEV    interface unregistered (slcand/socat restart, USB unplug): the
//             socket is closed, the name re-resolved (the ifindex changes)
//             and re-bound, retried with exponential backoff
//             (kReopenBackoffInitialMs doubling to kReopenBackoffMaxMs);
//             read() returns kNoDevice meanwhile.
// All errno handling is in one place (classify_errno in the .cpp).
//
// System calls go through CanSocketOps so the state machine is tested here,
// on a kernel without AF_CAN, with scripted faults. Production uses
// linux_can_socket_ops(). Thread rules: one owner thread. After open(),
// noexcept and allocation-free.

#include <sys/socket.h>
#include <sys/types.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "agriloc/can/frame_source.hpp"

namespace agriloc::can {

inline constexpr int kReopenBackoffInitialMs = 100;
inline constexpr int kReopenBackoffMaxMs = 5000;
/// Kernel receive buffer requested (SO_RCVBUF): ~1 s of a busy 1 Mbit/s bus.
inline constexpr int kSocketRcvBufBytes = 256 * 1024;
/// Filters installed: FEEDBACK, STATUS, PROTECTION_MOTOR_STATE per wheel.
inline constexpr int kFilterCount = 12;

/// The system calls the transport uses; each behaves like the libc call
/// (returns -1 and sets errno on failure).
class CanSocketOps {
 public:
  virtual ~CanSocketOps() = default;
  virtual int socket(int domain, int type, int protocol) noexcept = 0;
  virtual int setsockopt(int fd, int level, int name, const void* value, socklen_t len) noexcept = 0;
  /// if_nametoindex(); 0 with errno set if there is no such interface.
  virtual unsigned int if_nametoindex(const char* name) noexcept = 0;
  virtual int bind(int fd, const sockaddr* addr, socklen_t len) noexcept = 0;
  /// poll() on one fd for POLLIN: >0 ready, 0 timeout, -1 error.
  virtual int poll_in(int fd, int timeout_ms) noexcept = 0;
  virtual ssize_t recvmsg(int fd, msghdr* msg, int flags) noexcept = 0;
  virtual int close(int fd) noexcept = 0;
  virtual StampNs realtime_ns() noexcept = 0;
  virtual StampNs monotonic_ns() noexcept = 0;
  virtual void sleep_ms(int ms) noexcept = 0;
};

/// The real Linux system calls.
[[nodiscard]] CanSocketOps& linux_can_socket_ops() noexcept;

/// Map an errno value to the module's error enum (the one errno wrapper).
[[nodiscard]] CanError classify_errno(int err) noexcept;

class SocketCanSource final : public FrameSource {
 public:
  /// Start-up: open, configure and bind. Fails (with a message naming the
  /// interface, the call and the errno text) if AF_CAN is missing, on a
  /// permission error, or if the interface does not exist now.
  [[nodiscard]] static tl::expected<std::unique_ptr<SocketCanSource>, std::string> open(
      const CanParams& params, CanSocketOps& ops = linux_can_socket_ops());
  ~SocketCanSource() override;

  [[nodiscard]] tl::expected<void, CanError> read(CanFrame& out, int timeout_ms) noexcept override;
  [[nodiscard]] StampNs now_ns() const noexcept override { return ops_.realtime_ns(); }
  [[nodiscard]] TransportHealth health() const noexcept override { return health_; }
  [[nodiscard]] const char* last_diagnostic() const noexcept override { return diag_.data(); }
  /// The interface index currently bound (changes after an ENODEV re-bind), 0 if none.
  [[nodiscard]] unsigned int ifindex() const noexcept { return ifindex_; }

 private:
  SocketCanSource(const CanParams& params, CanSocketOps& ops) noexcept;
  /// socket + options + bind; on failure closes and returns the error.
  tl::expected<void, CanError> open_socket() noexcept;
  CanError fail(const char* call, int err) noexcept;
  void close_socket() noexcept;

  CanSocketOps& ops_;
  std::array<char, 32> iface_{};
  std::array<std::uint32_t, 4> device_ids_{};
  int fd_{-1};
  unsigned int ifindex_{0};
  std::uint32_t last_drop_counter_{0};
  StampNs next_reopen_mono_ns_{0};
  int backoff_ms_{kReopenBackoffInitialMs};
  TransportHealth health_{};
  std::array<char, 192> diag_{};
};

}  // namespace agriloc::can
