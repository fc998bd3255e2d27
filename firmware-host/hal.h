// The controller's hardware abstraction: everything the firmware (firmware-host/firmware/) knows about the
// board. On the microcontroller it is implemented over registers and DMA; on the host by the simulator
// (sim/) or by a test double (tests/firmware/). The firmware calls it only from Firmware::Step and
// Firmware::OnBytesReceived, on one thread, and never keeps a pointer into buffers passed to it.
//
// Units: axis positions are millidegrees of the axis's own encoder coordinate ("raw": zero wherever the
// encoder powered up; the firmware learns the logical zero by homing). Times are microseconds from the clock
// passed to Firmware::Step. Temperatures in millidegrees Celsius. Counts are spectrometer ADC counts.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware-host/protocol/messages.h"

namespace nacre::fw {

using proto::Axis;
using proto::kAxisCount;
using proto::TemperatureSensor;

// The two links that carry the same framed protocol.
enum class Link : uint8_t { kUsb = 0, kUart = 1 };
inline constexpr int kLinkCount = 2;

class Hal {
 public:
  virtual ~Hal() = default;

  // ---- Motors (closed-loop stepper drivers in position mode) ----
  // Commands the driver's position setpoint (raw mdeg). The firmware updates it every Step along its
  // trapezoidal profile; the driver follows it (an ideal driver is there at once).
  virtual void SetAxisSetpoint(Axis axis, int32_t raw_mdeg) = 0;
  // Encoder position, raw mdeg.
  virtual int32_t ReadAxisEncoder(Axis axis) = 0;
  // Home switch input: true while the axis is at or beyond its switch edge (on the seek side).
  virtual bool HomeSwitch(Axis axis) = 0;
  // Hardware end-of-travel switch (either end): true when tripped. The firmware treats it as a fault.
  virtual bool LimitSwitch(Axis axis) = 0;
  // Driver's stall detection flag (latched by the driver until the next setpoint change).
  virtual bool AxisStalled(Axis axis) = 0;

  // ---- Lamp ----
  virtual void SetLampPower(bool on) = 0;
  virtual void SetShutter(bool open) = 0;
  // Lamp current sense: true when the lamp is powered and drawing current. Meaningless while off.
  virtual bool LampOk() = 0;

  // ---- Spectrometer ----
  virtual uint16_t PixelCount() = 0;                       // at most kMaxPixels
  virtual uint32_t PixelWavelengthPm(uint16_t pixel) = 0;  // calibration, picometres
  virtual uint32_t SaturationCounts() = 0;                 // full-scale ADC count
  // Starts one exposure of `integration_us`; the previous one must be finished (IntegrationReady).
  virtual void StartIntegration(uint32_t integration_us) = 0;
  // True once the exposure started last has finished and its pixels can be read.
  virtual bool IntegrationReady() = 0;
  // Copies PixelCount() counts of the finished exposure into `counts` (counts.size() >= PixelCount()).
  virtual void ReadPixels(std::span<uint32_t> counts) = 0;

  // ---- Board ----
  virtual int32_t ReadTemperatureMc(TemperatureSensor sensor) = 0;
  // Factory serial number, ASCII, NUL-padded.
  virtual std::array<char, proto::kSerialSize> SerialNumber() = 0;

  // ---- Transport ----
  // Queues bytes for transmission on `link`. The board's TX buffers take at least kMaxEncodedFrame bytes per
  // call; the firmware sends one frame per call.
  virtual void Transmit(Link link, std::span<const uint8_t> bytes) = 0;

  // Sample changer (optional hardware): a holder that puts the sample or the white tile in the beam.
  // Boards without one keep these defaults, and the firmware answers SelectSlot with kUnsupported.
  virtual bool HasSampleChanger() { return false; }
  // Moves the slot into the beam; false when the changer failed to reach it.
  virtual bool SelectSlot(proto::SampleSlot slot) { return false; }
};

// The largest spectrometer the firmware supports (fixed buffers are sized by it).
inline constexpr size_t kMaxPixels = 1024;

}  // namespace nacre::fw
