#include "firmware-host/protocol/messages.h"

#include <concepts>
#include <type_traits>

#include "firmware-host/protocol/field_io.h"
#include "firmware-host/protocol/units.h"

namespace nacre::proto {
namespace {

// ---- Field lists -------------------------------------------------------------------------------------
// One per message, in wire order (the layouts of messages.h and docs/protocol.md); `io` is a FieldWriter
// (m const), a FieldReader or a FieldSizer (field_io.h). A check names the offset of the field it follows
// (or of a Mark), so the offsets in kPayloadValue errors come from the list itself.

// M, const or not: a field list serves the writer (const message) and the reader (mutable message).
template <typename T, typename M>
concept Like = std::same_as<std::remove_const_t<T>, M>;

constexpr void Fields(auto&, Like<IdentifyRequest> auto&) {}
constexpr void Fields(auto&, Like<GetStatusRequest> auto&) {}
constexpr void Fields(auto&, Like<GetConfigRequest> auto&) {}
constexpr void Fields(auto&, Like<StopRequest> auto&) {}
constexpr void Fields(auto&, Like<AbortRequest> auto&) {}
constexpr void Fields(auto&, Like<AckResponse> auto&) {}

// ---- Requests ----
constexpr void Fields(auto& io, Like<PingRequest> auto& m) { io.U32(m.nonce); }
constexpr void Fields(auto& io, Like<GetWavelengthsRequest> auto& m) {
  io.U16(m.first_pixel);
  io.U16(m.count);
  io.Check(m.count > 0 && m.count <= kMaxWavelengthsPerFrame);
}
constexpr void Fields(auto& io, Like<HomeRequest> auto& m) {
  io.U8(m.axis_mask);
  io.Check((m.axis_mask & ~kAllAxesMask) == 0);
}
constexpr void Fields(auto& io, Like<MoveToRequest> auto& m) { io.Pose(m.target); }
constexpr void Fields(auto& io, Like<SetShutterRequest> auto& m) { io.Bool(m.open); }
constexpr void Fields(auto& io, Like<SetLampRequest> auto& m) { io.Bool(m.on); }
constexpr void Fields(auto& io, Like<MeasureRequest> auto& m) {
  io.U32(m.integration_us);
  io.U16(m.averages);
  io.FlagBit(m.dark, kMeasureFlagDark);
  io.Reserved(1);
}
constexpr void Fields(auto& io, Like<SelectSlotRequest> auto& m) { io.Enum(m.slot, SampleSlot::kWhiteTile); }
constexpr void Fields(auto& io, Like<ReadSpectrumRequest> auto& m) {
  io.U32(m.measurement_id);
  io.U16(m.first_pixel);
  io.U16(m.count);
  io.Check(m.count > 0 && m.count <= kMaxPixelsPerChunk);
}
constexpr void Fields(auto& io, Like<ClearFaultsRequest> auto& m) { io.U32(m.mask); }
constexpr void Fields(auto& io, Like<SetWatchdogRequest> auto& m) { io.U32(m.timeout_ms); }

// ---- Responses ----
constexpr void Fields(auto& io, Like<IdentifyResponse> auto& m) {
  io.U16(m.protocol_version);
  io.U8(m.fw_major);
  io.U8(m.fw_minor);
  io.U8(m.fw_patch);
  io.U8(m.hw_revision);
  io.Chars(m.serial);
  io.Chars(m.model);
  io.U32(m.capabilities);
  io.U16(m.max_payload);
  io.U16(m.pixel_count);
}
constexpr void Fields(auto& io, Like<PingResponse> auto& m) {
  io.U32(m.nonce);
  io.U64(m.uptime_us);
}
constexpr void Fields(auto& io, Like<StatusResponse> auto& m) {
  io.U64(m.uptime_us);
  io.Pose(m.position);
  io.Pose(m.target);
  io.U8(m.moving_mask);
  io.Check((m.moving_mask & ~kAllAxesMask) == 0);
  io.U8(m.homed_mask);
  io.Check((m.homed_mask & ~kAllAxesMask) == 0);
  io.Enum(m.motion_state, MotionState::kParking);
  io.Enum(m.measurement_state, MeasurementState::kIntegrating);
  io.U32(m.faults);
  io.Enum(m.lamp_state, LampState::kFailed);
  io.Bool(m.shutter_open);
  io.Reserved(2);
  io.U32(m.lamp_on_ms);
  io.I32s(m.temperature_mc);
  io.U32(m.watchdog_timeout_ms);
  io.U32(m.rx_frames);
  io.U32(m.rx_errors);
  io.U32(m.duplicates);
}
constexpr void Fields(auto& io, Like<AxisConfig> auto& a) {
  io.I32(a.min_mdeg);
  io.I32(a.max_mdeg);
  io.I32(a.max_speed_mdeg_s);
  io.I32(a.accel_mdeg_s2);
  io.I32(a.home_switch_mdeg);
  // A bad direction and non-zero padding are both reported at the direction's offset: the axis's record
  // is wrong, whichever byte it is.
  const FieldMark direction = io.Mark();
  io.I8(a.home_direction);
  io.CheckAt(direction, a.home_direction == 1 || a.home_direction == -1);
  io.Reserved(3, direction);
}
constexpr void Fields(auto& io, Like<ConfigResponse> auto& m) {
  for (auto& a : m.axes) Fields(io, a);
  io.I32(m.min_separation_mdeg);
  io.Pose(m.park);
  io.U16(m.pixel_count);
  io.U16(m.max_averages);
  io.U32(m.saturation_counts);
  io.U32(m.min_integration_us);
  io.U32(m.max_integration_us);
  io.U32(m.watchdog_timeout_ms);
  io.U32(m.lamp_warmup_ms);
  io.I32(m.over_temperature_mc);
  io.U32(m.wavelength_first_pm);
  io.U32(m.wavelength_last_pm);
}
constexpr void Fields(auto& io, Like<WavelengthsResponse> auto& m) {
  io.U16(m.first_pixel);
  io.U16(m.count);
  io.Check(m.count <= kMaxWavelengthsPerFrame);
  io.Counted(m.wavelength_pm, m.count);
}
constexpr void Fields(auto& io, Like<MotionAccepted> auto& m) {
  io.U32(m.motion_id);
  io.U32(m.expected_duration_us);
}
constexpr void Fields(auto& io, Like<MeasureAccepted> auto& m) {
  io.U32(m.measurement_id);
  io.U32(m.expected_duration_us);
}
constexpr void Fields(auto& io, Like<ClearFaultsResponse> auto& m) { io.U32(m.remaining); }
constexpr void Fields(auto& io, Like<ErrorResponse> auto& m) {
  io.Code(m.code);
  io.Check(m.code != ErrorCode::kOk);  // an error always names one
  io.U8(m.request_type);
  io.Reserved(1);
  io.U32(m.detail);
}

// ---- Events ----
constexpr void Fields(auto& io, Like<MotionDoneEvent> auto& m) {
  io.U32(m.motion_id);
  io.Enum(m.kind, MotionKind::kPark);
  io.Reserved(1);
  io.Code(m.result);
  io.Pose(m.position);
}
constexpr void Fields(auto& io, Like<FaultEvent> auto& m) {
  io.U32(m.raised);
  io.U32(m.active);
  io.Code(m.code);
  io.U8(m.axis);
  io.Check(m.axis == kNoAxis || m.axis < kAxisCount);
  io.Reserved(1);
  io.U64(m.time_us);
}
constexpr void Fields(auto& io, Like<SpectrumChunkEvent> auto& m) {
  io.U32(m.measurement_id);
  io.U16(m.total_pixels);
  const FieldMark first = io.Mark();
  io.U16(m.first_pixel);
  io.U16(m.count);
  io.Check(m.count <= kMaxPixelsPerChunk);
  // A range past the spectrum's end is the first pixel's fault (checked after the count's own limit).
  io.CheckAt(first, static_cast<uint32_t>(m.first_pixel) + m.count <= m.total_pixels);
  io.Reserved(2);
  io.Counted(m.counts, m.count);
}
constexpr void Fields(auto& io, Like<MeasurementDoneEvent> auto& m) {
  io.U32(m.measurement_id);
  io.Code(m.result);
  io.Bool(m.dark);
  io.Reserved(1);
  io.U32(m.integration_us);
  io.U16(m.averages);
  io.U16(m.saturated_pixels);
  io.U64(m.start_us);
  io.U64(m.end_us);
  io.U32(m.peak_counts);
  io.I32(m.spectrometer_temp_mc);
}

// Bytes of M's fixed layout (for a variable payload: of its header), counted from its field list.
template <typename M>
constexpr size_t LayoutSize() {
  FieldSizer s;
  M m{};
  Fields(s, m);
  return s.size();
}
// The documented sizes (messages.h, docs/protocol.md).
static_assert(LayoutSize<IdentifyResponse>() == 46 && LayoutSize<StatusResponse>() == 88 &&
              LayoutSize<AxisConfig>() == 24 && LayoutSize<ConfigResponse>() == 152);
static_assert(LayoutSize<MotionDoneEvent>() == 24 && LayoutSize<FaultEvent>() == 20 &&
              LayoutSize<MeasurementDoneEvent>() == 40 && LayoutSize<ErrorResponse>() == 8);
static_assert(LayoutSize<SpectrumChunkEvent>() == kSpectrumChunkHeader &&
              LayoutSize<WavelengthsResponse>() == 4);

template <typename M>
size_t Encode(const M& m, std::span<uint8_t> out) {
  FieldWriter w(out);
  Fields(w, m);
  return w.size();
}
template <typename M>
ErrorCode Decode(std::span<const uint8_t> in, M* m, uint32_t* bad_offset) {
  FieldReader r(in);
  Fields(r, *m);
  return r.Finish(bad_offset);
}

}  // namespace

std::string_view ToString(MessageType type) {
  switch (type) {
    case MessageType::kIdentify:
      return "identify";
    case MessageType::kPing:
      return "ping";
    case MessageType::kGetStatus:
      return "get_status";
    case MessageType::kGetConfig:
      return "get_config";
    case MessageType::kGetWavelengths:
      return "get_wavelengths";
    case MessageType::kHome:
      return "home";
    case MessageType::kMoveTo:
      return "move_to";
    case MessageType::kStop:
      return "stop";
    case MessageType::kAbort:
      return "abort";
    case MessageType::kSetShutter:
      return "set_shutter";
    case MessageType::kSetLamp:
      return "set_lamp";
    case MessageType::kMeasure:
      return "measure";
    case MessageType::kSelectSlot:
      return "select_slot";
    case MessageType::kReadSpectrum:
      return "read_spectrum";
    case MessageType::kClearFaults:
      return "clear_faults";
    case MessageType::kSetWatchdog:
      return "set_watchdog";
    case MessageType::kMotionDone:
      return "motion_done";
    case MessageType::kFault:
      return "fault";
    case MessageType::kSpectrumChunk:
      return "spectrum_chunk";
    case MessageType::kMeasurementDone:
      return "measurement_done";
    case MessageType::kError:
      return "error";
  }
  return "unknown";
}

namespace {
constexpr MessageType kAllTypes[] = {
    MessageType::kIdentify,    MessageType::kPing,           MessageType::kGetStatus,
    MessageType::kGetConfig,   MessageType::kGetWavelengths, MessageType::kHome,
    MessageType::kMoveTo,      MessageType::kStop,           MessageType::kAbort,
    MessageType::kSetShutter,  MessageType::kSetLamp,        MessageType::kMeasure,
    MessageType::kClearFaults, MessageType::kSetWatchdog,    MessageType::kMotionDone,
    MessageType::kFault,       MessageType::kSpectrumChunk,  MessageType::kMeasurementDone,
    MessageType::kError,       MessageType::kSelectSlot,     MessageType::kReadSpectrum};
}  // namespace

std::optional<MessageType> MessageTypeFromString(std::string_view name) {
  for (MessageType t : kAllTypes) {
    if (ToString(t) == name) return t;
  }
  return std::nullopt;
}

bool IsKnownMessageType(uint8_t raw) {
  for (MessageType t : kAllTypes) {
    if (static_cast<uint8_t>(t) == raw) return true;
  }
  return false;
}
bool IsRequestType(MessageType type) {
  const auto v = static_cast<uint8_t>(type);
  return v >= 0x01 && v <= 0x3F;
}
bool IsEventType(MessageType type) {
  const auto v = static_cast<uint8_t>(type);
  return v >= 0x40 && v <= 0x5F;
}

std::optional<size_t> RequestPayloadSize(MessageType type) {
  switch (type) {
    case MessageType::kIdentify:
      return LayoutSize<IdentifyRequest>();
    case MessageType::kPing:
      return LayoutSize<PingRequest>();
    case MessageType::kGetStatus:
      return LayoutSize<GetStatusRequest>();
    case MessageType::kGetConfig:
      return LayoutSize<GetConfigRequest>();
    case MessageType::kGetWavelengths:
      return LayoutSize<GetWavelengthsRequest>();
    case MessageType::kHome:
      return LayoutSize<HomeRequest>();
    case MessageType::kMoveTo:
      return LayoutSize<MoveToRequest>();
    case MessageType::kStop:
      return LayoutSize<StopRequest>();
    case MessageType::kAbort:
      return LayoutSize<AbortRequest>();
    case MessageType::kSetShutter:
      return LayoutSize<SetShutterRequest>();
    case MessageType::kSetLamp:
      return LayoutSize<SetLampRequest>();
    case MessageType::kMeasure:
      return LayoutSize<MeasureRequest>();
    case MessageType::kSelectSlot:
      return LayoutSize<SelectSlotRequest>();
    case MessageType::kReadSpectrum:
      return LayoutSize<ReadSpectrumRequest>();
    case MessageType::kClearFaults:
      return LayoutSize<ClearFaultsRequest>();
    case MessageType::kSetWatchdog:
      return LayoutSize<SetWatchdogRequest>();
    default:
      return std::nullopt;
  }
}

std::string_view ToString(Axis axis) {
  switch (axis) {
    case Axis::kSourceZenith:
      return "source_zenith";
    case Axis::kSourceAzimuth:
      return "source_azimuth";
    case Axis::kDetectorZenith:
      return "detector_zenith";
    case Axis::kDetectorAzimuth:
      return "detector_azimuth";
  }
  return "unknown";
}
std::string_view ToString(MotionState s) {
  switch (s) {
    case MotionState::kIdle:
      return "idle";
    case MotionState::kMoving:
      return "moving";
    case MotionState::kHoming:
      return "homing";
    case MotionState::kStopping:
      return "stopping";
    case MotionState::kParking:
      return "parking";
  }
  return "unknown";
}
std::string_view ToString(MeasurementState s) {
  switch (s) {
    case MeasurementState::kIdle:
      return "idle";
    case MeasurementState::kIntegrating:
      return "integrating";
  }
  return "unknown";
}
std::string_view ToString(LampState s) {
  switch (s) {
    case LampState::kOff:
      return "off";
    case LampState::kWarmingUp:
      return "warming_up";
    case LampState::kReady:
      return "ready";
    case LampState::kFailed:
      return "failed";
  }
  return "unknown";
}
std::string_view ToString(TemperatureSensor s) {
  switch (s) {
    case TemperatureSensor::kLampHousing:
      return "lamp_housing";
    case TemperatureSensor::kSpectrometer:
      return "spectrometer";
    case TemperatureSensor::kController:
      return "controller";
    case TemperatureSensor::kMotorDrivers:
      return "motor_drivers";
  }
  return "unknown";
}
std::string_view ToString(MotionKind k) {
  switch (k) {
    case MotionKind::kMove:
      return "move";
    case MotionKind::kHome:
      return "home";
    case MotionKind::kPark:
      return "park";
  }
  return "unknown";
}
std::string_view ToString(SampleSlot s) {
  switch (s) {
    case SampleSlot::kSample:
      return "sample";
    case SampleSlot::kWhiteTile:
      return "white_tile";
  }
  return "unknown";
}

Pose Pose::FromDeg(double theta_i, double phi_i, double theta_o, double phi_o) {
  Pose p;
  p.mdeg = {MdegFromDeg(theta_i), MdegFromDeg(phi_i), MdegFromDeg(theta_o), MdegFromDeg(phi_o)};
  return p;
}

bool WavelengthsResponse::operator==(const WavelengthsResponse& o) const {
  if (first_pixel != o.first_pixel || count != o.count) return false;
  for (size_t i = 0; i < count && i < wavelength_pm.size(); ++i) {
    if (wavelength_pm[i] != o.wavelength_pm[i]) return false;
  }
  return true;
}
bool SpectrumChunkEvent::operator==(const SpectrumChunkEvent& o) const {
  if (measurement_id != o.measurement_id || total_pixels != o.total_pixels || first_pixel != o.first_pixel ||
      count != o.count) {
    return false;
  }
  for (size_t i = 0; i < count && i < counts.size(); ++i) {
    if (counts[i] != o.counts[i]) return false;
  }
  return true;
}

size_t EncodeResponse(MessageType request_type, uint16_t seq, const ErrorResponse& m,
                      std::span<uint8_t> out) {
  (void)request_type;  // carried in the payload (m.request_type)
  return EncodeMessageFrame(static_cast<uint8_t>(MessageType::kError), kFlagResponse, seq, m, out);
}

size_t EncodeError(const FrameHeader& request, ErrorCode code, uint32_t detail, std::span<uint8_t> out) {
  ErrorResponse m;
  m.code = code;
  m.request_type = request.type;
  m.detail = detail;
  return EncodeResponse(static_cast<MessageType>(request.type), request.seq, m, out);
}

// ---- Codec: every message through its field list ----
#define NACRE_PROTO_CODEC(T)                                                          \
  size_t EncodePayload(const T& m, std::span<uint8_t> out) { return Encode(m, out); } \
  ErrorCode DecodePayload(std::span<const uint8_t> in, T* m, uint32_t* bad_offset) {  \
    return Decode(in, m, bad_offset);                                                 \
  }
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
NACRE_PROTO_CODEC(SelectSlotRequest)
NACRE_PROTO_CODEC(ReadSpectrumRequest)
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
NACRE_PROTO_CODEC(MeasurementDoneEvent)
#undef NACRE_PROTO_CODEC

}  // namespace nacre::proto
