// The real libusb and libserialport code paths of the rig's transports, against devices faked by umockdev
// (fake_usb_rig.h, fake_serial_rig.h). The binary re-executes itself with umockdev's preload library;
// without umockdev it reports itself skipped (exit 77), never passed.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <numeric>
#include <thread>

#include "drivers/rig.h"
#include "drivers/scan/scanner.h"
#include "drivers/serial/serial_transport.h"
#include "drivers/usb/usb_transport.h"
#include "model/core/aperture.h"
#include "tests/devices/fake_serial_rig.h"
#include "tests/devices/fake_usb_rig.h"
#include "tests/devices/sim_endpoint.h"
#include "tests/devices/umockdev_env.h"
#include "tests/drivers/test_samples.h"

namespace nacre::drivers {
namespace {

using nacre::testing::EchoEndpoint;
using nacre::testing::FakeSerialRig;
using nacre::testing::FakeUsbRig;

// The unplug: how long after the second sample is stored the fake device is unplugged (the host is then
// moving to the next geometry or measuring there: 1 s of simulated motion is 2.5 ms at 400x), and how long
// it stays unplugged (a cable pulled and pushed back in; the client tries again for up to 3 s).
constexpr int kUnplugDelayMs = 3;
constexpr int kOffMs = 400;

std::vector<uint8_t> Pattern(size_t n) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>((i * 37 + 11) & 0xff);
  return v;
}

// Reads until `n` bytes arrived or `deadline_ms` passed.
std::vector<uint8_t> ReadAll(Transport& t, size_t n, int deadline_ms) {
  std::vector<uint8_t> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(deadline_ms);
  std::vector<uint8_t> buf(512);
  while (got.size() < n && std::chrono::steady_clock::now() < end) {
    auto r = t.Read(buf, 50);
    if (!r.ok()) break;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(*r));
  }
  return got;
}

TEST(UsbTransportTest, ParsesDeviceIds) {
  auto id = ParseUsbDeviceId("1209:0001:SIM-7");
  ASSERT_TRUE(id.ok()) << id.status().message();
  EXPECT_EQ(id->vid, 0x1209);
  EXPECT_EQ(id->pid, 0x0001);
  EXPECT_EQ(id->serial, "SIM-7");
  EXPECT_FALSE(ParseUsbDeviceId("1209").ok());
  EXPECT_NE(ParseUsbDeviceId("12g9:0001").status().message().find("VID '12g9'"), std::string::npos);
  EXPECT_FALSE(ParseUsbDeviceId("1209:00001").ok());
  EXPECT_FALSE(ParseUsbDeviceId("1209:0001:").ok());
}

TEST(UsbTransportTest, ListsAndOpensByVidPidAndSerial) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeUsbRig rig(echo, "SIM-00042");
  auto list = ListUsbDevices(kRigUsbVid, kRigUsbPid);
  ASSERT_TRUE(list.ok()) << list.status().message();
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].serial, "SIM-00042");
  EXPECT_EQ((*list)[0].product, "Nacre gonioreflectometer");

  UsbTransport by_pid({kRigUsbVid, kRigUsbPid, ""});
  const Status opened = by_pid.Open();
  ASSERT_TRUE(opened.ok()) << opened.message();
  by_pid.Close();

  UsbTransport by_serial({kRigUsbVid, kRigUsbPid, "SIM-00042"});
  const Status s = by_serial.Open();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(by_serial.is_connected());

  UsbTransport wrong({kRigUsbVid, kRigUsbPid, "SIM-99999"});
  const Status w = wrong.Open();
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.message().find("none with serial 'SIM-99999'"), std::string::npos) << w.message();

  UsbTransport absent({0x1209, 0x0002, ""});
  EXPECT_NE(absent.Open().message().find("no device with this VID:PID"), std::string::npos);
}

