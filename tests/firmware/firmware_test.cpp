// Behaviour of the controller firmware, stepped with simulated time on the ideal test HAL (test_hal.h):
// identification, homing, motion limits and the collision zone, measurement sequencing, retries, the
// watchdog and fault reporting.
#include "firmware-host/firmware/firmware.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "firmware-host/firmware/motion.h"
#include "firmware-host/protocol/units.h"
#include "tests/firmware/test_hal.h"

namespace nacre::fw::testing {
namespace {

using proto::ErrorCode;
using proto::MessageType;
using proto::Pose;

ErrorCode ErrorOf(const std::optional<HostFrame>& r) {
  if (!r) return ErrorCode::kAborted;  // no answer at all: reported as a failure of the test
  if (!r->is(MessageType::kError)) return ErrorCode::kOk;
  return DecodeOrFail<proto::ErrorResponse>(*r).code;
}
uint32_t DetailOf(const std::optional<HostFrame>& r) { return DecodeOrFail<proto::ErrorResponse>(*r).detail; }

size_t CountEvents(TestRig& rig, MessageType t) { return rig.Events(t).size(); }

proto::MotionDoneEvent LastMotionDone(TestRig& rig) {
  auto ev = rig.Events(MessageType::kMotionDone);
  EXPECT_FALSE(ev.empty());
  return ev.empty() ? proto::MotionDoneEvent{} : DecodeOrFail<proto::MotionDoneEvent>(ev.back());
}

// Moves and waits for MotionDone; returns its result.
ErrorCode MoveAndWait(TestRig& rig, const Pose& target, std::optional<HostFrame>* response = nullptr) {
  const size_t before = CountEvents(rig, MessageType::kMotionDone);
  proto::MoveToRequest req;
  req.target = target;
  auto r = rig.Request(req);
  if (response) *response = r;
  if (ErrorOf(r) != ErrorCode::kOk) return ErrorOf(r);
  rig.KeepAliveUntil([&] { return CountEvents(rig, MessageType::kMotionDone) > before; }, 60000000);
  return LastMotionDone(rig).result;
}

void LampReady(TestRig& rig) {
  ASSERT_EQ(ErrorOf(rig.Request(proto::SetLampRequest{true})), ErrorCode::kOk);
  rig.KeepAliveUntil([&] { return rig.fw().Status().lamp_state == proto::LampState::kReady; }, 70000000,
                     10000);
  ASSERT_EQ(rig.fw().Status().lamp_state, proto::LampState::kReady);
}

class HomedRig : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(rig.HomeAndWait(), ErrorCode::kOk); }
  TestRig rig;
};

TEST(Identify, ReportsVersionSerialAndCapabilities) {
  TestRig rig;
  auto r = rig.Request(proto::IdentifyRequest{});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->header.flags, proto::kFlagResponse);
  const auto id = DecodeOrFail<proto::IdentifyResponse>(*r);
  EXPECT_EQ(id.protocol_version, proto::kProtocolVersion);
  EXPECT_EQ(std::string(id.serial.data()), "NCR-TEST-0001");
  EXPECT_EQ(id.pixel_count, 401);
  EXPECT_EQ(id.max_payload, proto::kMaxPayload);
  EXPECT_TRUE(id.capabilities & proto::kCapCollisionGuard);
  EXPECT_EQ(id.fw_major, 1);
}

TEST(Config, MatchesTheRigAndPagesWavelengths) {
  TestRig rig;
  const auto cfg = DecodeOrFail<proto::ConfigResponse>(*rig.Request(proto::GetConfigRequest{}));
  EXPECT_EQ(cfg.axes, rig.config().axes);
  EXPECT_EQ(cfg.min_separation_mdeg, 5000);
  EXPECT_EQ(cfg.wavelength_first_pm, 380000u);
  EXPECT_EQ(cfg.wavelength_last_pm, 780000u);
  EXPECT_EQ(cfg.saturation_counts, 65535u);
  const auto page =
      DecodeOrFail<proto::WavelengthsResponse>(*rig.Request(proto::GetWavelengthsRequest{253, 148}));
  EXPECT_EQ(page.count, 148);
  EXPECT_EQ(page.wavelength_pm[0], 633000u);
  EXPECT_EQ(page.wavelength_pm[147], 780000u);
  EXPECT_EQ(ErrorOf(rig.Request(proto::GetWavelengthsRequest{300, 102})), ErrorCode::kPayloadValue);
}

