// SimEndpoint: the simulated rig (firmware and all, with its fault-injecting link) behind a fake USB
// device or serial port. A thread advances the rig's simulated time at `speedup` times the wall clock, as
// `nacre sim` does, so that the host's real transports and timeouts run against it unchanged. The speed-up
// may be changed while it runs (the benchmark brings the rig up fast, then measures in real time). A
// disconnect is the fake device's plug pulled (FakeUsbRig::Unplug, FakeSerialRig::Unplug), not the
// simulator's disconnect_at_s fault, which only the socket server and the in-process link act on.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "sim/rig.h"
#include "tests/devices/fake_usb_rig.h"

namespace nacre::testing {

class SimEndpoint : public DeviceEndpoint {
 public:
  SimEndpoint(sim::RigOptions options, double speedup) : rig_(std::move(options)), speedup_(speedup) {
    thread_ = std::thread([this] {
      auto last = std::chrono::steady_clock::now();
      while (!stop_) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        const auto now = std::chrono::steady_clock::now();
        const double dt = std::chrono::duration<double>(now - last).count();
        last = now;
        std::lock_guard<std::mutex> lock(mu_);
        rig_.Advance(std::min(0.25, dt * speedup_.load()));
      }
    });
  }
  ~SimEndpoint() override {
    stop_ = true;
    thread_.join();
  }
  void FromHost(std::span<const uint8_t> bytes) override {
    std::lock_guard<std::mutex> lock(mu_);
    rig_.Receive(bytes);
  }
  std::vector<uint8_t> ToHost() override {
    std::lock_guard<std::mutex> lock(mu_);
    return rig_.TakeOutput();
  }
  void set_speedup(double speedup) { speedup_ = speedup; }
  // A new connection after a replug: what was in flight on the old one is lost.
  void ResetLink() {
    std::lock_guard<std::mutex> lock(mu_);
    rig_.ResetLink();
  }
  // For the test's reference mount (the rig's sample changer is also reachable by SelectSlot).
  template <typename F>
  auto WithRig(F&& f) {
    std::lock_guard<std::mutex> lock(mu_);
    return f(rig_);
  }

 private:
  std::mutex mu_;
  sim::SimRig rig_;
  std::atomic<double> speedup_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace nacre::testing