TEST(UsbTransportTest, BulkRoundTripOfManyPackets) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeUsbRig rig(echo, "SIM-00001");
  UsbTransport t({kRigUsbVid, kRigUsbPid, "SIM-00001"});
  ASSERT_TRUE(t.Open().ok());
  const auto data = Pattern(2048);
  ASSERT_TRUE(t.Write(data, 1000).ok());
  const auto got = ReadAll(t, data.size(), 3000);
  ASSERT_EQ(got.size(), data.size()) << "device sent " << rig.in_bytes();
  EXPECT_EQ(got, data);
  EXPECT_EQ(rig.out_bytes(), data.size());
}

TEST(UsbTransportTest, ReadTimesOutWithNoBytes) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeUsbRig rig(echo, "SIM-00001");
  UsbTransport t({kRigUsbVid, kRigUsbPid, ""});
  ASSERT_TRUE(t.Open().ok());
  std::vector<uint8_t> buf(64);
  auto r = t.Read(buf, 30);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(*r, 0u);
  EXPECT_TRUE(t.is_connected());
  EXPECT_GE(rig.discarded_urbs(), 1u) << "libusb cancels the timed-out IN transfer";
}

TEST(UsbTransportTest, UnplugGivesANamedErrorAndReconnects) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeUsbRig rig(echo, "SIM-00001");
  UsbTransport t({kRigUsbVid, kRigUsbPid, "SIM-00001"});
  ASSERT_TRUE(t.Open().ok());
  rig.Unplug();
  const auto data = Pattern(10);
  Status w = t.Write(data, 200);
  std::vector<uint8_t> buf(64);
  auto r = t.Read(buf, 50);
  ASSERT_TRUE(!w.ok() || !r.ok()) << "a transfer on an unplugged device must fail";
  const std::string msg = !w.ok() ? w.message() : r.status().message();
  EXPECT_NE(msg.find("LIBUSB_ERROR"), std::string::npos) << msg;
  EXPECT_NE(msg.find("usb 1209:0001 SIM-00001"), std::string::npos) << msg;
  EXPECT_FALSE(t.is_connected());
  EXPECT_FALSE(t.Open().ok());

  rig.Plug();
  ASSERT_TRUE(t.WaitForDevice(2000));
  ASSERT_TRUE(t.Open().ok());
  ASSERT_TRUE(t.Write(data, 500).ok());
  EXPECT_EQ(ReadAll(t, data.size(), 2000), data);
}

TEST(SerialTransportTest, ParsesSettings) {
  auto o = ParseSerialOptions("921600,8N1,rtscts");
  ASSERT_TRUE(o.ok()) << o.status().message();
  EXPECT_EQ(o->baud, 921600);
  EXPECT_EQ(o->flow, FlowControl::kRtsCts);
  EXPECT_EQ(ParseSerialOptions("115200,7E2")->parity, 'E');
  EXPECT_NE(ParseSerialOptions("fast").status().message().find("field 1 'fast'"), std::string::npos);
  EXPECT_FALSE(ParseSerialOptions("9600,9N1").ok());
  EXPECT_FALSE(ParseSerialOptions("9600,8N1,carrier-pigeon").ok());
}

TEST(SerialTransportTest, ListsTheUsbPortWithVidPidAndSerial) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeSerialRig rig(echo, "SIM-00007");
  auto ports = ListSerialPorts();
  ASSERT_TRUE(ports.ok()) << ports.status().message();
  bool found = false;
  for (const auto& p : *ports) {
    if (p.name != "/dev/ttyACM0") continue;
    found = true;
    EXPECT_TRUE(p.usb);
    EXPECT_EQ(p.vid, 0x1209);
    EXPECT_EQ(p.pid, 0x0001);
    EXPECT_EQ(p.serial, "SIM-00007");
  }
  EXPECT_TRUE(found);
}

