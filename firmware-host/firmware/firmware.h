// The rig controller's firmware as it runs on the microcontroller, built for the host: frame decoding and
// command dispatch, homing, coordinated trapezoidal motion with soft limits and the collision zone enforced
// along the whole path, measurement sequencing (shutter, integration, averaging, dark frames), the host
// watchdog and fault reporting. docs/firmware.md describes the behaviour; docs/protocol.md the wire.
//
// Use (the simulator's or the board's main loop):
//   Firmware fw(hal);            // all memory is inside the object: no heap, ever
//   fw.Start(now_us);            // power-on
//   loop: fw.OnBytesReceived(link, bytes) for every chunk a link delivers;
//         fw.Step(now_us) every tick (1 kHz on the board; the simulator may step at any rate)
// Time only comes in through Start/Step (monotonic µs); OnBytesReceived acts at the last Step's time.
// Output goes out through Hal::Transmit, one frame per call, from inside these calls.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "firmware-host/firmware/config.h"
#include "firmware-host/firmware/motion.h"
#include "firmware-host/hal.h"
#include "firmware-host/protocol/frame.h"
#include "firmware-host/protocol/messages.h"

namespace nacre::fw {

class Firmware {
 public:
  // `hal` must outlive the firmware. `config` is copied.
  explicit Firmware(Hal& hal, const RigConfig& config = DefaultRigConfig());
  Firmware(const Firmware&) = delete;
  Firmware& operator=(const Firmware&) = delete;

  // Power-on: lamp off, shutter closed, axes held where they are, not homed, watchdog armed.
  void Start(uint64_t now_us);
  // Feeds received bytes of one link; complete requests are executed and answered at once.
  void OnBytesReceived(Link link, std::span<const uint8_t> bytes);
  // Advances motion, homing, measurement, watchdog and fault monitoring to `now_us` (monotonic).
  void Step(uint64_t now_us);

  // Read-only views for the simulator and tests (the host sees the same through GetStatus/GetConfig).
  proto::StatusResponse Status() const;
  proto::ConfigResponse Config() const;
  const RigConfig& rig_config() const { return config_; }
  bool all_homed() const { return homed_mask_ == proto::kAllAxesMask; }
  uint32_t faults() const { return faults_; }

  // Replay cache: the last kReplaySlots responses, with the key (seq, CRC) of their requests
  // (docs/protocol.md; the protocol model firmware-host/protocol/link.pml has the same number).
  static constexpr int kReplaySlots = 8;

 private:
  // The members are defined by concept: firmware.cpp (link, dispatch, reports), motion_control.cpp,
  // measurement.cpp and safety.cpp; firmware_internal.h holds what they share.

  // ---- Link and dispatch ----
  void HandleFrame(Link link, const proto::FrameDecoder::Result& result);
  // Executes a request (size and flags already checked) and encodes its response into tx_; returns its size.
  size_t Execute(const proto::FrameView& frame);
  size_t Error(const proto::FrameView& frame, proto::ErrorCode code, uint32_t detail);
  template <typename M>
  size_t Respond(const proto::FrameView& frame, const M& m);
  template <typename M>
  void SendEvent(const M& m);
  // Decodes the frame's payload and runs `handler` on it, or answers the payload error.
  template <typename Req>
  size_t DecodeAndRun(const proto::FrameView& f,
                      size_t (Firmware::*handler)(const proto::FrameView&, const Req&));
  // One handler per request type (Execute's table); each answers into tx_ and returns the size.
  size_t OnIdentify(const proto::FrameView& f, const proto::IdentifyRequest& req);
  size_t OnPing(const proto::FrameView& f, const proto::PingRequest& req);
  size_t OnGetStatus(const proto::FrameView& f, const proto::GetStatusRequest& req);
  size_t OnGetConfig(const proto::FrameView& f, const proto::GetConfigRequest& req);
  size_t OnGetWavelengths(const proto::FrameView& f, const proto::GetWavelengthsRequest& req);
  size_t OnHome(const proto::FrameView& f, const proto::HomeRequest& req);
  size_t OnMoveTo(const proto::FrameView& f, const proto::MoveToRequest& req);
  size_t OnStop(const proto::FrameView& f, const proto::StopRequest& req);
  size_t OnAbort(const proto::FrameView& f, const proto::AbortRequest& req);
  size_t OnSetShutter(const proto::FrameView& f, const proto::SetShutterRequest& req);
  size_t OnSetLamp(const proto::FrameView& f, const proto::SetLampRequest& req);
  size_t OnMeasure(const proto::FrameView& f, const proto::MeasureRequest& req);
  size_t OnSelectSlot(const proto::FrameView& f, const proto::SelectSlotRequest& req);
  size_t OnReadSpectrum(const proto::FrameView& f, const proto::ReadSpectrumRequest& req);
  size_t OnClearFaults(const proto::FrameView& f, const proto::ClearFaultsRequest& req);
  size_t OnSetWatchdog(const proto::FrameView& f, const proto::SetWatchdogRequest& req);

