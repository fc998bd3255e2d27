// Error codes and fault bits of the rig protocol: every way a frame, a request or the rig itself can fail
// has one integer code here, shared by the firmware and the host drivers. docs/protocol.md has the table
// with what each code means and what the host should do about it.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace nacre::proto {

// Wire type: uint16. Codes are grouped by their high byte (0x01 framing, 0x02 payload, 0x03 command,
// 0x04 device); never renumber, only add.
enum class ErrorCode : uint16_t {
  kOk = 0x0000,
  // Framing (reported by FrameDecoder; the frame is dropped and the stream resynchronises at the next 0x00).
  kFrameCrc = 0x0101,          // CRC-32 mismatch.
  kFrameTooShort = 0x0102,     // Fewer bytes than header + CRC.
  kFrameLength = 0x0103,       // Length field disagrees with the bytes received.
  kFrameOversized = 0x0104,    // More than kMaxEncodedFrame bytes before a delimiter.
  kFrameCobs = 0x0105,         // COBS code byte points past the end of the frame.
  kFrameUnknownType = 0x0106,  // CRC is good but the message type is not known: answered with an Error.
  kFrameFlags = 0x0107,        // Reserved flag bits set, or a host sent a response/event.
  // Payload (the frame is good; its payload is not).
  kPayloadLength = 0x0201,  // Payload size is wrong for the message type.
  kPayloadValue = 0x0202,   // A field is out of range; ErrorResponse.detail = field index (docs).
  // Command (the request is well formed but cannot be executed now).
  kNotHomed = 0x0301,       // MoveTo before a successful Home.
  kBusy = 0x0302,           // Axes moving / a measurement running.
  kOutOfLimits = 0x0303,    // Target outside the soft limits; detail = axis index.
  kForbiddenZone = 0x0304,  // Target or path enters the collision/shadow zone; detail = path fraction in ppm.
  kFaultActive = 0x0305,    // A latched fault blocks this command; detail = fault bits.
  kLampNotReady = 0x0306,   // Light measurement while the lamp is off, warming up or failed.
  kUnsupported = 0x0307,    // Request known but not supported by this device (see capabilities).
  kAborted = 0x0308,        // Result of a motion/measurement ended by Abort or a fault.
  kStopped = 0x0309,        // Result of a motion ended by Stop before reaching its target.
  // Device (results carried by MotionDone / MeasurementDone / Fault).
  kSpectrometerTimeout = 0x0401,
  kHomingFailed = 0x0402,
  kStall = 0x0403,
  kLimitSwitch = 0x0404,
  kLampFailure = 0x0405,
  kOverTemperature = 0x0406,
  kWatchdog = 0x0407,
  kParkBlocked = 0x0408,
  kFollowingError = 0x0409,
};

// The detail of a kBusy answer (docs/protocol.md): what the rig is busy with. kBusyLinkInUse: a rig (or
// simulator) whose link is held by another host answers the newcomer's first request with it and closes
// that connection.
inline constexpr uint32_t kBusyMotion = 1;
inline constexpr uint32_t kBusyMeasurement = 2;
inline constexpr uint32_t kBusyLinkInUse = 3;

// "kFrameCrc" -> "frame_crc" style names, for logs and the command line.
std::string_view ToString(ErrorCode code);
std::optional<ErrorCode> ErrorCodeFromString(std::string_view name);
// True when `raw` is one of the codes above (the decoder of an ErrorResponse checks it).
bool IsKnownErrorCode(uint16_t raw);

// Fault bits (wire type uint32). A fault latches when it occurs, is reported once as a Fault event and stays
// in Status.faults until ClearFaults clears it and its cause has gone.
namespace fault {
inline constexpr uint32_t kStallAxis0 = 1u << 0;  // bits 0..3: stall of axis 0..3
inline constexpr uint32_t kLimitAxis0 = 1u << 4;  // bits 4..7: hardware limit switch of axis 0..3
inline constexpr uint32_t kLampFailure = 1u << 8;
inline constexpr uint32_t kOverTemperature = 1u << 9;
inline constexpr uint32_t kWatchdog = 1u << 10;
inline constexpr uint32_t kHomingFailed = 1u << 11;
inline constexpr uint32_t kSpectrometer = 1u << 12;
inline constexpr uint32_t kParkBlocked = 1u << 13;
inline constexpr uint32_t kFollowingError = 1u << 14;
inline constexpr uint32_t kAll = (1u << 15) - 1;
// Faults that stop all motion and refuse new moves until cleared.
inline constexpr uint32_t kMotionBlocking = 0xFFu | kHomingFailed | kFollowingError | kOverTemperature;
constexpr uint32_t StallAxis(int axis) { return kStallAxis0 << axis; }
constexpr uint32_t LimitAxis(int axis) { return kLimitAxis0 << axis; }
}  // namespace fault

}  // namespace nacre::proto
