// Tests of the simulated devices: spectrometer noise statistics and saturation against the stated noise
// model, lamp warm-up and failure, the thermal model and over-temperature, the motor's backlash, encoder,
// switches and injected stall, the white tile, and the --faults parser.
#include "sim/devices.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>

#include "sim/faults.h"
#include "sim/spectrometer.h"
#include "sim/white_tile.h"

namespace nacre::sim {
namespace {

// Mean and (unbiased) variance of all pixels of `scans` single scans at a uniform photo rate.
void ScanStatistics(const SimSpectrometer& s, double rate_e_per_s, double t_ms, int scans, double* mean,
                    double* var, bool* saturated) {
  std::mt19937_64 rng(42);
  const std::vector<double> rate(s.pixel_nm().size(), rate_e_per_s);
  std::vector<double> values;
  *saturated = false;
  for (int k = 0; k < scans; ++k) {
    const Scan scan = s.Acquire(rate, t_ms, 1, 25.0, rng);
    *saturated |= scan.saturated;
    for (uint32_t c : scan.sum_counts) values.push_back(c);
  }
  const double n = static_cast<double>(values.size());
  *mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double ss = 0;
  for (double v : values) ss += (v - *mean) * (v - *mean);
  *var = ss / (n - 1);
}

TEST(SpectrometerTest, NoiseMeanAndVarianceMatchTheModel) {
  const SimSpectrometer s;
  // Three regimes: read-noise dominated (Poisson path), shot-noise dominated (Poisson path, mean < 1000 e)
  // and the normal approximation (mean > 1000 e).
  for (double rate : {0.0, 5000.0, 2.0e5}) {
    const double t_ms = 100;
    double mean = 0, var = 0;
    bool saturated = false;
    ScanStatistics(s, rate, t_ms, 50, &mean, &var, &saturated);
    const double e = (rate + s.DarkRate(25.0)) * t_ms * 1e-3;
    const double want_mean = s.ExpectedMeanCounts(e);
    const double want_var = s.ExpectedVarianceCounts(e);
    const double n = 50.0 * static_cast<double>(s.pixel_nm().size());
    EXPECT_FALSE(saturated);
    // Mean within 5 standard errors; variance within 5 standard errors of a sample variance, sqrt(2/(n-1)).
    EXPECT_NEAR(mean, want_mean, 5 * std::sqrt(want_var / n)) << "rate " << rate;
    EXPECT_NEAR(var / want_var, 1.0, 5 * std::sqrt(2.0 / (n - 1))) << "rate " << rate << " var " << var;
  }
}

TEST(SpectrometerTest, VarianceGrowsLinearlyWithSignal) {
  // The photon-transfer curve: var - read^2/g^2 is proportional to (mean - bias) with slope 1/g.
  const SimSpectrometer s;
  double m1, v1, m2, v2;
  bool sat;
  ScanStatistics(s, 1.0e5, 100, 40, &m1, &v1, &sat);
  ScanStatistics(s, 4.0e5, 100, 40, &m2, &v2, &sat);
  const double slope = (v2 - v1) / (m2 - m1);
  EXPECT_NEAR(slope, 1.0 / s.params().gain_e_per_count, 0.05 / s.params().gain_e_per_count);
}

TEST(SpectrometerTest, SaturatesAtFullWellAndAtTheAdcTop) {
  SimSpectrometer s;
  double mean, var;
  bool saturated;
  // 10x the full well in 100 ms: every pixel sits at bias + full_well / gain, without noise beyond read
  // noise.
  ScanStatistics(s, 9.0e6, 100, 2, &mean, &var, &saturated);
  EXPECT_TRUE(saturated);
  const double well_counts = s.params().bias_counts + s.params().full_well_e / s.params().gain_e_per_count;
  EXPECT_NEAR(mean, well_counts, 1.0);
  EXPECT_LT(var, 2 * s.ExpectedVarianceCounts(0));  // the shot noise is gone: clipped
  // A detector whose well exceeds the ADC range clips at 2^bits - 1 exactly.
  SpectrometerParams p;
  p.full_well_e = 500000;
  SimSpectrometer adc(p);
  ScanStatistics(adc, 5.0e6, 100, 1, &mean, &var, &saturated);
  EXPECT_TRUE(saturated);
  EXPECT_EQ(mean, adc.max_count());
  EXPECT_EQ(var, 0);
  // Just below the well: not saturated.
  ScanStatistics(s, 0.8 * s.params().full_well_e / 0.1, 100, 1, &mean, &var, &saturated);
  EXPECT_FALSE(saturated);
}

TEST(SpectrometerTest, AveragingSumsScansAndDarkCurrentDoublesWithTemperature) {
  const SimSpectrometer s;
  std::mt19937_64 rng(7);
  const std::vector<double> rate(s.pixel_nm().size(), 1.0e5);
  const Scan one = s.Acquire(rate, 50, 1, 25, rng);
  const Scan ten = s.Acquire(rate, 50, 10, 25, rng);
  double m1 = 0, m10 = 0;
  for (size_t p = 0; p < one.sum_counts.size(); ++p) {
    m1 += one.sum_counts[p];
    m10 += ten.sum_counts[p];
  }
  EXPECT_NEAR(m10 / m1, 10.0, 0.05);
  EXPECT_NEAR(s.DarkRate(25 + s.params().dark_doubling_c) / s.DarkRate(25), 2.0, 1e-12);
}

TEST(LampTest, WarmUpFollowsTheTimeConstant) {
  LampParams p;
  p.drift_per_hour = 0;
  SimLamp lamp(p);
  EXPECT_EQ(lamp.Output(560), 0);  // off
  lamp.SetOn(true);
  lamp.SetShutterOpen(true);
  double previous = 0;
  for (int i = 1; i <= 10; ++i) {
    lamp.Step(p.warmup_tau_s / 2);
    const double out = lamp.Output(560);
    EXPECT_GT(out, previous);
    previous = out;
    if (i == 2) {
      EXPECT_NEAR(out, 1 - std::exp(-1.0), 1e-9);  // at t = tau
    }
  }
  EXPECT_NEAR(lamp.Output(560), 1 - std::exp(-5.0), 1e-9);
  // The colour temperature has climbed to (nearly) its final value; red/blue ratio grows during warm-up.
  EXPECT_NEAR(lamp.current_cct_k(), p.cct_k, 0.01 * (p.cct_k - p.cct_cold_k));
  lamp.SetShutterOpen(false);
  EXPECT_EQ(lamp.Output(560), 0);
}

TEST(LampTest, PlanckShapeAndColourShiftDuringWarmUp) {
  // At 3000 K the Planck peak is at 2.898e6 nm K / 3000 K = 966 nm (Wien), so the shape rises across the
  // visible.
  double prev = 0;
  for (double nm = 380; nm <= 780; nm += 20) {
    const double v = SimLamp::WarmShape(nm, 3000);
    EXPECT_GT(v, prev);
    prev = v;
  }
  EXPECT_DOUBLE_EQ(SimLamp::WarmShape(560, 3000), 1.0);
  // Hotter filament: relatively more blue.
  EXPECT_GT(SimLamp::WarmShape(400, 3200), SimLamp::WarmShape(400, 2700));
}

TEST(LampTest, DriftAndFailure) {
  LampParams p;
  p.fail_at_s = 7200;
  SimLamp lamp(p);
  lamp.SetOn(true);
  lamp.SetShutterOpen(true);
  lamp.Step(3600);
  EXPECT_NEAR(lamp.Output(560), 1 + p.drift_per_hour, 1e-9);
  lamp.Step(3600);
  EXPECT_TRUE(lamp.failed());
  EXPECT_EQ(lamp.Output(560), 0);
}

TEST(ThermalTest, FirstOrderRiseAndFanFailure) {
  ThermalParams p;
  SimThermal t(p);
  t.Step(p.tau_s, true);
  EXPECT_NEAR(t.temperature_c(), p.ambient_c + p.lamp_heating_c * (1 - std::exp(-1.0)), 1e-9);
  p.overtemp_at_s = 100;
  SimThermal hot(p);
  for (int i = 0; i < 200; ++i) hot.Step(1, true);
  EXPECT_TRUE(hot.fan_failed());
  EXPECT_GT(hot.temperature_c(),
            70.0);  // beyond the firmware's 70 °C limit (firmware-host/firmware/config.h)
}

TEST(MotorTest, SlewEncoderAndBacklash) {
  MotorParams p;
  p.power_on_deg = 10;
  p.backlash_deg = 0.02;
  p.driver_speed_deg_s = 10;
  SimMotor m(p);
  EXPECT_EQ(m.encoder_raw_mdeg(), 0);  // raw zero at power-on
  m.SetSetpoint(5.0);
  m.Step(0.25);
  EXPECT_NEAR(m.shaft_deg(), 12.5, 1e-9);  // slew-limited
  m.Step(1.0);
  EXPECT_NEAR(m.shaft_deg(), 15.0, 1e-9);
  EXPECT_EQ(m.encoder_raw_mdeg(), 5000);
  // Approaching from below, the load trails the shaft by half the backlash...
  EXPECT_NEAR(m.load_deg(), 15.0 - 0.01, 1e-9);
  // ...and after reversing, it leads by half; the encoder cannot see the difference.
  m.SetSetpoint(4.0);
  m.Step(1.0);
  EXPECT_NEAR(m.load_deg(), 14.0 + 0.01, 1e-9);
  EXPECT_EQ(m.encoder_raw_mdeg(), 4000);
  // Encoder quantisation: a setpoint between counts reads as the nearest count.
  m.SetSetpoint(4.0004);
  m.Step(1.0);
  EXPECT_EQ(m.encoder_raw_mdeg(), 4000);
}

TEST(MotorTest, SwitchesAndStall) {
  MotorParams p;
  p.power_on_deg = 10;
  p.home_switch_deg = 0;
  p.home_direction = -1;
  p.limit_min_deg = -5;
  SimMotor m(p);
  EXPECT_FALSE(m.home_switch());
  m.SetSetpoint(-10.5);  // raw -10.5 = rig -0.5
  m.Step(5);
  EXPECT_TRUE(m.home_switch());
  EXPECT_FALSE(m.limit_switch());
  m.SetSetpoint(-16);
  m.Step(5);
  EXPECT_TRUE(m.limit_switch());

  SimMotor s(p);
  s.InjectStallAt(20);
  s.SetSetpoint(30);  // rig 40: through the obstruction at 20
  s.Step(5);
  EXPECT_NEAR(s.load_deg(), 20, 1e-9);
  EXPECT_TRUE(s.ReadStallFlag());
  EXPECT_TRUE(s.ReadStallFlag());  // latched until a new setpoint
  s.SetSetpoint(0);                // back away: free
  EXPECT_FALSE(s.ReadStallFlag());
  s.Step(5);
  EXPECT_NEAR(s.shaft_deg(), 10, 1e-9);
  s.SetSetpoint(30);  // and into it again: stalls again
  s.Step(5);
  EXPECT_TRUE(s.ReadStallFlag());
  EXPECT_NEAR(s.load_deg(), 20, 1e-9);
}

TEST(WhiteTileTest, LambertianWithStatedReflectance) {
  const std::vector<double> nm = {400, 500, 600};
  const WhiteTile tile = WhiteTile::Flat(nm, 0.98);
  const Vector3 wi = DirectionFromDeg({45, 0});
  for (double theta : {0.0, 30.0, 60.0, 85.0}) {
    const std::vector<double> f = tile.EvalSpectrum(wi, DirectionFromDeg({theta, 180}));
    for (double v : f) EXPECT_DOUBLE_EQ(v, 0.98 / kPi);
  }
  // Directional-hemispherical reflectance: integral of f cos(theta_o) over the hemisphere = 0.98
  // (midpoint rule in mu = cos theta; the integrand is linear in mu, so the rule is exact).
  double rho = 0;
  const int n = 100;
  for (int i = 0; i < n; ++i) {
    const double mu = (i + 0.5) / n;
    const Vector3 wo(std::sqrt(1 - mu * mu), 0, mu);
    rho += tile.EvalSpectrum(wi, wo)[1] * mu * (1.0 / n) * 2 * kPi;
  }
  EXPECT_NEAR(rho, 0.98, 1e-12);
  EXPECT_EQ(tile.EvalSpectrum(wi, Vector3(0, 0, -1))[0], 0);  // no transmission
}

TEST(FaultSpecTest, ParsesEveryKeyAndRoundTrips) {
  const StatusOr<FaultSpec> f = ParseFaultSpec(
      "corrupt=1e-3,drop=0.01,dup=0.02,latency_ms=5,disconnect_at_s=30,disconnect_every_s=12.5,"
      "stall=theta_o:42.5,stall=1:-10,lamp_fail_at_s=100,overtemp_at_s=200");
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_EQ(f->corrupt, 1e-3);
  EXPECT_EQ(f->drop, 0.01);
  EXPECT_EQ(f->dup, 0.02);
  EXPECT_EQ(f->latency_ms, 5);
  EXPECT_EQ(f->disconnect_at_s, 30);
  EXPECT_EQ(f->disconnect_every_s, 12.5);
  ASSERT_EQ(f->stalls.size(), 2u);
  EXPECT_EQ(f->stalls[0].axis, 2);
  EXPECT_EQ(f->stalls[0].deg, 42.5);
  EXPECT_EQ(f->stalls[1].axis, 1);
  EXPECT_EQ(f->lamp_fail_at_s, 100);
  EXPECT_EQ(f->overtemp_at_s, 200);
  const StatusOr<FaultSpec> again = ParseFaultSpec(f->ToString());
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->ToString(), f->ToString());
  EXPECT_TRUE(ParseFaultSpec("").ok());
  EXPECT_TRUE(ParseFaultSpec("none").ok());
}

TEST(FaultSpecTest, BadTokensAreNamed) {
  struct Case {
    const char* spec;
    const char* token;
  };
  for (const Case& c :
       {Case{"drop=2", "'drop=2'"}, Case{"corrupt=1e-3,dup=x", "'dup=x'"},
        Case{"latency_ms=-1", "'latency_ms=-1'"}, Case{"stall=theta_q:3", "'stall=theta_q:3'"},
        Case{"stall=2", "'stall=2'"}, Case{"bogus=1", "'bogus=1'"}, Case{"drop", "'drop'"},
        Case{"drop=0.1,,dup=0.1", "''"}, Case{"drop=nan", "'drop=nan'"},
        Case{"disconnect_every_s=0", "'disconnect_every_s=0'"}}) {
    const StatusOr<FaultSpec> f = ParseFaultSpec(c.spec);
    ASSERT_FALSE(f.ok()) << c.spec;
    EXPECT_NE(f.status().message().find(c.token), std::string::npos) << f.status().message();
    EXPECT_EQ(f.status().message().rfind("--faults: token ", 0), 0u) << f.status().message();
  }
}

}  // namespace
}  // namespace nacre::sim
