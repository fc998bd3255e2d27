// Tests of SimHal, the simulated board under the firmware: the aperture's blur of a narrow peak, the
// cosine law of the detected white-tile signal, exposures, switches and the lamp's warm-up as the
// spectrometer sees it.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <numeric>
#include <thread>

#include "firmware-host/firmware/config.h"
#include "sim/rig.h"
#include "sim/server.h"

namespace nacre::sim {
namespace {

// A test sample: a Gaussian lobe of angular width sigma around the mirror direction, flat in wavelength:
// f = a exp(-delta^2 / (2 sigma^2)), delta the angle between wo and the mirror of wi.
class GaussianLobe final : public SpectralBrdf {
 public:
  GaussianLobe(std::vector<double> nm, double a, double sigma_deg)
      : nm_(std::move(nm)), a_(a), sigma_(Radians(sigma_deg)) {}
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    const double c = std::clamp(MirrorAboutZ(wi).dot(wo), -1.0, 1.0);
    const double delta = std::acos(c);
    std::fill(f.begin(), f.end(), a_ * std::exp(-delta * delta / (2 * sigma_ * sigma_)));
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "gaussian-lobe"; }

 private:
  std::vector<double> nm_;
  double a_, sigma_;
};

double Mean(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); }

TEST(SimHalTest, ApertureBlursANarrowPeakAsTheConvolutionPredicts) {
  const double sigma_deg = 0.5;
  RigOptions o;
  o.sample = std::make_shared<GaussianLobe>(std::vector<double>{380, 780}, 10.0, sigma_deg);
  const Geometry specular{{30, 0}, {30, 180}};
  const double cos_o = std::cos(Radians(30));
  // No aperture: the detector sees the peak value.
  o.aperture.source_half_angle_deg = 0;
  o.aperture.detector_half_angle_deg = 0;
  SimHal sharp(o, fw::DefaultRigConfig());
  EXPECT_NEAR(Mean(sharp.SignalAt(specular)) / cos_o, 10.0, 1e-9);
  // A detector cone of half-angle alpha: the peak averaged over a disc of radius alpha (small angles) is
  // 10 * (2 sigma^2 / alpha^2) (1 - exp(-alpha^2 / (2 sigma^2))).
  const double alpha_deg = 1.0;
  o.aperture.detector_half_angle_deg = alpha_deg;
  o.aperture.rings =
      24;  // the cone rule converges slowly at a peak (its centre node is at the edge of its cell)
  o.aperture.nodes_per_ring = 8;
  SimHal blurred(o, fw::DefaultRigConfig());
  const double x = alpha_deg * alpha_deg / (2 * sigma_deg * sigma_deg);
  const double want = 10.0 * (1 - std::exp(-x)) / x;
  EXPECT_NEAR(Mean(blurred.SignalAt(specular)) / cos_o, want, 0.01 * want);
  // The energy is spread, not lost: 3 sigma off the peak the blurred signal is larger than the sharp one.
  const Geometry off{{30, 0}, {30 + 3 * sigma_deg, 180}};
  EXPECT_GT(Mean(blurred.SignalAt(off)), Mean(sharp.SignalAt(off)));
}

TEST(SimHalTest, WhiteTileSignalFollowsTheCosineOfTheDetector) {
  RigOptions o;  // default sample: a white tile
  SimHal hal(o, fw::DefaultRigConfig());
  const std::vector<double> s0 = hal.SignalAt({{45, 0}, {0, 0}});
  const std::vector<double> s60 = hal.SignalAt({{45, 0}, {60, 180}});
  EXPECT_NEAR(Mean(s60) / Mean(s0), 0.5, 1e-3);
  EXPECT_NEAR(Mean(s0), 0.98 / kPi, 1e-3);
}

TEST(SimHalTest, ExposureTakesItsTimeAndSeesTheWarmingLamp) {
  RigOptions o;
  o.seed = 3;
  SimHal hal(o, fw::DefaultRigConfig());
  hal.SetLampPower(true);
  hal.SetShutter(true);
  std::vector<uint32_t> counts(hal.PixelCount());
  auto expose = [&](double t_s) {
    hal.StartIntegration(static_cast<uint32_t>(t_s * 1e6));
    EXPECT_FALSE(hal.IntegrationReady());
    for (int i = 0; i < 1000 && !hal.IntegrationReady(); ++i) hal.Step(1e-3);
    EXPECT_TRUE(hal.IntegrationReady());
    hal.ReadPixels(counts);
    return std::accumulate(counts.begin(), counts.end(), 0.0) / counts.size() - o.spectrometer.bias_counts;
  };
  const double early = expose(0.1);
  for (int i = 0; i < 300; ++i) hal.Step(1.0);  // 5 warm-up time constants
  const double warm = expose(0.1);
  EXPECT_GT(warm, 10 * early);
  hal.SetShutter(false);
  const double dark = expose(0.1);
  EXPECT_LT(dark, 0.01 * warm);
  EXPECT_EQ(hal.exposures(), 3u);
  EXPECT_TRUE(hal.LampOk());
}

