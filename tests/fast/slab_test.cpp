// The slab solver against published adding-doubling / van de Hulst values.
#include "model/fast/slab.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "base/geometry.h"
#include "model/fast/fast_model.h"
#include "model/fast/internal/hg_order_zero.h"
#include "model/paint/paint.h"

namespace nacre::fast {
namespace {

SlabResult Solve(double a, double b, double g, double n, double slide, int k, double mu0 = 1) {
  SlabSpec s;
  s.albedo = a;
  s.optical_depth = b;
  s.g = g;
  s.n = n;
  s.n_slide = slide;
  s.quadrature = k;
  s.mu0 = mu0;
  auto r = SolveSlab(s);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return r.ok() ? *r : SlabResult{};
}

// van de Hulst, Multiple Light Scattering (1980), as tabulated for the validation of Prahl's
// adding-doubling program (S. A. Prahl, "The adding-doubling method", 1995, table 1): a = 1, b = 1, g = 0,
// index matched.
TEST(SlabTest, ConservativeIsotropicMatchedSlab) {
  const SlabResult r = Solve(1, 1, 0, 1, 0, 16);
  EXPECT_NEAR(r.ur1, 0.34133, 2e-5);
  EXPECT_NEAR(r.ut1, 0.65867, 2e-5);
  EXPECT_NEAR(r.uru, 0.44659, 2e-5);
  EXPECT_NEAR(r.utu, 0.55341, 2e-5);
}

// Same source: a = 0.9, b = 1, g = 0.5, matched.
TEST(SlabTest, AnisotropicMatchedSlab) {
  const SlabResult r = Solve(0.9, 1, 0.5, 1, 0, 16);
  EXPECT_NEAR(r.ur1, 0.12979, 5e-5);
  EXPECT_NEAR(r.ut1, 0.73909, 5e-5);
}

// Prahl's table with a mismatched boundary: a = 0.9, b = 1, g = 0.8, n = 1.4 between glass slides
// n = 1.5 (as given in the task brief, from Prahl's adding-doubling validation, computed there with 8
// quadrature points and delta-M). Those are themselves 8-point approximations: this solver converges
// (32 and 64 points agree to 1e-6) to UR1 0.10639, UT1 0.71900, URU 0.18116, UTU 0.59526, within the
// tolerances below of the published values; the mismatch is largest for the diffuse-incidence values,
// which SpecularOnlyDiffuseReflectanceMatchesFresnelIntegral checks against a closed form instead.
TEST(SlabTest, MismatchedSlabWithSlides) {
  const SlabResult r = Solve(0.9, 1, 0.8, 1.4, 1.5, 32);
  EXPECT_NEAR(r.ur1, 0.10548, 1.5e-3);
  EXPECT_NEAR(r.ut1, 0.72162, 3e-3);
  EXPECT_NEAR(r.uru, 0.17603, 6e-3);
  EXPECT_NEAR(r.utu, 0.59995, 6e-3);
  const SlabResult r64 = Solve(0.9, 1, 0.8, 1.4, 1.5, 64);
  EXPECT_NEAR(r.ur1, r64.ur1, 1e-5);
  EXPECT_NEAR(r.ut1, r64.ut1, 1e-5);
}

// A non-scattering semi-infinite medium n = 1.4 behind a glass slide n = 1.5 reflects only at the two
// interfaces: UR1 = 0.04110 (scottprahl/iadpython tests/test_ur1_uru.py, test_05, a = 0).
TEST(SlabTest, SpecularOnlySemiInfiniteWithSlide) {
  const SlabResult r = Solve(0, std::numeric_limits<double>::infinity(), 0.9, 1.4, 1.5, 16);
  EXPECT_NEAR(r.ur1, 0.04110, 1e-5);
}

// Unpolarised Fresnel reflectance of a planar interface n1 -> n2 at incidence cosine mu (written out here,
// independently of model/optics, as the reference).
double FresnelRef(double mu, double n1, double n2) {
  const double s2 = (n1 / n2) * (n1 / n2) * (1 - mu * mu);
  if (s2 >= 1) return 1;
  const double mt = std::sqrt(1 - s2);
  const double rs = (n1 * mu - n2 * mt) / (n1 * mu + n2 * mt);
  const double rp = (n2 * mu - n1 * mt) / (n2 * mu + n1 * mt);
  return 0.5 * (rs * rs + rp * rp);
}
// Air | slide n_s | semi-infinite non-scattering medium n: the slide's two faces with incoherent multiple
// reflections inside it; nothing that enters the medium returns.
double SlideReflectance(double mu, double n_s, double n) {
  const double r1 = FresnelRef(mu, 1, n_s);
  const double mu_s = std::sqrt(1 - (1 - mu * mu) / (n_s * n_s));
  const double r2 = FresnelRef(mu_s, n_s, n);
  return r1 + (1 - r1) * (1 - r1) * r2 / (1 - r1 * r2);
}

// A mismatched index with diffuse incidence, against a closed form: with albedo 0 a semi-infinite medium
// behind a slide reflects only at the interfaces, so UR1 = R(mu0) and URU = 2 int_0^1 R(mu) mu dmu
// (midpoint rule, 2e5 points). This checks the diffuse-incidence values that differ from Prahl's 8-point
// table in MismatchedSlabWithSlides: a coarse quadrature misses the grazing directions where R -> 1
// (iadpython's 4-point run gives URU = 0.06735 for the slide case, tests/test_ur1_uru.py test_05; the
// integral is 0.09293).
TEST(SlabTest, SpecularOnlyDiffuseReflectanceMatchesFresnelIntegral) {
  for (double n_s : {0.0, 1.5}) {
    const double n = 1.4;
    auto R = [&](double mu) { return n_s > 0 ? SlideReflectance(mu, n_s, n) : FresnelRef(mu, 1, n); };
    const int m = 200000;
    double uru = 0;
    for (int i = 0; i < m; ++i) {
      const double mu = (i + 0.5) / m;
      uru += 2 * mu * R(mu) / m;
    }
    const SlabResult r = Solve(0, std::numeric_limits<double>::infinity(), 0.9, n, n_s, 32);
    EXPECT_NEAR(r.uru, uru, 1e-6) << "slide " << n_s;
    const SlabResult r5 = Solve(0, std::numeric_limits<double>::infinity(), 0.9, n, n_s, 16, 0.5);
    EXPECT_NEAR(r5.ur1, R(0.5), 1e-9) << "slide " << n_s;
  }
}

// Matched slab a = 0.5, b = 1, g = 0.9 (same file, test_01, 4-point delta-M run): the diffuse values agree
// to 3e-4; this solver's 32-point run is converged to 1e-5 (UR1 of a 4-point delta-M run is not, so it is
// not compared).
TEST(SlabTest, ForwardScatteringMatchedSlab) {
  const SlabResult r = Solve(0.5, 1, 0.9, 1, 0, 32);
  EXPECT_NEAR(r.uru, 0.01641, 3e-4);
  EXPECT_NEAR(r.utu, 0.42287, 5e-4);
  EXPECT_NEAR(r.ut1, 0.59232, 2e-3);
}

// A conservative slab conserves energy at every incidence and index. The discrete problem conserves it
// exactly, and the doublings keep it (adding.h, ConserveEnergy; until 2026-12-21 rounding over the fine
// fallback's 24 doublings left 1e-5 in UR1 + UT1 and 5e-9 in URU + UTU). Left: up to 7e-12, the O(1e-12)
// of the zero-weight user nodes.
TEST(SlabTest, ConservativeSlabConservesEnergy) {
  for (double n : {1.0, 1.33, 1.5, 2.0})
    for (double mu0 : {1.0, 0.5, 0.1}) {
      const SlabResult r = Solve(1, 2, 0.7, n, 0, 16, mu0);
      EXPECT_NEAR(r.ur1 + r.ut1, 1, 1e-10) << n << " " << mu0;
      EXPECT_NEAR(r.uru + r.utu, 1, 1e-10) << n << " " << mu0;
    }
}

// A semi-infinite conservative medium reflects everything, at every quadrature (issue 18 row 5: UR1 was
// 1.0118 at the default quadrature for n = 3, g = 0.9, and 1.0027 at 8 nodes in the portable build), to
// rounding. What is left below 1 is the O(1e-12) of the zero-weight user nodes (adding.h). 128 and 256
// nodes give the same (nacre slab --albedo 1 --optical-depth inf --g 0.9 --n 3 --quadrature 256: UR1
// 1 - 1.9e-12, in 0.3 s).
TEST(SlabTest, SemiInfiniteConservative) {
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    double g, n, slide;
  };
  for (const Case& c :
       {Case{0.5, 1.4, 0}, Case{0.9, 3, 0}, Case{0, 1, 0}, Case{-0.5, 1.5, 1.5}, Case{0.99, 4, 0}})
    for (int k : {2, 4, 8, 16, 32, 64}) {
      const SlabResult r = Solve(1, inf, c.g, c.n, c.slide, k);
      EXPECT_LE(r.ur1, 1 + 1e-14) << c.g << " " << c.n << " " << k;
      EXPECT_LE(r.uru, 1 + 1e-14) << c.g << " " << c.n << " " << k;
      EXPECT_NEAR(r.ur1, 1, 1e-10) << c.g << " " << c.n << " " << k;
      EXPECT_NEAR(r.uru, 1, 1e-10) << c.g << " " << c.n << " " << k;
      EXPECT_EQ(r.ut1, 0);
    }
}

// Thick conservative slabs, beyond what the shifted modal solve reaches (optical depth > 100): doubled with
// the energy kept, then extrapolated along the diffusion mode (adding.h, DiffusionTail). Energy is kept at
// every depth and quadrature; before, R + T drifted as 1e-16 d / d0 and the transmission came out negative
// (-7.7e-4 at depth 1e6) or zero (depth 1e10) in the portable build.
TEST(SlabTest, ThickConservativeSlabsConserveEnergy) {
  for (double g : {0.0, 0.9})
    for (int k : {2, 8, 64})
      for (double depth : {3e2, 1e4, 1e6, 1e10, 1e50}) {
        const SlabResult r = Solve(1, depth, g, 3, 0, k);
        EXPECT_NEAR(r.ur1 + r.ut1, 1, 1e-10) << g << " " << k << " " << depth;
        EXPECT_NEAR(r.uru + r.utu, 1, 1e-10) << g << " " << k << " " << depth;
        EXPECT_GT(r.ut1, 0) << g << " " << k << " " << depth;
        EXPECT_LE(r.ur1, 1 + 1e-14) << g << " " << k << " " << depth;
      }
}

// Diffusion asymptotics of a thick, index-matched, isotropically scattering conservative slab of optical
// depth b (van de Hulst, "Multiple Light Scattering" (1980), ch. 14): diffuse transmission
// 4 / (3 (b + 2 q0)), and at normal incidence 4 K(1) / (3 (b + 2 q0)) = H(1) / sqrt(3) / (b + 2 q0), with
// the extrapolation length q0 = 0.710446 and H(1) = 2.90781 of the conservative isotropic H-function
// (Chandrasekhar, "Radiative Transfer" (1950), ch. IV and table XIII).
TEST(SlabTest, ThickConservativeSlabFollowsDiffusion) {
  const double q0 = 0.710446, h1 = 2.90781;
  for (double b : {1e3, 1e5, 1e8, 1e12, 1e100}) {
    const SlabResult r = Solve(1, b, 0, 1, 0, 64);
    EXPECT_NEAR(r.utu * (b + 2 * q0), 4.0 / 3, 1e-6) << b;
    EXPECT_NEAR(r.ut1 * (b + 2 * q0), h1 / std::sqrt(3.0), 2e-5) << b;
  }
}

// A slab too thick for any light to cross is the semi-infinite slab, up to the largest double: 1e303 and
// above came out fully transmitting (the doubling's start overflowed), 1e302 and inf were right.
TEST(SlabTest, HugeOpticalDepthIsSemiInfinite) {
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    double albedo, g, n, slide;
    int quadrature;
  };
  for (const Case& c : {Case{0.5, 0, 1, 0, 16}, Case{1, 0.9, 3, 0, 8}, Case{0.99, -0.5, 1.5, 1.5, 64}}) {
    const SlabResult want = Solve(c.albedo, inf, c.g, c.n, c.slide, c.quadrature);
    for (double depth : {1e200, 1e303, 1.7e308, std::numeric_limits<double>::max()}) {
      const SlabResult got = Solve(c.albedo, depth, c.g, c.n, c.slide, c.quadrature);
      EXPECT_EQ(got.ur1, want.ur1) << depth << " albedo " << c.albedo;
      EXPECT_EQ(got.ut1, want.ut1) << depth << " albedo " << c.albedo;
      EXPECT_EQ(got.uru, want.uru) << depth << " albedo " << c.albedo;
      EXPECT_EQ(got.utu, want.utu) << depth << " albedo " << c.albedo;
    }
    // Just below the switch the finite slab is solved as such, and agrees, conservative or not (the
    // conservative one through its diffusion tail, adding.h).
    const SlabResult near = Solve(c.albedo, 0.99e200, c.g, c.n, c.slide, c.quadrature);
    EXPECT_NEAR(near.ur1, want.ur1, 1e-12) << c.albedo;
    EXPECT_NEAR(near.uru, want.uru, 1e-12) << c.albedo;
    EXPECT_LT(near.ut1, 1e-150) << c.albedo;
  }
}

