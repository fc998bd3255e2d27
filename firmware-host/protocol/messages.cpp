#include "firmware-host/protocol/messages.h"

#include "firmware-host/protocol/units.h"
#include "firmware-host/protocol/wire.h"

namespace nacre::proto {
namespace {

// Payload sizes of the fixed layouts (messages.h, docs/protocol.md).
constexpr size_t kPoseSize = 16;
constexpr size_t kIdentifyResponseSize = 2 + 4 + kSerialSize + kModelSize + 4 + 2 + 2;                  // 46
constexpr size_t kStatusResponseSize = 8 + 2 * kPoseSize + 4 + 4 + 4 + 4 + 4 * kTemperatureCount + 16;  // 88
constexpr size_t kAxisConfigSize = 24;
constexpr size_t kConfigResponseSize = kAxisCount * kAxisConfigSize + 4 + kPoseSize + 4 + 4 + 4 * 7;  // 152
constexpr size_t kMotionDoneSize = 8 + kPoseSize;                                                     // 24
constexpr size_t kFaultSize = 20;
constexpr size_t kMeasurementDoneSize = 40;
static_assert(kIdentifyResponseSize == 46 && kStatusResponseSize == 88 && kConfigResponseSize == 152);

// Finishes a decode: the reader must have consumed exactly the payload.
ErrorCode Finish(const WireReader& r, std::span<const uint8_t> in, size_t expected, uint32_t* bad_offset) {
  if (in.size() != expected || !r.ok() || r.remaining() != 0) {
    if (bad_offset) *bad_offset = static_cast<uint32_t>(expected);
    return ErrorCode::kPayloadLength;
  }
  return ErrorCode::kOk;
}
ErrorCode ValueError(size_t offset, uint32_t* bad_offset) {
  if (bad_offset) *bad_offset = static_cast<uint32_t>(offset);
  return ErrorCode::kPayloadValue;
}
ErrorCode LengthError(size_t expected, uint32_t* bad_offset) {
  if (bad_offset) *bad_offset = static_cast<uint32_t>(expected);
  return ErrorCode::kPayloadLength;
}

// Reads a boolean byte (0 or 1) at the reader's position; false when it is neither.
bool ReadBool(WireReader& r, bool* value) {
  const uint8_t b = r.U8();
  *value = b == 1;
  return b <= 1;
}

void WritePose(WireWriter& w, const Pose& p) {
  for (int32_t v : p.mdeg) w.I32(v);
}
void ReadPose(WireReader& r, Pose* p) {
  for (int32_t& v : p->mdeg) v = r.I32();
}

template <typename M>
ErrorCode DecodeEmpty(std::span<const uint8_t> in, M*, uint32_t* bad_offset) {
  return in.empty() ? ErrorCode::kOk : LengthError(0, bad_offset);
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
    case MessageType::kGetStatus:
    case MessageType::kGetConfig:
    case MessageType::kStop:
    case MessageType::kAbort:
      return 0;
    case MessageType::kPing:
      return 4;
    case MessageType::kGetWavelengths:
      return 4;
    case MessageType::kHome:
      return 1;
    case MessageType::kMoveTo:
      return kPoseSize;
    case MessageType::kSetShutter:
    case MessageType::kSetLamp:
      return 1;
    case MessageType::kMeasure:
      return 8;
    case MessageType::kSelectSlot:
      return 1;
    case MessageType::kReadSpectrum:
      return 8;
    case MessageType::kClearFaults:
    case MessageType::kSetWatchdog:
      return 4;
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

// ---- Empty payloads ----
#define NACRE_EMPTY_CODEC(T)                                                         \
  size_t EncodePayload(const T&, std::span<uint8_t>) { return 0; }                   \
  ErrorCode DecodePayload(std::span<const uint8_t> in, T* m, uint32_t* bad_offset) { \
    return DecodeEmpty(in, m, bad_offset);                                           \
  }
NACRE_EMPTY_CODEC(IdentifyRequest)
NACRE_EMPTY_CODEC(GetStatusRequest)
NACRE_EMPTY_CODEC(GetConfigRequest)
NACRE_EMPTY_CODEC(StopRequest)
NACRE_EMPTY_CODEC(AbortRequest)
NACRE_EMPTY_CODEC(AckResponse)
#undef NACRE_EMPTY_CODEC

// ---- Requests ----
size_t EncodePayload(const PingRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.nonce);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, PingRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->nonce = r.U32();
  return Finish(r, in, 4, bad_offset);
}

size_t EncodePayload(const GetWavelengthsRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U16(m.first_pixel);
  w.U16(m.count);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, GetWavelengthsRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->first_pixel = r.U16();
  m->count = r.U16();
  if (const ErrorCode e = Finish(r, in, 4, bad_offset); e != ErrorCode::kOk) return e;
  if (m->count == 0 || m->count > kMaxWavelengthsPerFrame) return ValueError(2, bad_offset);
  return ErrorCode::kOk;
}

size_t EncodePayload(const HomeRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U8(m.axis_mask);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, HomeRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->axis_mask = r.U8();
  if (const ErrorCode e = Finish(r, in, 1, bad_offset); e != ErrorCode::kOk) return e;
  if ((m->axis_mask & ~kAllAxesMask) != 0) return ValueError(0, bad_offset);
  return ErrorCode::kOk;
}

size_t EncodePayload(const MoveToRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  WritePose(w, m.target);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, MoveToRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  ReadPose(r, &m->target);
  return Finish(r, in, kPoseSize, bad_offset);
}

size_t EncodePayload(const SetShutterRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U8(m.open ? 1 : 0);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, SetShutterRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  const bool valid = ReadBool(r, &m->open);
  if (const ErrorCode e = Finish(r, in, 1, bad_offset); e != ErrorCode::kOk) return e;
  return valid ? ErrorCode::kOk : ValueError(0, bad_offset);
}

size_t EncodePayload(const SetLampRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U8(m.on ? 1 : 0);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, SetLampRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  const bool valid = ReadBool(r, &m->on);
  if (const ErrorCode e = Finish(r, in, 1, bad_offset); e != ErrorCode::kOk) return e;
  return valid ? ErrorCode::kOk : ValueError(0, bad_offset);
}

size_t EncodePayload(const MeasureRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.integration_us);
  w.U16(m.averages);
  w.U8(m.dark ? kMeasureFlagDark : 0);
  w.U8(0);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, MeasureRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->integration_us = r.U32();
  m->averages = r.U16();
  const uint8_t flags = r.U8();
  const uint8_t reserved = r.U8();
  if (const ErrorCode e = Finish(r, in, 8, bad_offset); e != ErrorCode::kOk) return e;
  if ((flags & ~kMeasureFlagDark) != 0) return ValueError(6, bad_offset);
  if (reserved != 0) return ValueError(7, bad_offset);
  m->dark = (flags & kMeasureFlagDark) != 0;
  return ErrorCode::kOk;
}

size_t EncodePayload(const ClearFaultsRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.mask);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, ClearFaultsRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->mask = r.U32();
  return Finish(r, in, 4, bad_offset);
}

