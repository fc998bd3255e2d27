// Randomised command sequences (fixed seed) against the firmware on the ideal test HAL, with the rig's
// safety invariants checked after every Step:
//   - the source and detector directions never come closer than the minimum separation;
//   - no hardware end stop is ever reached, and once homed (outside homing) every axis is inside its soft
//     limits;
//   - every fault bit that appears in the status was announced by a Fault event;
//   - after every host silence longer than the watchdog timeout the shutter is closed, a measurement in
//     progress ended, a Fault event reported the watchdog, and the arms end parked or park_blocked is raised;
//   - a retried request is answered with the identical bytes and executes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "firmware-host/firmware/firmware.h"
#include "firmware-host/firmware/motion.h"
#include "tests/firmware/test_hal.h"
#include "tests/sanitized.h"

namespace nacre::fw::testing {
namespace {

using proto::ErrorCode;
using proto::MessageType;
using proto::Pose;

constexpr double kRadPerMdeg = M_PI / 180000.0;

RigConfig FastHomingConfig() {
  RigConfig c = DefaultRigConfig();
  // Faster homing keeps each sequence short; the slow re-approach bounds the zero error to
  // slow speed x tick (2°/s x 5 ms = 10 mdeg at most per axis).
  c.homing.seek_speed_mdeg_s = 90000;
  c.homing.slow_speed_mdeg_s = 2000;
  c.homing.backoff_mdeg = 500;
  c.lamp_warmup_ms = 2000;
  return c;
}

struct Stats {
  int sequences = 0, actions = 0, commands = 0, moves_accepted = 0, moves_refused_zone = 0,
      moves_refused_limits = 0;
  int watchdog_firings = 0, parks = 0, park_blocked = 0, measurements = 0, duplicates = 0,
      faults_injected = 0;
  uint64_t steps = 0;
};

class Sequence {
 public:
  Sequence(uint32_t seed, Stats* stats) : rng_(seed), stats_(stats), rig_(FastHomingConfig()) {
    const uint64_t ticks[] = {2000, 5000};
    tick_us_ = ticks[rng_() % 2];
    cfg_ = rig_.config();
    rig_.check = [this] { CheckInvariants(); };
  }

  void Run(int actions) {
    if (rng_() % 8 != 0) rig_.HomeAndWait();
    for (int i = 0; i < actions; ++i) {
      RandomAction();
      // Idle for a while with heartbeats, like a host waiting for events.
      KeepAlive(static_cast<uint64_t>(rng_() % 2000000));
      if (::testing::Test::HasFatalFailure()) return;
    }
    ++stats_->sequences;
  }

 private:
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }

  void KeepAlive(uint64_t duration_us) {
    const uint64_t end = rig_.now_us() + duration_us;
    while (rig_.now_us() < end) {
      const uint64_t step = std::min<uint64_t>(end - rig_.now_us(), 900000);
      rig_.Advance(step, tick_us_);
      Send(proto::PingRequest{static_cast<uint32_t>(rng_())});
    }
  }

  template <typename M>
  std::optional<HostFrame> Send(const M& m) {
    ++stats_->commands;
    auto r = rig_.Request(m);
    EXPECT_TRUE(r.has_value()) << "no response to type " << int(M::kType);
    last_wire_ = rig_.last_request();
    last_response_ = r;
    return r;
  }

  Pose RandomTarget() {
    Pose p;
    if (rng_() % 2 == 0) {
      for (size_t k = 0; k < 4; ++k) {
        p.mdeg[k] =
            static_cast<int32_t>(Uniform(cfg_.axes[k].min_mdeg - 3000.0, cfg_.axes[k].max_mdeg + 3000.0));
      }
      return p;
    }
    // Near the zone: the detector a few degrees from the source, sometimes across the pole.
    const double ti = Uniform(0, 85), pi = Uniform(-180, 180);
    double to = ti + Uniform(-10, 10), po = pi + Uniform(-12, 12);
    if (rng_() % 4 == 0) {
      to = Uniform(0, 8);
      po = pi + 180 + Uniform(-20, 20);
    }
    if (po > 180) po -= 360;
    if (po < -180) po += 360;
    return Pose::FromDeg(ti, pi, std::clamp(to, 0.0, 85.0), po);
  }

