// FakeSerialRig: a USB CDC-ACM serial port (/dev/ttyACM0 with USB parent attributes: VID:PID 1209:0001 and
// a serial number) in a umockdev testbed, backed by a real pseudo-terminal, so that the real
// libserialport code lists, opens and configures it. The modem-line ioctls (TIOCM*), which a pty rejects,
// are answered here; every other ioctl goes to the real pty. A thread moves bytes between the pty's
// master side and a DeviceEndpoint.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "tests/devices/fake_usb_rig.h"  // DeviceEndpoint

namespace nacre::testing {

class FakeSerialRig {
 public:
  FakeSerialRig(std::shared_ptr<DeviceEndpoint> endpoint, std::string serial);
  ~FakeSerialRig();
  FakeSerialRig(const FakeSerialRig&) = delete;
  FakeSerialRig& operator=(const FakeSerialRig&) = delete;

  const std::string& devnode() const { return devnode_; }
  // The USB cable pulled: the port's device node and sysfs entries go, and the pty behind the host's open
  // descriptor is hung up, so that reads and writes on it fail (as on a real ttyACM whose device left).
  void Unplug();
  // Plugged in again: the same port name and USB attributes, on a new pty.
  void Plug();
  bool plugged() const { return plugged_; }
  size_t bytes_from_host() const { return from_host_; }

  struct Impl;

 private:
  void Pump();
  void Add();
  std::unique_ptr<Impl> impl_;
  std::shared_ptr<DeviceEndpoint> endpoint_;
  std::string devnode_ = "/dev/ttyACM0";
  std::atomic<bool> stop_{false};
  std::atomic<size_t> from_host_{0};
  std::atomic<bool> plugged_{false};
  std::string serial_;
  std::thread pump_;
};

}  // namespace nacre::testing