size_t EncodePayload(const SetWatchdogRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.timeout_ms);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, SetWatchdogRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->timeout_ms = r.U32();
  return Finish(r, in, 4, bad_offset);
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

size_t EncodePayload(const SelectSlotRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U8(static_cast<uint8_t>(m.slot));
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, SelectSlotRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  const uint8_t slot = r.U8();
  if (const ErrorCode e = Finish(r, in, 1, bad_offset); e != ErrorCode::kOk) return e;
  if (slot > 1) return ValueError(0, bad_offset);
  m->slot = static_cast<SampleSlot>(slot);
  return ErrorCode::kOk;
}

size_t EncodePayload(const ReadSpectrumRequest& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.measurement_id);
  w.U16(m.first_pixel);
  w.U16(m.count);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, ReadSpectrumRequest* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->measurement_id = r.U32();
  m->first_pixel = r.U16();
  m->count = r.U16();
  if (const ErrorCode e = Finish(r, in, 8, bad_offset); e != ErrorCode::kOk) return e;
  if (m->count == 0 || m->count > kMaxPixelsPerChunk) return ValueError(6, bad_offset);
  return ErrorCode::kOk;
}

// ---- Responses ----
size_t EncodePayload(const IdentifyResponse& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U16(m.protocol_version);
  w.U8(m.fw_major);
  w.U8(m.fw_minor);
  w.U8(m.fw_patch);
  w.U8(m.hw_revision);
  for (char c : m.serial) w.U8(static_cast<uint8_t>(c));
  for (char c : m.model) w.U8(static_cast<uint8_t>(c));
  w.U32(m.capabilities);
  w.U16(m.max_payload);
  w.U16(m.pixel_count);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, IdentifyResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->protocol_version = r.U16();
  m->fw_major = r.U8();
  m->fw_minor = r.U8();
  m->fw_patch = r.U8();
  m->hw_revision = r.U8();
  for (char& c : m->serial) c = static_cast<char>(r.U8());
  for (char& c : m->model) c = static_cast<char>(r.U8());
  m->capabilities = r.U32();
  m->max_payload = r.U16();
  m->pixel_count = r.U16();
  return Finish(r, in, kIdentifyResponseSize, bad_offset);
}

