// The socket backend of Transport: a stream socket to the simulated rig, either a Unix-domain socket
// (a path) or TCP on the loopback interface only (127.0.0.1; the simulated rig must not be reachable from
// the network). SocketListener is the other end, used by `nacre sim` to accept one host at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "transport/transport.h"

namespace nacre::drivers {

struct SocketAddress {
  enum class Kind { kUnix, kTcp };
  Kind kind = Kind::kUnix;
  std::string path;              // kUnix
  uint16_t port = 0;             // kTcp (host is always 127.0.0.1)
  std::string ToString() const;  // "unix:PATH" / "tcp:127.0.0.1:PORT"
};

// "unix:PATH", bare "PATH", "tcp:127.0.0.1:PORT", "tcp:localhost:PORT" or "127.0.0.1:PORT". Any other host
// is refused ("only loopback addresses"); port 0 is allowed only for listening (the kernel picks one).
StatusOr<SocketAddress> ParseSocketAddress(const std::string& text);

class SocketTransport final : public Transport {
 public:
  explicit SocketTransport(SocketAddress address) : address_(std::move(address)) {}
  // Wraps an already connected socket (from SocketListener::Accept); takes ownership of fd.
  SocketTransport(SocketAddress address, int connected_fd)
      : address_(std::move(address)), fd_(connected_fd) {}
  ~SocketTransport() override { Close(); }
  SocketTransport(const SocketTransport&) = delete;
  SocketTransport& operator=(const SocketTransport&) = delete;

  Status Open() override;
  void Close() override;
  bool is_connected() const override { return fd_ >= 0; }
  StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) override;
  Status Write(std::span<const uint8_t> bytes, int timeout_ms) override;
  std::string name() const override { return address_.ToString(); }

 private:
  SocketAddress address_;
  int fd_ = -1;
};

class SocketListener {
 public:
  SocketListener() = default;
  ~SocketListener() { Close(); }
  SocketListener(const SocketListener&) = delete;
  SocketListener& operator=(const SocketListener&) = delete;

  // Binds and listens. A Unix socket path that exists is replaced only if it is a socket nobody listens on
  // (a stale one); otherwise an error. For TCP port 0 the kernel picks a port: see address().
  Status Listen(const SocketAddress& address);
  // Waits up to timeout_ms for a host. Returns nullptr on timeout.
  StatusOr<std::unique_ptr<SocketTransport>> Accept(int timeout_ms);
  // Closes the listening socket and unlinks a Unix socket's path.
  void Close();
  const SocketAddress& address() const { return address_; }

 private:
  SocketAddress address_;
  int fd_ = -1;
};

}  // namespace nacre::drivers
