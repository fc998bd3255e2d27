// Tests of model/optics/fresnel.h: closed forms, identities and invariants of one smooth interface.
#include "model/optics/fresnel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>

namespace nacre {
namespace {

constexpr double kPi = std::numbers::pi;
double Rad(double deg) { return deg * kPi / 180; }

TEST(FresnelTest, NormalIncidenceClosedForm) {
  // R = ((eta - 1) / (eta + 1))^2 at normal incidence, for both polarisations (Born & Wolf eq. 1.5.24).
  for (double eta : {1.0, 1.33, 1.5, 2.6, 0.5}) {
    const double expected = std::pow((eta - 1) / (eta + 1), 2);
    const Polarized r = FresnelDielectricSP(1.0, eta);
    EXPECT_NEAR(r.s, expected, 1e-15) << "eta = " << eta;
    EXPECT_NEAR(r.p, expected, 1e-15) << "eta = " << eta;
    EXPECT_NEAR(FresnelDielectric(1.0, eta), expected, 1e-15);
  }
  EXPECT_NEAR(FresnelDielectric(1.0, 1.5), 0.04, 1e-15);  // the textbook 4 % of glass
}

TEST(FresnelTest, BrewsterAngleZeroP) {
  for (double eta : {1.33, 1.5, 2.4, 1 / 1.5}) {
    const double theta_b = std::atan(eta);  // tan(theta_B) = n_t / n_i
    const Polarized r = FresnelDielectricSP(std::cos(theta_b), eta);
    EXPECT_NEAR(r.p, 0, 1e-15) << "eta = " << eta;
    EXPECT_GT(r.s, 0.01) << "eta = " << eta;
  }
}

TEST(FresnelTest, AbelesRelationAt45Degrees) {
  // At 45 degrees, R_p = R_s^2 for any interface (F. Abeles, 1950), a check independent of the formula's
  // form.
  for (double eta : {1.2, 1.5, 2.0, 3.0}) {
    const Polarized r = FresnelDielectricSP(std::cos(Rad(45)), eta);
    EXPECT_NEAR(r.p, r.s * r.s, 1e-15) << "eta = " << eta;
  }
  // And for absorbing media (the relation holds for complex eta too).
  const Polarized m = FresnelConductorSP(std::cos(Rad(45)), {0.96, 6.69});
  EXPECT_NEAR(m.p, m.s * m.s, 1e-13);
}

TEST(FresnelTest, SnellAndCriticalAngle) {
  const double eta = 1.5;
  const double theta_i = Rad(30);
  const auto cos_t = RefractedCos(std::cos(theta_i), eta);
  ASSERT_TRUE(cos_t.has_value());
  EXPECT_NEAR(std::sin(theta_i), eta * std::sqrt(1 - *cos_t * *cos_t), 1e-15);  // n_i sin_i = n_t sin_t

  // Glass to air: critical angle asin(1/1.5) = 41.8103149 deg.
  const auto theta_c = CriticalAngleRad(1 / 1.5);
  ASSERT_TRUE(theta_c.has_value());
  EXPECT_NEAR(*theta_c * 180 / kPi, 41.810314895778596, 1e-12);
  EXPECT_FALSE(CriticalAngleRad(1.5).has_value());
  EXPECT_FALSE(CriticalAngleRad(1.0).has_value());
  EXPECT_TRUE(RefractedCos(std::cos(*theta_c - 1e-6), 1 / 1.5).has_value());
  EXPECT_FALSE(RefractedCos(std::cos(*theta_c + 1e-6), 1 / 1.5).has_value());
}

TEST(FresnelTest, TotalInternalReflection) {
  const double eta = 1 / 1.5;
  for (double deg : {42.0, 50.0, 70.0, 89.9, 90.0}) {
    const Polarized r = FresnelDielectricSP(std::cos(Rad(deg)), eta);
    EXPECT_EQ(r.s, 1.0) << deg;
    EXPECT_EQ(r.p, 1.0) << deg;
    EXPECT_EQ(FresnelDielectricTransmittance(std::cos(Rad(deg)), eta), 0.0) << deg;
    // The complex form: |r| = 1, the evanescent wave carries no power.
    const FresnelAmplitudes a = FresnelCoefficients(1.5, 1.0, std::cos(Rad(deg)));
    EXPECT_NEAR(a.R.s, 1, 1e-14) << deg;
    EXPECT_NEAR(a.R.p, 1, 1e-14) << deg;
    EXPECT_NEAR(a.T.s, 0, 1e-14) << deg;
    EXPECT_NEAR(a.T.p, 0, 1e-14) << deg;
    EXPECT_GE(a.nt_cos_t.imag(), 0) << deg;
  }
}

TEST(FresnelTest, GrazingIncidenceReflectsEverything) {
  for (double eta : {1.5, 1 / 1.5, 2.6}) {
    EXPECT_NEAR(FresnelDielectric(0.0, eta), 1, 1e-15);
    EXPECT_NEAR(FresnelDielectric(1e-9, eta), 1, 1e-8);
  }
  EXPECT_NEAR(FresnelConductor(0.0, {0.96, 6.69}), 1, 1e-15);
}

TEST(FresnelTest, NegativeCosineMeansOtherSide) {
  // Light from the glass side at theta inside equals eta -> 1/eta at |cos|.
  const double c = std::cos(Rad(25));
  const Polarized a = FresnelDielectricSP(-c, 1.5);
  const Polarized b = FresnelDielectricSP(c, 1 / 1.5);
  EXPECT_EQ(a.s, b.s);
  EXPECT_EQ(a.p, b.p);
}

TEST(FresnelTest, TransmittanceIsReciprocal) {
  // Power transmittance is the same both ways through an interface along the same ray (Stokes relations),
  // s and p separately: T(theta_i, eta) = T(theta_t, 1/eta).
  for (double eta : {1.33, 1.5, 2.6}) {
    for (double deg = 0; deg < 90; deg += 7.5) {
      const double cos_i = std::cos(Rad(deg));
      const double cos_t = *RefractedCos(cos_i, eta);
      const Polarized t_front = FresnelDielectricTransmittanceSP(cos_i, eta);
      const Polarized t_back = FresnelDielectricTransmittanceSP(-cos_t, eta);
      EXPECT_NEAR(t_front.s, t_back.s, 1e-14) << "eta " << eta << " deg " << deg;
      EXPECT_NEAR(t_front.p, t_back.p, 1e-14) << "eta " << eta << " deg " << deg;
    }
  }
}

TEST(FresnelTest, PowerTransmittanceFromAmplitudes) {
  // The fast R (and T = 1 - R) agree with |r|^2 and the flux-weighted |t|^2 of the amplitude form.
  for (double eta : {1.33, 1.5, 2.6, 1 / 1.5}) {
    for (double deg = 0; deg <= 90; deg += 2.5) {
      const double cos_i = std::cos(Rad(deg));
      const FresnelAmplitudes a = FresnelCoefficients(1.0, eta, cos_i);
      const Polarized r = FresnelDielectricSP(cos_i, eta);
      const Polarized t = FresnelDielectricTransmittanceSP(cos_i, eta);
      EXPECT_NEAR(a.R.s, r.s, 1e-14) << eta << " " << deg;
      EXPECT_NEAR(a.R.p, r.p, 1e-14) << eta << " " << deg;
      EXPECT_NEAR(a.T.s, t.s, 1e-13) << eta << " " << deg;
      EXPECT_NEAR(a.T.p, t.p, 1e-13) << eta << " " << deg;
      // Tangential E continuous for s: 1 + r_s = t_s.
      EXPECT_NEAR(std::abs(1.0 + a.r_s - a.t_s), 0, 1e-14);
    }
  }
}

TEST(FresnelTest, ConductorMatchesComplexAmplitudes) {
  // The real-arithmetic conductor formula equals |r|^2 from complex arithmetic, for metals (McPeak-like
  // Al, Ag, Cu indices near 550 nm), an absorbing dielectric and a weakly absorbing one.
  const std::complex<double> media[] = {{0.96, 6.69}, {0.12, 3.4}, {1.0, 2.6}, {2.9, 0.3}, {1.5, 1e-6}};
  for (auto N : media) {
    for (double deg = 0; deg <= 90; deg += 2.5) {
      const double cos_i = std::cos(Rad(deg));
      const Polarized fast = FresnelConductorSP(cos_i, N);
      const FresnelAmplitudes a = FresnelCoefficients(1.0, N, cos_i);
      EXPECT_NEAR(fast.s, a.R.s, 1e-13) << N << " " << deg;
      EXPECT_NEAR(fast.p, a.R.p, 1e-13) << N << " " << deg;
      // Energy: R + T = 1 at the interface, T >= 0.
      EXPECT_NEAR(a.R.s + a.T.s, 1, 1e-13) << N << " " << deg;
      EXPECT_NEAR(a.R.p + a.T.p, 1, 1e-13) << N << " " << deg;
      EXPECT_GE(a.T.s, -1e-15);
      EXPECT_GE(a.T.p, -1e-15);
    }
  }
}

TEST(FresnelTest, ConductorNormalIncidenceAndDielectricLimit) {
  // Normal incidence: R = ((n - 1)^2 + k^2) / ((n + 1)^2 + k^2) (Born & Wolf eq. 14.2.16).
  const double n = 0.96, k = 6.69;
  EXPECT_NEAR(FresnelConductor(1.0, {n, k}), ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k),
              1e-15);
  // k = 0 and eta > 1: the dielectric formula.
  for (double deg = 0; deg <= 90; deg += 5) {
    const double c = std::cos(Rad(deg));
    const Polarized d = FresnelDielectricSP(c, 1.7);
    const Polarized m = FresnelConductorSP(c, {1.7, 0});
    EXPECT_NEAR(d.s, m.s, 1e-14) << deg;
    EXPECT_NEAR(d.p, m.p, 1e-14) << deg;
  }
  // Metals reflect less p than s at oblique incidence (pseudo-Brewster dip), never more than s.
  for (double deg = 5; deg < 90; deg += 5) {
    const Polarized m = FresnelConductorSP(std::cos(Rad(deg)), {n, k});
    EXPECT_LE(m.p, m.s + 1e-15) << deg;
  }
}

TEST(FresnelTest, MonotoneAndBoundedOverAngle) {
  // Unpolarised dielectric R grows monotonically from normal to grazing incidence for eta > 1, in [0, 1].
  double previous = 0;
  for (double deg = 0; deg <= 90; deg += 0.5) {
    const double r = FresnelDielectric(std::cos(Rad(deg)), 1.5);
    EXPECT_GE(r, previous - 1e-15) << deg;
    EXPECT_LE(r, 1.0);
    previous = r;
  }
}

}  // namespace
}  // namespace nacre
