// The Firmware's frame: construction and power-on, the link (bytes to frames, the replay cache, the dispatch
// of Execute) and the requests that only report: Identify, Ping, GetStatus, GetConfig, GetWavelengths. The
// other requests and the periodic control are defined by concept in motion_control.cpp, measurement.cpp and
// safety.cpp.
#include "firmware-host/firmware/firmware.h"

#include <algorithm>

#include "firmware-host/firmware/firmware_internal.h"
#include "firmware-host/protocol/crc32.h"

namespace nacre::fw {

using internal::Idx;
using internal::kHomingOrder;
using internal::SaturatingU32;
using proto::ErrorCode;
using proto::FrameView;
using proto::MessageType;

namespace {

// Key of a request for the replay cache: CRC-32 of type, flags and payload (seq is compared separately).
uint32_t RequestKey(const FrameView& f) {
  const uint8_t head[2] = {f.header.type, f.header.flags};
  return proto::Crc32Final(proto::Crc32Update(proto::Crc32Update(proto::kCrc32Init, head), f.payload));
}

}  // namespace

Firmware::Firmware(Hal& hal, const RigConfig& config) : hal_(hal), config_(config) {}

void Firmware::Start(uint64_t now_us) {
  now_us_ = start_us_ = last_rx_us_ = now_us;
  pixel_count_ = static_cast<uint16_t>(std::min<size_t>(hal_.PixelCount(), kMaxPixels));
  watchdog_timeout_ms_ = config_.watchdog_timeout_ms;
  hal_.SetLampPower(false);
  hal_.SetShutter(false);
  lamp_on_ = shutter_open_ = false;
  HoldAtEncoders();
}

// ---- Links and dispatch ------------------------------------------------------------------------------

void Firmware::OnBytesReceived(Link link, std::span<const uint8_t> bytes) {
  proto::FrameDecoder& decoder = decoders_[static_cast<size_t>(link)];
  proto::FrameDecoder::Result result;
  for (uint8_t b : bytes) {
    if (decoder.Push(b, &result)) HandleFrame(link, result);
  }
}

void Firmware::HandleFrame(Link link, const proto::FrameDecoder::Result& result) {
  const ErrorCode e = result.error;
  if (e != ErrorCode::kOk && e != ErrorCode::kFrameUnknownType && e != ErrorCode::kFrameFlags) {
    ++rx_errors_;  // header not trusted: no answer, the host retries
    return;
  }
  // The CRC was good: the host is alive and this is the link it uses.
  ++rx_frames_;
  last_rx_us_ = now_us_;
  watchdog_armed_ = true;
  watchdog_fired_ = false;
  event_link_ = link;
  const FrameView& f = result.frame;

  const uint32_t key = RequestKey(f);
  for (const Replay& r : replay_) {
    if (r.valid && r.seq == f.header.seq && r.request_crc == key) {
      ++duplicates_;
      hal_.Transmit(link, std::span<const uint8_t>(r.bytes.data(), r.size));
      return;
    }
  }

  size_t n = 0;
  if (e != ErrorCode::kOk) {
    ++rx_errors_;
    n = Error(f, e, e == ErrorCode::kFrameFlags ? f.header.flags : f.header.type);
  } else if (f.header.flags != 0) {
    ++rx_errors_;
    n = Error(f, ErrorCode::kFrameFlags, f.header.flags);  // a response or event sent to the device
  } else if (!proto::IsRequestType(static_cast<MessageType>(f.header.type))) {
    ++rx_errors_;
    n = Error(f, ErrorCode::kFrameUnknownType, f.header.type);
  } else {
    n = Execute(f);
  }
  if (n == 0) return;  // cannot happen with kMaxEncodedFrame buffers; nothing sensible to send
  Replay& slot = replay_[static_cast<size_t>(replay_next_)];
  replay_next_ = (replay_next_ + 1) % kReplaySlots;
  slot.valid = true;
  slot.seq = f.header.seq;
  slot.request_crc = key;
  slot.size = static_cast<uint16_t>(n);
  std::copy_n(tx_.begin(), n, slot.bytes.begin());
  hal_.Transmit(link, std::span<const uint8_t>(tx_.data(), n));
}

size_t Firmware::Error(const FrameView& frame, ErrorCode code, uint32_t detail) {
  return proto::EncodeError(frame.header, code, detail, tx_);
}

template <typename Req>
size_t Firmware::DecodeAndRun(const FrameView& f, size_t (Firmware::*handler)(const FrameView&, const Req&)) {
  Req req;
  uint32_t bad = 0;
  if (const ErrorCode pe = proto::DecodePayload(f.payload, &req, &bad); pe != ErrorCode::kOk) {
    ++rx_errors_;
    return Error(f, pe, bad);
  }
  return (this->*handler)(f, req);
}

size_t Firmware::Execute(const FrameView& f) {
  switch (static_cast<MessageType>(f.header.type)) {
    case MessageType::kIdentify:
      return DecodeAndRun(f, &Firmware::OnIdentify);
    case MessageType::kPing:
      return DecodeAndRun(f, &Firmware::OnPing);
    case MessageType::kGetStatus:
      return DecodeAndRun(f, &Firmware::OnGetStatus);
    case MessageType::kGetConfig:
      return DecodeAndRun(f, &Firmware::OnGetConfig);
    case MessageType::kGetWavelengths:
      return DecodeAndRun(f, &Firmware::OnGetWavelengths);
    case MessageType::kHome:
      return DecodeAndRun(f, &Firmware::OnHome);
    case MessageType::kMoveTo:
      return DecodeAndRun(f, &Firmware::OnMoveTo);
    case MessageType::kStop:
      return DecodeAndRun(f, &Firmware::OnStop);
    case MessageType::kAbort:
      return DecodeAndRun(f, &Firmware::OnAbort);
    case MessageType::kSetShutter:
      return DecodeAndRun(f, &Firmware::OnSetShutter);
    case MessageType::kSetLamp:
      return DecodeAndRun(f, &Firmware::OnSetLamp);
    case MessageType::kMeasure:
      return DecodeAndRun(f, &Firmware::OnMeasure);
    case MessageType::kSelectSlot:
      return DecodeAndRun(f, &Firmware::OnSelectSlot);
    case MessageType::kReadSpectrum:
      return DecodeAndRun(f, &Firmware::OnReadSpectrum);
    case MessageType::kClearFaults:
      return DecodeAndRun(f, &Firmware::OnClearFaults);
    case MessageType::kSetWatchdog:
      return DecodeAndRun(f, &Firmware::OnSetWatchdog);
    default:
      return Error(f, ErrorCode::kFrameUnknownType, f.header.type);
  }
}

// ---- Reports: identity, status, configuration --------------------------------------------------------

size_t Firmware::OnIdentify(const FrameView& f, const proto::IdentifyRequest&) {
  proto::IdentifyResponse m;
  m.fw_major = config_.fw_major;
  m.fw_minor = config_.fw_minor;
  m.fw_patch = config_.fw_patch;
  m.hw_revision = config_.hw_revision;
  m.serial = hal_.SerialNumber();
  m.model = config_.model;
  m.capabilities = proto::kCapUsb | proto::kCapUart | proto::kCapShutter | proto::kCapLampControl |
                   proto::kCapDarkMeasure | proto::kCapTemperatures | proto::kCapWatchdogConfig |
                   proto::kCapCollisionGuard | proto::kCapReadSpectrum |
                   (hal_.HasSampleChanger() ? proto::kCapSampleChanger : 0u);
  m.pixel_count = pixel_count_;
  return Respond(f, m);
}

size_t Firmware::OnPing(const FrameView& f, const proto::PingRequest& req) {
  return Respond(f, proto::PingResponse{req.nonce, now_us_ - start_us_});
}

size_t Firmware::OnGetStatus(const FrameView& f, const proto::GetStatusRequest&) {
  return Respond(f, Status());
}

size_t Firmware::OnGetConfig(const FrameView& f, const proto::GetConfigRequest&) {
  return Respond(f, Config());
}

size_t Firmware::OnGetWavelengths(const FrameView& f, const proto::GetWavelengthsRequest& req) {
  if (static_cast<uint32_t>(req.first_pixel) + req.count > pixel_count_)
    return Error(f, ErrorCode::kPayloadValue, 0);
  proto::WavelengthsResponse m;
  m.first_pixel = req.first_pixel;
  m.count = req.count;
  for (uint16_t i = 0; i < req.count; ++i) {
    m.wavelength_pm[i] = hal_.PixelWavelengthPm(static_cast<uint16_t>(req.first_pixel + i));
  }
  return Respond(f, m);
}

proto::StatusResponse Firmware::Status() const {
  proto::StatusResponse s;
  s.uptime_us = now_us_ - start_us_;
  s.position = EncoderPose();
  s.target = target_;
  if (phase_ == Phase::kLegs || phase_ == Phase::kStopping) {
    for (size_t k = 0; k < kAxisCount; ++k) {
      if (trajectory_.from().mdeg[k] != trajectory_.to().mdeg[k])
        s.moving_mask |= static_cast<uint8_t>(1u << k);
    }
  } else if (phase_ == Phase::kHomingAxis) {
    s.moving_mask = static_cast<uint8_t>(1u << Idx(kHomingOrder[home_axis_index_]));
  }
  s.homed_mask = homed_mask_;
  if (!motion_active()) {
    s.motion_state = proto::MotionState::kIdle;
  } else if (phase_ == Phase::kStopping) {
    s.motion_state = proto::MotionState::kStopping;
  } else if (kind_ == proto::MotionKind::kHome) {
    s.motion_state = proto::MotionState::kHoming;
  } else if (kind_ == proto::MotionKind::kPark) {
    s.motion_state = proto::MotionState::kParking;
  } else {
    s.motion_state = proto::MotionState::kMoving;
  }
  s.measurement_state = measuring_ ? proto::MeasurementState::kIntegrating : proto::MeasurementState::kIdle;
  s.faults = faults_;
  s.lamp_state = lamp_state();
  s.shutter_open = shutter_open_;
  s.lamp_on_ms = lamp_on_ ? SaturatingU32((now_us_ - lamp_on_since_us_) / 1000) : 0;
  for (int k = 0; k < proto::kTemperatureCount; ++k) {
    s.temperature_mc[static_cast<size_t>(k)] = hal_.ReadTemperatureMc(static_cast<TemperatureSensor>(k));
  }
  s.watchdog_timeout_ms = watchdog_timeout_ms_;
  s.rx_frames = rx_frames_;
  s.rx_errors = rx_errors_;
  s.duplicates = duplicates_;
  return s;
}

proto::ConfigResponse Firmware::Config() const {
  proto::ConfigResponse c;
  c.axes = config_.axes;
  c.min_separation_mdeg = config_.min_separation_mdeg;
  c.park = config_.park;
  c.pixel_count = pixel_count_;
  c.max_averages = config_.max_averages;
  c.saturation_counts = hal_.SaturationCounts();
  c.min_integration_us = config_.min_integration_us;
  c.max_integration_us = config_.max_integration_us;
  c.watchdog_timeout_ms = watchdog_timeout_ms_;
  c.lamp_warmup_ms = config_.lamp_warmup_ms;
  c.over_temperature_mc = config_.over_temperature_mc;
  if (pixel_count_ > 0) {
    c.wavelength_first_pm = hal_.PixelWavelengthPm(0);
    c.wavelength_last_pm = hal_.PixelWavelengthPm(static_cast<uint16_t>(pixel_count_ - 1));
  }
  return c;
}

// ---- Step ----------------------------------------------------------------------------------------------

void Firmware::Step(uint64_t now_us) {
  if (now_us > now_us_) now_us_ = now_us;  // monotonic
  MonitorFaults();
  StepLamp();
  StepWatchdog();
  StepMotion();
  StepMeasurement();
}

}  // namespace nacre::fw
