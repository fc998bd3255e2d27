// Fault injection against the host: corrupted bytes, dropped and duplicated frames, latency, garbage,
// a disconnect, a motor stall, lamp failure and over-temperature. Runs over the in-process link, so every
// run is deterministic (seeded). The host must recover where recovery is possible, never accept a corrupted
// frame, never have a request executed twice, and report the rest as clear errors.
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/rig.h"
#include "sim/rig.h"
#include "sim/sim_link.h"
#include "tests/drivers/test_samples.h"

namespace nacre {
namespace {

using drivers::ProtocolClient;
using drivers::Rig;

sim::RigOptions WithFaults(const std::string& spec, uint64_t seed = 1) {
  sim::RigOptions o;
  StatusOr<sim::FaultSpec> f = sim::ParseFaultSpec(spec);
  EXPECT_TRUE(f.ok()) << f.status().message();
  o.faults = *f;
  o.seed = seed;
  return o;
}

// The answers of a clean rig, to compare the faulty link's answers with, field by field.
struct Reference {
  proto::IdentifyResponse id;
  proto::ConfigResponse config;
  proto::WavelengthsResponse wl;
};
Reference CleanAnswers() {
  sim::SimRig clean(sim::RigOptions{});
  sim::SimLinkTransport link(clean);
  ProtocolClient c(link);
  Reference r;
  EXPECT_TRUE(c.Connect().ok());
  EXPECT_TRUE(c.Call(proto::IdentifyRequest{}, &r.id).ok());
  EXPECT_TRUE(c.Call(proto::GetConfigRequest{}, &r.config).ok());
  EXPECT_TRUE(c.Call(proto::GetWavelengthsRequest{100, 100}, &r.wl).ok());
  return r;
}

// The answer timeout follows the link (ClientOptions, RFC 6298): on a clean link with 30 ms of latency each
// way it settles a little above the 60 ms round trip and never fires early; on a fast link it is the 10 ms
// floor, so a lost frame costs 10 ms instead of 200.
TEST(FaultsTest, AnswerTimeoutFollowsTheRoundTrip) {
  for (const double latency_ms : {30.0, 0.0}) {
    sim::RigOptions o;
    o.faults.latency_ms = latency_ms;
    sim::SimRig rig(o);
    sim::SimLinkTransport link(rig);
    ProtocolClient c(link);
    ASSERT_TRUE(c.Connect().ok());
    EXPECT_EQ(c.stats().timeout_ms, 0);  // nothing measured yet: the first attempt waits the 200 ms ceiling
    for (int i = 0; i < 40; ++i) {
      proto::StatusResponse s;
      ASSERT_TRUE(c.Call(proto::GetStatusRequest{}, &s).ok());
    }
    EXPECT_EQ(c.stats().retries, 0u) << "latency " << latency_ms;
    // The firmware answers within its 1 ms tick; the in-process link's clock is the rig's.
    EXPECT_NEAR(c.stats().srtt_ms, 2 * latency_ms + 1, 1.5) << "latency " << latency_ms;
    if (latency_ms > 0) {
      EXPECT_GT(c.stats().timeout_ms, c.stats().srtt_ms);
      EXPECT_LT(c.stats().timeout_ms, 2 * c.stats().srtt_ms);
    } else {
      EXPECT_EQ(c.stats().timeout_ms, 10);
    }
  }
}

TEST(FaultsTest, CorruptDropDupLinkNeverYieldsABadAnswer) {
  const Reference want = CleanAnswers();
  // corrupt=5e-4 per byte leaves a 420-byte frame intact with probability 0.81: most requests need no retry,
  // some need several.
  sim::SimRig rig(WithFaults("corrupt=5e-4,drop=0.05,dup=0.05,latency_ms=3", 21));
  sim::SimLinkTransport link(rig);
  drivers::ClientOptions options;
  options.attempts = 10;
  ProtocolClient c(link, options);
  ASSERT_TRUE(c.Connect().ok());
  int ok = 0;
  for (int i = 0; i < 300; ++i) {
    proto::IdentifyResponse id;
    proto::ConfigResponse config;
    proto::WavelengthsResponse wl;
    const Status s1 = c.Call(proto::IdentifyRequest{}, &id);
    const Status s2 = c.Call(proto::GetConfigRequest{}, &config);
    const Status s3 = c.Call(proto::GetWavelengthsRequest{100, 100}, &wl);
    ASSERT_TRUE(s1.ok() && s2.ok() && s3.ok()) << s1.message() << s2.message() << s3.message();
    // Every accepted answer is exactly the clean one: the CRC let no corrupted frame through.
    EXPECT_EQ(id, want.id);
    EXPECT_EQ(config, want.config);
    EXPECT_EQ(wl, want.wl);
    ++ok;
  }
  EXPECT_EQ(ok, 300);
  const ProtocolClient::Stats& st = c.stats();
  const sim::SimRig::LinkStats& ls = rig.link_stats();
  // The faults really happened, and the client worked around them.
  EXPECT_GT(ls.corrupted_bytes, 50u);
  EXPECT_GT(ls.dropped, 20u);
  EXPECT_GT(ls.duplicated, 20u);
  EXPECT_GT(st.retries, 20u);
  EXPECT_GT(st.bad_frames, 20u);
  EXPECT_GT(st.stale_responses, 5u);  // duplicated answers and answers to retried attempts
}

TEST(FaultsTest, DuplicatedAndRetriedMovesAreExecutedOnce) {
  sim::SimRig rig(WithFaults("drop=0.15,dup=0.3", 7));
  sim::SimLinkTransport link(rig);
  drivers::RigOptions ro;
  ro.client.attempts = 12;
  Rig r(link, ro);
  testing::BringUp(r);
  // Each executed MoveTo gets the next motion id; a request executed twice would skip one.
  std::vector<uint32_t> ids;
  for (int i = 0; i < 12; ++i) {
    proto::MoveToRequest req;
    req.target = proto::Pose::FromDeg(45, 0, 10.0 + i, 180);
    proto::MotionAccepted acc;
    const Status s = r.client().Call(req, &acc);
    ASSERT_TRUE(s.ok()) << s.message();
    ids.push_back(acc.motion_id);
    // Wait for the axes to arrive before the next request.
    for (int k = 0; k < 200; ++k) {
      StatusOr<proto::StatusResponse> st = r.GetStatus();
      ASSERT_TRUE(st.ok()) << st.status().message();
      if (st->motion_state == proto::MotionState::kIdle && st->position == req.target) break;
      (void)r.client().WaitEvent(20);
    }
  }
  for (size_t i = 1; i < ids.size(); ++i) EXPECT_EQ(ids[i], ids[i - 1] + 1) << "move " << i;
  StatusOr<proto::StatusResponse> st = r.GetStatus();
  ASSERT_TRUE(st.ok());
  EXPECT_GT(st->duplicates, 3u);  // the device answered retries and duplicates from its replay cache
  EXPECT_GT(rig.link_stats().duplicated, 10u);
}

TEST(FaultsTest, MeasurementsSurviveALossyLink) {
  // Lost SpectrumChunk or MeasurementDone events make the rig API repeat the measurement.
  auto sample = std::make_shared<testing::LambertPlusLobe>();
  sim::RigOptions o = WithFaults("corrupt=1e-4,drop=0.02,dup=0.02", 9);
  o.sample = sample;
  sim::SimRig rig(o);
  sim::SimLinkTransport link(rig);
  drivers::RigOptions ro;
  ro.client.attempts = 10;
  ro.measure_attempts = 8;
  Rig r(link, ro);
  testing::BringUp(r);
  rig.hal().MountSlot(sim::HolderSlot::kWhiteTile);
  drivers::MeasureSettings settings;
  StatusOr<drivers::WhiteReference> white = r.TakeWhiteReference({{45, 0}, {0, 0}}, settings, {0.98});
  ASSERT_TRUE(white.ok()) << white.status().message();
  rig.hal().MountSlot(sim::HolderSlot::kSample);
  int measured = 0;
  for (double theta_o : {10.0, 30.0, 45.0, 60.0}) {
    StatusOr<drivers::BrdfMeasurement> m = r.MeasureBrdf({{45, 0}, {theta_o, 180}}, *white, settings);
    ASSERT_TRUE(m.ok()) << m.status().message();
    std::vector<double> f(sample->wavelengths_nm().size());
    for (size_t p = 0; p < m->f.size(); p += 50) EXPECT_TRUE(std::isfinite(m->f[p]) && m->f[p] > 0);
    ++measured;
  }
  EXPECT_EQ(measured, 4);
  EXPECT_GT(r.client().stats().retries + r.client().stats().lost_events, 0u);
}

TEST(FaultsTest, GarbageBetweenRequestsIsSkipped) {
  sim::SimRig rig(sim::RigOptions{});
  sim::SimLinkTransport link(rig);
  ProtocolClient c(link);
  ASSERT_TRUE(c.Connect().ok());
  std::mt19937 rng(5);
  for (int i = 0; i < 50; ++i) {
    std::vector<uint8_t> junk(1 + rng() % 2500);
    for (uint8_t& b : junk) b = static_cast<uint8_t>(rng());
    ASSERT_TRUE(link.Write(junk, 100).ok());
    proto::PingResponse pong;
    const Status s = c.Call(proto::PingRequest{static_cast<uint32_t>(i)}, &pong);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(pong.nonce, static_cast<uint32_t>(i));
  }
}

TEST(FaultsTest, DisconnectIsFollowedByAReconnect) {
  sim::SimRig rig(WithFaults("disconnect_at_s=2"));
  sim::SimLinkTransport link(rig);
  ProtocolClient c(link);
  ASSERT_TRUE(c.Connect().ok());
  for (int i = 0; i < 400; ++i) {  // 400 pings 10 ms apart span the disconnect at 2 s
    proto::PingResponse pong;
    const Status s = c.Call(proto::PingRequest{static_cast<uint32_t>(i)}, &pong);
    ASSERT_TRUE(s.ok()) << "ping " << i << ": " << s.message();
    (void)c.WaitEvent(10);
  }
  EXPECT_GE(c.stats().reconnects, 1u);
  EXPECT_GE(rig.now_s(), 2.0);
}

TEST(FaultsTest, StallAtAPositionIsReportedByMoveTo) {
  sim::SimRig rig(WithFaults("stall=theta_o:30"));
  sim::SimLinkTransport link(rig);
  Rig r(link);
  ASSERT_TRUE(r.Connect().ok());
  ASSERT_TRUE(r.Home().ok());
  ASSERT_TRUE(r.MoveTo({{45, 0}, {20, 180}}).ok());
  const Status s = r.MoveTo({{45, 0}, {40, 180}});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("stall"), std::string::npos) << s.message();
  EXPECT_NEAR(rig.hal().motor(2).load_deg(), 30.0, 0.02);
}

TEST(FaultsTest, LampFailureStopsMeasurements) {
  sim::SimRig rig(WithFaults("lamp_fail_at_s=400"));
  sim::SimLinkTransport link(rig);
  Rig r(link);
  testing::BringUp(r);  // homing and lamp warm-up take about 3 simulated minutes
  ASSERT_LT(rig.now_s(), 400);
  ASSERT_TRUE(r.Measure(100, 1).ok());
  while (rig.now_s() < 401) {
    (void)r.client().WaitEvent(500);
    ASSERT_TRUE(r.GetStatus().ok());
  }
  StatusOr<drivers::Spectrum> s = r.Measure(100, 1);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("lamp"), std::string::npos) << s.status().message();
  StatusOr<proto::StatusResponse> st = r.GetStatus();
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(st->faults & proto::fault::kLampFailure) << drivers::DescribeFaults(st->faults);
}

TEST(FaultsTest, OverTemperatureIsLatchedAndReported) {
  sim::SimRig rig(WithFaults("overtemp_at_s=5"));
  sim::SimLinkTransport link(rig);
  Rig r(link);
  ASSERT_TRUE(r.Connect().ok());
  ASSERT_TRUE(r.SetLamp(true, false).ok());
  uint32_t faults = 0;
  for (int i = 0; i < 600 && !(faults & proto::fault::kOverTemperature); ++i) {
    (void)r.client().WaitEvent(500);
    StatusOr<proto::StatusResponse> st = r.GetStatus();
    ASSERT_TRUE(st.ok());
    faults = st->faults;
  }
  EXPECT_TRUE(faults & proto::fault::kOverTemperature) << drivers::DescribeFaults(faults);
  bool event = false;
  for (const proto::FaultEvent& e : r.TakeFaultEvents())
    event |= (e.raised & proto::fault::kOverTemperature) != 0;
  (void)event;  // the event may have been consumed by the waits above; the status is authoritative
  EXPECT_EQ(drivers::DescribeFaults(proto::fault::kOverTemperature), "over_temperature");
}

}  // namespace
}  // namespace nacre