TEST(Homing, FindsTheSwitchesAndEndsAtThePark) {
  TestRig rig;
  EXPECT_EQ(rig.fw().Status().homed_mask, 0);
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(45, 0, 45, 180);
  auto r = rig.Request(mv);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kNotHomed);
  ASSERT_EQ(rig.HomeAndWait(), ErrorCode::kOk);
  const auto st = rig.fw().Status();
  EXPECT_EQ(st.homed_mask, proto::kAllAxesMask);
  EXPECT_EQ(LastMotionDone(rig).kind, proto::MotionKind::kHome);
  // The firmware's logical positions equal the true ones to within one tick of the slow seek
  // (0.5°/s x 1 ms = 0.5 mdeg, rounded to 1 mdeg).
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(st.position.mdeg[k], rig.hal().true_pose().mdeg[k], 1) << k;
    EXPECT_NEAR(rig.hal().true_pose().mdeg[k], rig.config().park.mdeg[k], 1) << k;
  }
  // Homing again from a known pose works too.
  ASSERT_EQ(MoveAndWait(rig, Pose::FromDeg(30, 45, 60, -120)), ErrorCode::kOk);
  ASSERT_EQ(rig.HomeAndWait(), ErrorCode::kOk);
  for (size_t k = 0; k < 4; ++k) EXPECT_NEAR(rig.hal().true_pose().mdeg[k], rig.config().park.mdeg[k], 1);
}

TEST(Homing, BrokenSwitchEndsAtTheEndStopWithAFault) {
  TestRig rig;
  rig.hal().switch_broken_[2] = true;  // detector zenith: seeks past -1° into the end stop at -4°
  EXPECT_EQ(rig.HomeAndWait(), ErrorCode::kLimitSwitch);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::LimitAxis(2));
  EXPECT_EQ(rig.fw().Status().homed_mask, 0);
  EXPECT_FALSE(rig.Events(MessageType::kFault).empty());
}

TEST(Homing, SeekWithoutSwitchGivesUpAfterMaximumTravel) {
  TestRig rig;
  rig.hal().switch_broken_[1] = true;
  rig.hal().limits_disconnected_ = true;
  EXPECT_EQ(rig.HomeAndWait(), ErrorCode::kHomingFailed);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kHomingFailed);
  // Detector zenith was homed first; the source zenith second; the source azimuth failed.
  EXPECT_EQ(rig.fw().Status().homed_mask, 0x05);
  const auto ev = DecodeOrFail<proto::FaultEvent>(rig.Events(MessageType::kFault).back());
  EXPECT_EQ(ev.code, ErrorCode::kHomingFailed);
  EXPECT_EQ(ev.axis, 1);
}

TEST_F(HomedRig, MoveReachesTargetWithinSpeedAndAccelerationLimits) {
  const Pose target = Pose::FromDeg(45, -30, 60, 150);
  Pose prev = rig.hal().true_pose();
  double prev_v[4] = {0, 0, 0, 0};
  double max_v[4] = {0, 0, 0, 0};
  const double dt = 1e-3;
  rig.check = [&] {
    const Pose p = rig.hal().true_pose();
    for (size_t k = 0; k < 4; ++k) {
      const double v = (p.mdeg[k] - prev.mdeg[k]) / dt;
      const auto& ax = rig.config().axes[k];
      // Rounding to whole mdeg adds up to 1 mdeg per tick (1000 mdeg/s at 1 ms) of apparent speed.
      EXPECT_LE(std::fabs(v), ax.max_speed_mdeg_s + 1000.0) << k;
      EXPECT_LE(std::fabs(v - prev_v[k]) / dt, ax.accel_mdeg_s2 * 1.0 + 2e6) << k;
      max_v[k] = std::max(max_v[k], std::fabs(v));
      prev_v[k] = v;
    }
    prev = p;
  };
  std::optional<HostFrame> resp;
  ASSERT_EQ(MoveAndWait(rig, target, &resp), ErrorCode::kOk);
  EXPECT_EQ(rig.hal().true_pose(), target);
  const auto acc = DecodeOrFail<proto::MotionAccepted>(*resp);
  EXPECT_GT(acc.expected_duration_us, 1000000u);
  // The longest move (φo: 150°, 45°/s) sets the pace and reaches the speed limit.
  EXPECT_GT(max_v[3], 0.95 * rig.config().axes[3].max_speed_mdeg_s);
}

TEST_F(HomedRig, RefusesTargetsOutsideLimits) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(86, 0, 30, 180);
  auto r = rig.Request(mv);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kOutOfLimits);
  EXPECT_EQ(DetailOf(r), 0u);
  mv.target = Pose::FromDeg(45, 0, 30, 180.001);
  r = rig.Request(mv);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kOutOfLimits);
  EXPECT_EQ(DetailOf(r), 3u);
  EXPECT_EQ(rig.fw().Status().motion_state, proto::MotionState::kIdle);
}

