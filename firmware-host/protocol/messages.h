// Messages of the rig protocol: types, payload structs and their codec (encode a struct into a payload,
// decode a payload into a struct). Shared by the firmware and the host drivers; the payload layouts below
// are the reference, docs/protocol.md shows them as tables. Wire units: units.h.
//
// Request/response: the host sends a request with flags 0 and its own sequence number; the device answers
// with exactly one frame of the same type and seq and kFlagResponse set (or an ErrorResponse, type kError).
// Events (kFlagEvent) carry the device's own event counter as seq.
//
//   type  request                    -> response
//   0x01  Identify {}                -> IdentifyResponse
//   0x02  Ping {nonce}               -> PingResponse            (also the host's heartbeat)
//   0x03  GetStatus {}               -> StatusResponse
//   0x04  GetConfig {}               -> ConfigResponse
//   0x05  GetWavelengths {first,n}   -> WavelengthsResponse
//   0x10  Home {axis_mask}           -> MotionAccepted, later event MotionDone
//   0x11  MoveTo {pose}              -> MotionAccepted, later event MotionDone
//   0x12  Stop {}                    -> Ack (decelerate along the path; cancels a measurement)
//   0x13  Abort {}                   -> Ack (halt now, shutter closed, measurement cancelled)
//   0x20  SetShutter {open}          -> Ack
//   0x21  SetLamp {on}               -> Ack
//   0x22  Measure {t, averages, dark}-> MeasureAccepted, later events SpectrumChunk..., MeasurementDone
//   0x23  SelectSlot {slot}          -> Ack (sample changer: the sample or the white tile in the beam)
//   0x24  ReadSpectrum {id,first,n}  -> SpectrumChunk payload (re-read part of the last spectrum)
//   0x30  ClearFaults {mask}         -> ClearFaultsResponse
//   0x31  SetWatchdog {timeout_ms}   -> Ack
//   0x40  event MotionDone   0x41 event Fault   0x42 event SpectrumChunk   0x43 event MeasurementDone
//   0x7F  ErrorResponse (response to any request that failed)
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "firmware-host/protocol/errors.h"
#include "firmware-host/protocol/frame.h"

