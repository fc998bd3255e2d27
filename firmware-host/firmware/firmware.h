// The rig controller's firmware as it runs on the microcontroller, built for the host: frame decoding and
// command dispatch, homing, coordinated trapezoidal motion with soft limits and the collision zone enforced
// along the whole path, measurement sequencing (shutter, integration, averaging, dark frames), the host
// watchdog and fault reporting. docs/firmware.md describes the behaviour; docs/protocol.md the wire.
//
// Use (the simulator's or the board's main loop):
//   Firmware fw(hal);            // all memory is inside the object: no heap, ever
//   fw.Start(now_us);            // power-on
//   loop: fw.OnBytesReceived(link, bytes) for every chunk a link delivers;
//         fw.Step(now_us) every tick (1 kHz on the board; the simulator may step at any rate)
// Time only comes in through Start/Step (monotonic µs); OnBytesReceived acts at the last Step's time.
// Output goes out through Hal::Transmit, one frame per call, from inside these calls.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware-host/firmware/config.h"
#include "firmware-host/firmware/motion.h"
#include "firmware-host/hal.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"

namespace nacre::fw {

class Firmware {
 public:
  // `hal` must outlive the firmware. `config` is copied.
  explicit Firmware(Hal& hal, const RigConfig& config = DefaultRigConfig());
  Firmware(const Firmware&) = delete;
  Firmware& operator=(const Firmware&) = delete;

  // Power-on: lamp off, shutter closed, axes held where they are, not homed, watchdog armed.
  void Start(uint64_t now_us);
  // Feeds received bytes of one link; complete requests are executed and answered at once.
  void OnBytesReceived(Link link, std::span<const uint8_t> bytes);
  // Advances motion, homing, measurement, watchdog and fault monitoring to `now_us` (monotonic).
  void Step(uint64_t now_us);

  // Read-only views for the simulator and tests (the host sees the same through GetStatus/GetConfig).
  proto::StatusResponse Status() const;
  proto::ConfigResponse Config() const;
  const RigConfig& rig_config() const { return config_; }
  bool all_homed() const { return homed_mask_ == proto::kAllAxesMask; }
  uint32_t faults() const { return faults_; }

 private:
  // Filled in by firmware.cpp; private layout is not part of the interface.
  Hal& hal_;
  RigConfig config_;
  uint32_t faults_ = 0;
  uint8_t homed_mask_ = 0;
};

}  // namespace nacre::fw
