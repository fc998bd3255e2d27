// Tests of the Monte Carlo paint models: energy conservation, analytic limits (single scattering,
// Chandrasekhar's semi-infinite slab), estimator consistency (next-event vs cone capture, reciprocity),
// reproducibility, the dilute limit of explicit flakes and the cell-size independence.
#include "model/full/monte_carlo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "model/optics/fresnel.h"
#include "tests/full/test_paints.h"

namespace nacre {
namespace {

using testing::AddMirrorFlake;
using testing::PigmentSlab;

MonteCarloOptions SmallRun(FlakeTreatment mode, std::vector<double> wl = {550}) {
  MonteCarloOptions o;
  o.flakes = mode;
  o.wavelengths_nm = std::move(wl);
  o.threads = 2;
  o.target_rel_error = 0;
  o.min_paths = 1 << 15;
  o.max_paths = 1 << 15;
  return o;
}

std::vector<SpectralBrdf::Query> Queries(const AnglesDeg& in, const std::vector<AnglesDeg>& outs) {
  std::vector<SpectralBrdf::Query> q;
  for (const auto& o : outs) q.push_back({DirectionFromDeg(in), DirectionFromDeg(o)});
  return q;
}

// Expects |a - b| within k combined standard errors plus a relative slack.
void ExpectAgree(double a, double ua, double b, double ub, double k, double rel, const std::string& what) {
  const double tol = k * std::hypot(ua, ub) + rel * std::abs(b);
  EXPECT_NEAR(a, b, tol) << what << ": " << a << " +- " << ua << " vs " << b << " +- " << ub;
}

// White furnace: a lossless scattering layer on a white Lambertian substrate loses nothing, so every
// path leaves and the directional-hemispherical reflectance is exactly 1 - R_F(theta_i).
TEST(MonteCarloTest, WhiteFurnaceLosesNoEnergy) {
  Paint paint = PigmentSlab(1.5, 5, 0.5, 0, 0.3, SubstrateKind::kLambertian, 1.0);
  for (FlakeTreatment mode : {FlakeTreatment::kImplicit, FlakeTreatment::kExplicit}) {
    Paint p = paint;
    AddMirrorFlake(&p, 0.05, 10, 0.5, 15, 1.0);  // lossless mirror flakes
    MonteCarloOptions o = SmallRun(mode);
    o.min_paths = o.max_paths = 1 << 12;
    o.paths_per_batch = 128;  // 32 batches: explicit flakes need that many for their error estimate
    o.next_event = false;     // only the hemispherical balance is tested here
    auto model = MonteCarloBrdf::Create(p, o);
    ASSERT_TRUE(model.ok()) << model.status().message();
    for (double theta : {0.0, 45.0, 80.0}) {
      const auto q = Queries({theta, 0}, {{30, 180}});
      const MonteCarloResult r = (*model)->Run(q);
      const double rf = FresnelDielectric(std::cos(Radians(theta)), 1.5);
      EXPECT_NEAR(r.reflected[0] + rf, 1.0, 1e-9) << ToString(mode) << " theta " << theta;
      EXPECT_EQ(r.stats[0].truncated_weight, 0.0);
    }
  }
}

// Absorbing flakes and pigments: the reflected power is below the lossless value and positive.
TEST(MonteCarloTest, LossyPaintReflectsLess) {
  Paint p = PigmentSlab(1.5, 10, 0.5, 0.05, 0.3, SubstrateKind::kLambertian, 0.8);
  AddMirrorFlake(&p, 0.05, 10, 0.5, 15, 0.6);
  auto model = MonteCarloBrdf::Create(p, SmallRun(FlakeTreatment::kExplicit));
  ASSERT_TRUE(model.ok());
  const MonteCarloResult r = (*model)->Run(Queries({45, 0}, {{30, 180}}));
  EXPECT_GT(r.reflected[0], 0.05);
  EXPECT_LT(r.reflected[0] + FresnelDielectric(std::cos(Radians(45)), 1.5), 0.95);
  EXPECT_GT(r.f[0], 0);
}

// Chandrasekhar's H function for isotropic scattering of albedo omega, by iterating
// 1/H(mu) = sqrt(1 - omega) + (omega/2) \int_0^1 mu' H(mu') / (mu + mu') dmu' on Gauss-Legendre nodes
// (S. Chandrasekhar, Radiative Transfer, 1960, ch. V, eq. (V.12) in its second form).
class HFunction {
 public:
  explicit HFunction(double omega) : omega_(omega) {
    const int n = 64;
    // Gauss-Legendre nodes on [0, 1] by Newton's method.
    for (int i = 0; i < n; ++i) {
      double x = std::cos(kPi * (i + 0.75) / (n + 0.5));
      double dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = x;
        for (int k = 2; k <= n; ++k) {
          const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = n * (x * p1 - p0) / (x * x - 1);
        const double dx = p1 / dp;
        x -= dx;
        if (std::abs(dx) < 1e-15) break;
      }
      mu_.push_back(0.5 * (x + 1));
      w_.push_back(1 / ((1 - x * x) * dp * dp));  // 2 / ((1-x^2) P'^2) on [-1,1], halved for [0,1]
    }
    h_.assign(mu_.size(), 1.0);
    // (Converges for omega < 1; the conservative case needs another form.)
    for (int it = 0; it < 2000; ++it) {
      std::vector<double> next(h_.size());
      for (size_t i = 0; i < mu_.size(); ++i) next[i] = At(mu_[i]);
      h_ = next;
    }
  }
  double At(double mu) const {
    double s = 0;
    for (size_t j = 0; j < mu_.size(); ++j) s += w_[j] * mu_[j] * h_[j] / (mu + mu_[j]);
    return 1 / (std::sqrt(1 - omega_) + 0.5 * omega_ * s);
  }

