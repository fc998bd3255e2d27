// Transport: the byte stream between the host and the rig's controller, whatever carries it. The protocol
// client (client.h) sees only this interface; backends are a socket (Unix or TCP on loopback, for the
// simulated rig: socket_transport.h), USB bulk endpoints (libusb: usb/usb_transport.h) and a serial port
// (libserialport). The simulator's in-process link (sim/sim_link.h) implements it too.
//
// Contract for every backend:
//   - Open() connects (again, after a disconnect: reconnecting is Close() then Open()).
//   - Read() waits at most timeout_ms for the first byte, then returns what is already available (never
//     blocks longer); 0 bytes means the timeout passed. An error means the link is gone; is_connected()
//     is then false until the next successful Open().
//   - Write() sends all the bytes or fails (timeout, link gone); a partial write is an error.
//   - NowUs() is the clock that Read()'s timeout counts in: the steady wall clock, or for the in-process
//     simulator its simulated time. The client measures round trips with it (adaptive timeouts, client.h).
//   - No method throws; none is thread-safe (one owner at a time).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "base/status.h"

namespace nacre::drivers {

class Transport {
 public:
  virtual ~Transport() = default;

  virtual Status Open() = 0;
  virtual void Close() = 0;
  virtual bool is_connected() const = 0;
  virtual StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) = 0;
  virtual Status Write(std::span<const uint8_t> bytes, int timeout_ms) = 0;
  // Where it goes, for messages: "unix:/run/nacre/rig.sock", "tcp:127.0.0.1:5025".
  virtual std::string name() const = 0;
  // Microseconds on the clock that Read() waits in (see above); only differences are meaningful.
  virtual int64_t NowUs() const;
};

// Microseconds on the steady wall clock: Transport::NowUs unless a transport keeps its own time, and the
// client's measure of how long a Read really took.
int64_t SteadyNowUs();

// Opens a transport from an address: "unix:PATH", "tcp:127.0.0.1:PORT" (or "tcp:localhost:PORT"), or a
// bare PATH (a Unix socket). The transport is returned connected.
StatusOr<std::unique_ptr<Transport>> OpenTransport(const std::string& address);

}  // namespace nacre::drivers