// The same slab through the whole paint model: a Paint (the slab between its slides, over air), a FastModel
// at one wavelength with the kernel sampled at 512 azimuths and Fourier-transformed, and its Totals.
// SolveSlab solves order 0 alone on the same grid, with the kernel's azimuthal mean in closed form
// (model/fast/internal/hg_order_zero.h).
SlabResult SolveByFastModel(const SlabSpec& spec) {
  const double depth =
      spec.optical_depth >= 1e200 ? std::numeric_limits<double>::infinity() : spec.optical_depth;
  Paint paint;
  Layer slide;
  slide.thickness_um = 1;
  slide.binder.cauchy_a = spec.n_slide;
  Layer slab;
  slab.thickness_um = depth;
  slab.binder.cauchy_a = spec.n;
  Pigment p;
  p.pvc = 1;
  p.g = spec.g;
  p.absorption_per_um = PiecewiseLinearSpectrum::Constant(1 - spec.albedo);
  p.scattering_per_um = PiecewiseLinearSpectrum::Constant(spec.albedo);
  slab.pigments.push_back(p);
  if (spec.n_slide != 0) paint.layers.push_back(slide);
  paint.layers.push_back(slab);
  if (spec.n_slide != 0 && !std::isinf(depth)) paint.layers.push_back(slide);
  paint.substrate.kind = SubstrateKind::kTransparent;
  paint.substrate.n = 1;
  FastModelOptions opt;
  const bool mismatched = spec.n != 1 || (spec.n_slide != 0 && spec.n_slide != 1);
  opt.escape_nodes = mismatched ? (spec.quadrature + 1) / 2 : spec.quadrature;
  opt.trapped_nodes = std::max(1, spec.quadrature / 2);
  opt.sublayer_optical_depth = 1.0 / 4096;
  opt.azimuth_samples = 512;
  opt.wavelengths = WavelengthGrid::Uniform(550, 550, 1);
  auto model = FastModel::Create(paint, opt);
  EXPECT_TRUE(model.ok()) << model.status().message();
  if (!model.ok()) return {};
  const FastTotals t = (*model)->Totals(std::acos(spec.mu0));
  return {t.r_sci[0], t.t[0], t.rd_sci[0], t.td[0]};
}