// A non-finite angle a host converts for the wire (Pose::FromDeg) arrives as a value the firmware refuses
// with an error frame: NaN as 0 would have been a valid zenith, and the rig moved there.
TEST_F(HomedRig, RefusesNonFiniteTargets) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const Pose targets[] = {Pose::FromDeg(nan, 0, 30, 180), Pose::FromDeg(45, nan, 30, 180),
                          Pose::FromDeg(45, 0, nan, 180), Pose::FromDeg(45, 0, 30, nan),
                          Pose::FromDeg(inf, 0, 30, 180), Pose::FromDeg(45, -inf, 30, 180)};
  for (size_t i = 0; i < std::size(targets); ++i) {
    proto::MoveToRequest mv;
    mv.target = targets[i];
    const auto r = rig.Request(mv);
    EXPECT_EQ(ErrorOf(r), ErrorCode::kOutOfLimits) << "target " << i;
    EXPECT_EQ(DetailOf(r), i < 4 ? i : i - 4) << "target " << i;
  }
  EXPECT_EQ(rig.fw().Status().motion_state, proto::MotionState::kIdle);
  // A NaN integration time is refused too (0 µs is below the minimum).
  EXPECT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{proto::UsFromSeconds(nan), 1, true})),
            ErrorCode::kPayloadValue);
}

TEST_F(HomedRig, RefusesTargetsInsideTheZone) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(45, 10, 45, 14);  // directions ~2.8° apart
  EXPECT_LT(SeparationRad(mv.target), 5.0 * M_PI / 180);
  EXPECT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kForbiddenZone);
  mv.target = Pose::FromDeg(0, 0, 4, 77);  // both near the pole
  EXPECT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kForbiddenZone);
}

TEST_F(HomedRig, RefusesPathsThatCrossTheZoneEvenWithSafeEndPoints) {
  ASSERT_EQ(MoveAndWait(rig, Pose::FromDeg(30, 0, 30, 90)), ErrorCode::kOk);
  // Detector swings from φo = 90° to -90° at θo = 30°, through the source at φ = 0°: both ends are 41° from
  // the source, the middle of the path is 0°.
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(30, 0, 30, -90);
  EXPECT_GT(SeparationRad(mv.target), 0.5);
  auto r = rig.Request(mv);
  ASSERT_EQ(ErrorOf(r), ErrorCode::kForbiddenZone);
  // It enters the zone a little before halfway (5° of the 180° swing before, at 0.5 - 5/180/... ≈ 0.47).
  const double fraction = DetailOf(r) * 1e-6;
  EXPECT_GT(fraction, 0.44);
  EXPECT_LT(fraction, 0.5);
  // The same swing at θo = 80° passes 50° from the source and is allowed.
  ASSERT_EQ(MoveAndWait(rig, Pose::FromDeg(30, 0, 80, 90)), ErrorCode::kOk);
  EXPECT_EQ(MoveAndWait(rig, Pose::FromDeg(30, 0, 80, -90)), ErrorCode::kOk);
}

TEST_F(HomedRig, APoseInsideTheZoneMayOnlyMoveOut) {
  ASSERT_EQ(MoveAndWait(rig, Pose::FromDeg(45, 0, 45, 10)), ErrorCode::kOk);  // 7.1° apart
  // The detector arm is pushed to φo = 6° (4.2° from the source): a following error; Abort accepts the
  // pose as it is, ClearFaults then clears.
  Pose pushed = rig.hal().true_pose();
  pushed[Axis::kDetectorAzimuth] = 6000;
  rig.hal().set_true_pose(pushed);
  rig.Advance(1000);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kFollowingError);
  ASSERT_EQ(ErrorOf(rig.Request(proto::AbortRequest{})), ErrorCode::kOk);
  EXPECT_EQ(DecodeOrFail<proto::ClearFaultsResponse>(*rig.Request(proto::ClearFaultsRequest{})).remaining,
            0u);
  EXPECT_LT(SeparationRad(rig.fw().Status().position), 5.0 * M_PI / 180);
  // Deeper in: refused. Out: allowed.
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(45, 0, 45, 4);
  EXPECT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kForbiddenZone);
  EXPECT_EQ(MoveAndWait(rig, Pose::FromDeg(45, 0, 45, 40)), ErrorCode::kOk);
}

TEST(PathClear, BoundIsNeverFooledByCoarseSampling) {
  // A path whose closest approach (0.9° inside the 5° limit) lies between any pair of coarse samples:
  // brute-force dense sampling agrees with the bisection check.
  const Pose from = Pose::FromDeg(45, 0, 45, 8.3);
  const Pose to = Pose::FromDeg(45, 0, 45.2, -200);
  double frac = 0;
  const bool clear = PathClear(from, to, 5000, &frac);
  double min_sep = 10;
  for (int i = 0; i <= 200000; ++i) {
    const double s = i / 200000.0;
    Pose p;
    for (size_t k = 0; k < 4; ++k)
      p.mdeg[k] = static_cast<int32_t>(std::lround(from.mdeg[k] + s * (to.mdeg[k] - from.mdeg[k])));
    min_sep = std::min(min_sep, SeparationRad(p));
  }
  EXPECT_EQ(clear, min_sep >= 5.0 * M_PI / 180);
  EXPECT_FALSE(clear);
  // And a clear path is accepted.
  EXPECT_TRUE(PathClear(Pose::FromDeg(45, 0, 45, 30), Pose::FromDeg(45, 0, 45, 150), 5000, nullptr));
}

