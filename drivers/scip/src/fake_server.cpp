#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "agriloc/scip/fake.hpp"
#include "agriloc/scip/session.hpp"

namespace agriloc::scip {

namespace {
constexpr int kIdlePollMs = 20;
constexpr StampNs kDrainAtEndNs = 200'000'000;  // let the last frame leave before exiting

void set_nonblocking(int fd) noexcept { (void)::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK); }
}  // namespace

FakeServer::~FakeServer() {
  stop();
  close_client();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (pty_master_ >= 0) ::close(pty_master_);
  if (pty_slave_ >= 0) ::close(pty_slave_);
  if (!cfg_.pty_link.empty()) ::unlink(cfg_.pty_link.c_str());
}

std::string FakeServer::device_path() const { return cfg_.pty_link.empty() ? slave_path_ : cfg_.pty_link; }

Status FakeServer::open_pty(std::string& error) {
  if (pty_master_ >= 0) ::close(pty_master_);
  if (pty_slave_ >= 0) ::close(pty_slave_);
  pty_master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (pty_master_ < 0 || ::grantpt(pty_master_) != 0 || ::unlockpt(pty_master_) != 0) {
    error = std::string("posix_openpt: ") + std::strerror(errno);
    return tl::unexpected(error_from_errno(errno));
  }
  const char* name = ::ptsname(pty_master_);
  if (name == nullptr) {
    error = "ptsname failed";
    return tl::unexpected(Error::kIo);
  }
  slave_path_ = name;
  // Hold the slave open in raw mode: no echo of our replies back to us, and
  // the master never sees a hang-up between client sessions.
  pty_slave_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (pty_slave_ < 0) {
    error = "open " + slave_path_ + ": " + std::strerror(errno);
    return tl::unexpected(error_from_errno(errno));
  }
  termios t{};
  (void)::tcgetattr(pty_slave_, &t);
  ::cfmakeraw(&t);
  (void)::tcsetattr(pty_slave_, TCSANOW, &t);
  set_nonblocking(pty_master_);
  if (!cfg_.pty_link.empty()) {
    const std::string tmp = cfg_.pty_link + ".tmp";
    ::unlink(tmp.c_str());
    if (::symlink(name, tmp.c_str()) != 0 || ::rename(tmp.c_str(), cfg_.pty_link.c_str()) != 0) {
      error = "symlink " + cfg_.pty_link + " -> " + slave_path_ + ": " + std::strerror(errno);
      return tl::unexpected(error_from_errno(errno));
    }
  }
  return {};
}

Status FakeServer::open(std::string& error) {
  if (cfg_.transport == FakeTransport::kPty) {
    auto s = open_pty(error);
    if (s) fake_.on_session_start();
    return s;
  }
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) {
    error = std::string("socket: ") + std::strerror(errno);
    return tl::unexpected(error_from_errno(errno));
  }
  const int one = 1;
  (void)::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(cfg_.port));
  if (::inet_pton(AF_INET, cfg_.host.c_str(), &a.sin_addr) != 1) {
    error = "--tcp: '" + cfg_.host + "' is not a numeric IPv4 address";
    return tl::unexpected(Error::kInvalidArgument);
  }
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 4) != 0) {
    error = "bind/listen " + cfg_.host + ":" + std::to_string(cfg_.port) + ": " + std::strerror(errno);
    return tl::unexpected(error_from_errno(errno));
  }
  socklen_t len = sizeof a;
  (void)::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  set_nonblocking(listen_fd_);
  return {};
}

void FakeServer::close_client() noexcept {
  if (client_fd_ >= 0) {
    ::close(client_fd_);
    client_fd_ = -1;
    fake_.on_session_end();
  }
}

void FakeServer::run(const std::atomic<bool>& stop_flag) noexcept {
  std::uint8_t buf[1024];
  StampNs ended_at = -1;
  while (!stop_flag.load(std::memory_order_relaxed)) {
    const StampNs now = monotonic_now_ns();
    if (cfg_.exit_at_log_end && fake_.log_ended()) {
      if (ended_at < 0) ended_at = now;
      if (fake_.output().empty() || now - ended_at > kDrainAtEndNs) break;
    }
    const bool pty = cfg_.transport == FakeTransport::kPty;
    const int io_fd = pty ? pty_master_ : client_fd_;
    pollfd fds[2]{};
    nfds_t n = 0;
    if (io_fd >= 0) {
      fds[n++] = {io_fd, static_cast<short>(POLLIN | (fake_.output().empty() ? 0 : POLLOUT)), 0};
    } else if (listen_fd_ >= 0) {
      fds[n++] = {listen_fd_, POLLIN, 0};
    }
    int timeout = kIdlePollMs;
    const StampNs due = fake_.next_due_ns();
    if (due != INT64_MAX) {
      const StampNs wait_ms = (due - now + 999'999) / 1'000'000;
      if (wait_ms < timeout) timeout = wait_ms < 0 ? 0 : static_cast<int>(wait_ms);
    }
    const int r = ::poll(fds, n, timeout);
    const StampNs t = monotonic_now_ns();
    if (r > 0 && io_fd < 0 && listen_fd_ >= 0 && (fds[0].revents & POLLIN) != 0) {
      client_fd_ = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (client_fd_ >= 0) {
        const int one = 1;
        (void)::setsockopt(client_fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        fake_.on_session_start();
      }
      continue;
    }
    if (r > 0 && io_fd >= 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      const ssize_t got = ::read(io_fd, buf, sizeof buf);
      if (got > 0) {
        fake_.on_input(buf, static_cast<std::size_t>(got), t);
      } else if (!pty && (got == 0 || (errno != EAGAIN && errno != EINTR))) {
        close_client();
        continue;
      }
    }
    fake_.tick(t);
    if (fake_.take_disconnect_request()) {
      if (pty) {
        std::string err;
        fake_.on_session_end();
        if (!open_pty(err)) break;  // cannot recreate the device: stop serving
        fake_.on_session_start();
      } else {
        close_client();
      }
      continue;
    }
    const int out_fd = pty ? pty_master_ : client_fd_;
    if (out_fd >= 0 && !fake_.output().empty()) {
      const auto out = fake_.output();
      const ssize_t w = pty ? ::write(out_fd, out.data(), out.size())
                            : ::send(out_fd, out.data(), out.size(), MSG_NOSIGNAL);
      if (w > 0) {
        fake_.consume_output(static_cast<std::size_t>(w));
      } else if (w < 0 && errno != EAGAIN && errno != EINTR && !pty) {
        close_client();
      } else if (w < 0 && pty && fake_.output().size() > 60000) {
        fake_.consume_output(fake_.output().size());  // nobody is reading the pty: drop
        ++fake_.mutable_stats().frames_dropped;
      }
    } else if (out_fd < 0 && !fake_.output().empty()) {
      fake_.consume_output(fake_.output().size());
    }
  }
}

Status FakeServer::start(std::string& error) {
  if (auto s = open(error); !s) return s;
  stop_.store(false);
  thread_ = std::thread([this] { run(stop_); });
  return {};
}

void FakeServer::stop() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

}  // namespace agriloc::scip
