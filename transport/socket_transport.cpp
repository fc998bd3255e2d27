#include "transport/socket_transport.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>

namespace nacre::drivers {
namespace {

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

bool FillUnix(const std::string& path, sockaddr_un* sa) {
  std::memset(sa, 0, sizeof(*sa));
  sa->sun_family = AF_UNIX;
  if (path.size() + 1 > sizeof(sa->sun_path)) return false;
  std::memcpy(sa->sun_path, path.c_str(), path.size() + 1);
  return true;
}

sockaddr_in Loopback(uint16_t port) {
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(port);
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return sa;
}

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::string SocketAddress::ToString() const {
  return kind == Kind::kUnix ? "unix:" + path : "tcp:127.0.0.1:" + std::to_string(port);
}

StatusOr<SocketAddress> ParseSocketAddress(const std::string& text) {
  SocketAddress a;
  std::string rest = text;
  bool tcp = false;
  if (rest.rfind("unix:", 0) == 0) {
    rest = rest.substr(5);
  } else if (rest.rfind("tcp:", 0) == 0) {
    rest = rest.substr(4);
    tcp = true;
  } else if (rest.rfind("127.0.0.1:", 0) == 0 || rest.rfind("localhost:", 0) == 0) {
    tcp = true;
  }
  if (!tcp) {
    if (rest.empty()) return Status::Error("socket address '" + text + "': empty path");
    sockaddr_un sa;
    if (!FillUnix(rest, &sa)) {
      return Status::Error("socket address '" + text + "': path longer than " +
                           std::to_string(sizeof(sa.sun_path) - 1) + " bytes");
    }
    a.kind = SocketAddress::Kind::kUnix;
    a.path = rest;
    return a;
  }
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos) {
    return Status::Error("socket address '" + text + "': expected tcp:127.0.0.1:PORT");
  }
  const std::string host = rest.substr(0, colon);
  const std::string port = rest.substr(colon + 1);
  if (host != "127.0.0.1" && host != "localhost") {
    return Status::Error("socket address '" + text + "': host '" + host +
                         "' refused; the simulated rig listens only on loopback (127.0.0.1)");
  }
  unsigned value = 0;
  auto [ptr, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc() || ptr != port.data() + port.size() || value > 65535) {
    return Status::Error("socket address '" + text + "': port '" + port + "' is not a number in [0, 65535]");
  }
  a.kind = SocketAddress::Kind::kTcp;
  a.port = static_cast<uint16_t>(value);
  return a;
}

Status SocketTransport::Open() {
  Close();
  if (address_.kind == SocketAddress::Kind::kUnix) {
    sockaddr_un sa;
    if (!FillUnix(address_.path, &sa)) return Status::Error(name() + ": path too long");
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Status::Error(Errno(name() + ": socket"));
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof(sa)) != 0) {
      const Status s = Status::Error(Errno(name() + ": connect"));
      ::close(fd);
      return s;
    }
    fd_ = fd;
  } else {
    if (address_.port == 0) return Status::Error(name() + ": port 0 cannot be connected to");
    const sockaddr_in sa = Loopback(address_.port);
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Status::Error(Errno(name() + ": socket"));
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof(sa)) != 0) {
      const Status s = Status::Error(Errno(name() + ": connect"));
      ::close(fd);
      return s;
    }
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));  // small frames: no Nagle delay
    fd_ = fd;
  }
  return Status::Ok();
}

void SocketTransport::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

StatusOr<size_t> SocketTransport::Read(std::span<uint8_t> buffer, int timeout_ms) {
  if (fd_ < 0) return Status::Error(name() + ": not connected");
  if (buffer.empty()) return size_t{0};
  pollfd p{fd_, POLLIN, 0};
  int r;
  do {
    r = ::poll(&p, 1, std::max(0, timeout_ms));
  } while (r < 0 && errno == EINTR);
  if (r < 0) return Status::Error(Errno(name() + ": poll"));
  if (r == 0) return size_t{0};
  ssize_t n;
  do {
    n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
  } while (n < 0 && errno == EINTR);
  if (n == 0) {
    Close();
    return Status::Error(name() + ": the other end closed the connection");
  }
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return size_t{0};
    const Status s = Status::Error(Errno(name() + ": recv"));
    Close();
    return s;
  }
  return static_cast<size_t>(n);
}