  void RandomAction() {
    ++stats_->actions;
    switch (rng_() % 16) {
      case 0:
      case 1:
      case 2:
      case 3:
      case 4: {
        proto::MoveToRequest mv;
        mv.target = RandomTarget();
        auto r = Send(mv);
        if (r && !r->is(MessageType::kError)) {
          ++stats_->moves_accepted;
        } else if (r) {
          const auto e = DecodeOrFail<proto::ErrorResponse>(*r).code;
          stats_->moves_refused_zone += e == ErrorCode::kForbiddenZone;
          stats_->moves_refused_limits += e == ErrorCode::kOutOfLimits;
        }
        break;
      }
      case 5:
        Send(proto::StopRequest{});
        break;
      case 6:
        Send(proto::AbortRequest{});
        break;
      case 7:
        Send(proto::HomeRequest{});
        break;
      case 8: {
        proto::MeasureRequest m;
        m.integration_us = 100 + rng_() % 50000;
        m.averages = static_cast<uint16_t>(1 + rng_() % 5);
        m.dark = rng_() % 2;
        auto r = Send(m);
        if (r && !r->is(MessageType::kError)) ++stats_->measurements;
        break;
      }
      case 9:
        Send(proto::SetLampRequest{rng_() % 3 != 0});
        break;
      case 10:
        Send(proto::SetShutterRequest{rng_() % 2 == 0});
        break;
      case 11:
        Send(proto::ClearFaultsRequest{});
        break;
      case 12: {
        // Garbage on the wire, then the host's flush byte.
        std::vector<uint8_t> junk(1 + rng_() % 200);
        for (auto& b : junk) b = static_cast<uint8_t>(rng_());
        junk.push_back(0);
        rig_.SendBytes(junk, rng_() % 2 ? Link::kUart : Link::kUsb);
        break;
      }
      case 13: {
        // Retry of the last request: identical answer, nothing executed.
        if (last_wire_.empty() || !last_response_) break;
        const auto before = rig_.fw().Status();
        const size_t accepted_before = rig_.frames().size();
        const uint16_t seq = last_response_->header.seq;
        auto again = rig_.SendAndAwait(last_wire_, seq);
        ASSERT_TRUE(again.has_value());
        EXPECT_EQ(again->wire, last_response_->wire);
        EXPECT_EQ(rig_.fw().Status().duplicates, before.duplicates + 1);
        EXPECT_EQ(rig_.frames().size(), accepted_before + 1);  // the replay only, no new events
        ++stats_->duplicates;
        break;
      }
      case 14:
        Silence();
        break;
      case 15:
        InjectFault();
        break;
    }
  }

  // The host goes quiet for longer than the watchdog timeout.
  void Silence() {
    const auto before = rig_.fw().Status();
    const size_t faults_before = rig_.Events(MessageType::kFault).size();
    const size_t md_before = rig_.Events(MessageType::kMeasurementDone).size();
    const uint64_t timeout_us = uint64_t(before.watchdog_timeout_ms) * 1000;
    rig_.Advance(timeout_us + tick_us_, tick_us_);
    if (before.rx_frames == 0) {
      // The watchdog is armed by the first good frame: a rig nobody has talked to stays as it is.
      EXPECT_EQ(rig_.fw().faults() & proto::fault::kWatchdog, 0u);
      return;
    }
    ++stats_->watchdog_firings;
    EXPECT_FALSE(rig_.hal().shutter_open());
    EXPECT_EQ(rig_.fw().Status().measurement_state, proto::MeasurementState::kIdle);
    if (before.measurement_state != proto::MeasurementState::kIdle) {
      EXPECT_GT(rig_.Events(MessageType::kMeasurementDone).size(), md_before);
    }
    bool reported = false;
    auto faults = rig_.Events(MessageType::kFault);
    for (size_t i = faults_before; i < faults.size(); ++i) {
      reported |= (DecodeOrFail<proto::FaultEvent>(faults[i]).raised & proto::fault::kWatchdog) != 0;
    }
    EXPECT_TRUE(reported) << "watchdog fired without a Fault event";
    // Still silent: the arms come to rest and park (or the firmware says it cannot).
    rig_.Advance(15000000, tick_us_);
    const auto after = rig_.fw().Status();
    EXPECT_EQ(after.motion_state, proto::MotionState::kIdle);
    if (after.faults & proto::fault::kParkBlocked) {
      ++stats_->park_blocked;
    } else {
      EXPECT_EQ(after.position, cfg_.park);
      for (size_t k = 0; k < 4; ++k) EXPECT_NEAR(rig_.hal().true_pose().mdeg[k], cfg_.park.mdeg[k], 10);
      ++stats_->parks;
    }
  }

  void InjectFault() {
    ++stats_->faults_injected;
    const int what = rng_() % 4;
    const size_t axis = rng_() % 4;
    if (what == 0) {
      rig_.hal().stall_[axis] = true;
      rig_.Advance(3 * tick_us_, tick_us_);
      rig_.hal().stall_[axis] = false;
    } else if (what == 1) {
      rig_.hal().temperature_mc[rng_() % 4] = 80000;
      rig_.Advance(3 * tick_us_, tick_us_);
      rig_.hal().temperature_mc = {25000, 30000, 35000, 32000};
    } else if (what == 2) {
      rig_.hal().lamp_broken_ = true;
      rig_.Advance(100000, tick_us_);
      rig_.hal().lamp_broken_ = false;
    } else {
      rig_.hal().spectrometer_hung_ = true;
      rig_.Advance(300000, tick_us_);
      rig_.hal().spectrometer_hung_ = false;
    }
  }

