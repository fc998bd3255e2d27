// Tests of model/optics/thin_film.h: closed forms (quarter- and half-wave layers, Brewster), an independent
// Airy-sum implementation for one absorbing film, energy conservation, reciprocity, the conductor and
// single-interface limits, total internal reflection (plain and frustrated) and grazing incidence.
#include "model/optics/thin_film.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <vector>

#include "model/optics/fresnel.h"

namespace nacre {
namespace {

using C = std::complex<double>;
constexpr double kPi = std::numbers::pi;
double Rad(double deg) { return deg * kPi / 180; }

// Cosine in the medium n_back of the ray that enters the stack from n_front with cos_front (Snell).
double BackCos(double n_front, double n_back, double cos_front) {
  const double s = n_front * std::sqrt(1 - cos_front * cos_front) / n_back;
  return std::sqrt(1 - s * s);
}

TEST(ThinFilmTest, QuarterWaveClosedForm) {
  // A quarter-wave layer at normal incidence: R = ((n0 ns - n1^2) / (n0 ns + n1^2))^2
  // (Macleod, Thin-Film Optical Filters, sec. 3.2).
  struct Case {
    double n0, n1, ns;
  };
  for (const Case& c :
       {Case{1.0, 1.38, 1.52}, Case{1.5, 2.6, 1.58}, Case{1.0, 2.3, 1.5}, Case{1.33, 1.2, 1.7}}) {
    const double lambda = 550;
    const std::vector<FilmLayer> layers = {{c.n1, lambda / (4 * c.n1)}};
    const ThinFilmResult r = ThinFilmRT(c.n0, layers, c.ns, lambda, 1.0);
    const double expected = std::pow((c.n0 * c.ns - c.n1 * c.n1) / (c.n0 * c.ns + c.n1 * c.n1), 2);
    EXPECT_NEAR(r.R.s, expected, 1e-14) << c.n0 << " " << c.n1 << " " << c.ns;
    EXPECT_NEAR(r.R.p, expected, 1e-14);
    EXPECT_NEAR(r.R.s + r.T.s, 1, 1e-14);
  }
  // The perfect antireflection layer n1 = sqrt(n0 ns).
  const std::vector<FilmLayer> ar = {{std::sqrt(1.52), 550 / (4 * std::sqrt(1.52))}};
  EXPECT_NEAR(ThinFilmRT(1.0, ar, 1.52, 550, 1.0).R_unpolarized(), 0, 1e-15);
}

TEST(ThinFilmTest, HalfWaveLayerIsAbsent) {
  // A layer with n1 d cos(theta1) = lambda / 2 leaves R and T of the bare substrate at that angle.
  const double n0 = 1.0, n1 = 2.4, ns = 1.52, lambda = 600;
  for (double deg : {0.0, 30.0, 60.0, 80.0}) {
    const double cos0 = std::cos(Rad(deg));
    const double cos1 = BackCos(n0, n1, cos0);
    const std::vector<FilmLayer> layers = {{n1, lambda / (2 * n1 * cos1)}};
    const ThinFilmResult with = ThinFilmRT(n0, layers, ns, lambda, cos0);
    const Polarized bare = FresnelDielectricSP(cos0, ns / n0);
    EXPECT_NEAR(with.R.s, bare.s, 1e-13) << deg;
    EXPECT_NEAR(with.R.p, bare.p, 1e-13) << deg;
    EXPECT_NEAR(with.T.s, 1 - bare.s, 1e-13) << deg;
  }
}

TEST(ThinFilmTest, NoLayersIsFresnel) {
  // Zero layers, and layers of zero thickness, give the single-interface Fresnel formulas.
  const std::vector<FilmLayer> none;
  const std::vector<FilmLayer> zero = {{2.6, 0.0}, {C(0.96, 6.69), 0.0}};
  for (double eta : {1.5, 1 / 1.5, 2.6}) {
    for (double deg = 0; deg < 90; deg += 3) {
      const double c = std::cos(Rad(deg));
      const Polarized f = FresnelDielectricSP(c, eta);
      for (const auto* layers : {&none, &zero}) {
        const ThinFilmResult r = ThinFilmRT(1.0, *layers, eta, 550, c);
        EXPECT_NEAR(r.R.s, f.s, 1e-13) << eta << " " << deg;
        EXPECT_NEAR(r.R.p, f.p, 1e-13) << eta << " " << deg;
        EXPECT_NEAR(r.T.s, 1 - f.s, 1e-13) << eta << " " << deg;
        EXPECT_NEAR(r.T.p, 1 - f.p, 1e-13) << eta << " " << deg;
      }
    }
  }
  // A metal as the exit medium: the conductor formula.
  const C al(0.96, 6.69);
  for (double deg = 0; deg < 90; deg += 3) {
    const double c = std::cos(Rad(deg));
    const ThinFilmResult r = ThinFilmRT(1.5, none, al, 550, c);
    const Polarized f = FresnelConductorSP(c, al / 1.5);
    EXPECT_NEAR(r.R.s, f.s, 1e-13) << deg;
    EXPECT_NEAR(r.R.p, f.p, 1e-13) << deg;
    EXPECT_NEAR(r.R.s + r.T.s, 1, 1e-13) << deg;  // T = power entering the metal
  }
}

TEST(ThinFilmTest, BrewsterAngle) {
  const double n0 = 1.0, ns = 1.52;
  const double theta_b = std::atan(ns / n0);
  const std::vector<FilmLayer> none;
  const ThinFilmResult r = ThinFilmRT(n0, none, ns, 550, std::cos(theta_b));
  EXPECT_NEAR(r.R.p, 0, 1e-15);
  EXPECT_GT(r.R.s, 0.1);
  // A film of the substrate's own index changes nothing, so R_p stays 0.
  const std::vector<FilmLayer> same = {{ns, 123.0}};
  EXPECT_NEAR(ThinFilmRT(n0, same, ns, 550, std::cos(theta_b)).R.p, 0, 1e-15);
}

// An independent reference for one film between two media: the Airy sum of the multiply reflected waves,
// with the interface coefficients written on q = N cos(theta) (s: E field; p: H field, tangential).
struct Airy {
  double R_s, R_p, T_s, T_p;
};
Airy AiryFilm(double n0, C n1, C n2, double d_nm, double lambda_nm, double cos0) {
  const double beta2 = n0 * n0 * (1 - cos0 * cos0);
  auto q_of = [&](C n) {
    C q = std::sqrt(n * n - beta2);
    if (q.imag() < 0) q = -q;
    return q;
  };
  const C N[3] = {n0, n1, n2};
  const C q[3] = {q_of(N[0]), q_of(N[1]), q_of(N[2])};
  const C phase = std::exp(C(0, 1) * (2 * kPi / lambda_nm) * d_nm * q[1]);  // e^{i delta}
  auto rs = [&](int i, int j) { return (q[i] - q[j]) / (q[i] + q[j]); };
  auto ts = [&](int i, int j) { return 2.0 * q[i] / (q[i] + q[j]); };
  auto u = [&](int i) { return q[i] / (N[i] * N[i]); };  // p: H-field "admittance" q / N^2
  auto rp = [&](int i, int j) { return (u(i) - u(j)) / (u(i) + u(j)); };
  auto tp = [&](int i, int j) { return 2.0 * u(i) / (u(i) + u(j)); };
  const C r_s = (rs(0, 1) + rs(1, 2) * phase * phase) / (1.0 + rs(0, 1) * rs(1, 2) * phase * phase);
  const C t_s = ts(0, 1) * ts(1, 2) * phase / (1.0 + rs(0, 1) * rs(1, 2) * phase * phase);
  const C r_p = (rp(0, 1) + rp(1, 2) * phase * phase) / (1.0 + rp(0, 1) * rp(1, 2) * phase * phase);
  const C t_p = tp(0, 1) * tp(1, 2) * phase / (1.0 + rp(0, 1) * rp(1, 2) * phase * phase);
  // Power: s flux ~ Re(q) |E|^2, p flux ~ Re(q / N^2) |H|^2.
  return {std::norm(r_s), std::norm(r_p), q[2].real() / q[0].real() * std::norm(t_s),
          u(2).real() / u(0).real() * std::norm(t_p)};
}

TEST(ThinFilmTest, MatchesAirySumForAbsorbingFilm) {
  const C films[] = {{2.9, 0.3}, {0.96, 6.69}, {0.12, 3.4}, {2.6, 0.0}, {1.2, 0.0}};
  for (C n1 : films) {
    for (double d : {5.0, 37.0, 180.0}) {
      for (double deg = 0; deg < 90; deg += 6) {
        const double c = std::cos(Rad(deg));
        const std::vector<FilmLayer> layers = {{n1, d}};
        const ThinFilmResult r = ThinFilmRT(1.5, layers, 1.58, 520, c);
        const Airy a = AiryFilm(1.5, n1, 1.58, d, 520, c);
        EXPECT_NEAR(r.R.s, a.R_s, 1e-12) << n1 << " d " << d << " deg " << deg;
        EXPECT_NEAR(r.R.p, a.R_p, 1e-12) << n1 << " d " << d << " deg " << deg;
        EXPECT_NEAR(r.T.s, a.T_s, 1e-12) << n1 << " d " << d << " deg " << deg;
        EXPECT_NEAR(r.T.p, a.T_p, 1e-12) << n1 << " d " << d << " deg " << deg;
      }
    }
  }
}

// A pearlescent flake (TiO2 | mica | TiO2 in binder) and a multilayer with an absorbing layer.
const std::vector<FilmLayer> kFlake = {{2.65, 60}, {1.58, 300}, {2.65, 60}};
const std::vector<FilmLayer> kLossy = {{2.65, 80}, {C(2.9, 0.3), 40}, {1.38, 100}, {C(0.96, 6.69), 8}};

TEST(ThinFilmTest, LosslessStacksConserveEnergy) {
  for (double lambda = 380; lambda <= 780; lambda += 20) {
    for (double deg = 0; deg < 90; deg += 1.5) {
      const double c = std::cos(Rad(deg));
      for (StackSide side : {StackSide::kFront, StackSide::kBack}) {
        const ThinFilmResult r = ThinFilmRT(1.5, kFlake, 1.5, lambda, c, side);
        EXPECT_NEAR(r.R.s + r.T.s, 1, 1e-13) << lambda << " " << deg;
        EXPECT_NEAR(r.R.p + r.T.p, 1, 1e-13) << lambda << " " << deg;
        EXPECT_NEAR(r.A.s, 0, 1e-13);
        EXPECT_NEAR(r.A.p, 0, 1e-13);
        EXPECT_GE(r.R.s, 0);
        EXPECT_GE(r.T.p, 0);
      }
    }
  }
}

TEST(ThinFilmTest, AbsorbingStacksHavePositiveAbsorptance) {
  for (double lambda = 380; lambda <= 780; lambda += 40) {
    for (double deg = 0; deg < 90; deg += 5) {
      const ThinFilmResult r = ThinFilmRT(1.0, kLossy, 1.52, lambda, std::cos(Rad(deg)));
      for (double a : {r.A.s, r.A.p}) {
        EXPECT_GT(a, 0) << lambda << " " << deg;
        EXPECT_LT(a, 1) << lambda << " " << deg;
      }
      EXPECT_NEAR(r.R.s + r.T.s + r.A.s, 1, 1e-15);
    }
  }
}

TEST(ThinFilmTest, TransmittanceIsReciprocalReflectanceIsNotWhenAbsorbing) {
  // T(front, theta0) = T(back, theta_s) along the same ray for any stack between lossless media
  // (Stokes/Lorentz reciprocity); R is the same from both sides only for lossless stacks.
  const double n0 = 1.0, ns = 1.52;
  double max_r_difference = 0;
  for (double lambda = 400; lambda <= 700; lambda += 50) {
    for (double deg = 0; deg < 90; deg += 7) {
      const double c0 = std::cos(Rad(deg));
      const double cs = BackCos(n0, ns, c0);
      for (const auto* layers : {&kFlake, &kLossy}) {
        const ThinFilmResult front = ThinFilmRT(n0, *layers, ns, lambda, c0, StackSide::kFront);
        const ThinFilmResult back = ThinFilmRT(n0, *layers, ns, lambda, cs, StackSide::kBack);
        EXPECT_NEAR(front.T.s, back.T.s, 1e-13) << lambda << " " << deg;
        EXPECT_NEAR(front.T.p, back.T.p, 1e-13) << lambda << " " << deg;
        if (layers == &kFlake) {
          EXPECT_NEAR(front.R.s, back.R.s, 1e-13);
          EXPECT_NEAR(front.R.p, back.R.p, 1e-13);
        } else {
          max_r_difference = std::max(max_r_difference, std::abs(front.R.s - back.R.s));
        }
      }
    }
  }
  EXPECT_GT(max_r_difference, 0.05);  // the absorbing stack reflects differently from its two sides
}

TEST(ThinFilmTest, ThickMetalLayerIsTheConductorFormula) {
  // A metal layer much thicker than its skin depth (lambda / (4 pi k) ~ 6.5 nm here) reflects as a
  // semi-infinite metal and transmits nothing; even absurd thicknesses stay finite.
  const C al(0.96, 6.69);
  for (double d : {400.0, 1e4, 1e9}) {
    const std::vector<FilmLayer> layers = {{al, d}};
    for (double deg = 0; deg < 90; deg += 5) {
      const double c = std::cos(Rad(deg));
      const ThinFilmResult r = ThinFilmRT(1.5, layers, 1.0, 550, c);
      const Polarized f = FresnelConductorSP(c, al / 1.5);
      EXPECT_NEAR(r.R.s, f.s, 1e-13) << d << " " << deg;
      EXPECT_NEAR(r.R.p, f.p, 1e-13) << d << " " << deg;
      EXPECT_LT(r.T.s, 1e-20);
      EXPECT_LT(r.T.p, 1e-20);
      EXPECT_TRUE(std::isfinite(r.A.s) && std::isfinite(r.A.p));
    }
  }
}

TEST(ThinFilmTest, SplittingALayerChangesNothing) {
  const std::vector<FilmLayer> one = {{C(2.9, 0.3), 150}};
  const std::vector<FilmLayer> three = {{C(2.9, 0.3), 20}, {C(2.9, 0.3), 100}, {C(2.9, 0.3), 30}};
  for (double deg = 0; deg < 90; deg += 10) {
    const ThinFilmResult a = ThinFilmRT(1.0, one, 1.5, 480, std::cos(Rad(deg)));
    const ThinFilmResult b = ThinFilmRT(1.0, three, 1.5, 480, std::cos(Rad(deg)));
    EXPECT_NEAR(a.R.s, b.R.s, 1e-14);
    EXPECT_NEAR(a.R.p, b.R.p, 1e-14);
    EXPECT_NEAR(a.T.s, b.T.s, 1e-14);
    EXPECT_NEAR(a.T.p, b.T.p, 1e-14);
  }
}

TEST(ThinFilmTest, TotalAndFrustratedTotalInternalReflection) {
  const std::vector<FilmLayer> none;
  const double theta_c = std::asin(1 / 1.5);
  for (double deg : {45.0, 60.0, 85.0}) {
    ASSERT_GT(Rad(deg), theta_c);
    const double c = std::cos(Rad(deg));
    const ThinFilmResult tir = ThinFilmRT(1.5, none, 1.0, 550, c);
    EXPECT_NEAR(tir.R.s, 1, 1e-14);
    EXPECT_NEAR(tir.R.p, 1, 1e-14);
    EXPECT_NEAR(tir.T.s, 0, 1e-14);
    // Glass | air gap | glass: the evanescent wave tunnels; T falls as the gap opens, R + T = 1.
    double previous_t = 1.0;
    for (double gap : {0.0, 10.0, 50.0, 200.0, 1000.0, 1e5}) {
      const std::vector<FilmLayer> air = {{1.0, gap}};
      const ThinFilmResult r = ThinFilmRT(1.5, air, 1.5, 550, c);
      EXPECT_NEAR(r.R.s + r.T.s, 1, 1e-13) << deg << " " << gap;
      EXPECT_NEAR(r.R.p + r.T.p, 1, 1e-13) << deg << " " << gap;
      EXPECT_LE(r.T.s, previous_t + 1e-15) << deg << " " << gap;
      previous_t = r.T.s;
    }
    EXPECT_LT(previous_t, 1e-100);
  }
}

TEST(ThinFilmTest, GrazingIncidence) {
  for (double c : {1e-3, 1e-6, 1e-9}) {
    const ThinFilmResult r = ThinFilmRT(1.5, kFlake, 1.5, 550, c);
    EXPECT_NEAR(r.R.s + r.T.s, 1, 1e-12) << c;
    EXPECT_NEAR(r.R.p + r.T.p, 1, 1e-12) << c;
    EXPECT_GT(r.R.s, 0.99) << c;
    const ThinFilmResult l = ThinFilmRT(1.0, kLossy, 1.52, 550, c);
    EXPECT_NEAR(l.R.s + l.T.s + l.A.s, 1, 1e-12);
    EXPECT_GE(l.A.s, -1e-12);
    EXPECT_GT(l.R.p, 0.99) << c;
  }
  const ThinFilmResult g = ThinFilmRT(1.5, kFlake, 1.5, 550, 0.0);
  EXPECT_EQ(g.R.s, 1.0);
  EXPECT_EQ(g.T.p, 0.0);
  // A layer that is crossed exactly at its critical angle (q = 0 inside it) stays finite.
  const double c_crit = std::sqrt(1 - std::pow(1.0 / 1.5, 2));
  const std::vector<FilmLayer> air = {{1.0, 100}};
  const ThinFilmResult at = ThinFilmRT(1.5, air, 1.5, 550, c_crit);
  EXPECT_TRUE(std::isfinite(at.R.s) && std::isfinite(at.R.p));
  EXPECT_NEAR(at.R.s + at.T.s, 1, 1e-12);
  EXPECT_NEAR(at.R.p + at.T.p, 1, 1e-12);
}

TEST(ThinFilmTest, CheckRejectsBadStacks) {
  EXPECT_TRUE(CheckThinFilm(1.5, kLossy, 1.0, 550, StackSide::kFront).ok());
  const Status absorbing_incident = CheckThinFilm(C(0.96, 6.69), kFlake, 1.0, 550, StackSide::kFront);
  EXPECT_FALSE(absorbing_incident.ok());
  EXPECT_NE(absorbing_incident.message().find("lossless"), std::string::npos) << absorbing_incident.message();
  EXPECT_FALSE(CheckThinFilm(1.0, kFlake, C(0.96, 6.69), 550, StackSide::kBack).ok());
  const std::vector<FilmLayer> negative_k = {{C(1.5, -0.1), 10}};
  const Status s = CheckThinFilm(1.0, negative_k, 1.5, 550, StackSide::kFront);
  EXPECT_NE(s.message().find("layer 1"), std::string::npos) << s.message();
  const std::vector<FilmLayer> negative_d = {{1.5, -1}};
  EXPECT_FALSE(CheckThinFilm(1.0, negative_d, 1.5, 550, StackSide::kFront).ok());
  EXPECT_FALSE(CheckThinFilm(1.0, kFlake, 1.5, 0, StackSide::kFront).ok());
}

TEST(ThinFilmStackTest, ParsesAndEvaluatesMaterials) {
  StatusOr<ThinFilmStack> stack = ThinFilmStack::Parse("1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5");
  ASSERT_TRUE(stack.ok()) << stack.status().message();
  ASSERT_EQ(stack->layers().size(), 3u);
  EXPECT_EQ(stack->layers()[1].thickness_nm, 300);
  EXPECT_EQ(stack->ToString(), "1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5");
  EXPECT_TRUE(stack->Check(550, StackSide::kFront).ok());
  std::vector<FilmLayer> layers;
  stack->LayersAt(550, &layers);
  ASSERT_EQ(layers.size(), 3u);
  EXPECT_NEAR(layers[0].n.real(), 2.6479, 1e-4);  // Devore n_o at 0.55 um (FORMULAS.md check value)
  EXPECT_EQ(layers[1].n, C(1.58, 0));
  const ThinFilmResult r = stack->Evaluate(550, 1.0);
  const ThinFilmResult direct = ThinFilmRT(1.5, layers, 1.5, 550, 1.0);
  EXPECT_EQ(r.R.s, direct.R.s);
  EXPECT_FALSE(stack->IsExtrapolated(550));
  EXPECT_TRUE(stack->IsExtrapolated(400));  // Devore's formula starts at 430 nm

  StatusOr<ThinFilmStack> metal = ThinFilmStack::Parse("1.5|0.96+6.69i:10|Al");
  ASSERT_TRUE(metal.ok()) << metal.status().message();
  EXPECT_TRUE(metal->Check(550, StackSide::kFront).ok());
  const Status back = metal->Check(550, StackSide::kBack);
  EXPECT_FALSE(back.ok());
  EXPECT_NE(back.message().find("back medium"), std::string::npos) << back.message();
}

TEST(ThinFilmStackTest, ParseErrorsNameTheElement) {
  struct Case {
    const char* text;
    const char* must_contain;
  };
  const Case cases[] = {
      {"1.5", "separated by '|'"},
      {"", "separated by '|'"},
      {"1.5|TiO2_rutile|1.5", "element 2 'TiO2_rutile'"},
      {"1.5|TiO2_rutile|1.5", "MEDIUM:THICKNESS_NM"},
      {"1.5|unobtainium:60|1.5", "unknown material 'unobtainium'"},
      {"1.5|1.2-0.3i:60|1.5", "k = -0.3 < 0"},
      {"1.5|mica:-3|1.5", "thickness '-3'"},
      {"1.5|mica:abc|1.5", "element 2"},
      {"1.5|mica:|1.5", "thickness ''"},
      {"1.5:10|mica:300|1.5", "takes no thickness"},
      {"1.5|mica:300|1.5:3", "element 3"},
      {"1.5||1.5", "element 2"},
      {"1.5|mica:300|", "element 3"},
      {"1.5|mica:1e999|1.5", "thickness"},
  };
  for (const Case& c : cases) {
    StatusOr<ThinFilmStack> s = ThinFilmStack::Parse(c.text);
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_NE(s.status().message().find(c.must_contain), std::string::npos)
        << c.text << " -> " << s.status().message();
  }
}

}  // namespace
}  // namespace nacre