TEST_F(HomedRig, StopDeceleratesAlongThePath) {
  const Pose start = rig.hal().true_pose();
  const Pose target = Pose::FromDeg(20, 90, 60, 120);
  proto::MoveToRequest mv;
  mv.target = target;
  ASSERT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kOk);
  rig.Advance(1500000);
  ASSERT_EQ(ErrorOf(rig.Request(proto::StopRequest{})), ErrorCode::kOk);
  EXPECT_EQ(rig.fw().Status().motion_state, proto::MotionState::kStopping);
  rig.KeepAliveUntil([&] { return rig.fw().Status().motion_state == proto::MotionState::kIdle; }, 10000000);
  const auto done = LastMotionDone(rig);
  EXPECT_EQ(done.result, ErrorCode::kStopped);
  const Pose p = rig.hal().true_pose();
  EXPECT_NE(p, target);
  // On the straight line start -> target: every axis has covered the same fraction.
  const double s = (p.mdeg[1] - start.mdeg[1]) / double(target.mdeg[1] - start.mdeg[1]);
  EXPECT_GT(s, 0.05);
  EXPECT_LT(s, 0.95);
  for (size_t k = 0; k < 4; ++k) {
    if (target.mdeg[k] == start.mdeg[k]) continue;
    EXPECT_NEAR((p.mdeg[k] - start.mdeg[k]) / double(target.mdeg[k] - start.mdeg[k]), s, 1e-3) << k;
  }
}

TEST_F(HomedRig, AbortHoldsAtOnce) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(20, 90, 60, 120);
  ASSERT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kOk);
  rig.Advance(1000000);
  const Pose at_abort = rig.hal().true_pose();
  ASSERT_EQ(ErrorOf(rig.Request(proto::AbortRequest{})), ErrorCode::kOk);
  EXPECT_EQ(LastMotionDone(rig).result, ErrorCode::kAborted);
  rig.Advance(1000000);
  EXPECT_EQ(rig.hal().true_pose(), at_abort);
}

TEST_F(HomedRig, BusyWhileMoving) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(20, 90, 60, 120);
  ASSERT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kOk);
  auto r = rig.Request(mv);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kBusy);
  EXPECT_EQ(DetailOf(r), proto::kBusyMotion);
  EXPECT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{1000, 1, true})), ErrorCode::kBusy);
  EXPECT_EQ(ErrorOf(rig.Request(proto::HomeRequest{})), ErrorCode::kBusy);
}

// ---- Measurements ----

struct Spectrum {
  std::vector<uint32_t> counts;
  proto::MeasurementDoneEvent done;
  int chunks = 0;
};

Spectrum MeasureAndWait(TestRig& rig, const proto::MeasureRequest& req, ErrorCode* error = nullptr) {
  Spectrum s;
  const size_t frames_before = rig.frames().size();
  auto r = rig.Request(req);
  if (error) *error = ErrorOf(r);
  if (ErrorOf(r) != ErrorCode::kOk) return s;
  const auto acc = DecodeOrFail<proto::MeasureAccepted>(*r);
  rig.KeepAliveUntil(
      [&] {
        return CountEvents(rig, MessageType::kMeasurementDone) > 0 &&
               DecodeOrFail<proto::MeasurementDoneEvent>(rig.Events(MessageType::kMeasurementDone).back())
                       .measurement_id == acc.measurement_id;
      },
      uint64_t(req.averages) * req.integration_us + 5000000, 500);
  for (size_t i = frames_before; i < rig.frames().size(); ++i) {
    const HostFrame& f = rig.frames()[i];
    if (!f.is_event()) continue;
    if (f.is(MessageType::kSpectrumChunk)) {
      const auto c = DecodeOrFail<proto::SpectrumChunkEvent>(f);
      EXPECT_EQ(c.measurement_id, acc.measurement_id);
      s.counts.resize(c.total_pixels);
      for (size_t p = 0; p < c.count; ++p) s.counts[c.first_pixel + p] = c.counts[p];
      ++s.chunks;
    } else if (f.is(MessageType::kMeasurementDone)) {
      s.done = DecodeOrFail<proto::MeasurementDoneEvent>(f);
    }
  }
  return s;
}

