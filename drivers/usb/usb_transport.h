// UsbTransport: the rig over USB — vendor-class interface 0 with one bulk OUT and one bulk IN endpoint
// (docs/rig.md: "Connecting a real rig"). libusb is wrapped here once: every call's result is checked,
// transferred lengths are verified, and each failure becomes a Status that names the libusb error and
// what was being done ("usb 1209:0001 SIM-00001: bulk OUT of 42 bytes: LIBUSB_ERROR_NO_DEVICE (No such
// device (it may have been disconnected))").
//
// Finding the rig: by VID:PID, optionally by serial number (the iSerialNumber string). Hotplug: when the
// platform supports it, arrivals and removals of matching devices are tracked; after an unplug every call
// fails with a clear error, is_connected() turns false, and Open() (or WaitForDevice + Open) reconnects.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "transport/transport.h"

namespace nacre::drivers {

// pid.codes test VID/PID (https://pid.codes/1209/0001/): what the simulated rig enumerates as. A real rig
// ships with its own allocated PID; pass it with --usb VID:PID.
inline constexpr uint16_t kRigUsbVid = 0x1209;
inline constexpr uint16_t kRigUsbPid = 0x0001;

struct UsbDeviceId {
  uint16_t vid = kRigUsbVid;
  uint16_t pid = kRigUsbPid;
  std::string serial;  // empty: the first matching device
};
// Parses "VID:PID[:SERIAL]" with hexadecimal VID and PID, e.g. "1209:0001:SIM-00001".
StatusOr<UsbDeviceId> ParseUsbDeviceId(const std::string& text);

struct UsbDeviceInfo {
  uint16_t vid = 0, pid = 0;
  uint8_t bus = 0, address = 0;
  std::string serial, manufacturer, product;
};
// Every USB device with this VID:PID (pid 0 matches any product of the vendor).
StatusOr<std::vector<UsbDeviceInfo>> ListUsbDevices(uint16_t vid, uint16_t pid);

struct UsbOptions {
  int interface_number = 0;
  int transfer_timeout_ms = 1000;  // a Write's limit when the caller's is larger
};

class UsbTransport final : public Transport {
 public:
  explicit UsbTransport(UsbDeviceId id, UsbOptions options = {});
  ~UsbTransport() override;
  UsbTransport(const UsbTransport&) = delete;
  UsbTransport& operator=(const UsbTransport&) = delete;

  Status Open() override;
  void Close() override;
  bool is_connected() const override;
  StatusOr<size_t> Read(std::span<uint8_t> buffer, int timeout_ms) override;
  Status Write(std::span<const uint8_t> bytes, int timeout_ms) override;
  std::string name() const override;

  // Waits up to timeout_ms for a matching device to be present (hotplug events where supported,
  // otherwise polling the bus); true when one is.
  bool WaitForDevice(int timeout_ms);
  // Hotplug notifications seen so far (arrivals and removals of matching devices).
  int arrivals() const;
  int removals() const;
  bool hotplug_supported() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;  // hides libusb from users of this header
};

}  // namespace nacre::drivers