size_t EncodePayload(const PingResponse& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.nonce);
  w.U64(m.uptime_us);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, PingResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->nonce = r.U32();
  m->uptime_us = r.U64();
  return Finish(r, in, 12, bad_offset);
}

size_t EncodePayload(const StatusResponse& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U64(m.uptime_us);
  WritePose(w, m.position);
  WritePose(w, m.target);
  w.U8(m.moving_mask);
  w.U8(m.homed_mask);
  w.U8(static_cast<uint8_t>(m.motion_state));
  w.U8(static_cast<uint8_t>(m.measurement_state));
  w.U32(m.faults);
  w.U8(static_cast<uint8_t>(m.lamp_state));
  w.U8(m.shutter_open ? 1 : 0);
  w.U16(0);
  w.U32(m.lamp_on_ms);
  for (int32_t t : m.temperature_mc) w.I32(t);
  w.U32(m.watchdog_timeout_ms);
  w.U32(m.rx_frames);
  w.U32(m.rx_errors);
  w.U32(m.duplicates);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, StatusResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->uptime_us = r.U64();
  ReadPose(r, &m->position);
  ReadPose(r, &m->target);
  m->moving_mask = r.U8();
  m->homed_mask = r.U8();
  const uint8_t motion_state = r.U8();
  const uint8_t measurement_state = r.U8();
  m->faults = r.U32();
  const uint8_t lamp_state = r.U8();
  bool shutter_valid = ReadBool(r, &m->shutter_open);
  const uint16_t reserved = r.U16();
  m->lamp_on_ms = r.U32();
  for (int32_t& t : m->temperature_mc) t = r.I32();
  m->watchdog_timeout_ms = r.U32();
  m->rx_frames = r.U32();
  m->rx_errors = r.U32();
  m->duplicates = r.U32();
  if (const ErrorCode e = Finish(r, in, kStatusResponseSize, bad_offset); e != ErrorCode::kOk) return e;
  if ((m->moving_mask & ~kAllAxesMask) != 0) return ValueError(40, bad_offset);
  if ((m->homed_mask & ~kAllAxesMask) != 0) return ValueError(41, bad_offset);
  if (motion_state > static_cast<uint8_t>(MotionState::kParking)) return ValueError(42, bad_offset);
  if (measurement_state > static_cast<uint8_t>(MeasurementState::kIntegrating))
    return ValueError(43, bad_offset);
  if (lamp_state > static_cast<uint8_t>(LampState::kFailed)) return ValueError(48, bad_offset);
  if (!shutter_valid) return ValueError(49, bad_offset);
  if (reserved != 0) return ValueError(50, bad_offset);
  m->motion_state = static_cast<MotionState>(motion_state);
  m->measurement_state = static_cast<MeasurementState>(measurement_state);
  m->lamp_state = static_cast<LampState>(lamp_state);
  return ErrorCode::kOk;
}

