// The Firmware's safety: the Abort, SetLamp, ClearFaults and SetWatchdog requests, the lamp's state and the
// detection of its failure, fault latching and monitoring (limit switches, stalls, following error,
// temperatures) and the host watchdog.
#include "firmware-host/firmware/firmware.h"
#include "firmware-host/firmware/firmware_internal.h"

namespace nacre::fw {

using internal::Abs32;
using internal::Idx;
using proto::ErrorCode;
using proto::FrameView;

// ---- Requests ------------------------------------------------------------------------------------------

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

// ---- Lamp ----------------------------------------------------------------------------------------------

proto::LampState Firmware::lamp_state() const {
  if (lamp_failed_) return proto::LampState::kFailed;
  if (!lamp_on_) return proto::LampState::kOff;
  if (now_us_ - lamp_on_since_us_ < static_cast<uint64_t>(config_.lamp_warmup_ms) * 1000) {
    return proto::LampState::kWarmingUp;
  }
  return proto::LampState::kReady;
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

// ---- Faults and watchdog -------------------------------------------------------------------------------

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

}  // namespace nacre::fw