namespace nacre::proto {

inline constexpr uint16_t kProtocolVersion = 1;

enum class MessageType : uint8_t {
  kIdentify = 0x01,
  kPing = 0x02,
  kGetStatus = 0x03,
  kGetConfig = 0x04,
  kGetWavelengths = 0x05,
  kHome = 0x10,
  kMoveTo = 0x11,
  kStop = 0x12,
  kAbort = 0x13,
  kSetShutter = 0x20,
  kSetLamp = 0x21,
  kMeasure = 0x22,
  kSelectSlot = 0x23,
  kReadSpectrum = 0x24,
  kClearFaults = 0x30,
  kSetWatchdog = 0x31,
  kMotionDone = 0x40,
  kFault = 0x41,
  kSpectrumChunk = 0x42,
  kMeasurementDone = 0x43,
  kError = 0x7F,
};
std::string_view ToString(MessageType type);
std::optional<MessageType> MessageTypeFromString(std::string_view name);
bool IsKnownMessageType(uint8_t raw);
bool IsRequestType(MessageType type);  // 0x01..0x3F
bool IsEventType(MessageType type);    // 0x40..0x5F

// The four axes, in wire order everywhere a Pose or per-axis array appears.
enum class Axis : uint8_t {
  kSourceZenith = 0,
  kSourceAzimuth = 1,
  kDetectorZenith = 2,
  kDetectorAzimuth = 3
};
inline constexpr int kAxisCount = 4;
inline constexpr uint8_t kAllAxesMask = 0x0F;
std::string_view ToString(Axis axis);

// (θi, φi, θo, φo) in millidegrees, indexed by Axis. Wire: 4 x int32.
struct Pose {
  std::array<int32_t, kAxisCount> mdeg{};
  int32_t& operator[](Axis a) { return mdeg[static_cast<size_t>(a)]; }
  int32_t operator[](Axis a) const { return mdeg[static_cast<size_t>(a)]; }
  static Pose FromDeg(double theta_i, double phi_i, double theta_o, double phi_o);
  bool operator==(const Pose&) const = default;
};

// ---- Requests ------------------------------------------------------------------------------------------
struct IdentifyRequest {  // payload: empty
  static constexpr MessageType kType = MessageType::kIdentify;
  bool operator==(const IdentifyRequest&) const = default;
};
struct PingRequest {  // payload: u32 nonce
  static constexpr MessageType kType = MessageType::kPing;
  uint32_t nonce = 0;
  bool operator==(const PingRequest&) const = default;
};
struct GetStatusRequest {  // payload: empty
  static constexpr MessageType kType = MessageType::kGetStatus;
  bool operator==(const GetStatusRequest&) const = default;
};
struct GetConfigRequest {  // payload: empty
  static constexpr MessageType kType = MessageType::kGetConfig;
  bool operator==(const GetConfigRequest&) const = default;
};
inline constexpr size_t kMaxWavelengthsPerFrame = (kMaxPayload - 4) / 4;  // 255
struct GetWavelengthsRequest {  // payload: u16 first_pixel, u16 count (1..kMaxWavelengthsPerFrame)
  static constexpr MessageType kType = MessageType::kGetWavelengths;
  uint16_t first_pixel = 0;
  uint16_t count = 0;
  bool operator==(const GetWavelengthsRequest&) const = default;
};
struct HomeRequest {  // payload: u8 axis_mask (this firmware homes all axes: kAllAxesMask, or 0 meaning all)
  static constexpr MessageType kType = MessageType::kHome;
  uint8_t axis_mask = kAllAxesMask;
  bool operator==(const HomeRequest&) const = default;
};
struct MoveToRequest {  // payload: Pose target (4 x i32 mdeg)
  static constexpr MessageType kType = MessageType::kMoveTo;
  Pose target;
  bool operator==(const MoveToRequest&) const = default;
};
struct StopRequest {  // payload: empty
  static constexpr MessageType kType = MessageType::kStop;
  bool operator==(const StopRequest&) const = default;
};
struct AbortRequest {  // payload: empty
  static constexpr MessageType kType = MessageType::kAbort;
  bool operator==(const AbortRequest&) const = default;
};
struct SetShutterRequest {  // payload: u8 open (0 or 1)
  static constexpr MessageType kType = MessageType::kSetShutter;
  bool open = false;
  bool operator==(const SetShutterRequest&) const = default;
};
struct SetLampRequest {  // payload: u8 on (0 or 1)
  static constexpr MessageType kType = MessageType::kSetLamp;
  bool on = false;
  bool operator==(const SetLampRequest&) const = default;
};
inline constexpr uint8_t kMeasureFlagDark = 1u << 0;
struct MeasureRequest {  // payload: u32 integration_us, u16 averages, u8 flags (bit 0 dark), u8 reserved 0
  static constexpr MessageType kType = MessageType::kMeasure;
  uint32_t integration_us = 0;
  uint16_t averages = 1;
  bool dark = false;  // true: shutter kept closed for the whole measurement
  bool operator==(const MeasureRequest&) const = default;
};
// Which holder slot is in the beam (rigs with a sample changer, capability kCapSampleChanger).
enum class SampleSlot : uint8_t { kSample = 0, kWhiteTile = 1 };
std::string_view ToString(SampleSlot s);
struct SelectSlotRequest {  // payload: u8 slot (0 sample, 1 white tile). Refused while moving or measuring.
  static constexpr MessageType kType = MessageType::kSelectSlot;
  SampleSlot slot = SampleSlot::kSample;
  bool operator==(const SelectSlotRequest&) const = default;
};
// Re-reads pixels [first_pixel, first_pixel + count) of the last finished measurement, which the
// firmware keeps until the next Measure. The answer has the SpectrumChunk payload layout. As a request
// it is retried like any other, so the host recovers chunks lost on a noisy link piece by piece
// (a small count keeps each answer short, hence likely to arrive whole).
struct ReadSpectrumRequest {  // payload: u32 measurement_id, u16 first_pixel, u16 count
                              // (1..kMaxPixelsPerChunk)
  static constexpr MessageType kType = MessageType::kReadSpectrum;
  uint32_t measurement_id = 0;
  uint16_t first_pixel = 0;
  uint16_t count = 0;
  bool operator==(const ReadSpectrumRequest&) const = default;
};
struct ClearFaultsRequest {  // payload: u32 mask of fault bits to clear
  static constexpr MessageType kType = MessageType::kClearFaults;
  uint32_t mask = fault::kAll;
  bool operator==(const ClearFaultsRequest&) const = default;
};
// The range a SetWatchdog may ask for (docs/protocol.md); a rig may allow less, never more.
inline constexpr uint32_t kWatchdogMinMs = 200;
inline constexpr uint32_t kWatchdogMaxMs = 600000;
struct SetWatchdogRequest {  // payload: u32 timeout_ms (in [kWatchdogMinMs, kWatchdogMaxMs]; never disables)
  static constexpr MessageType kType = MessageType::kSetWatchdog;
  uint32_t timeout_ms = 0;
  bool operator==(const SetWatchdogRequest&) const = default;
};

// ---- Responses -----------------------------------------------------------------------------------------
inline constexpr uint32_t kCapUsb = 1u << 0;
inline constexpr uint32_t kCapUart = 1u << 1;
inline constexpr uint32_t kCapShutter = 1u << 2;
inline constexpr uint32_t kCapLampControl = 1u << 3;
inline constexpr uint32_t kCapDarkMeasure = 1u << 4;
inline constexpr uint32_t kCapTemperatures = 1u << 5;
inline constexpr uint32_t kCapWatchdogConfig = 1u << 6;
inline constexpr uint32_t kCapCollisionGuard = 1u << 7;
inline constexpr uint32_t kCapSampleChanger = 1u << 8;  // SelectSlot is supported
inline constexpr uint32_t kCapReadSpectrum = 1u << 9;   // ReadSpectrum is supported
inline constexpr size_t kSerialSize = 16;
inline constexpr size_t kModelSize = 16;

struct IdentifyResponse {
  // payload: u16 protocol_version, u8 fw_major, u8 fw_minor, u8 fw_patch, u8 hw_revision,
  //          char serial[16] (ASCII, NUL-padded), char model[16], u32 capabilities, u16 max_payload,
  //          u16 pixel_count                                                                    (46 bytes)
  uint16_t protocol_version = kProtocolVersion;
  uint8_t fw_major = 0, fw_minor = 0, fw_patch = 0, hw_revision = 0;
  std::array<char, kSerialSize> serial{};
  std::array<char, kModelSize> model{};
  uint32_t capabilities = 0;
  uint16_t max_payload = kMaxPayload;
  uint16_t pixel_count = 0;
  bool operator==(const IdentifyResponse&) const = default;
};
struct PingResponse {  // payload: u32 nonce, u64 uptime_us
  uint32_t nonce = 0;
  uint64_t uptime_us = 0;
  bool operator==(const PingResponse&) const = default;
};

enum class MotionState : uint8_t { kIdle = 0, kMoving = 1, kHoming = 2, kStopping = 3, kParking = 4 };
enum class MeasurementState : uint8_t { kIdle = 0, kIntegrating = 1 };
enum class LampState : uint8_t { kOff = 0, kWarmingUp = 1, kReady = 2, kFailed = 3 };
std::string_view ToString(MotionState s);
std::string_view ToString(MeasurementState s);
std::string_view ToString(LampState s);

inline constexpr int kTemperatureCount = 4;
enum class TemperatureSensor : uint8_t {
  kLampHousing = 0,
  kSpectrometer = 1,
  kController = 2,
  kMotorDrivers = 3
};
std::string_view ToString(TemperatureSensor s);

struct StatusResponse {
  // payload: u64 uptime_us, Pose position, Pose target, u8 moving_mask, u8 homed_mask, u8 motion_state,
  //          u8 measurement_state, u32 faults, u8 lamp_state, u8 shutter_open, u16 reserved 0, u32
  //          lamp_on_ms, i32 temperature_mc[4], u32 watchdog_timeout_ms, u32 rx_frames, u32 rx_errors, u32
  //          duplicates                                                                     (88 bytes)
  uint64_t uptime_us = 0;
  Pose position;  // encoder positions; meaningful per axis only when its homed bit is set
  Pose target;
  uint8_t moving_mask = 0;
  uint8_t homed_mask = 0;
  MotionState motion_state = MotionState::kIdle;
  MeasurementState measurement_state = MeasurementState::kIdle;
  uint32_t faults = 0;
  LampState lamp_state = LampState::kOff;
  bool shutter_open = false;
  uint32_t lamp_on_ms = 0;  // since the lamp was switched on (saturates), 0 when off
  std::array<int32_t, kTemperatureCount> temperature_mc{};
  uint32_t watchdog_timeout_ms = 0;
  uint32_t rx_frames = 0;
  uint32_t rx_errors = 0;
  uint32_t duplicates = 0;  // retried requests answered from the replay cache
  bool operator==(const StatusResponse&) const = default;
};

struct AxisConfig {
  // wire: i32 min_mdeg, i32 max_mdeg, i32 max_speed_mdeg_s, i32 accel_mdeg_s2, i32 home_switch_mdeg,
  //       i8 home_direction (-1 or +1), 3 bytes reserved 0                                      (24 bytes)
  int32_t min_mdeg = 0;
  int32_t max_mdeg = 0;
  int32_t max_speed_mdeg_s = 0;
  int32_t accel_mdeg_s2 = 0;
  int32_t home_switch_mdeg = 0;  // logical position of the home switch edge
  int8_t home_direction = -1;    // direction of travel that seeks the switch
  bool operator==(const AxisConfig&) const = default;
};
struct ConfigResponse {
  // payload: AxisConfig axes[4], i32 min_separation_mdeg, Pose park, u16 pixel_count, u16 max_averages,
  //          u32 saturation_counts, u32 min_integration_us, u32 max_integration_us, u32 watchdog_timeout_ms,
  //          u32 lamp_warmup_ms, i32 over_temperature_mc, u32 wavelength_first_pm,
  //          u32 wavelength_last_pm                                                            (152 bytes)
  std::array<AxisConfig, kAxisCount> axes{};
  int32_t min_separation_mdeg = 0;
  Pose park;
  uint16_t pixel_count = 0;
  uint16_t max_averages = 0;
  uint32_t saturation_counts = 0;
  uint32_t min_integration_us = 0;
  uint32_t max_integration_us = 0;
  uint32_t watchdog_timeout_ms = 0;
  uint32_t lamp_warmup_ms = 0;
  int32_t over_temperature_mc = 0;
  uint32_t wavelength_first_pm = 0;
  uint32_t wavelength_last_pm = 0;
  bool operator==(const ConfigResponse&) const = default;
};
struct WavelengthsResponse {  // payload: u16 first_pixel, u16 count, u32 wavelength_pm[count]
  uint16_t first_pixel = 0;
  uint16_t count = 0;
  std::array<uint32_t, kMaxWavelengthsPerFrame> wavelength_pm{};
  bool operator==(const WavelengthsResponse& o) const;  // compares the first `count` entries only
};
struct MotionAccepted {  // payload: u32 motion_id, u32 expected_duration_us (0 when not known, e.g. homing)
  uint32_t motion_id = 0;
  uint32_t expected_duration_us = 0;
  bool operator==(const MotionAccepted&) const = default;
};
struct MeasureAccepted {  // payload: u32 measurement_id, u32 expected_duration_us
  uint32_t measurement_id = 0;
  uint32_t expected_duration_us = 0;
  bool operator==(const MeasureAccepted&) const = default;
};
struct AckResponse {  // payload: empty (Stop, Abort, SetShutter, SetLamp, SetWatchdog)
  bool operator==(const AckResponse&) const = default;
};
struct ClearFaultsResponse {  // payload: u32 faults still latched (cause still present)
  uint32_t remaining = 0;
  bool operator==(const ClearFaultsResponse&) const = default;
};
struct ErrorResponse {  // type kError. payload: u16 code, u8 request_type, u8 reserved 0, u32 detail
  static constexpr MessageType kType = MessageType::kError;
  ErrorCode code = ErrorCode::kOk;
  uint8_t request_type = 0;
  uint32_t detail = 0;  // code-specific (field index, axis, fault bits, path fraction): docs/protocol.md
  bool operator==(const ErrorResponse&) const = default;
};

// ---- Events --------------------------------------------------------------------------------------------
enum class MotionKind : uint8_t { kMove = 0, kHome = 1, kPark = 2 };
std::string_view ToString(MotionKind k);

struct MotionDoneEvent {  // payload: u32 motion_id, u8 kind, u8 reserved 0, u16 result (ErrorCode), Pose
                          // position
  static constexpr MessageType kType = MessageType::kMotionDone;
  uint32_t motion_id = 0;
  MotionKind kind = MotionKind::kMove;
  ErrorCode result = ErrorCode::kOk;  // kOk, kStopped, kAborted, kStall, kLimitSwitch, kHomingFailed, ...
  Pose position;
  bool operator==(const MotionDoneEvent&) const = default;
};
inline constexpr uint8_t kNoAxis = 0xFF;
struct FaultEvent {  // payload: u32 raised, u32 active, u16 code, u8 axis (0xFF: none), u8 reserved 0, u64
                     // time_us
  static constexpr MessageType kType = MessageType::kFault;
  uint32_t raised = 0;  // bits newly latched by this event
  uint32_t active = 0;  // all latched bits after it
  ErrorCode code = ErrorCode::kOk;
  uint8_t axis = kNoAxis;
  uint64_t time_us = 0;
  bool operator==(const FaultEvent&) const = default;
};
inline constexpr size_t kSpectrumChunkHeader = 12;
inline constexpr size_t kMaxPixelsPerChunk = (kMaxPayload - kSpectrumChunkHeader) / 4;  // 253
struct SpectrumChunkEvent {
  // payload: u32 measurement_id, u16 total_pixels, u16 first_pixel, u16 count, u16 reserved 0,
  //          u32 counts[count] (summed over the measurement's averages)
  static constexpr MessageType kType = MessageType::kSpectrumChunk;
  uint32_t measurement_id = 0;
  uint16_t total_pixels = 0;
  uint16_t first_pixel = 0;
  uint16_t count = 0;
  std::array<uint32_t, kMaxPixelsPerChunk> counts{};
  bool operator==(const SpectrumChunkEvent& o) const;  // compares the first `count` entries only
};
struct MeasurementDoneEvent {
  // payload: u32 measurement_id, u16 result, u8 dark, u8 reserved 0, u32 integration_us, u16 averages,
  //          u16 saturated_pixels, u64 start_us, u64 end_us, u32 peak_counts, i32 spectrometer_temp_mc (40
  //          bytes)
  static constexpr MessageType kType = MessageType::kMeasurementDone;
  uint32_t measurement_id = 0;
  ErrorCode result = ErrorCode::kOk;  // kOk: all chunks were sent before this event
  bool dark = false;
  uint32_t integration_us = 0;
  uint16_t averages = 0;
  uint16_t saturated_pixels = 0;  // pixels at the saturation level in at least one average
  uint64_t start_us = 0;
  uint64_t end_us = 0;
  uint32_t peak_counts = 0;  // largest single-read count of any pixel
  int32_t spectrometer_temp_mc = 0;
  bool operator==(const MeasurementDoneEvent&) const = default;
};

// ---- Codec ---------------------------------------------------------------------------------------------
// EncodePayload writes the payload bytes of `m` into `out` and returns their number (0 when `out` is too
// small or a count field exceeds its array). DecodePayload checks size and field ranges and returns kOk,
// kPayloadLength or kPayloadValue; *m is only valid on kOk. On kPayloadValue, *bad_offset (if given) is the
// byte offset of the offending field; on kPayloadLength it is the expected size (for variable payloads, the
// size implied by the count field).
#define NACRE_PROTO_CODEC(T)                                \
  size_t EncodePayload(const T& m, std::span<uint8_t> out); \
  ErrorCode DecodePayload(std::span<const uint8_t> in, T* m, uint32_t* bad_offset = nullptr);
NACRE_PROTO_CODEC(IdentifyRequest)
NACRE_PROTO_CODEC(PingRequest)
NACRE_PROTO_CODEC(GetStatusRequest)
NACRE_PROTO_CODEC(GetConfigRequest)
NACRE_PROTO_CODEC(GetWavelengthsRequest)
NACRE_PROTO_CODEC(HomeRequest)
NACRE_PROTO_CODEC(MoveToRequest)
NACRE_PROTO_CODEC(StopRequest)
NACRE_PROTO_CODEC(AbortRequest)
NACRE_PROTO_CODEC(SetShutterRequest)
NACRE_PROTO_CODEC(SetLampRequest)
NACRE_PROTO_CODEC(MeasureRequest)
NACRE_PROTO_CODEC(ClearFaultsRequest)
NACRE_PROTO_CODEC(SetWatchdogRequest)
NACRE_PROTO_CODEC(IdentifyResponse)
NACRE_PROTO_CODEC(PingResponse)
NACRE_PROTO_CODEC(StatusResponse)
NACRE_PROTO_CODEC(ConfigResponse)
NACRE_PROTO_CODEC(WavelengthsResponse)
NACRE_PROTO_CODEC(MotionAccepted)
NACRE_PROTO_CODEC(MeasureAccepted)
NACRE_PROTO_CODEC(AckResponse)
NACRE_PROTO_CODEC(ClearFaultsResponse)
NACRE_PROTO_CODEC(ErrorResponse)
NACRE_PROTO_CODEC(MotionDoneEvent)
NACRE_PROTO_CODEC(FaultEvent)
NACRE_PROTO_CODEC(SpectrumChunkEvent)
NACRE_PROTO_CODEC(SelectSlotRequest)
NACRE_PROTO_CODEC(ReadSpectrumRequest)
NACRE_PROTO_CODEC(MeasurementDoneEvent)
#undef NACRE_PROTO_CODEC

// True for messages whose payload is empty by layout.
template <typename M>
constexpr bool IsEmptyPayload(const M&) {
  return false;
}
constexpr bool IsEmptyPayload(const IdentifyRequest&) { return true; }
constexpr bool IsEmptyPayload(const GetStatusRequest&) { return true; }
constexpr bool IsEmptyPayload(const GetConfigRequest&) { return true; }
constexpr bool IsEmptyPayload(const StopRequest&) { return true; }
constexpr bool IsEmptyPayload(const AbortRequest&) { return true; }
constexpr bool IsEmptyPayload(const AckResponse&) { return true; }

// Whole frames (COBS + delimiter) from a message; each returns bytes written into `out` (kMaxEncodedFrame
// always suffices) or 0 on failure. The payload is built in a kMaxPayload stack buffer.
template <typename M>
size_t EncodeMessageFrame(uint8_t type, uint8_t flags, uint16_t seq, const M& m, std::span<uint8_t> out) {
  std::array<uint8_t, kMaxPayload> payload;
  const size_t n = EncodePayload(m, std::span<uint8_t>(payload));
  // Every message with a non-empty layout encodes at least one byte; a 0 from those means failure.
  if (n == 0 && !IsEmptyPayload(m)) return 0;
  return EncodeFrame(FrameHeader{type, flags, seq}, std::span<const uint8_t>(payload.data(), n), out);
}
// A request: type M::kType, flags 0.
template <typename M>
size_t EncodeRequest(const M& m, uint16_t seq, std::span<uint8_t> out) {
  return EncodeMessageFrame(static_cast<uint8_t>(M::kType), 0, seq, m, out);
}
// A response to a request of `request_type` (ErrorResponse always goes out as type kError).
template <typename M>
size_t EncodeResponse(MessageType request_type, uint16_t seq, const M& m, std::span<uint8_t> out) {
  return EncodeMessageFrame(static_cast<uint8_t>(request_type), kFlagResponse, seq, m, out);
}
size_t EncodeResponse(MessageType request_type, uint16_t seq, const ErrorResponse& m, std::span<uint8_t> out);
// The Error frame that refuses the request with header `request`: code, detail, and the request's type and
// seq.
size_t EncodeError(const FrameHeader& request, ErrorCode code, uint32_t detail, std::span<uint8_t> out);
// An event: type M::kType, flags kFlagEvent, seq = the device's event counter.
template <typename M>
size_t EncodeEvent(const M& m, uint16_t seq, std::span<uint8_t> out) {
  return EncodeMessageFrame(static_cast<uint8_t>(M::kType), kFlagEvent, seq, m, out);
}

// Decodes a frame's payload into M after checking the frame carries it: `frame` must have the expected type
// (M::kType, or `expected_type` for responses) and kind (request/response/event). Returns kOk or the
// ErrorCode describing the mismatch (kFrameUnknownType for a wrong type, kFrameFlags for a wrong kind) or the
// payload error.
template <typename M>
ErrorCode DecodeFrameAs(const FrameView& frame, uint8_t expected_type, uint8_t expected_flags, M* m) {
  if (frame.header.type != expected_type) return ErrorCode::kFrameUnknownType;
  if (frame.header.flags != expected_flags) return ErrorCode::kFrameFlags;
  return DecodePayload(frame.payload, m);
}

// Fixed payload size of a request type (every request has one), or nullopt for unknown/non-request types.
std::optional<size_t> RequestPayloadSize(MessageType type);

}  // namespace nacre::proto
