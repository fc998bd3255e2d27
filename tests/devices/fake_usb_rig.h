// FakeUsbRig: a USB device in a umockdev testbed that enumerates like the rig's controller (VID:PID
// 1209:0001, vendor-class interface 0 with bulk OUT 0x01 and bulk IN 0x81, string descriptors with the
// serial number) and answers the real libusb's URBs from inside the test process: bytes the host sends
// on bulk OUT go to a DeviceEndpoint, and the endpoint's bytes come back on bulk IN.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

namespace nacre::testing {

// The device behind a fake link: receives the host's bytes, produces bytes for the host.
class DeviceEndpoint {
 public:
  virtual ~DeviceEndpoint() = default;
  virtual void FromHost(std::span<const uint8_t> bytes) = 0;
  // Bytes ready for the host now (may be empty).
  virtual std::vector<uint8_t> ToHost() = 0;
};

// Sends every byte back (what a loopback adapter does).
class EchoEndpoint : public DeviceEndpoint {
 public:
  void FromHost(std::span<const uint8_t> bytes) override {
    std::lock_guard<std::mutex> lock(mu_);
    out_.insert(out_.end(), bytes.begin(), bytes.end());
  }
  std::vector<uint8_t> ToHost() override {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<uint8_t> v(out_.begin(), out_.end());
    out_.clear();
    return v;
  }

 private:
  std::mutex mu_;
  std::deque<uint8_t> out_;
};

class FakeUsbRig {
 public:
  // Creates the testbed and plugs the device in (bus 1, address `address`).
  FakeUsbRig(std::shared_ptr<DeviceEndpoint> endpoint, std::string serial, int address = 2);
  ~FakeUsbRig();
  FakeUsbRig(const FakeUsbRig&) = delete;
  FakeUsbRig& operator=(const FakeUsbRig&) = delete;

  void Unplug();  // removes the device (hotplug "remove"); outstanding URBs fail with ENODEV
  void Plug();    // adds it again
  bool plugged() const { return plugged_; }

  // Statistics, for assertions.
  size_t out_bytes() const;
  size_t in_bytes() const;
  size_t discarded_urbs() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  bool plugged_ = false;
};

}  // namespace nacre::testing
