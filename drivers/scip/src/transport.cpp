#include "agriloc/scip/transport.hpp"

#include <arpa/inet.h>
#include <dirent.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace agriloc::scip {

namespace {

std::int64_t now_ms() noexcept {
  using namespace std::chrono;
  return duration_cast<milliseconds>(steady_clock::now().time_since_epoch()).count();
}

class FdTransport final : public Transport {
 public:
  FdTransport(int fd, std::string name, bool is_tty, bool connecting = false)
      : fd_(fd), name_(std::move(name)), tty_(is_tty), connecting_(connecting) {}

  Status finish_connect(int timeout_ms) noexcept override {
    if (fd_ < 0) return tl::unexpected(Error::kDisconnected);
    if (!connecting_) return {};
    pollfd p{fd_, POLLOUT, 0};
    int rc = 0;
    do {
      rc = ::poll(&p, 1, timeout_ms);
    } while (rc < 0 && errno == EINTR);
    if (rc == 0) return tl::unexpected(Error::kTimeout);
    int err = rc < 0 ? errno : 0;
    socklen_t len = sizeof err;
    if (rc > 0) (void)::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) return tl::unexpected(error_from_errno(err));
    connecting_ = false;
    const int one = 1;
    (void)::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return {};
  }
  ~FdTransport() override { close(); }
  FdTransport(const FdTransport&) = delete;
  FdTransport& operator=(const FdTransport&) = delete;

  Result<std::size_t> read(std::span<std::uint8_t> buf, int timeout_ms) noexcept override {
    if (fd_ < 0) return tl::unexpected(Error::kDisconnected);
    const std::int64_t deadline = now_ms() + timeout_ms;
    for (;;) {
      pollfd p{fd_, POLLIN, 0};
      const int left = static_cast<int>(std::max<std::int64_t>(0, deadline - now_ms()));
      const int r = ::poll(&p, 1, left);
      if (r < 0) {
        if (errno == EINTR) continue;  // hokuyo_node#11: EINTR is not a fault
        return tl::unexpected(error_from_errno(errno));
      }
      if (r == 0) return tl::unexpected(Error::kTimeout);
      if ((p.revents & POLLIN) == 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
        return tl::unexpected(Error::kDisconnected);
      }
      const ssize_t n = ::read(fd_, buf.data(), buf.size());
      if (n > 0) return static_cast<std::size_t>(n);
      if (n == 0) return tl::unexpected(Error::kDisconnected);
      if (errno == EINTR || errno == EAGAIN) continue;
      return tl::unexpected(error_from_errno(errno));
    }
  }

  Status write(std::span<const std::uint8_t> bytes) noexcept override {
    if (fd_ < 0) return tl::unexpected(Error::kDisconnected);
    std::size_t off = 0;
    const std::int64_t deadline = now_ms() + kWriteTimeoutMs;
    while (off < bytes.size()) {
      const ssize_t n = tty_ ? ::write(fd_, bytes.data() + off, bytes.size() - off)
                             : ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
      if (n > 0) {
        off += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno != EINTR && errno != EAGAIN) return tl::unexpected(error_from_errno(errno));
      pollfd p{fd_, POLLOUT, 0};
      const int left = static_cast<int>(std::max<std::int64_t>(0, deadline - now_ms()));
      if (left == 0) return tl::unexpected(Error::kTimeout);
      (void)::poll(&p, 1, left);
    }
    return {};
  }

  void close() noexcept override {
    if (fd_ < 0) return;
    if (tty_) {
      (void)::ioctl(fd_, TIOCNXCL);  // the exclusive flag outlives our fd otherwise
      (void)::flock(fd_, LOCK_UN);
    }
    ::close(fd_);
    fd_ = -1;
  }

  void discard_input() noexcept override {
    if (fd_ < 0) return;
    if (tty_) (void)::tcflush(fd_, TCIFLUSH);
    std::uint8_t junk[512];
    for (;;) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 0) <= 0 || (p.revents & POLLIN) == 0) break;
      if (::read(fd_, junk, sizeof junk) <= 0) break;
    }
  }

  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }

 private:
  int fd_;
  std::string name_;
  bool tty_;
  bool connecting_;
};

}  // namespace

std::unique_ptr<Transport> fd_transport(int fd, std::string name, bool is_tty) {
  return std::make_unique<FdTransport>(fd, std::move(name), is_tty);
}

Result<std::unique_ptr<Transport>> open_tty(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return tl::unexpected(error_from_errno(errno));
  auto fail = [fd](int err) -> Result<std::unique_ptr<Transport>> {
    ::close(fd);
    return tl::unexpected(error_from_errno(err));
  };
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) return fail(errno == EWOULDBLOCK ? EBUSY : errno);
  if (::ioctl(fd, TIOCEXCL) != 0) return fail(errno);
  termios t{};
  if (::tcgetattr(fd, &t) != 0) return fail(errno);
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  (void)::cfsetispeed(&t, B115200);
  (void)::cfsetospeed(&t, B115200);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) return fail(errno);
  (void)::tcflush(fd, TCIOFLUSH);
  return fd_transport(fd, path, true);
}

Result<std::unique_ptr<Transport>> start_tcp(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string service = std::to_string(port);
  hints.ai_flags = AI_NUMERICHOST;
  if (::getaddrinfo(host.c_str(), service.c_str(), &hints, &res) != 0 || res == nullptr) {
    hints.ai_flags = 0;
    if (::getaddrinfo(host.c_str(), service.c_str(), &hints, &res) != 0 || res == nullptr) {
      return tl::unexpected(Error::kNotFound);
    }
  }
  const int fd = ::socket(res->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    ::freeaddrinfo(res);
    return tl::unexpected(error_from_errno(errno));
  }
  const int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  ::freeaddrinfo(res);
  if (rc != 0 && errno != EINPROGRESS) {
    const int err = errno;
    ::close(fd);
    return tl::unexpected(error_from_errno(err));
  }
  auto t = std::make_unique<FdTransport>(fd, host + ":" + service, false, true);
  if (rc == 0) (void)t->finish_connect(0);
  return std::unique_ptr<Transport>(std::move(t));
}

Result<std::unique_ptr<Transport>> open_tcp(const std::string& host, int port) {
  auto t = start_tcp(host, port);
  if (!t) return t;
  if (auto c = (*t)->finish_connect(kConnectTimeoutMs); !c) {
    return tl::unexpected(c.error() == Error::kTimeout ? Error::kTimeout : c.error());
  }
  return t;
}

std::vector<std::string> list_tty_candidates(const std::string& dir, const std::string& prefix) {
  std::vector<std::string> out;
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return out;
  while (const dirent* e = ::readdir(d)) {
    if (std::strncmp(e->d_name, prefix.c_str(), prefix.size()) == 0) out.push_back(dir + "/" + e->d_name);
  }
  ::closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace agriloc::scip