 private:
  double omega_;
  std::vector<double> mu_, w_, h_;
};

TEST(MonteCarloTest, HFunctionSolverSatisfiesMomentIdentity) {
  // The zeroth moment of H is 2 (1 - sqrt(1 - omega)) / omega (Chandrasekhar 1960, ch. V, eq. (V.19)).
  for (double omega : {0.5, 0.9}) {
    const HFunction h(omega);
    double h0 = 0;
    const int n = 4000;
    for (int i = 0; i < n; ++i) h0 += h.At((i + 0.5) / n) / n;
    EXPECT_NEAR(h0, 2 * (1 - std::sqrt(1 - omega)) / omega, 1e-4) << omega;
  }
}

// A semi-infinite isotropically scattering medium without interfaces (n = 1): f = omega H(mu_i) H(mu_o) /
// (4 pi (mu_i + mu_o)) (Chandrasekhar 1960, ch. IV).
TEST(MonteCarloTest, SemiInfiniteSlabMatchesChandrasekhar) {
  const double omega = 0.9;
  Paint p = PigmentSlab(1.0, 200, omega, 1 - omega, 0, SubstrateKind::kBlack);
  MonteCarloOptions o = SmallRun(FlakeTreatment::kImplicit);
  o.cone_half_angle_deg = 2;
  o.min_paths = o.max_paths = 1 << 16;
  auto model = MonteCarloBrdf::Create(p, o);
  ASSERT_TRUE(model.ok());
  const std::vector<AnglesDeg> outs = {{0, 0}, {45, 180}, {60, 90}, {30, 0}};
  const MonteCarloResult r = (*model)->Run(Queries({30, 0}, outs));
  const HFunction h(omega);
  for (size_t i = 0; i < outs.size(); ++i) {
    const double mi = std::cos(Radians(30)), mo = std::cos(Radians(outs[i].theta_deg));
    const double expected = omega * h.At(mi) * h.At(mo) / (4 * kPi * (mi + mo));
    EXPECT_LT(r.u[i], 0.02 * r.f[i]);
    // 0.3 %: the cone average of this smooth function differs from its centre value by far less.
    ExpectAgree(r.f[i], r.u[i], expected, 0, 4, 0.003, "theta_o " + std::to_string(outs[i].theta_deg));
  }
}

// An optically thin pigment layer under a smooth interface: f tends to the single-scattering formula
//   f_ss = T_F(i) T_F(o) sigma_s p(cos) (1 - e^{-dK}) / (n^2 mu_i' mu_o' K),  K = sigma_t (1/mu_i' +
//   1/mu_o').
TEST(MonteCarloTest, ThinLayerMatchesSingleScattering) {
  const double n = 1.5, d = 1.0, sigma_s = 0.004, g = 0.5;
  Paint p = PigmentSlab(n, d, sigma_s, 0, g, SubstrateKind::kBlack);
  MonteCarloOptions o = SmallRun(FlakeTreatment::kImplicit);
  o.min_paths = o.max_paths = 1 << 20;
  o.cone_half_angle_deg = 1;
  auto model = MonteCarloBrdf::Create(p, o);
  ASSERT_TRUE(model.ok());
  const AnglesDeg in{40, 0};
  const std::vector<AnglesDeg> outs = {{10, 180}, {50, 180}, {30, 0}, {60, 90}};
  const MonteCarloResult r = (*model)->Run(Queries(in, outs));
  auto inside = [&](const AnglesDeg& a, bool down) {
    const Vector3 w = DirectionFromDeg(a);
    Vector3 v(w.x() / n, w.y() / n, 0);
    v.z() = std::sqrt(1 - v.x() * v.x() - v.y() * v.y());
    if (down) v = Vector3(-v.x(), -v.y(), -v.z());
    return v;
  };
  const Vector3 wi_travel = inside(in, true);
  for (size_t i = 0; i < outs.size(); ++i) {
    const Vector3 wo_in = inside(outs[i], false);
    const double mi = -wi_travel.z(), mo = wo_in.z();
    const double cos_t = wi_travel.dot(wo_in);
    const double phase = (1 - g * g) / (4 * kPi * std::pow(1 + g * g - 2 * g * cos_t, 1.5));
    const double K = sigma_s * (1 / mi + 1 / mo);
    const double tf = (1 - FresnelDielectric(std::cos(Radians(in.theta_deg)), n)) *
                      (1 - FresnelDielectric(std::cos(Radians(outs[i].theta_deg)), n));
    const double f_ss = tf * sigma_s * phase * (1 - std::exp(-d * K)) / (n * n * mi * mo * K);
    // Multiple scattering adds O(tau ln(1/tau)) ~ 2 %: allowed as a one-sided excess.
    EXPECT_GT(r.f[i], f_ss - 4 * r.u[i]) << i;
    EXPECT_LT(r.f[i], f_ss * 1.03 + 4 * r.u[i]) << i;
  }
}

// The next-event and cone-capture estimators estimate the same cone average.
TEST(MonteCarloTest, NextEventAgreesWithConeCapture) {
  Paint p = PigmentSlab(1.5, 20, 0.3, 0.02, 0.4, SubstrateKind::kLambertian, 0.7);
  AddMirrorFlake(&p, 0.03, 10, 0.5, 12, 0.8);
  const auto q = Queries({45, 0}, {{30, 180}, {0, 0}, {60, 180}});
  MonteCarloOptions with = SmallRun(FlakeTreatment::kImplicit);
  with.cone_half_angle_deg = 5;
  with.min_paths = with.max_paths = 1 << 16;
  MonteCarloOptions without = with;
  without.next_event = false;
  without.min_paths = without.max_paths = 1 << 19;
  const MonteCarloResult a = (*MonteCarloBrdf::Create(p, with))->Run(q);
  const MonteCarloResult b = (*MonteCarloBrdf::Create(p, without))->Run(q);
  for (size_t i = 0; i < q.size(); ++i) ExpectAgree(a.f[i], a.u[i], b.f[i], b.u[i], 4, 0, std::to_string(i));
}

// Reciprocity f(wi, wo) = f(wo, wi), for the implicit and the explicit flakes.
TEST(MonteCarloTest, Reciprocity) {
  Paint p = PigmentSlab(1.5, 15, 0.1, 0.02, 0.2, SubstrateKind::kLambertian, 0.5);
  AddMirrorFlake(&p, 0.04, 10, 0.5, 15, 0.7);
  for (FlakeTreatment mode : {FlakeTreatment::kImplicit, FlakeTreatment::kExplicit}) {
    MonteCarloOptions o = SmallRun(mode);
    o.cone_half_angle_deg = 3;
    o.min_paths = o.max_paths = 1 << 16;
    auto model = MonteCarloBrdf::Create(p, o);
    ASSERT_TRUE(model.ok());
    const Vector3 a = DirectionFromDeg({20, 0}), b = DirectionFromDeg({50, 180});
    const std::vector<SpectralBrdf::Query> q = {{a, b}, {b, a}};
    const MonteCarloResult r = (*model)->Run(q);
    ExpectAgree(r.f[0], r.u[0], r.f[1], r.u[1], 4, 0.01, ToString(mode));
  }
}

// A divergent source (each path's incidence drawn over the source cone) averages the BRDF over both cones.
// By reciprocity that average, with source cone a around wi and detector cone b around wo, equals the one
// with the roles swapped: source cone b around wo, detector cone a around wi. Near the peak of narrowly
// oriented flakes, where the 6° cone changes the value, so that a wrong draw or weight would show.
TEST(MonteCarloTest, SourceConeIsTheDetectorConeSwapped) {
  Paint p = PigmentSlab(1.5, 15, 0.05, 0.01, 0.2, SubstrateKind::kLambertian, 0.3);
  AddMirrorFlake(&p, 0.03, 10, 0.5, 4, 0.9);
  const Vector3 wi = DirectionFromDeg({40, 0}), wo = DirectionFromDeg({36, 180});
  MonteCarloOptions o = SmallRun(FlakeTreatment::kImplicit);
  o.min_paths = o.max_paths = 1 << 18;
  o.source_half_angle_deg = 6;
  o.cone_half_angle_deg = 1;
  const std::vector<SpectralBrdf::Query> forward = {{wi, wo}}, backward = {{wo, wi}};
  const MonteCarloResult a = (*MonteCarloBrdf::Create(p, o))->Run(forward);
  o.source_half_angle_deg = 1;
  o.cone_half_angle_deg = 6;
  const MonteCarloResult b = (*MonteCarloBrdf::Create(p, o))->Run(backward);
  ExpectAgree(a.f[0], a.u[0], b.f[0], b.u[0], 4, 0.01, "swapped cones");
  o.source_half_angle_deg = 0;
  o.cone_half_angle_deg = 1;
  const MonteCarloResult collimated = (*MonteCarloBrdf::Create(p, o))->Run(forward);
  EXPECT_GT(std::abs(collimated.f[0] - a.f[0]), 8 * std::hypot(collimated.u[0], a.u[0]))
      << "the source cone should change the value here: " << collimated.f[0] << " vs " << a.f[0];
}

// The same seed gives the same numbers whatever the thread count; another seed gives others.
TEST(MonteCarloTest, ReproducibleAndThreadIndependent) {
  Paint p = PigmentSlab(1.5, 15, 0.2, 0.02, 0.2, SubstrateKind::kLambertian, 0.5);
  AddMirrorFlake(&p, 0.04, 10, 0.5, 15, 0.7);
  const auto q = Queries({45, 0}, {{30, 180}, {0, 0}});
  for (FlakeTreatment mode : {FlakeTreatment::kImplicit, FlakeTreatment::kExplicit}) {
    MonteCarloOptions o = SmallRun(mode, {450, 550, 650});
    o.min_paths = o.max_paths = 1 << 13;
    o.paths_per_batch = 256;
    o.threads = 1;
    const MonteCarloResult one = (*MonteCarloBrdf::Create(p, o))->Run(q);
    o.threads = 2;
    const MonteCarloResult two = (*MonteCarloBrdf::Create(p, o))->Run(q);
    o.threads = 5;
    const MonteCarloResult five = (*MonteCarloBrdf::Create(p, o))->Run(q);
    EXPECT_EQ(one.f, two.f);
    EXPECT_EQ(one.f, five.f);
    EXPECT_EQ(one.u, five.u);
    o.seed = 2;
    const MonteCarloResult other = (*MonteCarloBrdf::Create(p, o))->Run(q);
    EXPECT_NE(one.f, other.f);
  }
}

// Target-error mode stops at a deterministic round and reaches the target.
TEST(MonteCarloTest, StopsAtTargetError) {
  Paint p = PigmentSlab(1.5, 20, 0.5, 0.05, 0.3, SubstrateKind::kLambertian, 0.5);
  MonteCarloOptions o = SmallRun(FlakeTreatment::kImplicit);
  o.target_rel_error = 0.02;
  o.min_paths = 1 << 12;
  o.max_paths = 1 << 22;
  const auto q = Queries({45, 0}, {{30, 180}, {0, 0}});
  const MonteCarloResult a = (*MonteCarloBrdf::Create(p, o))->Run(q);
  ASSERT_TRUE(a.stats[0].reached_target);
  EXPECT_LE(a.stats[0].max_rel_error, 0.02);
  for (size_t i = 0; i < q.size(); ++i) EXPECT_LE(a.u[i], 0.02 * a.f[i] * 1.0001);
  o.threads = 1;
  const MonteCarloResult b = (*MonteCarloBrdf::Create(p, o))->Run(q);
  EXPECT_EQ(a.stats[0].paths, b.stats[0].paths);
  EXPECT_EQ(a.f, b.f);
}

// Vanishing flake concentration: the full model tends to the pigment-only paint.
TEST(MonteCarloTest, VanishingFlakesGivePigmentOnly) {
  Paint base = PigmentSlab(1.5, 15, 0.2, 0.02, 0.2, SubstrateKind::kLambertian, 0.5);
  Paint flaky = base;
  AddMirrorFlake(&flaky, 1e-7, 10, 0.5, 15, 0.9);
  const auto q = Queries({45, 0}, {{30, 180}, {0, 0}});
  MonteCarloOptions o = SmallRun(FlakeTreatment::kExplicit);
  o.min_paths = o.max_paths = 1 << 16;
  const MonteCarloResult a = (*MonteCarloBrdf::Create(base, o))->Run(q);
  const MonteCarloResult b = (*MonteCarloBrdf::Create(flaky, o))->Run(q);
  for (size_t i = 0; i < q.size(); ++i)
    ExpectAgree(b.f[i], b.u[i], a.f[i], a.u[i], 4, 0.002, std::to_string(i));
}

// Dilute small flakes: explicit discs and the implicit (independent-scattering) medium agree.
TEST(MonteCarloTest, DiluteExplicitFlakesMatchImplicit) {
  Paint p = PigmentSlab(1.5, 20, 0.05, 0.01, 0.2, SubstrateKind::kLambertian, 0.3);
  AddMirrorFlake(&p, 0.004, 8, 0.4, 10, 0.9);
  const auto q = Queries({45, 0}, {{45, 180}, {35, 180}, {0, 0}});
  MonteCarloOptions o = SmallRun(FlakeTreatment::kExplicit);
  o.cone_half_angle_deg = 3;
  o.min_paths = o.max_paths = 1 << 17;
  const MonteCarloResult e = (*MonteCarloBrdf::Create(p, o))->Run(q);
  o.flakes = FlakeTreatment::kImplicit;
  const MonteCarloResult i = (*MonteCarloBrdf::Create(p, o))->Run(q);
  for (size_t k = 0; k < q.size(); ++k)
    ExpectAgree(e.f[k], e.u[k], i.f[k], i.u[k], 4, 0.03, std::to_string(k));
}

// The explicit answer does not depend on the periodic cell once it is a few diameters wide.
TEST(MonteCarloTest, CellSizeIndependence) {
  Paint p = PigmentSlab(1.5, 15, 0.05, 0.01, 0.2, SubstrateKind::kLambertian, 0.3);
  AddMirrorFlake(&p, 0.05, 10, 0.5, 12, 0.8);
  const auto q = Queries({45, 0}, {{45, 180}, {30, 180}, {0, 0}});
  MonteCarloOptions o = SmallRun(FlakeTreatment::kExplicit);
  o.cone_half_angle_deg = 3;
  o.min_paths = o.max_paths = 1 << 16;
  o.cell_um = 40;
  const MonteCarloResult small = (*MonteCarloBrdf::Create(p, o))->Run(q);
  o.cell_um = 160;
  const MonteCarloResult large = (*MonteCarloBrdf::Create(p, o))->Run(q);
  for (size_t k = 0; k < q.size(); ++k) {
    ExpectAgree(small.f[k], small.u[k], large.f[k], large.u[k], 4, 0.01, std::to_string(k));
  }
}

TEST(MonteCarloTest, RejectsBadInput) {
  Paint p = PigmentSlab(1.5, 15, 0.05, 0.01, 0.2, SubstrateKind::kBlack);
  MonteCarloOptions o;
  o.cone_half_angle_deg = 0;
  auto m = MonteCarloBrdf::Create(p, o);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("cone"), std::string::npos);
  o = MonteCarloOptions();
  o.source_half_angle_deg = -1;
  m = MonteCarloBrdf::Create(p, o);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("source half-angle"), std::string::npos) << m.status().message();
  o = MonteCarloOptions();
  AddMirrorFlake(&p, 0.05, 10, 0, 12, 0.8);
  m = MonteCarloBrdf::Create(p, o);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("layers[0].flakes[0]"), std::string::npos) << m.status().message();
  Paint empty;
  EXPECT_FALSE(MonteCarloBrdf::Create(empty, MonteCarloOptions()).ok());
}