TEST(SerialTransportTest, OpensByNameAndBySerialAndRoundTrips) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeSerialRig rig(echo, "SIM-00007");
  for (const std::string port : {"/dev/ttyACM0", "serial:SIM-00007"}) {
    SerialTransport t(port, {250000, 8, 'N', 1, FlowControl::kNone});
    const Status s = t.Open();
    ASSERT_TRUE(s.ok()) << port << ": " << s.message();
    EXPECT_EQ(t.resolved_name(), "/dev/ttyACM0");
    const auto data = Pattern(3000);
    ASSERT_TRUE(t.Write(data, 2000).ok());
    EXPECT_EQ(ReadAll(t, data.size(), 3000), data) << port;
    std::vector<uint8_t> buf(16);
    auto r = t.Read(buf, 20);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(*r, 0u);
  }
  SerialTransport missing("serial:NOPE");
  EXPECT_NE(missing.Open().message().find("no USB serial port with serial number 'NOPE'"), std::string::npos);
  SerialTransport bad_name("/dev/ttyNACRE9");
  EXPECT_FALSE(bad_name.Open().ok());
}

// One host at a time: a second program opening the port while the first holds it is refused with a line
// that says so, and gets the port once the first has closed it.
TEST(SerialTransportTest, ASecondHostIsRefusedWhileTheFirstHoldsThePort) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeSerialRig rig(echo, "SIM-00007");
  SerialTransport first("/dev/ttyACM0", {1000000, 8, 'N', 1, FlowControl::kNone});
  ASSERT_TRUE(first.Open().ok());
  SerialTransport second("serial:SIM-00007", {1000000, 8, 'N', 1, FlowControl::kNone});
  const Status refused = second.Open();
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("in use by another program"), std::string::npos) << refused.message();
  EXPECT_FALSE(second.is_connected());
  first.Close();
  const Status after = second.Open();
  EXPECT_TRUE(after.ok()) << after.message();
}

TEST(SerialTransportTest, UnplugGivesAnErrorAndReconnects) {
  auto echo = std::make_shared<EchoEndpoint>();
  FakeSerialRig rig(echo, "SIM-00007");
  SerialTransport t("serial:SIM-00007", {1000000, 8, 'N', 1, FlowControl::kNone});
  ASSERT_TRUE(t.Open().ok());
  const auto data = Pattern(100);
  ASSERT_TRUE(t.Write(data, 1000).ok());
  EXPECT_EQ(ReadAll(t, data.size(), 2000), data);
  rig.Unplug();
  // A hung-up tty reads as end of file: the transport must report the link gone, not a quiet line.
  std::vector<uint8_t> buf(64);
  auto r = t.Read(buf, 50);
  ASSERT_FALSE(r.ok()) << "a read on a port whose device left must fail";
  EXPECT_NE(r.status().message().find("serial /dev/ttyACM0: reading: the port hung up"), std::string::npos)
      << r.status().message();
  EXPECT_FALSE(t.is_connected());
  const Status gone = t.Open();
  EXPECT_FALSE(gone.ok());
  EXPECT_NE(gone.message().find("no USB serial port with serial number 'SIM-00007'"), std::string::npos)
      << gone.message();

  rig.Plug();
  const Status back = t.Open();
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_TRUE(t.Write(data, 1000).ok());
  EXPECT_EQ(ReadAll(t, data.size(), 2000), data);
}

// A whole ASTM E2194 scan through the real libusb / libserialport code paths against the simulated rig,
// with the link faults of the resilience run (1e-3 corrupted bytes, 1% dropped frames), and in the *Faults
// tests also a disconnect mid-scan (the fake device unplugged and plugged back in) and a motor stall.
struct ScanResult {
  scan::ScanPlan plan;
  scan::ScanSummary summary;
  std::vector<scan::SampleRecord> samples;
  std::vector<std::string> log;
};