size_t EncodePayload(const ConfigResponse& m, std::span<uint8_t> out) {
  WireWriter w(out);
  for (const AxisConfig& a : m.axes) {
    w.I32(a.min_mdeg);
    w.I32(a.max_mdeg);
    w.I32(a.max_speed_mdeg_s);
    w.I32(a.accel_mdeg_s2);
    w.I32(a.home_switch_mdeg);
    w.U8(static_cast<uint8_t>(a.home_direction));
    w.U8(0);
    w.U16(0);
  }
  w.I32(m.min_separation_mdeg);
  WritePose(w, m.park);
  w.U16(m.pixel_count);
  w.U16(m.max_averages);
  w.U32(m.saturation_counts);
  w.U32(m.min_integration_us);
  w.U32(m.max_integration_us);
  w.U32(m.watchdog_timeout_ms);
  w.U32(m.lamp_warmup_ms);
  w.I32(m.over_temperature_mc);
  w.U32(m.wavelength_first_pm);
  w.U32(m.wavelength_last_pm);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, ConfigResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  int bad_axis = -1;
  for (int i = 0; i < kAxisCount; ++i) {
    AxisConfig& a = m->axes[static_cast<size_t>(i)];
    a.min_mdeg = r.I32();
    a.max_mdeg = r.I32();
    a.max_speed_mdeg_s = r.I32();
    a.accel_mdeg_s2 = r.I32();
    a.home_switch_mdeg = r.I32();
    a.home_direction = static_cast<int8_t>(r.U8());
    const uint8_t r0 = r.U8();
    const uint16_t r1 = r.U16();
    if (bad_axis < 0 && ((a.home_direction != 1 && a.home_direction != -1) || r0 != 0 || r1 != 0))
      bad_axis = i;
  }
  m->min_separation_mdeg = r.I32();
  ReadPose(r, &m->park);
  m->pixel_count = r.U16();
  m->max_averages = r.U16();
  m->saturation_counts = r.U32();
  m->min_integration_us = r.U32();
  m->max_integration_us = r.U32();
  m->watchdog_timeout_ms = r.U32();
  m->lamp_warmup_ms = r.U32();
  m->over_temperature_mc = r.I32();
  m->wavelength_first_pm = r.U32();
  m->wavelength_last_pm = r.U32();
  if (const ErrorCode e = Finish(r, in, kConfigResponseSize, bad_offset); e != ErrorCode::kOk) return e;
  if (bad_axis >= 0) return ValueError(static_cast<size_t>(bad_axis) * kAxisConfigSize + 20, bad_offset);
  return ErrorCode::kOk;
}

size_t EncodePayload(const WavelengthsResponse& m, std::span<uint8_t> out) {
  if (m.count > kMaxWavelengthsPerFrame) return 0;
  WireWriter w(out);
  w.U16(m.first_pixel);
  w.U16(m.count);
  for (size_t i = 0; i < m.count; ++i) w.U32(m.wavelength_pm[i]);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, WavelengthsResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->first_pixel = r.U16();
  m->count = r.U16();
  if (!r.ok()) return LengthError(4, bad_offset);
  if (m->count > kMaxWavelengthsPerFrame) return ValueError(2, bad_offset);
  const size_t expected = 4 + 4 * static_cast<size_t>(m->count);
  if (in.size() != expected) return LengthError(expected, bad_offset);
  for (size_t i = 0; i < m->count; ++i) m->wavelength_pm[i] = r.U32();
  return Finish(r, in, expected, bad_offset);
}

size_t EncodePayload(const MotionAccepted& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.motion_id);
  w.U32(m.expected_duration_us);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, MotionAccepted* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->motion_id = r.U32();
  m->expected_duration_us = r.U32();
  return Finish(r, in, 8, bad_offset);
}

size_t EncodePayload(const MeasureAccepted& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.measurement_id);
  w.U32(m.expected_duration_us);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, MeasureAccepted* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->measurement_id = r.U32();
  m->expected_duration_us = r.U32();
  return Finish(r, in, 8, bad_offset);
}

size_t EncodePayload(const ClearFaultsResponse& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.remaining);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, ClearFaultsResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->remaining = r.U32();
  return Finish(r, in, 4, bad_offset);
}

size_t EncodePayload(const ErrorResponse& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U16(static_cast<uint16_t>(m.code));
  w.U8(m.request_type);
  w.U8(0);
  w.U32(m.detail);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, ErrorResponse* m, uint32_t* bad_offset) {
  WireReader r(in);
  const uint16_t code = r.U16();
  m->request_type = r.U8();
  const uint8_t reserved = r.U8();
  m->detail = r.U32();
  if (const ErrorCode e = Finish(r, in, 8, bad_offset); e != ErrorCode::kOk) return e;
  if (!IsKnownErrorCode(code) || code == 0) return ValueError(0, bad_offset);
  if (reserved != 0) return ValueError(3, bad_offset);
  m->code = static_cast<ErrorCode>(code);
  return ErrorCode::kOk;
}