// The hard-core placement reaches every batch's realisation: deterministic whatever the thread count,
// different from the independent placement, timed, and never redrawn at this moderate concentration.
TEST(MonteCarloTest, NonOverlappingPlacementIsUsedAndReproducible) {
  Paint p = PigmentSlab(1.5, 20, 0.02, 0.005, 0.2, SubstrateKind::kLambertian, 0.3);
  AddMirrorFlake(&p, 0.05, 15, 0.3, 10, 0.9);
  const auto q = Queries({45, 0}, {{45, 180}, {30, 180}});
  MonteCarloOptions o = SmallRun(FlakeTreatment::kExplicit);
  o.min_paths = o.max_paths = 1 << 13;
  o.paths_per_batch = 256;
  o.placement = FlakePlacementMode::kNonOverlapping;
  o.threads = 1;
  const MonteCarloResult one = (*MonteCarloBrdf::Create(p, o))->Run(q);
  o.threads = 2;
  const MonteCarloResult two = (*MonteCarloBrdf::Create(p, o))->Run(q);
  EXPECT_EQ(one.f, two.f);
  EXPECT_EQ(one.u, two.u);
  EXPECT_EQ(one.stats[0].realisations, 32u);
  EXPECT_GT(one.stats[0].placement_seconds, 0);
  EXPECT_EQ(one.stats[0].placement_retries, 0u);
  o.placement = FlakePlacementMode::kIndependent;
  const MonteCarloResult independent = (*MonteCarloBrdf::Create(p, o))->Run(q);
  EXPECT_NE(one.f, independent.f);
  EXPECT_EQ(independent.stats[0].realisations, 32u);
}

