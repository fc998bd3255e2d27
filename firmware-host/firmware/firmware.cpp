#include "firmware-host/firmware/firmware.h"

#include <algorithm>

#include "firmware-host/protocol/crc32.h"

namespace nacre::fw {

using proto::ErrorCode;
using proto::FrameView;
using proto::MessageType;
using proto::Pose;

namespace {

constexpr size_t Idx(Axis a) { return static_cast<size_t>(a); }
constexpr Axis kHomingOrder[kAxisCount] = {Axis::kDetectorZenith, Axis::kSourceZenith, Axis::kSourceAzimuth,
                                           Axis::kDetectorAzimuth};

int32_t Abs32(int32_t v) { return v < 0 ? -v : v; }
uint32_t SaturatingU32(uint64_t v) { return v > 0xFFFFFFFFu ? 0xFFFFFFFFu : static_cast<uint32_t>(v); }

// Key of a request for the replay cache: CRC-32 of type, flags and payload (seq is compared separately).
uint32_t RequestKey(const FrameView& f) {
  const uint8_t head[2] = {f.header.type, f.header.flags};
  return proto::Crc32Final(proto::Crc32Update(proto::Crc32Update(proto::kCrc32Init, head), f.payload));
}

// Position after moving from `start` toward `target` at `speed` for `elapsed_us`; *reached when there.
int32_t MoveToward(int32_t start, int32_t target, int32_t speed_mdeg_s, uint64_t elapsed_us, bool* reached) {
  const int64_t travel = static_cast<int64_t>(speed_mdeg_s) * static_cast<int64_t>(elapsed_us) / 1000000;
  const int64_t dist = static_cast<int64_t>(target) - start;
  const int64_t len = dist < 0 ? -dist : dist;
  if (travel >= len) {
    *reached = true;
    return target;
  }
  *reached = false;
  return static_cast<int32_t>(start + (dist < 0 ? -travel : travel));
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

template <typename M>
size_t Firmware::Respond(const FrameView& frame, const M& m) {
  return proto::EncodeResponse(static_cast<MessageType>(frame.header.type), frame.header.seq, m, tx_);
}

template <typename M>
void Firmware::SendEvent(const M& m) {
  std::array<uint8_t, proto::kMaxEncodedFrame> out;
  const size_t n = proto::EncodeEvent(m, event_seq_++, out);
  if (n > 0) hal_.Transmit(event_link_, std::span<const uint8_t>(out.data(), n));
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

size_t Firmware::OnHome(const FrameView& f, const proto::HomeRequest& req) {
  if (req.axis_mask != 0 && req.axis_mask != proto::kAllAxesMask)
    return Error(f, ErrorCode::kUnsupported, req.axis_mask);
  if (motion_active()) return Error(f, ErrorCode::kBusy, proto::kBusyMotion);
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  const uint32_t blocking = faults_ & proto::fault::kMotionBlocking;
  if (blocking != 0) return Error(f, ErrorCode::kFaultActive, blocking);
  pending_park_ = false;
  kind_ = proto::MotionKind::kHome;
  motion_id_ = next_motion_id_++;
  if (all_homed()) {
    // Positions are known: first go to the park pose on a checked path, where homing is safe.
    Pose from;
    for (int k = 0; k < kAxisCount; ++k)
      from.mdeg[static_cast<size_t>(k)] =
          setpoint_raw_[static_cast<size_t>(k)] + offset_mdeg_[static_cast<size_t>(k)];
    if (!PlanSafeLegs(from, config_.park)) return Error(f, ErrorCode::kForbiddenZone, 0);
    home_stage_ = 0;
    StartLegs(kind_, motion_id_);
  } else {
    // Unknown positions: the homing order is safe from the park pose (docs/firmware.md).
    home_stage_ = 1;
    home_axis_index_ = 0;
    homed_mask_ = 0;
    StartHomingAxis();
  }
  return Respond(f, proto::MotionAccepted{motion_id_, 0});
}

size_t Firmware::OnMoveTo(const FrameView& f, const proto::MoveToRequest& req) {
  if (motion_active()) return Error(f, ErrorCode::kBusy, proto::kBusyMotion);
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  const uint32_t blocking = faults_ & proto::fault::kMotionBlocking;
  if (blocking != 0) return Error(f, ErrorCode::kFaultActive, blocking);
  if (!all_homed()) return Error(f, ErrorCode::kNotHomed, homed_mask_);
  const int bad_axis = FirstAxisOutsideLimits(config_.axes, req.target);
  if (bad_axis >= 0) return Error(f, ErrorCode::kOutOfLimits, static_cast<uint32_t>(bad_axis));
  Pose from;
  for (size_t k = 0; k < kAxisCount; ++k) from.mdeg[k] = setpoint_raw_[k] + offset_mdeg_[k];
  double bad_fraction = 0;
  if (!PathClear(from, req.target, RequiredSeparationMdeg(from), &bad_fraction)) {
    return Error(f, ErrorCode::kForbiddenZone, static_cast<uint32_t>(bad_fraction * 1e6));
  }
  pending_park_ = false;
  legs_[0] = req.target;
  leg_count_ = 1;
  StartLegs(proto::MotionKind::kMove, next_motion_id_++);
  return Respond(f, proto::MotionAccepted{motion_id_, SaturatingU32(trajectory_.duration_us())});
}

size_t Firmware::OnStop(const FrameView& f, const proto::StopRequest&) {
  pending_park_ = false;
  StopMotion(ErrorCode::kStopped);
  if (measuring_) FinishMeasurement(ErrorCode::kAborted);
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnAbort(const FrameView& f, const proto::AbortRequest&) {
  pending_park_ = false;
  if (motion_active()) {
    HaltMotion(ErrorCode::kAborted);
  } else {
    // Hold where the axes are, even if that is not where they were told to be (an arm pushed by hand):
    // this is how a following error is acknowledged before ClearFaults.
    HoldAtEncoders();
  }
  if (measuring_) FinishMeasurement(ErrorCode::kAborted);
  shutter_open_ = false;
  hal_.SetShutter(false);
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnSetShutter(const FrameView& f, const proto::SetShutterRequest& req) {
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  shutter_open_ = req.open;
  hal_.SetShutter(req.open);
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnSetLamp(const FrameView& f, const proto::SetLampRequest& req) {
  if (measuring_ && !measure_.dark) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  if (req.on) {
    const uint32_t blocking = faults_ & (proto::fault::kOverTemperature | proto::fault::kLampFailure);
    if (blocking != 0) return Error(f, ErrorCode::kFaultActive, blocking);
    if (!lamp_on_) {
      lamp_on_ = true;
      lamp_bad_ = false;
      lamp_on_since_us_ = now_us_;
      hal_.SetLampPower(true);
    }
  } else {
    lamp_on_ = false;
    hal_.SetLampPower(false);
  }
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnMeasure(const FrameView& f, const proto::MeasureRequest& req) {
  if (motion_active()) return Error(f, ErrorCode::kBusy, proto::kBusyMotion);
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  if (req.integration_us < config_.min_integration_us || req.integration_us > config_.max_integration_us) {
    return Error(f, ErrorCode::kPayloadValue, 0);
  }
  const uint64_t sat = hal_.SaturationCounts();
  if (req.averages == 0 || req.averages > config_.max_averages || sat * req.averages > 0xFFFFFFFFull) {
    return Error(f, ErrorCode::kPayloadValue, 4);
  }
  if (faults_ & proto::fault::kSpectrometer) return Error(f, ErrorCode::kFaultActive, faults_);
  if (!req.dark) {
    const uint32_t blocking = faults_ & (proto::fault::kLampFailure | proto::fault::kOverTemperature);
    if (blocking != 0) return Error(f, ErrorCode::kFaultActive, blocking);
    if (lamp_state() != proto::LampState::kReady) {
      return Error(f, ErrorCode::kLampNotReady, static_cast<uint32_t>(lamp_state()));
    }
  }
  measuring_ = true;
  measure_ = req;
  measurement_id_ = next_measurement_id_++;
  exposures_done_ = 0;
  exposing_ = false;
  peak_counts_ = 0;
  last_measurement_ok_ = false;  // sum_ is about to hold a new measurement
  std::fill_n(sum_.begin(), pixel_count_, 0u);
  std::fill_n(saturated_.begin(), pixel_count_, false);
  measure_start_us_ = now_us_;
  shutter_before_ = shutter_open_;
  const bool want_open = !req.dark;
  settle_until_us_ = now_us_ + (want_open != shutter_open_ ? config_.shutter_settle_us : 0);
  shutter_open_ = want_open;
  hal_.SetShutter(want_open);
  const uint64_t expected =
      (settle_until_us_ - now_us_) + static_cast<uint64_t>(req.averages) * req.integration_us;
  return Respond(f, proto::MeasureAccepted{measurement_id_, SaturatingU32(expected)});
}

size_t Firmware::OnSelectSlot(const FrameView& f, const proto::SelectSlotRequest& req) {
  if (!hal_.HasSampleChanger()) return Error(f, ErrorCode::kUnsupported, 0);
  if (motion_active()) return Error(f, ErrorCode::kBusy, proto::kBusyMotion);
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  if (!hal_.SelectSlot(req.slot)) return Error(f, ErrorCode::kUnsupported, 1);
  return Respond(f, proto::AckResponse{});
}

size_t Firmware::OnReadSpectrum(const FrameView& f, const proto::ReadSpectrumRequest& req) {
  if (measuring_) return Error(f, ErrorCode::kBusy, proto::kBusyMeasurement);
  // Only the last measurement, and only once it has finished normally, is held.
  if (!last_measurement_ok_ || req.measurement_id != measurement_id_)
    return Error(f, ErrorCode::kPayloadValue, 0);
  if (static_cast<uint32_t>(req.first_pixel) + req.count > pixel_count_)
    return Error(f, ErrorCode::kPayloadValue, 4);
  proto::SpectrumChunkEvent chunk;
  chunk.measurement_id = measurement_id_;
  chunk.total_pixels = pixel_count_;
  chunk.first_pixel = req.first_pixel;
  chunk.count = req.count;
  std::copy_n(sum_.begin() + req.first_pixel, req.count, chunk.counts.begin());
  return Respond(f, chunk);
}

size_t Firmware::OnClearFaults(const FrameView& f, const proto::ClearFaultsRequest& req) {
  uint32_t clear = req.mask & faults_;
  for (int k = 0; k < kAxisCount; ++k) {
    const Axis a = static_cast<Axis>(k);
    if (hal_.LimitSwitch(a)) clear &= ~proto::fault::LimitAxis(k);
    if (hal_.AxisStalled(a)) clear &= ~proto::fault::StallAxis(k);
    if (Abs32(hal_.ReadAxisEncoder(a) - setpoint_raw_[Idx(a)]) > config_.following_error_mdeg) {
      clear &= ~proto::fault::kFollowingError;
    }
  }
  for (int s = 0; s < proto::kTemperatureCount; ++s) {
    if (hal_.ReadTemperatureMc(static_cast<TemperatureSensor>(s)) >
        config_.over_temperature_mc - config_.temperature_hysteresis_mc) {
      clear &= ~proto::fault::kOverTemperature;
    }
  }
  faults_ &= ~clear;
  if (clear & proto::fault::kLampFailure) lamp_failed_ = false;
  return Respond(f, proto::ClearFaultsResponse{faults_ & req.mask});
}

size_t Firmware::OnSetWatchdog(const FrameView& f, const proto::SetWatchdogRequest& req) {
  if (req.timeout_ms < config_.watchdog_min_ms || req.timeout_ms > config_.watchdog_max_ms) {
    return Error(f, ErrorCode::kPayloadValue, 0);
  }
  watchdog_timeout_ms_ = req.timeout_ms;
  return Respond(f, proto::AckResponse{});
}

// ---- Status and configuration ------------------------------------------------------------------------

proto::LampState Firmware::lamp_state() const {
  if (lamp_failed_) return proto::LampState::kFailed;
  if (!lamp_on_) return proto::LampState::kOff;
  if (now_us_ - lamp_on_since_us_ < static_cast<uint64_t>(config_.lamp_warmup_ms) * 1000) {
    return proto::LampState::kWarmingUp;
  }
  return proto::LampState::kReady;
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

void Firmware::RaiseFault(uint32_t bits, ErrorCode code, uint8_t axis, bool always_report) {
  const uint32_t raised = bits & ~faults_;
  if (raised == 0 && !always_report) return;
  faults_ |= bits;
  proto::FaultEvent ev;
  ev.raised = always_report ? bits : raised;
  ev.active = faults_;
  ev.code = code;
  ev.axis = axis;
  ev.time_us = now_us_ - start_us_;
  SendEvent(ev);
  if (raised & proto::fault::kMotionBlocking) {
    pending_park_ = false;
    if (motion_active()) HaltMotion(code);
  }
  if (raised & proto::fault::kOverTemperature) {
    lamp_on_ = false;
    hal_.SetLampPower(false);
  }
  if (raised & (proto::fault::kOverTemperature | proto::fault::kLampFailure)) {
    if (measuring_ && (!measure_.dark || (raised & proto::fault::kOverTemperature))) FinishMeasurement(code);
    shutter_open_ = false;
    hal_.SetShutter(false);
  }
}

void Firmware::MonitorFaults() {
  for (int k = 0; k < kAxisCount; ++k) {
    const Axis a = static_cast<Axis>(k);
    const auto axis = static_cast<uint8_t>(k);
    if (hal_.LimitSwitch(a)) RaiseFault(proto::fault::LimitAxis(k), ErrorCode::kLimitSwitch, axis);
    if (hal_.AxisStalled(a)) RaiseFault(proto::fault::StallAxis(k), ErrorCode::kStall, axis);
    if (Abs32(hal_.ReadAxisEncoder(a) - setpoint_raw_[Idx(a)]) > config_.following_error_mdeg) {
      RaiseFault(proto::fault::kFollowingError, ErrorCode::kFollowingError, axis);
    }
  }
  for (int s = 0; s < proto::kTemperatureCount; ++s) {
    if (hal_.ReadTemperatureMc(static_cast<TemperatureSensor>(s)) > config_.over_temperature_mc) {
      RaiseFault(proto::fault::kOverTemperature, ErrorCode::kOverTemperature, proto::kNoAxis);
    }
  }
}

void Firmware::StepLamp() {
  if (!lamp_on_) {
    lamp_bad_ = false;
    return;
  }
  if (hal_.LampOk()) {
    lamp_bad_ = false;
    return;
  }
  if (!lamp_bad_) {
    lamp_bad_ = true;
    lamp_bad_since_us_ = now_us_;
  }
  if (now_us_ - lamp_bad_since_us_ >= static_cast<uint64_t>(config_.lamp_fail_debounce_ms) * 1000) {
    lamp_on_ = false;
    lamp_failed_ = true;
    hal_.SetLampPower(false);
    RaiseFault(proto::fault::kLampFailure, ErrorCode::kLampFailure, proto::kNoAxis);
  }
}

void Firmware::StepWatchdog() {
  if (!watchdog_armed_ || watchdog_fired_) return;
  if (now_us_ - last_rx_us_ < static_cast<uint64_t>(watchdog_timeout_ms_) * 1000) return;
  watchdog_fired_ = true;
  shutter_open_ = false;
  hal_.SetShutter(false);
  if (measuring_) FinishMeasurement(ErrorCode::kWatchdog);
  RaiseFault(proto::fault::kWatchdog, ErrorCode::kWatchdog, proto::kNoAxis, /*always_report=*/true);
  StopMotion(ErrorCode::kWatchdog);
  pending_park_ = true;  // once the axes are at rest
}

// ---- Motion ----------------------------------------------------------------------------------------------

Pose Firmware::EncoderPose() const {
  Pose p;
  for (int k = 0; k < kAxisCount; ++k) {
    p.mdeg[static_cast<size_t>(k)] =
        hal_.ReadAxisEncoder(static_cast<Axis>(k)) + offset_mdeg_[static_cast<size_t>(k)];
  }
  return p;
}

void Firmware::CommandSetpoints(const Pose& logical) {
  for (int k = 0; k < kAxisCount; ++k) {
    const auto i = static_cast<size_t>(k);
    const int32_t raw = logical.mdeg[i] - offset_mdeg_[i];
    if (raw != setpoint_raw_[i]) {
      setpoint_raw_[i] = raw;
      hal_.SetAxisSetpoint(static_cast<Axis>(k), raw);
    }
  }
}

int32_t Firmware::RequiredSeparationMdeg(const Pose& from) const {
  // PathClear adds 2 mdeg of rounding margin, so a start closer than min + 2 mdeg would fail at s = 0 and
  // the arms could never leave. Such a start may move along paths that stay within 3 mdeg of its own
  // separation, but never more than 1° (the following-error tolerance, how far a halt can leave the path)
  // inside the zone.
  const double start_mdeg = SeparationRad(from) * (180000.0 / 3.14159265358979323846);
  const int32_t own = static_cast<int32_t>(start_mdeg) - 3;
  const int32_t floor_mdeg = config_.min_separation_mdeg - config_.following_error_mdeg;
  return std::max(floor_mdeg, std::min(config_.min_separation_mdeg, own));
}

bool Firmware::LegsClear(const Pose& from, const Pose* legs, int count) const {
  Pose at = from;
  for (int i = 0; i < count; ++i) {
    if (FirstAxisOutsideLimits(config_.axes, legs[i]) >= 0) return false;
    if (!PathClear(at, legs[i], RequiredSeparationMdeg(at), nullptr)) return false;
    at = legs[i];
  }
  return true;
}

bool Firmware::PlanSafeLegs(const Pose& from, const Pose& goal) {
  // Candidates, tried in order: straight; detector to the pole first; source down to the goal's zenith
  // first; both; and the same after swinging the source azimuth 90° either way (when the arms share a
  // meridian with the source between the detector and the pole). Each leg is checked like a MoveTo.
  const size_t ti = Idx(Axis::kSourceZenith), pi = Idx(Axis::kSourceAzimuth), to = Idx(Axis::kDetectorZenith);
  const int32_t pole = config_.axes[to].min_mdeg;
  const int32_t quarter = 90000;
  std::array<Pose, kMaxLegs> c{};
  for (int variant = 0; variant < 9; ++variant) {
    int n = 0;
    Pose at = from;
    const int swing = variant < 3 ? 0 : (variant < 6 ? 1 : -1);
    if (swing != 0) {
      at.mdeg[pi] += swing * quarter;
      c[static_cast<size_t>(n++)] = at;
    }
    const int order = variant % 3;  // 0: direct, 1: detector to the pole first, 2: source first then detector
    if (order == 1) {
      at.mdeg[to] = pole;
      c[static_cast<size_t>(n++)] = at;
    } else if (order == 2) {
      at.mdeg[ti] = goal.mdeg[ti];
      c[static_cast<size_t>(n++)] = at;
      at.mdeg[to] = pole;
      c[static_cast<size_t>(n++)] = at;
    }
    c[static_cast<size_t>(n++)] = goal;
    if (LegsClear(from, c.data(), n)) {
      std::copy_n(c.begin(), n, legs_.begin());
      leg_count_ = n;
      return true;
    }
  }
  return false;
}

void Firmware::StartLegs(proto::MotionKind kind, uint32_t motion_id) {
  kind_ = kind;
  motion_id_ = motion_id;
  leg_index_ = 0;
  StartNextLeg();
}

void Firmware::StartNextLeg() {
  Pose from;
  for (size_t k = 0; k < kAxisCount; ++k) from.mdeg[k] = setpoint_raw_[k] + offset_mdeg_[k];
  target_ = legs_[static_cast<size_t>(leg_index_)];
  trajectory_.Plan(from, target_, config_.axes, now_us_);
  phase_ = Phase::kLegs;
}

void Firmware::StartHomingAxis() {
  const Axis a = kHomingOrder[home_axis_index_];
  phase_ = Phase::kHomingAxis;
  home_step_ = HomeStep::kSeekFast;
  home_step_start_raw_ = setpoint_raw_[Idx(a)];
  home_step_start_us_ = now_us_;
}

void Firmware::StepMotion() {
  if (phase_ == Phase::kLegs || phase_ == Phase::kStopping) {
    CommandSetpoints(trajectory_.At(now_us_));
    if (trajectory_.Done(now_us_)) {
      if (phase_ == Phase::kStopping) {
        FinishMotion(stop_result_);
      } else if (++leg_index_ < leg_count_) {
        StartNextLeg();
      } else if (kind_ == proto::MotionKind::kHome && home_stage_ == 0) {
        home_stage_ = 1;
        home_axis_index_ = 0;
        homed_mask_ = 0;
        StartHomingAxis();
      } else {
        FinishMotion(ErrorCode::kOk);
      }
    }
  } else if (phase_ == Phase::kHomingAxis) {
    StepHoming();
  }
  if (!motion_active() && pending_park_) {
    pending_park_ = false;
    Pose from;
    for (size_t k = 0; k < kAxisCount; ++k) from.mdeg[k] = setpoint_raw_[k] + offset_mdeg_[k];
    if (all_homed() && (faults_ & proto::fault::kMotionBlocking) == 0 && PlanSafeLegs(from, config_.park)) {
      StartLegs(proto::MotionKind::kPark, next_motion_id_++);
    } else {
      RaiseFault(proto::fault::kParkBlocked, ErrorCode::kParkBlocked, proto::kNoAxis);
    }
  }
}

void Firmware::StepHoming() {
  const Axis a = kHomingOrder[home_axis_index_];
  const size_t i = Idx(a);
  const proto::AxisConfig& ax = config_.axes[i];
  const HomingConfig& h = config_.homing;
  const int32_t dir = ax.home_direction;
  const uint64_t elapsed = now_us_ - home_step_start_us_;
  auto begin_step = [&](HomeStep step, int32_t target_raw) {
    home_step_ = step;
    home_step_start_raw_ = setpoint_raw_[i];
    home_step_start_us_ = now_us_;
    home_step_target_raw_ = target_raw;
  };
  auto fail = [&]() {
    RaiseFault(proto::fault::kHomingFailed, ErrorCode::kHomingFailed, static_cast<uint8_t>(i));
    if (motion_active()) HaltMotion(ErrorCode::kHomingFailed);
  };
  auto command = [&](int32_t raw) {
    if (raw != setpoint_raw_[i]) {
      setpoint_raw_[i] = raw;
      hal_.SetAxisSetpoint(a, raw);
    }
  };
  bool reached = false;
  switch (home_step_) {
    case HomeStep::kSeekFast:
    case HomeStep::kSeekSlow: {
      if (hal_.HomeSwitch(a)) {
        if (home_step_ == HomeStep::kSeekFast) {
          begin_step(HomeStep::kBackoff, hal_.ReadAxisEncoder(a) - dir * h.backoff_mdeg);
        } else {
          // The switch edge is the axis's reference: logical = raw + offset.
          const int32_t edge_raw = hal_.ReadAxisEncoder(a);
          offset_mdeg_[i] = ax.home_switch_mdeg - edge_raw;
          command(edge_raw);
          begin_step(HomeStep::kPostMove, edge_raw - dir * h.post_home_offset_mdeg);
        }
        return;
      }
      const bool fast = home_step_ == HomeStep::kSeekFast;
      const int32_t limit = fast ? h.max_travel_mdeg : 2 * h.backoff_mdeg;
      const int32_t far = home_step_start_raw_ + dir * limit;
      const int32_t raw = MoveToward(home_step_start_raw_, far,
                                     fast ? h.seek_speed_mdeg_s : h.slow_speed_mdeg_s, elapsed, &reached);
      if (reached) {
        fail();  // no switch within the allowed travel
        return;
      }
      command(raw);
      return;
    }
    case HomeStep::kBackoff:
    case HomeStep::kPostMove: {
      command(
          MoveToward(home_step_start_raw_, home_step_target_raw_, h.seek_speed_mdeg_s, elapsed, &reached));
      if (!reached) return;
      if (home_step_ == HomeStep::kBackoff) {
        if (hal_.HomeSwitch(a)) {
          fail();  // switch stuck on
          return;
        }
        begin_step(HomeStep::kSeekSlow, 0);
        return;
      }
      // Homed once back inside the soft range (a homing stopped before this leaves the axis unhomed).
      homed_mask_ |= static_cast<uint8_t>(1u << i);
      if (++home_axis_index_ < kAxisCount) {
        StartHomingAxis();
        return;
      }
      // All axes homed: go to the park pose on a checked path.
      home_stage_ = 2;
      Pose from;
      for (size_t k = 0; k < kAxisCount; ++k) from.mdeg[k] = setpoint_raw_[k] + offset_mdeg_[k];
      if (!PlanSafeLegs(from, config_.park)) {
        FinishMotion(ErrorCode::kForbiddenZone);
        return;
      }
      leg_index_ = 0;
      StartNextLeg();
      return;
    }
  }
}

void Firmware::FinishMotion(ErrorCode result) {
  phase_ = Phase::kIdle;
  proto::MotionDoneEvent ev;
  ev.motion_id = motion_id_;
  ev.kind = kind_;
  ev.result = result;
  ev.position = EncoderPose();
  SendEvent(ev);
}

void Firmware::HaltMotion(ErrorCode result) {
  HoldAtEncoders();
  FinishMotion(result);
}

void Firmware::StopMotion(ErrorCode result) {
  if (phase_ == Phase::kLegs) {
    trajectory_.Stop(now_us_);
    phase_ = Phase::kStopping;
    stop_result_ = result;
  } else if (phase_ == Phase::kHomingAxis) {
    HaltMotion(result);
  }
}

void Firmware::HoldAtEncoders() {
  for (int k = 0; k < kAxisCount; ++k) {
    const Axis a = static_cast<Axis>(k);
    setpoint_raw_[Idx(a)] = hal_.ReadAxisEncoder(a);
    hal_.SetAxisSetpoint(a, setpoint_raw_[Idx(a)]);
  }
}

// ---- Measurement -----------------------------------------------------------------------------------------

void Firmware::StepMeasurement() {
  if (!measuring_ || now_us_ < settle_until_us_) return;
  if (!exposing_) {
    hal_.StartIntegration(measure_.integration_us);
    exposing_ = true;
    exposure_deadline_us_ = now_us_ + measure_.integration_us + config_.spectrometer_timeout_margin_us;
    return;
  }
  if (!hal_.IntegrationReady()) {
    if (now_us_ > exposure_deadline_us_) {
      RaiseFault(proto::fault::kSpectrometer, ErrorCode::kSpectrometerTimeout, proto::kNoAxis);
      FinishMeasurement(ErrorCode::kSpectrometerTimeout);
    }
    return;
  }
  hal_.ReadPixels(std::span<uint32_t>(read_.data(), pixel_count_));
  const uint32_t sat = hal_.SaturationCounts();
  for (size_t p = 0; p < pixel_count_; ++p) {
    const uint32_t v = std::min(read_[p], sat);
    sum_[p] += v;
    if (v >= sat) saturated_[p] = true;
    peak_counts_ = std::max(peak_counts_, v);
  }
  exposing_ = false;
  if (++exposures_done_ < measure_.averages) {
    hal_.StartIntegration(measure_.integration_us);
    exposing_ = true;
    exposure_deadline_us_ = now_us_ + measure_.integration_us + config_.spectrometer_timeout_margin_us;
    return;
  }
  // Done: shutter back as it was, stream the summed spectrum, then the summary.
  shutter_open_ = shutter_before_;
  hal_.SetShutter(shutter_before_);
  proto::SpectrumChunkEvent chunk;
  chunk.measurement_id = measurement_id_;
  chunk.total_pixels = pixel_count_;
  for (size_t first = 0; first < pixel_count_; first += proto::kMaxPixelsPerChunk) {
    const size_t n = std::min<size_t>(proto::kMaxPixelsPerChunk, pixel_count_ - first);
    chunk.first_pixel = static_cast<uint16_t>(first);
    chunk.count = static_cast<uint16_t>(n);
    std::copy_n(sum_.begin() + static_cast<std::ptrdiff_t>(first), n, chunk.counts.begin());
    SendEvent(chunk);
  }
  FinishMeasurement(ErrorCode::kOk);
}

void Firmware::FinishMeasurement(ErrorCode result) {
  measuring_ = false;
  last_measurement_ok_ = result == ErrorCode::kOk;
  exposing_ = false;
  if (result != ErrorCode::kOk) {
    shutter_open_ = false;
    hal_.SetShutter(false);
  }
  proto::MeasurementDoneEvent ev;
  ev.measurement_id = measurement_id_;
  ev.result = result;
  ev.dark = measure_.dark;
  ev.integration_us = measure_.integration_us;
  ev.averages = exposures_done_;
  ev.saturated_pixels =
      static_cast<uint16_t>(std::count(saturated_.begin(), saturated_.begin() + pixel_count_, true));
  ev.start_us = measure_start_us_ - start_us_;
  ev.end_us = now_us_ - start_us_;
  ev.peak_counts = peak_counts_;
  ev.spectrometer_temp_mc = hal_.ReadTemperatureMc(TemperatureSensor::kSpectrometer);
  SendEvent(ev);
}

}  // namespace nacre::fw
