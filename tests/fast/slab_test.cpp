// The slab solver against published adding-doubling / van de Hulst values.
#include "model/fast/slab.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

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
// tolerances below of the published values; the mismatch is largest for the diffuse-incidence values.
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
// exactly; what is left is rounding over the doublings (a conservative order cannot be solved from its
// modes, and its fallback doubling starts 64 times thinner: about 24 doublings here, 5e-9).
TEST(SlabTest, ConservativeSlabConservesEnergy) {
  for (double n : {1.0, 1.33, 1.5, 2.0})
    for (double mu0 : {1.0, 0.5, 0.1}) {
      const SlabResult r = Solve(1, 2, 0.7, n, 0, 16, mu0);
      EXPECT_NEAR(r.ur1 + r.ut1, 1, 1e-5) << n << " " << mu0;
      EXPECT_NEAR(r.uru + r.utu, 1, 2e-8) << n << " " << mu0;
    }
}

// A semi-infinite conservative medium reflects everything.
TEST(SlabTest, SemiInfiniteConservative) {
  const SlabResult r = Solve(1, std::numeric_limits<double>::infinity(), 0.5, 1.4, 0, 16);
  EXPECT_NEAR(r.ur1, 1, 2e-4);
  EXPECT_NEAR(r.uru, 1, 2e-4);
  EXPECT_EQ(r.ut1, 0);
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