// The order-0 solve agrees with the whole model on the same grid, within 1e-9 in every total (measured: up
// to 4e-11, x86-64-v3 build). The two differ in the kernel's azimuthal mean (closed form against the
// trapezoid rule on 512 samples) and, for slabs so thin that the model doubled them from its 1/4096 start
// (1e-5, 1e-6), in the depth solve. Index-matched and mismatched, slides of a higher and a lower index than
// the slab's, oblique incidence, semi-infinite (absorbing, and conservative: doubled to its diffusion
// tail), finite conservative (by extrapolation in the absorption), not scattering at all; 4 and 16 nodes.
TEST(SlabTest, OrderZeroSolveAgreesWithTheWholeModel) {
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    double albedo, depth, g, n, slide, mu0;
  };
  for (const Case& c :
       {Case{0.9, 1, 0.8, 1, 0, 1}, Case{0.95, 2, 0.7, 1.5, 0, 0.5}, Case{0.9, 1, 0.8, 1.4, 1.5, 0.3},
        Case{0.99, 10, 0.9, 1.5, 1.33, 0.7}, Case{0.8, inf, 0, 1.4, 0, 1}, Case{0.8, inf, 0.6, 1.4, 1.5, 0.2},
        Case{1, inf, 0.9, 3, 0, 0.6}, Case{1, 2, 0.7, 1.33, 0, 0.4}, Case{0, 3, 0.5, 1.5, 1.5, 0.8},
        Case{0.5, 1e-3, -0.4, 1.2, 1.6, 0.9}, Case{0.7, 1e-5, 0.3, 1.5, 0, 1},
        Case{0.7, 1e-6, 0.3, 1, 0, 0.5}})
    for (int k : {4, 16}) {
      SlabSpec s;
      s.albedo = c.albedo;
      s.optical_depth = c.depth;
      s.g = c.g;
      s.n = c.n;
      s.n_slide = c.slide;
      s.mu0 = c.mu0;
      s.quadrature = k;
      const auto lean = SolveSlab(s);
      ASSERT_TRUE(lean.ok()) << lean.status().message();
      const SlabResult full = SolveByFastModel(s);
      const std::string where = "albedo " + std::to_string(c.albedo) + " depth " + std::to_string(c.depth) +
                                " g " + std::to_string(c.g) + " n " + std::to_string(c.n) + " slide " +
                                std::to_string(c.slide) + " mu0 " + std::to_string(c.mu0) + " k " +
                                std::to_string(k);
      EXPECT_NEAR(lean->ur1, full.ur1, 1e-9) << where;
      EXPECT_NEAR(lean->ut1, full.ut1, 1e-9) << where;
      EXPECT_NEAR(lean->uru, full.uru, 1e-9) << where;
      EXPECT_NEAR(lean->utu, full.utu, 1e-9) << where;
    }
}