TEST_F(HomedRig, LightMeasurementSumsAveragesAndRestoresTheShutter) {
  EXPECT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{10000, 4, false})), ErrorCode::kLampNotReady);
  LampReady(rig);
  ASSERT_FALSE(rig.hal().shutter_open());
  const int exposures_before = rig.hal().exposures();
  const Spectrum s = MeasureAndWait(rig, proto::MeasureRequest{10000, 4, false});
  EXPECT_EQ(s.done.result, ErrorCode::kOk);
  EXPECT_EQ(s.chunks, 2);  // 253 + 148 pixels
  ASSERT_EQ(s.counts.size(), 401u);
  EXPECT_EQ(rig.hal().exposures() - exposures_before, 4);
  // Test HAL: 500 dark + 10000 µs x (1 + p % 4) per exposure, summed over 4.
  for (size_t p = 0; p < 401; ++p) EXPECT_EQ(s.counts[p], 4u * (500 + 10000 * (1 + p % 4))) << p;
  EXPECT_EQ(s.done.averages, 4);
  EXPECT_EQ(s.done.saturated_pixels, 0);
  EXPECT_EQ(s.done.peak_counts, 40500u);
  EXPECT_GE(s.done.end_us - s.done.start_us, 40000u);
  EXPECT_FALSE(rig.hal().shutter_open());  // closed before, closed after
}

// ReadSpectrum re-reads any range of the last finished measurement, identical to what was streamed, and
// refuses other measurements and ranges past the end.
TEST_F(HomedRig, ReadSpectrumReturnsTheStreamedCountsOfTheLastMeasurement) {
  LampReady(rig);
  const Spectrum s = MeasureAndWait(rig, proto::MeasureRequest{10000, 2, false});
  ASSERT_EQ(s.done.result, ErrorCode::kOk);
  for (uint16_t first : {uint16_t{0}, uint16_t{250}, uint16_t{369}}) {
    auto r = rig.Request(proto::ReadSpectrumRequest{s.done.measurement_id, first, 32});
    ASSERT_EQ(ErrorOf(r), ErrorCode::kOk);
    const auto c = DecodeOrFail<proto::SpectrumChunkEvent>(*r);
    EXPECT_EQ(c.measurement_id, s.done.measurement_id);
    EXPECT_EQ(c.total_pixels, 401);
    ASSERT_EQ(c.first_pixel, first);
    ASSERT_EQ(c.count, 32);
    for (size_t p = 0; p < 32; ++p) EXPECT_EQ(c.counts[p], s.counts[first + p]) << first + p;
  }
  EXPECT_EQ(ErrorOf(rig.Request(proto::ReadSpectrumRequest{s.done.measurement_id + 1, 0, 8})),
            ErrorCode::kPayloadValue);
  EXPECT_EQ(ErrorOf(rig.Request(proto::ReadSpectrumRequest{s.done.measurement_id, 390, 32})),
            ErrorCode::kPayloadValue);
  EXPECT_EQ(ErrorOf(rig.Request(proto::ReadSpectrumRequest{s.done.measurement_id, 0, 0})),
            ErrorCode::kPayloadValue);
  // While a measurement runs nothing is held: busy, with the measurement as the detail.
  ASSERT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{10000, 1, true})), ErrorCode::kOk);
  auto busy = rig.Request(proto::ReadSpectrumRequest{s.done.measurement_id, 0, 8});
  EXPECT_EQ(ErrorOf(busy), ErrorCode::kBusy);
  EXPECT_EQ(DetailOf(busy), proto::kBusyMeasurement);
  rig.Advance(1000000);
  // A new measurement replaces the held one.
  const Spectrum s2 = MeasureAndWait(rig, proto::MeasureRequest{10000, 1, true});
  EXPECT_EQ(ErrorOf(rig.Request(proto::ReadSpectrumRequest{s.done.measurement_id, 0, 8})),
            ErrorCode::kPayloadValue);
  EXPECT_EQ(ErrorOf(rig.Request(proto::ReadSpectrumRequest{s2.done.measurement_id, 0, 8})), ErrorCode::kOk);
}

TEST_F(HomedRig, SelectSlotIsUnsupportedWithoutASampleChanger) {
  EXPECT_EQ(ErrorOf(rig.Request(proto::SelectSlotRequest{proto::SampleSlot::kWhiteTile})),
            ErrorCode::kUnsupported);
}

TEST_F(HomedRig, DarkMeasurementKeepsTheShutterClosed) {
  LampReady(rig);
  ASSERT_EQ(ErrorOf(rig.Request(proto::SetShutterRequest{true})), ErrorCode::kOk);
  rig.hal().dark_expected = true;
  const Spectrum s = MeasureAndWait(rig, proto::MeasureRequest{20000, 3, true});
  EXPECT_EQ(s.done.result, ErrorCode::kOk);
  EXPECT_TRUE(s.done.dark);
  EXPECT_FALSE(rig.hal().dark_exposure_had_light_);
  for (uint32_t c : s.counts) EXPECT_EQ(c, 1500u);
  EXPECT_TRUE(rig.hal().shutter_open());  // restored to open
}