// A sample whose every evaluation waits until the test opens a gate: a paint model slower than the host's
// response deadline, without any timing in the test.
class GatedSample final : public SpectralBrdf {
 public:
  explicit GatedSample(const std::atomic<bool>* open) : open_(open) {}
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3&, const Vector3&, std::span<double> f) const override {
    while (!open_->load()) std::this_thread::yield();
    std::fill(f.begin(), f.end(), 0.2);
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "gated"; }

 private:
  const std::atomic<bool>* open_;
  std::vector<double> nm_{380, 780};
};

// The demo's scans reported request retries with no faults injected: the simulator rendered a new
// geometry's signal (200-330 ms for the demo's paint) inside its loop, which then answered nothing, and
// the host's 200 ms deadline ran out. The render now runs from the exposure's start on a worker; held,
// the exposure does not end (the rig can be stepped and answer) until the render is done, and the
// counts are those of an exposure rendered at its end.
TEST(SimHalTest, HeldExposureWaitsForItsRenderWhileTheRigSteps) {
  std::atomic<bool> open{false};
  RigOptions o;
  o.seed = 5;
  o.sample = std::make_shared<GatedSample>(&open);
  SimHal held(o, fw::DefaultRigConfig());
  held.SetHoldExposureWhileRendering(true);
  held.SetLampPower(true);
  held.SetShutter(true);
  held.StartIntegration(100000);
  EXPECT_TRUE(held.SignalPending());
  for (int i = 0; i < 1000; ++i) held.Step(1e-3);  // ten times the exposure: it waits for the render
  EXPECT_FALSE(held.IntegrationReady());
  EXPECT_TRUE(held.SignalPending());
  open = true;
  while (held.SignalPending()) std::this_thread::yield();
  held.Step(1e-3);
  ASSERT_TRUE(held.IntegrationReady());
  std::vector<uint32_t> got(held.PixelCount());
  held.ReadPixels(got);

  // The same exposure, not held (its end waits for the render), ending at the same simulated time
  // (t = 1.001 s): the same counts.
  SimHal plain(o, fw::DefaultRigConfig());
  plain.SetLampPower(true);
  plain.SetShutter(true);
  for (int i = 0; i < 901; ++i) plain.Step(1e-3);
  plain.StartIntegration(100000);
  for (int i = 0; i < 1000 && !plain.IntegrationReady(); ++i) plain.Step(1e-3);
  ASSERT_TRUE(plain.IntegrationReady());
  EXPECT_FALSE(plain.SignalPending());
  std::vector<uint32_t> want(plain.PixelCount());
  plain.ReadPixels(want);
  EXPECT_EQ(got, want);
}

// The server's clock while a render runs: slow (a tenth of wall time) and bounded (50 ms per render), so
// the firmware keeps answering and its spectrometer deadline (exposure + 100 ms) is never reached.
TEST(SimServerTest, SimulatedTimeWhileRendering) {
  ServerOptions o;
  o.speedup = 1000;
  double spent = 0;
  EXPECT_DOUBLE_EQ(SimulatedStepS(1e-3, false, o, &spent), 1.0);
  EXPECT_DOUBLE_EQ(SimulatedStepS(1e-3, true, o, &spent), 1e-4);
  double total = 1e-4;
  for (int i = 0; i < 10000; ++i) total += SimulatedStepS(1e-3, true, o, &spent);  // 10 s of wall time
  EXPECT_NEAR(total, 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(SimulatedStepS(1e-3, false, o, &spent), 1.0);  // the render done: full speed, budget reset
  EXPECT_DOUBLE_EQ(SimulatedStepS(1e-3, true, o, &spent), 1e-4);
  o.speedup = 0.01;  // slower than the render rate already: unchanged
  spent = 0;
  EXPECT_DOUBLE_EQ(SimulatedStepS(1e-3, true, o, &spent), 1e-5);
}

TEST(SimHalTest, LampFailureAndOverTemperatureAreVisibleToTheFirmware) {
  RigOptions o;
  o.lamp.fail_at_s = 10;
  o.thermal.overtemp_at_s = 20;
  SimHal hal(o, fw::DefaultRigConfig());
  hal.SetLampPower(true);
  for (int i = 0; i < 9; ++i) hal.Step(1.0);
  EXPECT_TRUE(hal.LampOk());
  hal.Step(2.0);
  EXPECT_FALSE(hal.LampOk());
  for (int i = 0; i < 300; ++i) hal.Step(1.0);
  EXPECT_GT(hal.ReadTemperatureMc(proto::TemperatureSensor::kLampHousing),
            fw::DefaultRigConfig().over_temperature_mc);
}

TEST(SimHalTest, AxesPowerUpOffTheirSwitchesWithRawZero) {
  RigOptions o;
  SimHal hal(o, fw::DefaultRigConfig());
  for (int a = 0; a < proto::kAxisCount; ++a) {
    const auto axis = static_cast<proto::Axis>(a);
    EXPECT_EQ(hal.ReadAxisEncoder(axis), 0);
    EXPECT_FALSE(hal.HomeSwitch(axis)) << a;
    EXPECT_FALSE(hal.LimitSwitch(axis)) << a;
  }
}

}  // namespace
}  // namespace nacre::sim