void RunScan(Transport& transport, const sim::RigOptions& o, ScanResult* out,
             std::function<void(const scan::SampleRecord&)> on_sample = {}) {
  ASSERT_TRUE(transport.Open().ok());
  RigOptions ro;
  ro.watchdog_ms = 600000;  // 5 s of simulated time would be ~12 ms of real time at 400x
  Rig rig(transport, ro);
  const Status connected = rig.Connect();
  ASSERT_TRUE(connected.ok()) << connected.message();
  ASSERT_TRUE(rig.info().capabilities & proto::kCapSampleChanger);
  out->plan = scan::AstmE2194Plan();
  scan::ScanOptions options;
  options.tile_reflectance = {o.white_tile_reflectance};
  options.mount_reference = [&rig](bool white) {
    return rig.SelectSlot(white ? proto::SampleSlot::kWhiteTile : proto::SampleSlot::kSample);
  };
  options.on_sample = [&](const scan::SampleRecord& r, size_t, size_t) {
    if (on_sample) on_sample(r);
  };
  options.log = [out](const std::string& line) { out->log.push_back(line); };
  const std::string path =
      ::testing::TempDir() + "nacre_transport_scan_" + std::to_string(::getpid()) + ".db";
  std::remove(path.c_str());
  auto store = scan::SampleStore::Create(path, out->plan, scan::OutputGrid(options));
  ASSERT_TRUE(store.ok()) << store.status().message();
  scan::Scanner scanner(rig, **store, options);
  auto summary = scanner.Run();
  ASSERT_TRUE(summary.ok()) << summary.status().message();
  out->summary = *summary;
  out->samples = (*store)->Samples();
  std::remove(path.c_str());
}

// Largest |f - model| / sqrt(u^2 + (rel f)^2) over the samples against the aperture-averaged sample;
// each band above 5 is reported.
double WorstZ(const ScanResult& res, const std::shared_ptr<const SpectralBrdf>& sample,
              const sim::RigOptions& o, double rel) {
  ApertureAveragedBrdf model(sample, o.aperture);
  double worst = 0;
  for (const auto& r : res.samples) {
    const auto f = model.EvalSpectrum(DirectionFromDeg(r.geometry.in), DirectionFromDeg(r.geometry.out));
    for (size_t l = 0; l < r.f.size(); ++l) {
      const double z = std::abs(r.f[l] - f[l]) / std::hypot(r.u[l], rel * f[l]);
      if (z > 5)
        ADD_FAILURE() << "geometry " << r.plan_index << " band " << l << " f " << r.f[l] << " model " << f[l]
                      << " u " << r.u[l] << " " << r.info_json;
      worst = std::max(worst, z);
    }
  }
  return worst;
}

// Link faults only: every geometry is measured once, and the calibrated BRDF agrees with the
// aperture-averaged sample within its noise.
void ScanThrough(Transport& transport, const std::shared_ptr<const SpectralBrdf>& sample,
                 const sim::RigOptions& o) {
  ScanResult res;
  ASSERT_NO_FATAL_FAILURE(RunScan(transport, o, &res));
  EXPECT_EQ(res.summary.measured, res.plan.geometries.size()) << res.summary.Report();
  EXPECT_GT(res.summary.link.bad_frames + res.summary.link.retries, 0u) << res.summary.Report();
  // Noise plus 1%: at the lobe flank (45°, 0°)/(30°, 180°) the simulated rig reads 0.8% below the
  // aperture-averaged sample in every run (an open finding: not backlash or encoder steps, which are
  // 100 times too small). A corrupted frame accepted would be off by orders of magnitude more.
  EXPECT_LT(WorstZ(res, sample, o, 0.01), 5.0) << res.summary.Report();
}

sim::RigOptions FaultyRig(std::shared_ptr<const SpectralBrdf> sample) {
  sim::RigOptions o;
  o.sample = std::move(sample);
  o.faults.corrupt = 1e-3;
  o.faults.drop = 0.01;
  o.seed = 5;
  return o;
}

TEST(ScanThroughTransportTest, UsbAgainstTheSimulatedRigWithLinkFaults) {
  auto sample = std::make_shared<testing::LambertPlusLobe>(1.5, 8);
  const sim::RigOptions o = FaultyRig(sample);
  auto device = std::make_shared<testing::SimEndpoint>(o, 400);
  FakeUsbRig usb(device, "SIM-00001");
  UsbTransport t({kRigUsbVid, kRigUsbPid, "SIM-00001"});
  ScanThrough(t, sample, o);
}