TEST_F(HomedRig, SaturationIsReported) {
  LampReady(rig);
  const Spectrum s = MeasureAndWait(rig, proto::MeasureRequest{20000, 2, false});
  // 500 + 20000 x (1 + p % 4) >= 65535 for p % 4 == 3 (80500 -> clipped): 100 of 401 pixels.
  EXPECT_EQ(s.done.saturated_pixels, 100);
  EXPECT_EQ(s.done.peak_counts, 65535u);
  EXPECT_EQ(s.counts[3], 2u * 65535u);
}

TEST_F(HomedRig, RejectsBadMeasurementParameters) {
  auto r = rig.Request(proto::MeasureRequest{50, 1, true});
  EXPECT_EQ(ErrorOf(r), ErrorCode::kPayloadValue);
  EXPECT_EQ(DetailOf(r), 0u);
  r = rig.Request(proto::MeasureRequest{1000, 0, true});
  EXPECT_EQ(ErrorOf(r), ErrorCode::kPayloadValue);
  EXPECT_EQ(DetailOf(r), 4u);
  EXPECT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{1000, 1001, true})), ErrorCode::kPayloadValue);
}

// ---- Retries ----

TEST_F(HomedRig, DuplicateRequestIsReplayedNotReExecuted) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(40, 20, 50, -100);
  auto first = rig.RequestWithSeq(mv, 500);
  ASSERT_EQ(ErrorOf(first), ErrorCode::kOk);
  const auto wire = rig.last_request();
  // A retry while the move runs (the response was lost): same bytes back, the move is not restarted.
  rig.Advance(500000);
  auto again = rig.SendAndAwait(wire, 500);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->wire, first->wire);
  rig.Advance(4000000);
  ASSERT_EQ(rig.fw().Status().motion_state, proto::MotionState::kIdle);
  EXPECT_EQ(rig.hal().true_pose(), mv.target);
  const size_t done_after_move = CountEvents(rig, MessageType::kMotionDone);
  // Move elsewhere with a few other requests in between (fewer than the 8 replay slots), then the stale
  // retry of seq 500 arrives: replayed again, no motion back to its target.
  for (int i = 0; i < 3; ++i) rig.Request(proto::PingRequest{static_cast<uint32_t>(i)});
  ASSERT_EQ(MoveAndWait(rig, Pose::FromDeg(60, 20, 30, -70)), ErrorCode::kOk);
  const Pose there = rig.hal().true_pose();
  again = rig.SendAndAwait(wire, 500);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->wire, first->wire);
  rig.Advance(3000000);
  EXPECT_EQ(rig.hal().true_pose(), there);
  EXPECT_EQ(CountEvents(rig, MessageType::kMotionDone), done_after_move + 1);
  EXPECT_EQ(rig.fw().Status().duplicates, 2u);
  // The same seq with different contents is a new request and runs.
  mv.target = Pose::FromDeg(40, 20, 50, -90);
  EXPECT_EQ(ErrorOf(rig.RequestWithSeq(mv, 500)), ErrorCode::kOk);
}

TEST_F(HomedRig, DuplicateMeasureDoesNotMeasureTwice) {
  auto first = rig.RequestWithSeq(proto::MeasureRequest{1000, 2, true}, 900);
  ASSERT_EQ(ErrorOf(first), ErrorCode::kOk);
  const auto wire = rig.last_request();
  rig.Advance(200000);
  const int exposures = rig.hal().exposures();
  auto again = rig.SendAndAwait(wire, 900);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->wire, first->wire);
  rig.Advance(200000);
  EXPECT_EQ(rig.hal().exposures(), exposures);
  EXPECT_EQ(CountEvents(rig, MessageType::kMeasurementDone), 1u);
}

// ---- Watchdog ----

TEST_F(HomedRig, WatchdogClosesShutterAbortsMeasurementAndParks) {
  ASSERT_EQ(MoveAndWait(rig, Pose::FromDeg(45, 0, 30, 180)), ErrorCode::kOk);
  LampReady(rig);
  ASSERT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{2000000, 10, false})), ErrorCode::kOk);
  EXPECT_TRUE(rig.hal().shutter_open());
  // The host goes silent.
  rig.Advance(5000000 + 2000);
  EXPECT_FALSE(rig.hal().shutter_open());
  const auto faults = rig.Events(MessageType::kFault);
  ASSERT_FALSE(faults.empty());
  EXPECT_TRUE(DecodeOrFail<proto::FaultEvent>(faults.back()).raised & proto::fault::kWatchdog);
  const auto md = DecodeOrFail<proto::MeasurementDoneEvent>(rig.Events(MessageType::kMeasurementDone).back());
  EXPECT_EQ(md.result, ErrorCode::kWatchdog);
  EXPECT_EQ(rig.Events(MessageType::kSpectrumChunk).size(), 0u);
  rig.Advance(10000000);
  const auto done = LastMotionDone(rig);
  EXPECT_EQ(done.kind, proto::MotionKind::kPark);
  EXPECT_EQ(done.result, ErrorCode::kOk);
  EXPECT_EQ(rig.hal().true_pose(), rig.config().park);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kWatchdog);
  // Another silence fires it again (and reports again although the bit is still latched).
  rig.Request(proto::PingRequest{1});
  rig.Advance(5100000);
  EXPECT_GT(rig.Events(MessageType::kFault).size(), faults.size());
}

