// SerialTransport: the rig over a serial port (the controller's UART, or its USB CDC-ACM function) through
// libserialport. libserialport is wrapped here once: each failure becomes a Status naming the port, what
// was being done and libserialport's own message.
//
// Ports are opened by name ("/dev/ttyACM0") or by the USB serial number of the adapter or the rig
// ("serial:SIM-00001"), so that a rig is found again after it re-enumerates under another name.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transport/transport.h"

namespace nacre::drivers {

enum class FlowControl { kNone, kRtsCts, kXonXoff };
std::string ToString(FlowControl f);
StatusOr<FlowControl> FlowControlFromString(const std::string& s);

struct SerialOptions {
  int baud = 1000000;  // the firmware's UART default (docs/firmware.md)
  int data_bits = 8;
  char parity = 'N';  // N, E or O
  int stop_bits = 1;
  FlowControl flow = FlowControl::kNone;
};
// Parses "BAUD[,8N1][,rtscts|xonxoff|none]", e.g. "921600,8N1,rtscts".
StatusOr<SerialOptions> ParseSerialOptions(const std::string& text);

struct SerialPortInfo {
  std::string name;         // /dev/ttyACM0
  std::string description;  // libserialport's description
  bool usb = false;
  uint16_t vid = 0, pid = 0;
  std::string serial, manufacturer, product;
};
StatusOr<std::vector<SerialPortInfo>> ListSerialPorts();

class SerialTransport final : public Transport {
 public:
  // `port` is a device name, or "serial:SERIALNUMBER" to find a USB serial device by its serial number.
  SerialTransport(std::string port, SerialOptions options = {});
  ~SerialTransport() override;
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  Status Open() override;
  void Close() override;
  bool is_connected() const override;
  StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) override;
  Status Write(std::span<const uint8_t> bytes, int timeout_ms) override;
  std::string name() const override;

  // The device name actually opened (after a serial-number lookup).
  const std::string& resolved_name() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nacre::drivers