TEST(ScanThroughTransportTest, SerialAgainstTheSimulatedRigWithLinkFaults) {
  auto sample = std::make_shared<testing::LambertPlusLobe>(1.5, 8);
  const sim::RigOptions o = FaultyRig(sample);
  auto device = std::make_shared<testing::SimEndpoint>(o, 400);
  FakeSerialRig serial(device, "SIM-00002");
  SerialTransport t("serial:SIM-00002", {1000000, 8, 'N', 1, FlowControl::kNone});
  ScanThrough(t, sample, o);
}

// Pulls the fake device's plug when asked (Arm: after a delay, from its own thread, so that the unplug
// lands in the middle of whatever the host is doing then) and pushes it back in after `off_ms` of
// wall-clock time. The rig keeps running meanwhile (a self-powered instrument whose cable was pulled);
// what was in flight on the link is lost.
class Replugger {
 public:
  Replugger(std::shared_ptr<testing::SimEndpoint> device, std::function<void()> unplug,
            std::function<void()> plug, int off_ms)
      : device_(std::move(device)), unplug_(std::move(unplug)), plug_(std::move(plug)), off_ms_(off_ms) {
    thread_ = std::thread([this] {
      while (!stop_) {
        if (armed_ && std::chrono::steady_clock::now() >= fire_at_.load()) {
          armed_ = false;
          unplug_();
          unplugged_at_s_ = device_->WithRig([](sim::SimRig& r) { return r.now_s(); });
          ++unplugs_;
          std::this_thread::sleep_for(std::chrono::milliseconds(off_ms_));
          device_->ResetLink();
          plug_();
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
  }
  ~Replugger() {
    stop_ = true;
    thread_.join();
  }
  // Unplugs once, delay_ms from now.
  void Arm(int delay_ms) {
    fire_at_ = std::chrono::steady_clock::now() + std::chrono::milliseconds(delay_ms);
    armed_ = true;
  }
  int unplugs() const { return unplugs_; }
  double unplugged_at_s() const { return unplugged_at_s_; }

 private:
  std::shared_ptr<testing::SimEndpoint> device_;
  std::function<void()> unplug_, plug_;
  int off_ms_;
  std::atomic<std::chrono::steady_clock::time_point> fire_at_{};
  std::atomic<bool> armed_{false};
  std::atomic<bool> stop_{false};
  std::atomic<int> unplugs_{0};
  std::atomic<double> unplugged_at_s_{-1};
  std::thread thread_;
};

// The resilience run of the issue through a real transport: link faults, the device unplugged mid-scan and
// plugged back in (the transport reconnects), and the detector arm stalling for good at 50°. The scan
// completes: each planned geometry is measured exactly once or reported failed with its reason (only the
// ones beyond the stall may fail, and only for the stall), no corrupted frame is accepted (the values agree
// with the model), and the summary lists the reconnect, the cleared fault and the re-homing.
void ScanThroughFaults(Transport& transport, const std::shared_ptr<const SpectralBrdf>& sample,
                       const sim::RigOptions& o, Replugger& replugger) {
  ScanResult res;
  size_t stored = 0, before_unplug = 0;
  ASSERT_NO_FATAL_FAILURE(RunScan(transport, o, &res, [&](const scan::SampleRecord&) {
    // Mid-scan: shortly after the second sample was stored, during the next geometry's move or exposures.
    if (++stored == 2) replugger.Arm(kUnplugDelayMs);
    if (replugger.unplugs() == 0) ++before_unplug;
  }));
  const std::string report = res.summary.Report();
  std::string log;
  for (const auto& l : res.log) log += "  " + l + "\n";
  std::printf("%s\n  unplugged at %.1f s simulated for %d ms, after %zu samples\n", report.c_str(),
              replugger.unplugged_at_s(), kOffMs, before_unplug);
  ASSERT_EQ(replugger.unplugs(), 1) << report;
  EXPECT_LT(before_unplug, res.summary.measured) << "the unplug came after the last sample\n"
                                                 << report << "\n"
                                                 << log;

  std::map<size_t, int> seen;
  for (const auto& r : res.samples) seen[r.plan_index]++;
  for (const auto& f : res.summary.failed) {
    seen[f.plan_index] += 100;
    EXPECT_NE(f.reason.find("stall"), std::string::npos) << f.reason;
    EXPECT_GT(res.plan.geometries[f.plan_index].out.theta_deg, 50.0) << f.reason;
  }
  size_t beyond_stall = 0;
  for (size_t i = 0; i < res.plan.geometries.size(); ++i) {
    EXPECT_TRUE(seen[i] == 1 || seen[i] == 100) << "geometry " << i << " seen " << seen[i] << "\n" << report;
    if (res.plan.geometries[i].out.theta_deg < 49.9) {
      EXPECT_EQ(seen[i], 1) << "geometry " << i << "\n" << report << "\n" << log;
    } else {
      ++beyond_stall;
    }
  }
  ASSERT_GE(beyond_stall, 1u) << "the plan must reach past the stall for the stall to be tested";
  EXPECT_EQ(res.summary.measured + res.summary.failed.size(), res.plan.geometries.size()) << report;
  // What was recovered is in the summary.
  EXPECT_GE(res.summary.link.reconnects, 1u) << report << "\n" << log;
  EXPECT_GE(res.summary.faults_cleared, 1) << report;
  EXPECT_GE(res.summary.rehomes, 1) << report;
  EXPECT_GT(res.summary.link.bad_frames, 0u) << report;
  EXPECT_GT(res.summary.link.retries, 0u) << report;
  EXPECT_NE(report.find("reconnects"), std::string::npos);
  // No corrupted frame accepted: noise plus 1% (positioning after the re-homing, and the 0.8% flank
  // offset noted above).
  EXPECT_LT(WorstZ(res, sample, o, 0.01), 5.0) << report;
}

sim::RigOptions FaultyRigWithStall(std::shared_ptr<const SpectralBrdf> sample) {
  sim::RigOptions o = FaultyRig(std::move(sample));
  o.faults.stalls.push_back({2, 50});  // detector zenith stalls when its arm reaches 50°
  return o;
}

TEST(ScanThroughTransportTest, UsbWithUnplugAndStall) {
  auto sample = std::make_shared<testing::LambertPlusLobe>(1.5, 8);
  const sim::RigOptions o = FaultyRigWithStall(sample);
  auto device = std::make_shared<testing::SimEndpoint>(o, 400);
  FakeUsbRig usb(device, "SIM-00001");
  Replugger replug(
      device, [&] { usb.Unplug(); }, [&] { usb.Plug(); }, kOffMs);
  UsbTransport t({kRigUsbVid, kRigUsbPid, "SIM-00001"});
  ScanThroughFaults(t, sample, o, replug);
}

TEST(ScanThroughTransportTest, SerialWithUnplugAndStall) {
  auto sample = std::make_shared<testing::LambertPlusLobe>(1.5, 8);
  const sim::RigOptions o = FaultyRigWithStall(sample);
  auto device = std::make_shared<testing::SimEndpoint>(o, 400);
  FakeSerialRig serial(device, "SIM-00002");
  Replugger replug(
      device, [&] { serial.Unplug(); }, [&] { serial.Plug(); }, kOffMs);
  SerialTransport t("serial:SIM-00002", {1000000, 8, 'N', 1, FlowControl::kNone});
  ScanThroughFaults(t, sample, o, replug);
}

}  // namespace
}  // namespace nacre::drivers

int main(int argc, char** argv) {
  nacre::testing::ReexecUnderUmockdev(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
