#include "firmware-host/protocol/errors.h"

namespace nacre::proto {
namespace {

struct Entry {
  ErrorCode code;
  std::string_view name;
};
constexpr Entry kEntries[] = {
    {ErrorCode::kOk, "ok"},
    {ErrorCode::kFrameCrc, "frame_crc"},
    {ErrorCode::kFrameTooShort, "frame_too_short"},
    {ErrorCode::kFrameLength, "frame_length"},
    {ErrorCode::kFrameOversized, "frame_oversized"},
    {ErrorCode::kFrameCobs, "frame_cobs"},
    {ErrorCode::kFrameUnknownType, "frame_unknown_type"},
    {ErrorCode::kFrameFlags, "frame_flags"},
    {ErrorCode::kPayloadLength, "payload_length"},
    {ErrorCode::kPayloadValue, "payload_value"},
    {ErrorCode::kNotHomed, "not_homed"},
    {ErrorCode::kBusy, "busy"},
    {ErrorCode::kOutOfLimits, "out_of_limits"},
    {ErrorCode::kForbiddenZone, "forbidden_zone"},
    {ErrorCode::kFaultActive, "fault_active"},
    {ErrorCode::kLampNotReady, "lamp_not_ready"},
    {ErrorCode::kUnsupported, "unsupported"},
    {ErrorCode::kAborted, "aborted"},
    {ErrorCode::kStopped, "stopped"},
    {ErrorCode::kSpectrometerTimeout, "spectrometer_timeout"},
    {ErrorCode::kHomingFailed, "homing_failed"},
    {ErrorCode::kStall, "stall"},
    {ErrorCode::kLimitSwitch, "limit_switch"},
    {ErrorCode::kLampFailure, "lamp_failure"},
    {ErrorCode::kOverTemperature, "over_temperature"},
    {ErrorCode::kWatchdog, "watchdog"},
    {ErrorCode::kParkBlocked, "park_blocked"},
    {ErrorCode::kFollowingError, "following_error"},
};

}  // namespace

std::string_view ToString(ErrorCode code) {
  for (const Entry& e : kEntries) {
    if (e.code == code) return e.name;
  }
  return "unknown_error";
}

std::optional<ErrorCode> ErrorCodeFromString(std::string_view name) {
  for (const Entry& e : kEntries) {
    if (e.name == name) return e.code;
  }
  return std::nullopt;
}

bool IsKnownErrorCode(uint16_t raw) {
  for (const Entry& e : kEntries) {
    if (static_cast<uint16_t>(e.code) == raw) return true;
  }
  return false;
}

}  // namespace nacre::proto