Status SocketTransport::Write(std::span<const uint8_t> bytes, int timeout_ms) {
  if (fd_ < 0) return Status::Error(name() + ": not connected");
  const int64_t deadline = NowMs() + std::max(0, timeout_ms);
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const int64_t left = deadline - NowMs();
      if (left <= 0) {
        return Status::Error(name() + ": write timed out after " + std::to_string(timeout_ms) + " ms with " +
                             std::to_string(bytes.size() - done) + " of " + std::to_string(bytes.size()) +
                             " bytes unsent");
      }
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, static_cast<int>(left));
      continue;
    }
    const Status s = Status::Error(Errno(name() + ": send"));
    Close();
    return s;
  }
  return Status::Ok();
}

Status SocketListener::Listen(const SocketAddress& address) {
  Close();
  address_ = address;
  if (address.kind == SocketAddress::Kind::kUnix) {
    sockaddr_un sa;
    if (!FillUnix(address.path, &sa)) return Status::Error(address.ToString() + ": path too long");
    struct stat st;
    if (::lstat(address.path.c_str(), &st) == 0) {
      if (!S_ISSOCK(st.st_mode)) {
        return Status::Error(address.ToString() + ": exists and is not a socket; refusing to replace it");
      }
      // A socket file: replace it only if nobody is listening (a leftover of a killed simulator).
      SocketTransport probe(address);
      if (probe.Open().ok())
        return Status::Error(address.ToString() + ": another process is listening there");
      ::unlink(address.path.c_str());
    }
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Status::Error(Errno(address.ToString() + ": socket"));
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof(sa)) != 0 || ::listen(fd, 1) != 0) {
      const Status s = Status::Error(Errno(address.ToString() + ": bind/listen"));
      ::close(fd);
      return s;
    }
    fd_ = fd;
  } else {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Status::Error(Errno(address.ToString() + ": socket"));
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    sockaddr_in sa = Loopback(address.port);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof(sa)) != 0 || ::listen(fd, 1) != 0) {
      const Status s = Status::Error(Errno(address.ToString() + ": bind/listen"));
      ::close(fd);
      return s;
    }
    socklen_t len = sizeof(sa);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
    address_.port = ntohs(sa.sin_port);
    fd_ = fd;
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<SocketTransport>> SocketListener::Accept(int timeout_ms) {
  if (fd_ < 0) return Status::Error("listener is not open");
  pollfd p{fd_, POLLIN, 0};
  int r;
  do {
    r = ::poll(&p, 1, std::max(0, timeout_ms));
  } while (r < 0 && errno == EINTR);
  if (r <= 0) return std::unique_ptr<SocketTransport>();
  const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) {
    if (errno == EAGAIN || errno == EINTR || errno == ECONNABORTED) return std::unique_ptr<SocketTransport>();
    return Status::Error(Errno(address_.ToString() + ": accept"));
  }
  if (address_.kind == SocketAddress::Kind::kTcp) {
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  }
  return std::make_unique<SocketTransport>(address_, fd);
}

void SocketListener::Close() {
  if (fd_ >= 0) {
    ::close(fd_);
    if (address_.kind == SocketAddress::Kind::kUnix) ::unlink(address_.path.c_str());
  }
  fd_ = -1;
}

StatusOr<std::unique_ptr<Transport>> OpenTransport(const std::string& address) {
  NACRE_ASSIGN_OR_RETURN(SocketAddress a, ParseSocketAddress(address));
  auto t = std::make_unique<SocketTransport>(a);
  NACRE_RETURN_IF_ERROR(t->Open());
  return std::unique_ptr<Transport>(std::move(t));
}

}  // namespace nacre::drivers