TEST_F(HomedRig, WatchdogStopsAMoveBeforeParking) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(10, 170, 70, -170);
  ASSERT_EQ(ErrorOf(rig.Request(proto::SetWatchdogRequest{500})), ErrorCode::kOk);
  ASSERT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kOk);
  rig.Advance(520000);
  EXPECT_EQ(rig.fw().Status().motion_state, proto::MotionState::kStopping);
  rig.Advance(20000000);
  auto done = rig.Events(MessageType::kMotionDone);
  ASSERT_GE(done.size(), 3u);  // home, stopped move, park
  EXPECT_EQ(DecodeOrFail<proto::MotionDoneEvent>(done[done.size() - 2]).result, ErrorCode::kWatchdog);
  EXPECT_EQ(DecodeOrFail<proto::MotionDoneEvent>(done.back()).kind, proto::MotionKind::kPark);
  EXPECT_EQ(rig.hal().true_pose(), rig.config().park);
  EXPECT_EQ(ErrorOf(rig.Request(proto::SetWatchdogRequest{10})), ErrorCode::kPayloadValue);
}

TEST(Watchdog, UnhomedRigCannotParkAndSaysSo) {
  TestRig rig;
  rig.Request(proto::PingRequest{1});
  rig.Advance(5100000);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kWatchdog);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kParkBlocked);
}

// ---- Faults ----

TEST_F(HomedRig, StallStopsMotionAndReachesTheHost) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(20, 90, 60, 120);
  ASSERT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kOk);
  rig.Advance(500000);
  rig.hal().stall_[1] = true;
  rig.Advance(1000);
  const auto faults = rig.Events(MessageType::kFault);
  ASSERT_EQ(faults.size(), 1u);
  const auto ev = DecodeOrFail<proto::FaultEvent>(faults.back());
  EXPECT_EQ(ev.raised, proto::fault::StallAxis(1));
  EXPECT_EQ(ev.axis, 1);
  EXPECT_EQ(ev.code, ErrorCode::kStall);
  EXPECT_EQ(LastMotionDone(rig).result, ErrorCode::kStall);
  EXPECT_EQ(rig.fw().Status().faults, proto::fault::StallAxis(1));
  auto r = rig.Request(mv);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kFaultActive);
  // Clearing while the driver still reports the stall keeps it; afterwards it clears.
  EXPECT_EQ(DecodeOrFail<proto::ClearFaultsResponse>(*rig.Request(proto::ClearFaultsRequest{})).remaining,
            proto::fault::StallAxis(1));
  rig.hal().stall_[1] = false;
  EXPECT_EQ(DecodeOrFail<proto::ClearFaultsResponse>(*rig.Request(proto::ClearFaultsRequest{})).remaining,
            0u);
  EXPECT_EQ(MoveAndWait(rig, mv.target), ErrorCode::kOk);
}

TEST_F(HomedRig, FollowingErrorIsAFault) {
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(20, 90, 60, 120);
  rig.hal().frozen_[3] = true;
  ASSERT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kOk);
  rig.Advance(3000000);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kFollowingError);
  EXPECT_EQ(LastMotionDone(rig).result, ErrorCode::kFollowingError);
}

TEST_F(HomedRig, LimitSwitchIsAFault) {
  Pose p = rig.hal().true_pose();
  p.mdeg[0] = 90500;  // past the source zenith's end stop at 90° (the arm was pushed)
  rig.hal().set_true_pose(p);
  rig.Advance(1000);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::LimitAxis(0));
  const auto ev = DecodeOrFail<proto::FaultEvent>(rig.Events(MessageType::kFault).front());
  EXPECT_EQ(ev.code, ErrorCode::kLimitSwitch);
  EXPECT_EQ(ev.raised, proto::fault::LimitAxis(0));
  EXPECT_EQ(ev.axis, 0);
  // Still tripped: ClearFaults keeps it.
  EXPECT_TRUE(DecodeOrFail<proto::ClearFaultsResponse>(*rig.Request(proto::ClearFaultsRequest{})).remaining &
              proto::fault::LimitAxis(0));
}

