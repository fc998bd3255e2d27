// End to end: the host's rig API measures the white tile and a sample through the simulated rig (firmware
// and all) and, after dark and white correction, gets the sample's BRDF averaged over the instrument's
// aperture (model/core/aperture.h) within the uncertainty it reports. Run three ways: over the in-process
// link (deterministic, single thread), over a Unix socket to a SimRig served on a thread, and over a socket
// to a `nacre sim` child process, which must also stop cleanly on SIGTERM and unlink its socket.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <thread>

#include "drivers/rig.h"
#include "model/core/aperture.h"
#include "model/spectra/spectrum.h"
#include "sim/rig.h"
#include "sim/server.h"
#include "sim/sim_link.h"
#include "tests/drivers/test_samples.h"
#include "transport/socket_transport.h"

extern char** environ;

namespace nacre {
namespace {

using drivers::BrdfMeasurement;
using drivers::MeasureSettings;
using drivers::Rig;
using drivers::WhiteReference;

const Geometry kWhiteGeometry{{45, 0}, {0, 0}};
const std::vector<Geometry> kGeometries = {{{45, 0}, {0, 0}},      {{45, 0}, {30, 180}}, {{45, 0}, {45, 180}},
                                           {{45, 0}, {60, 180}},   {{45, 0}, {20, 180}}, {{45, 0}, {30, 0}},
                                           {{20, 30}, {25, -150}}, {{60, 0}, {50, 180}}};

struct Comparison {
  double max_abs_z = 0;  // largest |measured - model| / u
  double rms_z = 0;
  size_t values = 0;
};

// Measures every geometry and compares with the aperture-averaged model at the pixel wavelengths.
Comparison MeasureAndCompare(Rig& rig, const SpectralBrdf& sample, const sim::RigOptions& o,
                             const std::function<void(sim::HolderSlot)>& mount) {
  mount(sim::HolderSlot::kWhiteTile);
  MeasureSettings settings;
  settings.integration_ms = 100;
  settings.averages = 4;
  StatusOr<WhiteReference> white =
      rig.TakeWhiteReference(kWhiteGeometry, settings, {o.white_tile_reflectance});
  EXPECT_TRUE(white.ok()) << white.status().message();
  if (!white.ok()) return {};
  mount(sim::HolderSlot::kSample);
  std::shared_ptr<const SpectralBrdf> alias(std::shared_ptr<const SpectralBrdf>(), &sample);
  const ApertureAveragedBrdf model(alias, o.aperture);
  Comparison c;
  double sum_z2 = 0;
  for (const Geometry& g : kGeometries) {
    StatusOr<BrdfMeasurement> m = rig.MeasureBrdf(g, *white, settings);
    EXPECT_TRUE(m.ok()) << m.status().message();
    if (!m.ok()) return {};
    const std::vector<double> f = model.EvalSpectrum(DirectionFromDeg(g.in), DirectionFromDeg(g.out));
    const std::vector<double> f_pix = Resample(sample.wavelengths_nm(), f, m->wavelengths_nm);
    for (size_t p = 0; p < f_pix.size(); ++p) {
      EXPECT_GT(m->u[p], 0);
      const double z = (m->f[p] - f_pix[p]) / m->u[p];
      c.max_abs_z = std::max(c.max_abs_z, std::abs(z));
      sum_z2 += z * z;
      ++c.values;
    }
    // The uncertainty is a small fraction of the value: the comparison below is a real test.
    EXPECT_LT(m->u[200] / m->f[200], 0.02) << "theta_o " << g.out.theta_deg;
  }
  c.rms_z = std::sqrt(sum_z2 / static_cast<double>(c.values));
  return c;
}

void ExpectWithinNoise(const Comparison& c) {
  ASSERT_GT(c.values, 1000u);
  // With honest uncertainties the z-scores are ~N(0, 1): RMS near 1, none beyond ~5 in a few thousand.
  EXPECT_GT(c.rms_z, 0.7);
  EXPECT_LT(c.rms_z, 1.3);
  EXPECT_LT(c.max_abs_z, 5.5);
}

// Over a socket the simulator runs on the wall clock at a high speed-up, so the host's 5 s (simulated)
// watchdog would be a few milliseconds of real time: give the host room, as `nacre rig` does.
drivers::RigOptions SocketHostOptions() {
  drivers::RigOptions o;
  o.watchdog_ms = 600000;
  return o;
}

sim::RigOptions SampleOptions(std::shared_ptr<const SpectralBrdf> sample, uint64_t seed) {
  sim::RigOptions o;
  o.sample = std::move(sample);
  o.seed = seed;
  return o;
}

TEST(EndToEndTest, InProcessLinkMeasuresTheAperturedBrdfWithinTheNoise) {
  auto sample = std::make_shared<testing::LambertPlusLobe>();
  const sim::RigOptions o = SampleOptions(sample, 11);
  sim::SimRig sim_rig(o);
  sim::SimLinkTransport link(sim_rig);
  Rig rig(link);
  testing::BringUp(rig);
  const Comparison c =
      MeasureAndCompare(rig, *sample, o, [&](sim::HolderSlot s) { sim_rig.hal().MountSlot(s); });
  ExpectWithinNoise(c);
  EXPECT_EQ(rig.client().stats().bad_frames, 0u);
  EXPECT_EQ(rig.client().stats().retries, 0u);
}

TEST(EndToEndTest, WhiteTileMeasuresAsItsOwnReflectance) {
  const sim::RigOptions o = SampleOptions(nullptr, 5);  // the sample slot holds a second tile
  sim::SimRig sim_rig(o);
  sim::SimLinkTransport link(sim_rig);
  Rig rig(link);
  testing::BringUp(rig);
  sim_rig.hal().MountSlot(sim::HolderSlot::kWhiteTile);
  MeasureSettings settings;
  StatusOr<WhiteReference> white = rig.TakeWhiteReference(kWhiteGeometry, settings, {0.98});
  ASSERT_TRUE(white.ok()) << white.status().message();
  sim_rig.hal().MountSlot(sim::HolderSlot::kSample);
  StatusOr<BrdfMeasurement> m = rig.MeasureBrdf({{45, 0}, {60, 180}}, *white, settings);
  ASSERT_TRUE(m.ok()) << m.status().message();
  for (size_t p = 0; p < m->f.size(); p += 20) EXPECT_NEAR(m->f[p], 0.98 / kPi, 5 * m->u[p]) << p;
}

TEST(EndToEndTest, SocketToASimulatorThread) {
  auto sample = std::make_shared<testing::LambertPlusLobe>();
  const sim::RigOptions o = SampleOptions(sample, 12);
  sim::SimRig sim_rig(o);
  drivers::SocketListener listener;
  const std::string path = ::testing::TempDir() + "nacre_e2e_" + std::to_string(::getpid()) + ".sock";
  ASSERT_TRUE(listener.Listen(*drivers::ParseSocketAddress(path)).ok());
  std::atomic<bool> stop{false};
  sim::ServerOptions server;
  server.speedup = 1000;  // homing and lamp warm-up take ~3 simulated minutes
  std::thread thread([&] { EXPECT_TRUE(sim::RunServer(sim_rig, listener, server, stop).ok()); });
  {
    drivers::SocketTransport transport(*drivers::ParseSocketAddress(path));
    ASSERT_TRUE(transport.Open().ok());
    Rig rig(transport, SocketHostOptions());
    testing::BringUp(rig);
    // Over the wire the host swaps samples itself, with the protocol's SelectSlot (sample changer).
    const Comparison c = MeasureAndCompare(rig, *sample, o, [&](sim::HolderSlot s) {
      const Status sel = rig.SelectSlot(s == sim::HolderSlot::kWhiteTile ? proto::SampleSlot::kWhiteTile
                                                                         : proto::SampleSlot::kSample);
      ASSERT_TRUE(sel.ok()) << sel.message();
    });
    ExpectWithinNoise(c);
  }
  stop.store(true);
  thread.join();
  struct stat st;
  EXPECT_NE(::stat(path.c_str(), &st), 0) << "socket not unlinked";
}

// Runs `nacre args...`; returns its pid. stdout/stderr go to files.
pid_t Spawn(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int WaitExit(pid_t pid, int timeout_ms) {
  for (int i = 0; i < timeout_ms; ++i) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  return -1;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(EndToEndTest, NacreSimProcessServesAHostAndStopsOnSigterm) {
  const std::string dir = ::testing::TempDir();
  const std::string path = dir + "nacre_sim_cli_" + std::to_string(::getpid()) + ".sock";
  const pid_t pid =
      Spawn({NACRE_BINARY, "sim", "--white", "--socket", path, "--speedup", "1000", "--seed", "3"},
            dir + "sim.out", dir + "sim.err");
  ASSERT_GT(pid, 0);
  drivers::SocketTransport transport(*drivers::ParseSocketAddress(path));
  bool connected = false;
  for (int i = 0; i < 5000 && !connected; ++i) {
    connected = transport.Open().ok();
    if (!connected) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(connected) << ReadFile(dir + "sim.err");
  {
    Rig rig(transport, SocketHostOptions());
    testing::BringUp(rig);
    EXPECT_EQ(rig.info().serial, "SIM-00001");
    // A second tile as the sample: white-corrected, it measures as 0.98 / pi.
    MeasureSettings settings;
    StatusOr<WhiteReference> white = rig.TakeWhiteReference(kWhiteGeometry, settings, {0.98});
    ASSERT_TRUE(white.ok()) << white.status().message();
    StatusOr<BrdfMeasurement> m = rig.MeasureBrdf({{45, 0}, {30, 180}}, *white, settings);
    ASSERT_TRUE(m.ok()) << m.status().message();
    EXPECT_NEAR(m->f[100], 0.98 / kPi, 5 * m->u[100]);
    // Garbage on the wire does not hurt the simulator.
    std::vector<uint8_t> junk(3000);
    for (size_t i = 0; i < junk.size(); ++i) junk[i] = static_cast<uint8_t>(i * 37 + 11);
    ASSERT_TRUE(transport.Write(junk, 1000).ok());
    EXPECT_TRUE(rig.GetStatus().ok());
  }
  transport.Close();
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  EXPECT_EQ(WaitExit(pid, 5000), 0) << ReadFile(dir + "sim.err");
  struct stat st;
  EXPECT_NE(::stat(path.c_str(), &st), 0) << "socket not unlinked";
  EXPECT_NE(ReadFile(dir + "sim.out").find("listening on unix:" + path), std::string::npos);
}

TEST(EndToEndTest, NacreSimRejectsABadFaultSpecNamingTheToken) {
  const std::string dir = ::testing::TempDir();
  const pid_t pid =
      Spawn({NACRE_BINARY, "sim", "--white", "--socket", dir + "never.sock", "--faults", "drop=0.1,dup=7"},
            dir + "bad.out", dir + "bad.err");
  ASSERT_GT(pid, 0);
  EXPECT_EQ(WaitExit(pid, 5000), 2);
  EXPECT_NE(ReadFile(dir + "bad.err").find("'dup=7'"), std::string::npos) << ReadFile(dir + "bad.err");
}

TEST(EndToEndTest, NacreSimRefusesNonLoopbackAddresses) {
  const std::string dir = ::testing::TempDir();
  const pid_t pid =
      Spawn({NACRE_BINARY, "sim", "--white", "--tcp", "0.0.0.0:5025"}, dir + "tcp.out", dir + "tcp.err");
  ASSERT_GT(pid, 0);
  EXPECT_EQ(WaitExit(pid, 5000), 2);
  EXPECT_NE(ReadFile(dir + "tcp.err").find("loopback"), std::string::npos) << ReadFile(dir + "tcp.err");
}

}  // namespace
}  // namespace nacre