TEST(MonteCarloTest, NonOverlappingRefusesUnreachableConcentration) {
  Paint p = PigmentSlab(1.5, 20, 0.02, 0.005, 0.2, SubstrateKind::kLambertian, 0.3);
  AddMirrorFlake(&p, 0.5, 50, 0.3, 60, 0.9);
  MonteCarloOptions o = SmallRun(FlakeTreatment::kExplicit);
  EXPECT_TRUE(MonteCarloBrdf::Create(p, o).ok());  // independent positions accept any concentration
  o.placement = FlakePlacementMode::kNonOverlapping;
  auto m = MonteCarloBrdf::Create(p, o);
  ASSERT_FALSE(m.ok());
  const std::string msg = m.status().message();
  EXPECT_NE(msg.find("layers[0]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("flake placement"), std::string::npos) << msg;
  EXPECT_NE(msg.find("reached pvc"), std::string::npos) << msg;
  // The implicit treatment has no positions: the placement is irrelevant there.
  o.flakes = FlakeTreatment::kImplicit;
  EXPECT_TRUE(MonteCarloBrdf::Create(p, o).ok());
  EXPECT_EQ(*FlakePlacementModeFromString("non-overlapping"), FlakePlacementMode::kNonOverlapping);
  EXPECT_EQ(ToString(*FlakePlacementModeFromString("independent")), std::string("independent"));
  auto bad = FlakePlacementModeFromString("hard-core");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("independent or non-overlapping"), std::string::npos);
}

}  // namespace
}  // namespace nacre
