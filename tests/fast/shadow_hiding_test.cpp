// Correlated paths in flake layers (model/fast/internal/shadow_hiding.h, FastModelOptions::correlated_paths):
// the shared-blocker depth against its definition, the depth integral against brute force, and the model's
// invariants with the correction on (it vanishes for dilute layers, keeps reciprocity, keeps energy <= 1).
#include "model/fast/internal/shadow_hiding.h"

#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <iostream>
#include <random>
#include <vector>

#include "base/geometry.h"
#include "model/fast/fast_model.h"
#include "model/fast/path_integrals.h"
#include "model/fast/quadrature.h"
#include "tests/full/fast_comparison.h"

namespace nacre::fast {
namespace {

// A_cap(s) / A for discs of diameter D: the formula, written out independently of the library.
double OverlapOverArea(double s, double D) {
  if (s >= D) return 0;
  const double cap = 0.5 * D * D * std::acos(s / D) - 0.5 * s * std::sqrt(D * D - s * s);
  return cap / (kPi * D * D / 4);
}

// int_0^z A_cap(v d) / A dv by a fine midpoint rule.
double SharedDepthBrute(double z, double d, double D) {
  const int n = 200000;
  double acc = 0;
  for (int i = 0; i < n; ++i) acc += OverlapOverArea((i + 0.5) / n * z * d, D);
  return acc * z / n;
}

TEST(ShadowHidingTest, SharedDepthIsTheOverlapIntegral) {
  for (double D : {5.0, 15.0, 50.0})
    for (double d : {1e-6, 0.05, 0.5, 1.06, 3.0})
      for (double z : {0.1, 2.0, 10.0, 40.0, 200.0}) {
        const double ref = SharedDepthBrute(z, d, D);
        EXPECT_NEAR(SharedDepth(z, d, D), ref, 1e-6 * std::max(ref, 1e-3)) << D << " " << d << " " << z;
      }
  // Limits: coincident rays share everything; distant ones saturate at 4 D / (3 pi d) (the integral of
  // the overlap of two discs, D^3 / 3, over A d).
  EXPECT_DOUBLE_EQ(SharedDepth(7.0, 0, 15), 7.0);
  EXPECT_NEAR(SharedDepth(1e3, 0.7, 15), 4 * 15 / (3 * kPi * 0.7), 1e-12);
  EXPECT_EQ(SharedDepth(0, 1, 15), 0);
  // A segment that starts where the rays are already s0 apart is the difference of two depths.
  EXPECT_NEAR(SharedDepthFrom(3.0, 4.0, 0.5, 15),
              SharedDepthBrute(10.0, 0.5, 15) - SharedDepthBrute(6.0, 0.5, 15), 1e-6);
  EXPECT_NEAR(SharedDepthFrom(3.0, 4.0, 0, 15), 4.0 * OverlapOverArea(3.0, 15), 1e-12);
  EXPECT_EQ(SharedDepthFrom(16.0, 4.0, 0.5, 15), 0);
  // The effective diameter of a distribution is E[D^3] / E[D^2]: the mean when all are alike.
  EXPECT_DOUBLE_EQ(SharedDiameter(15, 0), 15);
  EXPECT_NEAR(SharedDiameter(15, 5), (15.0 * 15 * 15 + 3 * 15 * 25) / (15.0 * 15 + 25), 1e-12);
}

TEST(ShadowHidingTest, DepthIntegralAgreesWithBruteForce) {
  struct Case {
    double K, z0, h, d;
    std::vector<SharedBlockers> b;
  };
  // Dilute to dense mirror flakes (K = 2 c / mu', b = c), a pearl-like partial blocker, two sizes, a
  // sublayer below the top of its layer, and coincident rays.
  const std::vector<Case> cases = {{2 * 0.0033 / 0.88, 0, 20, 1.06, {{0.0033, 15}}},
                                   {2 * 0.167 / 0.88, 0, 20, 1.06, {{0.167, 15}}},
                                   {2 * 0.67 / 0.88, 0, 20, 0.53, {{0.67, 50}}},
                                   {2 * 0.1 / 0.9, 0, 20, 0.2, {{0.1 * 0.04, 15}}},
                                   {0.5, 0, 30, 0.8, {{0.1, 5}, {0.1, 50}}},
                                   {0.4, 6, 4, 0.5, {{0.2, 15}}},
                                   {0.4, 0, 20, 0, {{0.2, 15}}}};
  double worst = 0;
  for (const Case& c : cases) {
    // int_0^h exp(-K z + sum_f b_f S_f(z0 + z)) dz by a fine midpoint rule.
    const double got = CorrelatedPathIntegral(c.K, c.z0, c.h, c.d, c.b);
    double ref = 0;
    {
      const int n = 200000;
      for (int i = 0; i < n; ++i) {
        const double z = (i + 0.5) / n * c.h;
        double e = 0;
        for (const auto& x : c.b) e += x.b * SharedDepth(c.z0 + z, c.d, x.diameter_um);
        ref += std::exp(-c.K * z + e);
      }
      ref *= c.h / n;
    }
    // 2 x 6 Gauss nodes: measured at most 2.6e-4 (2 x 8: 3.8e-5), against a fast model accurate to a few
    // 1e-3 and a correction of tens of %.
    worst = std::max(worst, std::abs(got - ref) / ref);
    EXPECT_NEAR(got, ref, 5e-4 * ref) << "K " << c.K << " d " << c.d;
    // And it is more than the independent paths' integral, by no more than one path's extinction removed.
    EXPECT_GT(got, PathIntegral(c.K, c.h));
  }
  std::cout << "depth integral against brute force: largest relative difference " << worst << "\n";
  // No blockers: the independent integral exactly; a semi-infinite sublayer converges.
  EXPECT_EQ(CorrelatedPathIntegral(0.3, 0, 20, 1, {}), PathIntegral(0.3, 20));
  const std::vector<SharedBlockers> one = {{0.2, 15}};
  EXPECT_NEAR(CorrelatedPathIntegral(0.5, 0, std::numeric_limits<double>::infinity(), 0.7, one),
              CorrelatedPathIntegral(0.5, 0, 400, 0.7, one), 1e-9);
  // Coincident rays through mirror flakes: one path free, exactly.
  EXPECT_NEAR(CorrelatedPathIntegral(0.4, 0, 20, 0, one), PathIntegral(0.2, 20),
              1e-6 * PathIntegral(0.2, 20));
}

// ---------------------------------------------------------------------------------------------------
// The model with the correction on.

// The accuracy sweep's paint (one 20 um flake layer in n = 1.5 over a lambertian substrate), on a substrate
// of the given albedo.
Paint FlakeCoat(FlakeKind kind, double pvc, double diameter_um, double sigma_deg, double albedo) {
  Paint p =
      testing::SweepPaint(kind == FlakeKind::kMirror ? "metallic" : "pearl", pvc, diameter_um, sigma_deg, 20);
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(albedo);
  return p;
}

FastModelOptions Options(bool correlated) {
  FastModelOptions o;
  o.wavelengths = WavelengthGrid::Uniform(450, 650, 100);
  o.correlated_paths = correlated;
  return o;
}

std::vector<double> Eval(const Paint& p, bool correlated, const std::vector<SpectralBrdf::Query>& q) {
  auto m = FastModel::Create(p, Options(correlated));
  EXPECT_TRUE(m.ok()) << m.status().message();
  std::vector<double> f(q.size() * 3);
  (*m)->EvalBatch(q, f, {});
  return f;
}

std::vector<SpectralBrdf::Query> Astm() {
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries())
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  return q;
}

double MaxRelative(const std::vector<double>& a, const std::vector<double>& b) {
  double w = 0;
  for (size_t i = 0; i < a.size(); ++i) w = std::max(w, std::abs(a[i] - b[i]) / b[i]);
  return w;
}

// The correction is of the order of the flakes' optical depth over a flake diameter: nothing for a dilute
// coat, a great deal for a dense one (docs/model-accuracy.md: the full model is 30 % brighter there).
TEST(ShadowHidingTest, VanishesForDiluteLayersOnly) {
  const auto q = Astm();
  for (FlakeKind kind : {FlakeKind::kMirror, FlakeKind::kInterference}) {
    const Paint dilute = FlakeCoat(kind, 1e-5, 15, 10, 0.3);
    EXPECT_LT(MaxRelative(Eval(dilute, true, q), Eval(dilute, false, q)), 2e-3);
    const Paint dense = FlakeCoat(kind, 0.05, 15, 10, 0.3);
    const auto on = Eval(dense, true, q), off = Eval(dense, false, q);
    EXPECT_GT(MaxRelative(on, off), kind == FlakeKind::kMirror ? 0.2 : 0.05);
    // Shared blockers only add light scattered once; the remainder gives up the light they let out.
    std::vector<double> s_on(q.size() * 3), r_on(q.size() * 3), s_off(q.size() * 3), r_off(q.size() * 3);
    (*FastModel::Create(dense, Options(true)))->EvalParts(q, s_on, r_on);
    (*FastModel::Create(dense, Options(false)))->EvalParts(q, s_off, r_off);
    for (size_t i = 0; i < on.size(); ++i) {
      EXPECT_GE(s_on[i], s_off[i]) << i;
      EXPECT_LE(r_on[i], r_off[i]) << i;
    }
  }
}

// f(wi, wo) = f(wo, wi): the separation of the two rays, the blockers' weights and the depth integral are
// symmetric in the two directions.
TEST(ShadowHidingTest, KeepsReciprocity) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SpectralBrdf::Query> q;
  for (int i = 0; i < 12; ++i) {
    const Vector3 a = DirectionFromDeg({Degrees(std::acos(u(rng))), 360 * u(rng)});
    const Vector3 b = DirectionFromDeg({Degrees(std::acos(u(rng))), 360 * u(rng)});
    q.push_back({a, b});
    q.push_back({b, a});
  }
  for (FlakeKind kind : {FlakeKind::kMirror, FlakeKind::kInterference}) {
    auto m = FastModel::Create(FlakeCoat(kind, 0.1, 50, 10, 0.5), Options(true));
    ASSERT_TRUE(m.ok());
    std::vector<double> single(q.size() * 3), rest(q.size() * 3);
    (*m)->EvalParts(q, single, rest);
    for (size_t i = 0; i < q.size(); i += 2)
      for (size_t l = 0; l < 3; ++l) {
        const double a = single[i * 3 + l], b = single[(i + 1) * 3 + l];
        EXPECT_NEAR(a, b, 1e-12 + 1e-10 * std::max(a, b)) << i;
      }
    // The whole BRDF, each direction pair alone (its own nodes: the remainder's share of the light the
    // shared blockers let out is estimated from the incidence node's column and the viewing node's row of
    // the solve, equal by the solve's own reciprocity).
    for (size_t i = 0; i < q.size(); i += 2) {
      std::vector<double> fa(3), fb(3);
      (*m)->EvalBatch(std::span<const SpectralBrdf::Query>(&q[i], 1), fa, {});
      (*m)->EvalBatch(std::span<const SpectralBrdf::Query>(&q[i + 1], 1), fb, {});
      for (size_t l = 0; l < 3; ++l) EXPECT_NEAR(fa[l], fb[l], 1e-6 * std::max(fa[l], fb[l])) << i;
    }
  }
}