  void CheckInvariants() {
    if (::testing::Test::HasFailure()) return;  // report the first violation only
    ++stats_->steps;
    const Pose truth = rig_.hal().true_pose();
    const proto::StatusResponse st = rig_.fw().Status();
    // The firmware's own (logical) pose never enters the zone; the true pose differs by the homing error
    // (at most 10 mdeg per axis, so 20 mdeg on a separation).
    ASSERT_GE(SeparationRad(st.position), cfg_.min_separation_mdeg * kRadPerMdeg - 1e-12)
        << "logical pose in the zone at t = " << rig_.now_us();
    ASSERT_GE(SeparationRad(truth), (cfg_.min_separation_mdeg - 20) * kRadPerMdeg)
        << "true pose in the zone at t = " << rig_.now_us();
    for (int k = 0; k < 4; ++k) {
      ASSERT_FALSE(rig_.hal().LimitSwitch(static_cast<Axis>(k))) << "end stop of axis " << k;
      if (st.homed_mask == proto::kAllAxesMask && st.motion_state != proto::MotionState::kHoming) {
        ASSERT_GE(st.position.mdeg[static_cast<size_t>(k)], cfg_.axes[static_cast<size_t>(k)].min_mdeg) << k;
        ASSERT_LE(st.position.mdeg[static_cast<size_t>(k)], cfg_.axes[static_cast<size_t>(k)].max_mdeg) << k;
      }
    }
    // Every newly latched fault bit was announced.
    const uint32_t fresh = st.faults & ~prev_faults_;
    if (fresh != 0) {
      uint32_t announced = 0;
      auto& frames = rig_.frames();
      for (size_t i = fault_scan_from_; i < frames.size(); ++i) {
        if (frames[i].is_event() && frames[i].is(MessageType::kFault)) {
          announced |= DecodeOrFail<proto::FaultEvent>(frames[i]).raised;
        }
      }
      ASSERT_EQ(fresh & ~announced, 0u) << "fault bits without a Fault event: " << (fresh & ~announced);
    }
    prev_faults_ = st.faults;
    fault_scan_from_ = rig_.frames().size();
  }

  std::mt19937 rng_;
  Stats* stats_;
  TestRig rig_;
  RigConfig cfg_;
  uint64_t tick_us_ = 1000;
  uint32_t prev_faults_ = 0;
  size_t fault_scan_from_ = 0;
  std::vector<uint8_t> last_wire_;
  std::optional<HostFrame> last_response_;
};

// The sanitizer build runs the first 300 sequences (same seeds) to keep CI within its budget; the Release
// build runs all 1000.
#ifdef NACRE_SANITIZED
constexpr int kSequences = 300;
#else
constexpr int kSequences = 1000;
#endif

TEST(Randomised, SafetyInvariantsHoldOverThousandsOfCommandSequences) {
  Stats stats;
  for (int s = 0; s < kSequences; ++s) {
    Sequence seq(20261213u + static_cast<uint32_t>(s), &stats);
    seq.Run(10);
    ASSERT_FALSE(::testing::Test::HasFailure()) << "sequence " << s;
  }
  // The sequences must actually exercise the interesting cases.
  EXPECT_EQ(stats.sequences, kSequences);
  // (Thresholds well below the counts of the full run: sequences 1000, moves accepted 955, refused for the
  // zone 322 and limits 106, watchdog 623, parked 487, measurements 224, duplicates 576.)
  const int n = kSequences;
  EXPECT_EQ(stats.actions, 10 * n);
  EXPECT_GT(stats.moves_accepted, n / 2);
  EXPECT_GT(stats.moves_refused_zone, n / 6);
  EXPECT_GT(stats.moves_refused_limits, n / 20);
  EXPECT_GT(stats.watchdog_firings, n / 3);
  EXPECT_GT(stats.parks, n / 4);
  EXPECT_GT(stats.measurements, n / 10);
  EXPECT_GT(stats.duplicates, n / 3);
  std::printf(
      "sequences %d, actions %d, commands %d, steps %llu, moves accepted %d, refused zone %d / limits %d, "
      "watchdog %d (parked %d, park blocked %d), measurements %d, duplicates %d, faults injected %d\n",
      stats.sequences, stats.actions, stats.commands, static_cast<unsigned long long>(stats.steps),
      stats.moves_accepted, stats.moves_refused_zone, stats.moves_refused_limits, stats.watchdog_firings,
      stats.parks, stats.park_blocked, stats.measurements, stats.duplicates, stats.faults_injected);
}

}  // namespace
}  // namespace nacre::fw::testing