TEST_F(HomedRig, LampFailureAbortsALightMeasurement) {
  LampReady(rig);
  ASSERT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{1000000, 5, false})), ErrorCode::kOk);
  rig.Advance(100000);
  rig.hal().lamp_broken_ = true;
  rig.Advance(100000);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kLampFailure);
  EXPECT_FALSE(rig.hal().lamp_on());
  EXPECT_FALSE(rig.hal().shutter_open());
  EXPECT_EQ(rig.fw().Status().lamp_state, proto::LampState::kFailed);
  const auto md = DecodeOrFail<proto::MeasurementDoneEvent>(rig.Events(MessageType::kMeasurementDone).back());
  EXPECT_EQ(md.result, ErrorCode::kLampFailure);
  EXPECT_EQ(ErrorOf(rig.Request(proto::SetLampRequest{true})), ErrorCode::kFaultActive);
  // Dark measurements still work.
  rig.hal().lamp_broken_ = false;
  EXPECT_EQ(MeasureAndWait(rig, proto::MeasureRequest{1000, 1, true}).done.result, ErrorCode::kOk);
}

TEST_F(HomedRig, OverTemperatureSwitchesTheLampOffAndBlocksMotion) {
  LampReady(rig);
  rig.hal().temperature_mc[0] = 75000;
  rig.Advance(1000);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kOverTemperature);
  EXPECT_FALSE(rig.hal().lamp_on());
  proto::MoveToRequest mv;
  mv.target = Pose::FromDeg(20, 90, 60, 120);
  EXPECT_EQ(ErrorOf(rig.Request(mv)), ErrorCode::kFaultActive);
  rig.hal().temperature_mc[0] = 67000;  // within the 5 °C hysteresis: stays latched
  EXPECT_NE(DecodeOrFail<proto::ClearFaultsResponse>(*rig.Request(proto::ClearFaultsRequest{})).remaining,
            0u);
  rig.hal().temperature_mc[0] = 60000;
  EXPECT_EQ(DecodeOrFail<proto::ClearFaultsResponse>(*rig.Request(proto::ClearFaultsRequest{})).remaining,
            0u);
}

TEST_F(HomedRig, HungSpectrometerTimesOut) {
  rig.hal().spectrometer_hung_ = true;
  const Spectrum s = MeasureAndWait(rig, proto::MeasureRequest{1000, 1, true});
  EXPECT_EQ(s.done.result, ErrorCode::kSpectrometerTimeout);
  EXPECT_TRUE(rig.fw().faults() & proto::fault::kSpectrometer);
  EXPECT_EQ(ErrorOf(rig.Request(proto::MeasureRequest{1000, 1, true})), ErrorCode::kFaultActive);
}

// ---- Wire errors ----

TEST(Wire, UnknownTypeAndBadSizesGetErrorFrames) {
  TestRig rig;
  std::vector<uint8_t> buf(proto::kMaxEncodedFrame);
  const std::vector<uint8_t> payload = {1, 2};
  buf.resize(proto::EncodeFrame(proto::FrameHeader{0x3E, 0, 42}, payload, buf));
  auto r = rig.SendAndAwait(buf, 42);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kFrameUnknownType);
  EXPECT_EQ(DetailOf(r), 0x3Eu);
  buf.assign(proto::kMaxEncodedFrame, 0);
  buf.resize(proto::EncodeFrame(proto::FrameHeader{0x02, 0, 43}, payload, buf));  // Ping with 2 bytes
  r = rig.SendAndAwait(buf, 43);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kPayloadLength);
  EXPECT_EQ(DetailOf(r), 4u);
  buf.assign(proto::kMaxEncodedFrame, 0);
  buf.resize(proto::EncodeFrame(proto::FrameHeader{0x02, proto::kFlagResponse, 44}, {}, buf));
  EXPECT_EQ(ErrorOf(rig.SendAndAwait(buf, 44)), ErrorCode::kFrameFlags);
  // Garbage, then a good request: answered.
  const std::vector<uint8_t> garbage = {0x13, 0x37, 0xFF, 0x00, 0x55, 0x00};
  rig.SendBytes(garbage);
  EXPECT_EQ(ErrorOf(rig.Request(proto::PingRequest{9})), ErrorCode::kOk);
  EXPECT_EQ(rig.fw().Status().rx_errors, 5u);  // 3 answered errors + 2 garbage frames
}

TEST(Wire, UartWorksTheSameAndEventsFollowTheActiveLink) {
  TestRig rig;
  auto r = rig.Request(proto::IdentifyRequest{}, Link::kUart);
  ASSERT_TRUE(r);
  EXPECT_EQ(ErrorOf(r), ErrorCode::kOk);
  EXPECT_TRUE(rig.hal().output(Link::kUsb).empty());
}

}  // namespace
}  // namespace nacre::fw::testing
