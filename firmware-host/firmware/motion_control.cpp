// The Firmware's motion: the Home, MoveTo and Stop requests, safe multi-leg paths, and the stepping of the
// legs and of the homing sequence (seek the switch fast, back off, seek it slowly, move off it). The geometry
// and the trajectory profile come from the planner (motion.h), which stays free of the Firmware and the HAL.
#include <algorithm>

#include "firmware-host/firmware/firmware.h"
#include "firmware-host/firmware/firmware_internal.h"

namespace nacre::fw {

using internal::Idx;
using internal::kHomingOrder;
using internal::SaturatingU32;
using proto::ErrorCode;
using proto::FrameView;
using proto::Pose;

namespace {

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

// ---- Requests ------------------------------------------------------------------------------------------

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

// ---- Paths and legs ------------------------------------------------------------------------------------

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

// ---- Homing --------------------------------------------------------------------------------------------

void Firmware::StartHomingAxis() {
  const Axis a = kHomingOrder[home_axis_index_];
  phase_ = Phase::kHomingAxis;
  home_step_ = HomeStep::kSeekFast;
  home_step_start_raw_ = setpoint_raw_[Idx(a)];
  home_step_start_us_ = now_us_;
}

void Firmware::StepHoming() {
  switch (home_step_) {
    case HomeStep::kSeekFast:
    case HomeStep::kSeekSlow:
      StepHomingSeek();
      return;
    case HomeStep::kBackoff:
    case HomeStep::kPostMove:
      StepHomingMove();
      return;
  }
}

void Firmware::StepHomingSeek() {
  const Axis a = kHomingOrder[home_axis_index_];
  const size_t i = Idx(a);
  const proto::AxisConfig& ax = config_.axes[i];
  const HomingConfig& h = config_.homing;
  const int32_t dir = ax.home_direction;
  if (hal_.HomeSwitch(a)) {
    if (home_step_ == HomeStep::kSeekFast) {
      BeginHomeStep(HomeStep::kBackoff, hal_.ReadAxisEncoder(a) - dir * h.backoff_mdeg);
    } else {
      // The switch edge is the axis's reference: logical = raw + offset.
      const int32_t edge_raw = hal_.ReadAxisEncoder(a);
      offset_mdeg_[i] = ax.home_switch_mdeg - edge_raw;
      CommandHomingSetpoint(edge_raw);
      BeginHomeStep(HomeStep::kPostMove, edge_raw - dir * h.post_home_offset_mdeg);
    }
    return;
  }
  const bool fast = home_step_ == HomeStep::kSeekFast;
  const int32_t limit = fast ? h.max_travel_mdeg : 2 * h.backoff_mdeg;
  const int32_t far = home_step_start_raw_ + dir * limit;
  bool reached = false;
  const int32_t raw = MoveToward(home_step_start_raw_, far, fast ? h.seek_speed_mdeg_s : h.slow_speed_mdeg_s,
                                 now_us_ - home_step_start_us_, &reached);
  if (reached) {
    FailHoming();  // no switch within the allowed travel
    return;
  }
  CommandHomingSetpoint(raw);
}

void Firmware::StepHomingMove() {
  const Axis a = kHomingOrder[home_axis_index_];
  const size_t i = Idx(a);
  bool reached = false;
  CommandHomingSetpoint(MoveToward(home_step_start_raw_, home_step_target_raw_,
                                   config_.homing.seek_speed_mdeg_s, now_us_ - home_step_start_us_,
                                   &reached));
  if (!reached) return;
  if (home_step_ == HomeStep::kBackoff) {
    if (hal_.HomeSwitch(a)) {
      FailHoming();  // switch stuck on
      return;
    }
    BeginHomeStep(HomeStep::kSeekSlow, 0);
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
}

// The three below act on the axis being homed, kHomingOrder[home_axis_index_].
void Firmware::BeginHomeStep(HomeStep step, int32_t target_raw) {
  home_step_ = step;
  home_step_start_raw_ = setpoint_raw_[Idx(kHomingOrder[home_axis_index_])];
  home_step_start_us_ = now_us_;
  home_step_target_raw_ = target_raw;
}

void Firmware::FailHoming() {
  RaiseFault(proto::fault::kHomingFailed, ErrorCode::kHomingFailed,
             static_cast<uint8_t>(Idx(kHomingOrder[home_axis_index_])));
  if (motion_active()) HaltMotion(ErrorCode::kHomingFailed);
}

void Firmware::CommandHomingSetpoint(int32_t raw) {
  const Axis a = kHomingOrder[home_axis_index_];
  if (raw != setpoint_raw_[Idx(a)]) {
    setpoint_raw_[Idx(a)] = raw;
    hal_.SetAxisSetpoint(a, raw);
  }
}

}  // namespace nacre::fw