// The closed-form azimuthal mean of the phase function: E(m) as the standard library has it, and h0
// normalised, 2 pi int_-1^1 h0(mu, mu') dmu' = 1 (the phase function integrates to 1 over the sphere),
// by the midpoint rule in theta' (2e5 points; the forward peak of g = 0.95 is about 0.05 rad wide, and the
// rule's error there, about (step / width)^2 / 24, is 4e-9).
TEST(SlabTest, HenyeyGreensteinOrderZeroIsNormalised) {
  for (double m : {0.0, 0.3, 0.9, 0.999, 1 - 1e-9})
    EXPECT_NEAR(CompleteEllipticE(m, 1 - m), std::comp_ellint_2(std::sqrt(m)), 1e-12) << m;
  for (double g : {-0.7, 0.0, 0.5, 0.95})
    for (double mu : {0.05, 0.6, 1.0}) {
      const int n = 200000;
      double sum = 0;
      for (int j = 0; j < n; ++j) {
        const double theta = kPi * (j + 0.5) / n;
        sum += HenyeyGreensteinOrderZero(g, mu * std::cos(theta), std::sqrt(1 - mu * mu) * std::sin(theta)) *
               std::sin(theta);
      }
      EXPECT_NEAR(2 * kPi * sum * kPi / n, 1, 1e-7) << "g " << g << " mu " << mu;
    }
}

TEST(SlabTest, RejectsBadInput) {
  SlabSpec s;
  s.albedo = 1.5;
  EXPECT_FALSE(SolveSlab(s).ok());
  s.albedo = 0.5;
  s.g = 1;
  EXPECT_FALSE(SolveSlab(s).ok());
}

}  // namespace
}  // namespace nacre::fast