  // ---- Motion ----
  enum class Phase : uint8_t { kIdle, kLegs, kStopping, kHomingAxis };
  enum class HomeStep : uint8_t { kSeekFast, kBackoff, kSeekSlow, kPostMove };
  proto::Pose EncoderPose() const;  // logical positions from the encoders
  void CommandSetpoints(const proto::Pose& logical);
  void StartLegs(proto::MotionKind kind, uint32_t motion_id);
  void StartNextLeg();
  void StartHomingAxis();
  void StepMotion();
  void StepHoming();      // the axis being homed: StepHomingSeek or StepHomingMove, by home_step_
  void StepHomingSeek();  // kSeekFast, kSeekSlow: toward the switch until it closes or the travel runs out
  void StepHomingMove();  // kBackoff, kPostMove: to home_step_target_raw_, then the next step or axis
  void BeginHomeStep(HomeStep step, int32_t target_raw);
  void FailHoming();                        // latches kHomingFailed for the axis being homed and halts
  void CommandHomingSetpoint(int32_t raw);  // of the axis being homed (to the HAL only when it changes)
  void FinishMotion(proto::ErrorCode result);
  void HaltMotion(proto::ErrorCode result);  // hold at the encoder positions at once
  void HoldAtEncoders();                     // setpoints := encoder positions on every axis
  // A move decelerates to rest (MotionDone when there); homing halts at once; idle: nothing. `result` goes
  // in the MotionDone.
  void StopMotion(proto::ErrorCode result);
  // Plans legs_ from `from` to `goal` through safe via-points; false when no candidate is clear.
  bool PlanSafeLegs(const proto::Pose& from, const proto::Pose& goal);
  bool LegsClear(const proto::Pose& from, const proto::Pose* legs, int count) const;
  // The separation a path from `from` must keep: the configured minimum, or, when `from` itself lies inside
  // the zone (an axis halted off its path by a fault), its own separation: such a pose may move only along
  // paths that never go deeper.
  int32_t RequiredSeparationMdeg(const proto::Pose& from) const;
  bool motion_active() const { return phase_ != Phase::kIdle; }

  // ---- Measurement, lamp, faults, watchdog ----
  void StepMeasurement();
  void FinishMeasurement(proto::ErrorCode result);
  void StepLamp();
  void MonitorFaults();
  // Latches `bits` and reports the newly latched ones in a Fault event (`always_report`: also when already
  // latched, as for each firing of the watchdog).
  void RaiseFault(uint32_t bits, proto::ErrorCode code, uint8_t axis, bool always_report = false);
  void StepWatchdog();
  proto::LampState lamp_state() const;

  Hal& hal_;
  RigConfig config_;
  uint64_t now_us_ = 0;
  uint64_t start_us_ = 0;
  uint16_t pixel_count_ = 0;

  // Links.
  std::array<proto::FrameDecoder, kLinkCount> decoders_{};
  Link event_link_ = Link::kUsb;
  std::array<uint8_t, proto::kMaxEncodedFrame> tx_{};
  uint16_t event_seq_ = 0;
  uint32_t duplicates_ = 0;
  uint32_t rx_errors_ = 0;
  uint32_t rx_frames_ = 0;
  struct Replay {
    bool valid = false;
    uint16_t seq = 0;
    uint32_t request_crc = 0;
    uint16_t size = 0;
    std::array<uint8_t, proto::kMaxEncodedFrame> bytes{};
  };
  std::array<Replay, kReplaySlots> replay_{};
  int replay_next_ = 0;

  // Axes.
  std::array<int32_t, kAxisCount> offset_mdeg_{};   // logical = raw + offset
  std::array<int32_t, kAxisCount> setpoint_raw_{};  // last commanded
  uint8_t homed_mask_ = 0;
  Phase phase_ = Phase::kIdle;
  proto::MotionKind kind_ = proto::MotionKind::kMove;
  uint32_t motion_id_ = 0;
  uint32_t next_motion_id_ = 1;
  proto::Pose target_{};
  Trajectory trajectory_;
  static constexpr int kMaxLegs = 5;
  std::array<proto::Pose, kMaxLegs> legs_{};
  int leg_count_ = 0;
  int leg_index_ = 0;
  // Homing: axis order, current axis, step and its reference point.
  int home_stage_ = 0;  // 0: legs to the park pose, 1: axes, 2: leg back to the park pose
  int home_axis_index_ = 0;
  HomeStep home_step_ = HomeStep::kSeekFast;
  int32_t home_step_start_raw_ = 0;
  uint64_t home_step_start_us_ = 0;
  int32_t home_step_target_raw_ = 0;
  bool pending_park_ = false;
  proto::ErrorCode stop_result_ = proto::ErrorCode::kStopped;

  // Lamp and shutter.
  bool lamp_on_ = false;
  bool lamp_failed_ = false;
  uint64_t lamp_on_since_us_ = 0;
  uint64_t lamp_bad_since_us_ = 0;
  bool lamp_bad_ = false;
  bool shutter_open_ = false;

  // Measurement.
  bool measuring_ = false;
  uint32_t measurement_id_ = 0;
  uint32_t next_measurement_id_ = 1;
  proto::MeasureRequest measure_{};
  bool shutter_before_ = false;
  uint16_t exposures_done_ = 0;
  bool exposing_ = false;
  uint64_t measure_start_us_ = 0;
  uint64_t exposure_deadline_us_ = 0;
  uint64_t settle_until_us_ = 0;
  uint32_t peak_counts_ = 0;
  bool last_measurement_ok_ = false;  // sum_ holds measurement_id_'s finished spectrum (ReadSpectrum)
  std::array<uint32_t, kMaxPixels> sum_{};
  std::array<uint32_t, kMaxPixels> read_{};
  std::array<bool, kMaxPixels> saturated_{};

  // Faults and watchdog.
  uint32_t faults_ = 0;
  uint64_t last_rx_us_ = 0;
  uint32_t watchdog_timeout_ms_ = 0;
  bool watchdog_armed_ = false;  // from the first good frame on
  bool watchdog_fired_ = false;
};

}  // namespace nacre::fw