// ---- Events ----
size_t EncodePayload(const MotionDoneEvent& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.motion_id);
  w.U8(static_cast<uint8_t>(m.kind));
  w.U8(0);
  w.U16(static_cast<uint16_t>(m.result));
  WritePose(w, m.position);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, MotionDoneEvent* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->motion_id = r.U32();
  const uint8_t kind = r.U8();
  const uint8_t reserved = r.U8();
  const uint16_t result = r.U16();
  ReadPose(r, &m->position);
  if (const ErrorCode e = Finish(r, in, kMotionDoneSize, bad_offset); e != ErrorCode::kOk) return e;
  if (kind > static_cast<uint8_t>(MotionKind::kPark)) return ValueError(4, bad_offset);
  if (reserved != 0) return ValueError(5, bad_offset);
  if (!IsKnownErrorCode(result)) return ValueError(6, bad_offset);
  m->kind = static_cast<MotionKind>(kind);
  m->result = static_cast<ErrorCode>(result);
  return ErrorCode::kOk;
}

size_t EncodePayload(const FaultEvent& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.raised);
  w.U32(m.active);
  w.U16(static_cast<uint16_t>(m.code));
  w.U8(m.axis);
  w.U8(0);
  w.U64(m.time_us);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, FaultEvent* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->raised = r.U32();
  m->active = r.U32();
  const uint16_t code = r.U16();
  m->axis = r.U8();
  const uint8_t reserved = r.U8();
  m->time_us = r.U64();
  if (const ErrorCode e = Finish(r, in, kFaultSize, bad_offset); e != ErrorCode::kOk) return e;
  if (!IsKnownErrorCode(code)) return ValueError(8, bad_offset);
  if (m->axis != kNoAxis && m->axis >= kAxisCount) return ValueError(10, bad_offset);
  if (reserved != 0) return ValueError(11, bad_offset);
  m->code = static_cast<ErrorCode>(code);
  return ErrorCode::kOk;
}

size_t EncodePayload(const SpectrumChunkEvent& m, std::span<uint8_t> out) {
  if (m.count > kMaxPixelsPerChunk) return 0;
  WireWriter w(out);
  w.U32(m.measurement_id);
  w.U16(m.total_pixels);
  w.U16(m.first_pixel);
  w.U16(m.count);
  w.U16(0);
  for (size_t i = 0; i < m.count; ++i) w.U32(m.counts[i]);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, SpectrumChunkEvent* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->measurement_id = r.U32();
  m->total_pixels = r.U16();
  m->first_pixel = r.U16();
  m->count = r.U16();
  const uint16_t reserved = r.U16();
  if (!r.ok()) return LengthError(kSpectrumChunkHeader, bad_offset);
  if (m->count > kMaxPixelsPerChunk) return ValueError(8, bad_offset);
  if (static_cast<uint32_t>(m->first_pixel) + m->count > m->total_pixels) return ValueError(6, bad_offset);
  if (reserved != 0) return ValueError(10, bad_offset);
  const size_t expected = kSpectrumChunkHeader + 4 * static_cast<size_t>(m->count);
  if (in.size() != expected) return LengthError(expected, bad_offset);
  for (size_t i = 0; i < m->count; ++i) m->counts[i] = r.U32();
  return Finish(r, in, expected, bad_offset);
}

size_t EncodePayload(const MeasurementDoneEvent& m, std::span<uint8_t> out) {
  WireWriter w(out);
  w.U32(m.measurement_id);
  w.U16(static_cast<uint16_t>(m.result));
  w.U8(m.dark ? 1 : 0);
  w.U8(0);
  w.U32(m.integration_us);
  w.U16(m.averages);
  w.U16(m.saturated_pixels);
  w.U64(m.start_us);
  w.U64(m.end_us);
  w.U32(m.peak_counts);
  w.I32(m.spectrometer_temp_mc);
  return w.size();
}
ErrorCode DecodePayload(std::span<const uint8_t> in, MeasurementDoneEvent* m, uint32_t* bad_offset) {
  WireReader r(in);
  m->measurement_id = r.U32();
  const uint16_t result = r.U16();
  const bool dark_valid = ReadBool(r, &m->dark);
  const uint8_t reserved = r.U8();
  m->integration_us = r.U32();
  m->averages = r.U16();
  m->saturated_pixels = r.U16();
  m->start_us = r.U64();
  m->end_us = r.U64();
  m->peak_counts = r.U32();
  m->spectrometer_temp_mc = r.I32();
  if (const ErrorCode e = Finish(r, in, kMeasurementDoneSize, bad_offset); e != ErrorCode::kOk) return e;
  if (!IsKnownErrorCode(result)) return ValueError(4, bad_offset);
  if (!dark_valid) return ValueError(6, bad_offset);
  if (reserved != 0) return ValueError(7, bad_offset);
  m->result = static_cast<ErrorCode>(result);
  return ErrorCode::kOk;
}

}  // namespace nacre::proto