// The directional-hemispherical reflectance: the independent model's exact totals (the grid's) plus the
// correction integrated over the hemisphere, for the densest, largest flakes of the accuracy sweep (pvc 20 %,
// D = 50 um) at the given spreads, incidences 0, 45 and 80 degrees, over a substrate of the given albedo.
double LargestReflectance(std::initializer_list<double> sigmas, double albedo, bool expect_below_one) {
  std::vector<double> mu, wmu;
  GaussLegendre(64, 0, 1, &mu, &wmu);
  const int nphi = 128;
  double worst = 0;
  for (FlakeKind kind : {FlakeKind::kMirror, FlakeKind::kInterference})
    for (double sigma : sigmas)
      for (double theta_i : {0.0, 45.0, 80.0}) {
        const Paint p = FlakeCoat(kind, 0.2, 50, sigma, albedo);
        auto on = FastModel::Create(p, Options(true));
        auto off = FastModel::Create(p, Options(false));
        EXPECT_TRUE(on.ok() && off.ok());
        if (!on.ok() || !off.ok()) return 2;
        const Vector3 wi = DirectionFromDeg({theta_i, 0});
        std::vector<SpectralBrdf::Query> q;
        for (double m : mu)
          for (int k = 0; k < nphi; ++k)
            q.push_back({wi, DirectionFromDeg({Degrees(std::acos(m)), 360.0 * (k + 0.5) / nphi})});
        std::vector<double> f_on(q.size() * 3), f_off(q.size() * 3);
        (*on)->EvalBatch(q, f_on, {});
        (*off)->EvalBatch(q, f_off, {});
        const FastTotals t = (*off)->Totals(Radians(theta_i));
        for (size_t l = 0; l < 3; ++l) {
          double extra = 0;
          for (size_t a = 0; a < mu.size(); ++a)
            for (int k = 0; k < nphi; ++k) {
              const size_t i = a * nphi + static_cast<size_t>(k);
              extra += wmu[a] * mu[a] * (2 * kPi / nphi) * (f_on[i * 3 + l] - f_off[i * 3 + l]);
            }
          const double total = t.r_sci[l] + extra;
          worst = std::max(worst, total);
          if (expect_below_one) {
            EXPECT_LE(total, 1.0) << (kind == FlakeKind::kMirror ? "Al" : "pearl") << " sigma " << sigma
                                  << " theta_i " << theta_i << " lambda " << l << ": " << t.r_sci[l] << " + "
                                  << extra;
          }
        }
      }
  return worst;
}

// Energy <= 1 on the extreme cases of the accuracy sweep (its grey primer, albedo 0.3) at every spread
// (measured: at most 0.86 at sigma 10 and 25 degrees, 0.93 at 3). The light the shared blockers let out
// is taken from the remainder by an estimate (docs/model.md section 1, "Correlated paths"): exact for the
// hemisphere as a whole in a lossless medium, and not for each incidence, where it moves energy between
// incidences. So a lossless coat over a white substrate reflects up to 1.05 at some incidences (without
// the estimate, 1.19); that figure is printed, not bounded.
TEST(ShadowHidingTest, EnergyStaysBelowOneOnTheSweepsExtremes) {
  const double real = LargestReflectance({10.0, 25.0}, 0.3, true);
  const double narrow = LargestReflectance({3.0}, 0.3, true);
  const double lossless = LargestReflectance({3.0, 10.0, 25.0}, 1.0, false);
  std::cout << "largest directional-hemispherical reflectance with correlated paths, grey primer: " << real
            << " (sigma 10, 25 deg), " << narrow << " (sigma 3 deg); over a white substrate: " << lossless
            << "\n";
  EXPECT_GT(real, 0.3);  // the integration sees the light at all
}

}  // namespace
}  // namespace nacre::fast
