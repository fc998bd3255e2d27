// The rig's built-in configuration: the figures the firmware enforces (soft limits, speeds, collision zone,
// homing, watchdog, lamp and spectrometer limits). On the microcontroller it is a constant in flash; the host
// reads it with GetConfig. docs/firmware.md states and explains every figure.
#pragma once

#include <array>
#include <cstdint>

#include "firmware-host/protocol/messages.h"

namespace nacre::fw {

struct HomingConfig {
  int32_t seek_speed_mdeg_s = 5000;      // fast approach to the switch
  int32_t slow_speed_mdeg_s = 500;       // slow re-approach that latches the edge
  int32_t backoff_mdeg = 2000;           // back off this far after the first hit
  int32_t max_travel_mdeg = 370000;      // a seek longer than this fails (switch broken)
  int32_t post_home_offset_mdeg = 3000;  // after latching, move this far into the soft range
};

struct RigConfig {
  std::array<proto::AxisConfig, proto::kAxisCount> axes{};
  int32_t min_separation_mdeg = 5000;  // forbidden: source/detector directions closer than this
  proto::Pose park;                    // where the watchdog parks the arms (and Home starts from)
  HomingConfig homing;
  int32_t following_error_mdeg = 1000;  // encoder vs setpoint deviation that raises kFollowingError
  uint32_t watchdog_timeout_ms = 5000;
  uint32_t watchdog_min_ms = proto::kWatchdogMinMs;
  uint32_t watchdog_max_ms = proto::kWatchdogMaxMs;
  uint32_t lamp_warmup_ms = 60000;
  uint32_t lamp_fail_debounce_ms = 50;  // LampOk must be false this long before kLampFailure
  int32_t over_temperature_mc = 70000;  // any sensor above this: lamp off, shutter closed, motion stopped
  uint32_t min_integration_us = 100;
  uint32_t max_integration_us = 10000000;
  uint16_t max_averages = 1000;
  uint32_t spectrometer_timeout_margin_us = 100000;  // an exposure later than t + margin is a fault
  uint32_t shutter_settle_us = 20000;                // shutter travel before the first exposure
  int32_t temperature_hysteresis_mc = 5000;          // over-temperature clears below limit - hysteresis
  uint8_t fw_major = 1, fw_minor = 0, fw_patch = 0, hw_revision = 2;
  std::array<char, proto::kModelSize> model{'N', 'A', 'C', 'R', 'E', '-', 'G', 'R', '4'};
};

// The figures of the Nacre gonioreflectometer (docs/firmware.md).
RigConfig DefaultRigConfig();

}  // namespace nacre::fw
