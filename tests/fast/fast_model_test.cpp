// The fast paint model: invariants (reciprocity, energy, positivity), convergence, closed-form limits and
// the sharp/smooth split against a fine grid without it.
#include "model/fast/fast_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "base/geometry.h"

namespace nacre::fast {
namespace {

Pigment MakePigment(double pvc, double absorption, double scattering, double g) {
  Pigment p;
  p.pvc = pvc;
  p.g = g;
  p.absorption_per_um = PiecewiseLinearSpectrum::Constant(absorption);
  p.scattering_per_um = PiecewiseLinearSpectrum::Constant(scattering);
  return p;
}

Flake MirrorFlake(double pvc, double sigma_deg, double reflectance, double thickness_um = 0.5) {
  Flake f;
  f.kind = FlakeKind::kMirror;
  f.pvc = pvc;
  f.thickness_um = thickness_um;
  f.diameter_um = 15;
  f.orientation_sigma_deg = sigma_deg;
  f.reflectance = PiecewiseLinearSpectrum::Constant(reflectance);
  return f;
}

Flake PearlFlake(double pvc, double sigma_deg) {
  Flake f;
  f.kind = FlakeKind::kInterference;
  f.pvc = pvc;
  f.thickness_um = 0.5;
  f.diameter_um = 15;
  f.orientation_sigma_deg = sigma_deg;
  f.stack = {{"TiO2_rutile", 60}, {"mica", 350}, {"TiO2_rutile", 60}};
  return f;
}

Layer MakeLayer(double thickness_um, double n) {
  Layer l;
  l.thickness_um = thickness_um;
  l.binder.cauchy_a = n;
  return l;
}

// Two-layer pearl: clear coat over a pearl basecoat with a little absorbing pigment, on a grey substrate.
Paint TwoLayerPearl(double sigma_deg = 8) {
  Paint p;
  p.layers.push_back(MakeLayer(40, 1.5));
  Layer base = MakeLayer(15, 1.5);
  base.flakes.push_back(PearlFlake(0.08, sigma_deg));
  base.pigments.push_back(MakePigment(0.02, 2.0, 1.0, 0.3));
  p.layers.push_back(base);
  p.substrate.kind = SubstrateKind::kLambertian;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(0.3);
  return p;
}

FastModelOptions Options(int nw = 1) {
  FastModelOptions o;
  o.wavelengths =
      nw == 1 ? WavelengthGrid::Uniform(550, 550, 1) : WavelengthGrid::Uniform(400, 700, 300.0 / (nw - 1));
  return o;
}

std::unique_ptr<FastModel> Make(const Paint& p, const FastModelOptions& o) {
  auto m = FastModel::Create(p, o);
  EXPECT_TRUE(m.ok()) << m.status().message();
  return std::move(m).value();
}

double EvalOne(const FastModel& m, const Vector3& wi, const Vector3& wo) { return m.EvalSpectrum(wi, wo)[0]; }

Vector3 Dir(double theta_deg, double phi_deg) { return DirectionFromDeg({theta_deg, phi_deg}); }

// A random composition over realistic ranges (for reciprocity and positivity).
Paint RandomPaint(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Paint p;
  const int layers = 1 + static_cast<int>(u(rng) * 2.99);
  for (int L = 0; L < layers; ++L) {
    Layer l = MakeLayer(1 + 40 * u(rng), 1.3 + 0.4 * u(rng));
    if (u(rng) < 0.7)
      l.pigments.push_back(MakePigment(0.1 * u(rng), 3 * u(rng), 5 * u(rng), -0.5 + 1.4 * u(rng)));
    if (u(rng) < 0.6) l.flakes.push_back(MirrorFlake(0.1 * u(rng), 3 + 25 * u(rng), 0.5 + 0.5 * u(rng)));
    if (u(rng) < 0.3) {
      l.depth_profile.pvc_scale_top = 2 * u(rng);
      l.depth_profile.pvc_scale_bottom = 2 * u(rng);
    }
    p.layers.push_back(l);
  }
  const double k = u(rng);
  if (k < 0.3) {
    p.substrate.kind = SubstrateKind::kLambertian;
    p.substrate.albedo = PiecewiseLinearSpectrum::Constant(u(rng));
  } else if (k < 0.5) {
    p.substrate.kind = SubstrateKind::kBlack;
  } else if (k < 0.75) {
    p.substrate.kind = SubstrateKind::kConductor;
    p.substrate.material = "Al";
  } else {
    p.substrate.kind = SubstrateKind::kTransparent;
    p.substrate.n = 1 + u(rng);
  }
  return p;
}

TEST(FastModelTest, ReciprocityOverRandomCompositions) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  FastModelOptions o = Options();
  o.escape_nodes = 6;
  o.trapped_nodes = 3;
  double worst = 0;
  for (int c = 0; c < 25; ++c) {
    const Paint p = RandomPaint(rng);
    auto m = Make(p, o);
    for (int d = 0; d < 4; ++d) {
      const Vector3 wi = Dir(85 * u(rng), 360 * u(rng)), wo = Dir(85 * u(rng), 360 * u(rng));
      const double a = EvalOne(*m, wi, wo), b = EvalOne(*m, wo, wi);
      EXPECT_GE(a, 0);
      const double rel = std::abs(a - b) / std::max(1e-6, std::max(a, b));
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 1e-6) << "composition " << c << " f = " << a << " vs " << b;
    }
  }
  std::cout << "worst relative reciprocity error " << worst << "\n";
}

// White furnace: nothing absorbs anywhere, so everything that enters comes back out.
TEST(FastModelTest, WhiteFurnaceConservesEnergy) {
  Paint p;
  Layer top = MakeLayer(30, 1.5);
  top.pigments.push_back(MakePigment(0.2, 0.0, 2.0, 0.6));
  top.flakes.push_back(MirrorFlake(0.1, 10, 1.0));
  p.layers.push_back(top);
  Layer under = MakeLayer(10, 1.6);
  under.pigments.push_back(MakePigment(0.3, 0.0, 5.0, -0.3));
  p.layers.push_back(under);
  p.substrate.kind = SubstrateKind::kLambertian;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(1.0);
  auto m = Make(p, Options());
  for (double th : {0.0, 30.0, 60.0, 80.0, 89.9}) {
    const FastTotals t = m->Totals(Radians(th));
    EXPECT_NEAR(t.r_sci[0], 1.0, 1e-4) << th;
    EXPECT_NEAR(t.rd_sci[0], 1.0, 1e-4) << th;
    EXPECT_LE(t.r_sci[0], 1 + 1e-6);
  }
  // A transparent substrate: reflected + transmitted = 1.
  p.substrate.kind = SubstrateKind::kTransparent;
  p.substrate.n = 1.3;
  auto m2 = Make(p, Options());
  for (double th : {0.0, 45.0, 85.0}) {
    const FastTotals t = m2->Totals(Radians(th));
    EXPECT_NEAR(t.r_sci[0] + t.t[0], 1.0, 1e-4) << th;
    EXPECT_NEAR(t.rd_sci[0] + t.td[0], 1.0, 1e-4) << th;
  }
}

// The BRDF integrated over the hemisphere (by a fine midpoint rule) agrees with the grid's
// directional-hemispherical reflectance: Eval and Totals describe the same light.
TEST(FastModelTest, IntegratedBrdfMatchesTotals) {
  Paint p;
  Layer l = MakeLayer(20, 1.5);
  l.pigments.push_back(MakePigment(0.2, 0.5, 3.0, 0.4));
  p.layers.push_back(l);
  p.substrate.kind = SubstrateKind::kBlack;
  auto m = Make(p, Options());
  const Vector3 wi = Dir(30, 0);
  std::vector<SpectralBrdf::Query> q;
  const int nt = 24, np = 24;
  for (int a = 0; a < nt; ++a)
    for (int b = 0; b < np; ++b)
      q.push_back({wi, Dir(Degrees(std::acos(1 - (a + 0.5) / nt)), 360.0 * (b + 0.5) / np)});
  std::vector<double> f(q.size());
  m->EvalBatch(q, f, {});
  double rho = 0;
  for (size_t k = 0; k < q.size(); ++k) rho += f[k] * q[k].wo.z();
  rho *= 2 * kPi / (nt * np);  // cos(theta) d(omega) = mu d(mu) d(phi), midpoint rule in mu and phi
  const FastTotals t = m->Totals(Radians(30));
  EXPECT_NEAR(rho, t.r_sce[0], 0.01 * t.r_sce[0]);
}

// Single scattering by an optically thin layer of mirror flakes over a black substrate, against the
// closed form f = T_F(i) T_F(o) c rho D(h) d / (4 n^2 mu_i' mu_o') with D normalised independently.
TEST(FastModelTest, ThinFlakeLayerMatchesClosedForm) {
  const double n = 1.5, pvc = 0.05, t_um = 0.5, d_um = 0.02, rho = 0.8, sigma_deg = 12;
  Paint p;
  Layer l = MakeLayer(d_um, n);
  l.flakes.push_back(MirrorFlake(pvc, sigma_deg, rho, t_um));
  p.layers.push_back(l);
  p.substrate.kind = SubstrateKind::kBlack;
  auto m = Make(p, Options());
  // Normalisation of D by Simpson's rule on [0, pi/2].
  const double s = Radians(sigma_deg);
  double z = 0;
  const int K = 20000;
  for (int k = 0; k <= K; ++k) {
    const double th = 0.5 * kPi * k / K;
    const double w = (k == 0 || k == K) ? 1 : (k % 2 ? 4 : 2);
    z += w * std::exp(-th * th / (2 * s * s)) * std::sin(th);
  }
  z *= 2 * kPi * (0.5 * kPi / K) / 3;
  auto fresnel_t = [&](double mu) {
    const double ct = std::sqrt(1 - (1 - mu * mu) / (n * n));
    const double rs = (mu - n * ct) / (mu + n * ct), rp = (n * mu - ct) / (n * mu + ct);
    return 1 - 0.5 * (rs * rs + rp * rp);
  };
  const double c = pvc / t_um;
  for (auto [ti, to, po] :
       {std::tuple{45.0, 30.0, 180.0}, {20.0, 25.0, 170.0}, {60.0, 50.0, 185.0}, {10.0, 0.0, 0.0}}) {
    const Vector3 wi = Dir(ti, 0), wo = Dir(to, po);
    const Vector3 pin(-wi.x() / n, -wi.y() / n,
                      -std::sqrt(1 - (wi.x() * wi.x() + wi.y() * wi.y()) / (n * n)));
    const Vector3 pout(wo.x() / n, wo.y() / n, std::sqrt(1 - (wo.x() * wo.x() + wo.y() * wo.y()) / (n * n)));
    const Vector3 h = (pout - pin).normalized();
    const double th = std::acos(h.z());
    const double D = std::exp(-th * th / (2 * s * s)) / z;
    const double expect =
        fresnel_t(wi.z()) * fresnel_t(wo.z()) * c * rho * D * d_um / (4 * n * n * -pin.z() * pout.z());
    const double got = EvalOne(*m, wi, wo);
    EXPECT_NEAR(got, expect, 0.01 * expect) << ti << " " << to << " " << po;
  }
}

// A thick absorbing layer hides its substrate.
TEST(FastModelTest, ThickLayerHidesSubstrate) {
  Paint p;
  Layer l = MakeLayer(2000, 1.5);
  l.pigments.push_back(MakePigment(0.2, 0.5, 4.0, 0.5));
  l.flakes.push_back(MirrorFlake(0.05, 15, 0.9));
  p.layers.push_back(l);
  p.substrate.kind = SubstrateKind::kBlack;
  auto black = Make(p, Options());
  p.substrate.kind = SubstrateKind::kLambertian;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(1.0);
  auto white = Make(p, Options());
  for (auto [ti, to, po] : {std::tuple{45.0, 30.0, 180.0}, {10.0, 70.0, 90.0}}) {
    const double a = EvalOne(*black, Dir(ti, 0), Dir(to, po)), b = EvalOne(*white, Dir(ti, 0), Dir(to, po));
    EXPECT_GT(a, 0);
    EXPECT_NEAR(a, b, 1e-9 * a);
  }
}

// A depth profile scales every concentration of its layer alike, so the layer depends on depth only through
// its optical depth (docs/model.md §1): cut into 16 sublayers at their mid-depth concentrations (the general
// multi-sublayer solve), a profile and its reverse give the same BRDF as the uniform layer at the mean
// scale, which is what the model solves by default. Measured: equal to 7e-15 (every sublayer here is solved
// exactly in depth; a doubled one would add its start's error).
TEST(FastModelTest, DepthProfileActsThroughOpticalDepthOnly) {
  Paint p;
  p.layers.push_back(MakeLayer(30, 1.5));
  Layer base = MakeLayer(20, 1.5);
  base.flakes.push_back(MirrorFlake(0.03, 12, 0.9, 0.3));
  base.pigments.push_back(MakePigment(0.02, 1.5, 2.0, 0.4));
  p.layers.push_back(base);
  p.substrate.kind = SubstrateKind::kLambertian;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(0.3);
  Paint uniform = p, settled = p, floated = p;
  uniform.layers[1].depth_profile = {0.9, 0.9};
  settled.layers[1].depth_profile = {0.3, 1.5};
  floated.layers[1].depth_profile = {1.5, 0.3};
  // A property of the transfer equation, whose paths are independent: with correlated paths the shared
  // flakes near the top count for more than those below, and the depth profile matters.
  FastModelOptions independent = Options();
  independent.correlated_paths = false;
  FastModelOptions cut = independent;
  cut.profile_sublayers = 16;
  auto m_uniform = Make(uniform, independent);
  auto m_settled = Make(settled, independent);
  auto m_settled_cut = Make(settled, cut);
  auto m_floated_cut = Make(floated, cut);
  // Everything in the upper part of the layer (1.8 at the top to 0 at the bottom, mean 0.9).
  Paint top = p;
  top.layers[1].depth_profile = {1.8, 0.0};
  auto m_top = Make(top, cut);
  double worst = 0, top_diff = 0;
  for (auto [ti, to, po] :
       {std::tuple{45.0, 60.0, 180.0}, {45.0, 20.0, 180.0}, {45.0, 65.0, 0.0}, {10.0, 70.0, 90.0}}) {
    const Vector3 wi = Dir(ti, 0), wo = Dir(to, po);
    const double ref = EvalOne(*m_uniform, wi, wo);
    ASSERT_GT(ref, 0);
    for (const FastModel* m : {m_settled.get(), m_settled_cut.get(), m_floated_cut.get()})
      worst = std::max(worst, std::abs(EvalOne(*m, wi, wo) - ref) / ref);
    top_diff = std::max(top_diff, std::abs(EvalOne(*m_top, wi, wo) - ref) / ref);
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(top_diff, 1e-9);
  // A different mean scale (another optical depth) is another paint: the comparison can fail.
  Paint thicker = p;
  thicker.layers[1].depth_profile = {0.9, 1.3};
  auto m_thicker = Make(thicker, cut);
  EXPECT_GT(std::abs(EvalOne(*m_thicker, Dir(45, 0), Dir(60, 180)) -
                     EvalOne(*m_uniform, Dir(45, 0), Dir(60, 180))) /
                EvalOne(*m_uniform, Dir(45, 0), Dir(60, 180)),
            1e-3);
}

// An isotropic layer (g = 0 pigments only) has no kernel of order m >= 1, so for those orders the model only
// attenuates through it instead of solving it; with g = 1e-7 it is solved at every order. Under a pearl
// layer, whose orders m >= 1 pass through it to the substrate and back, the two agree to O(g).
TEST(FastModelTest, IsotropicLayerOnlyAttenuatesAboveOrderZero) {
  Paint p;
  p.layers.push_back(MakeLayer(30, 1.5));
  Layer pearl = MakeLayer(20, 1.5);
  pearl.flakes.push_back(PearlFlake(0.04, 6));
  p.layers.push_back(pearl);
  Layer base = MakeLayer(10, 1.5);
  base.pigments.push_back(MakePigment(0.04, 0.5, 1.0, 0.0));
  p.layers.push_back(base);
  p.substrate.kind =
      SubstrateKind::kConductor;  // a mirror below: the orders m >= 1 come back through the base
  p.substrate.material = "Al";
  Paint q = p;
  q.layers[2].pigments[0].g = 1e-7;
  auto iso = Make(p, Options()), solved = Make(q, Options());
  double worst = 0;
  for (auto [ti, to, po] :
       {std::tuple{45.0, 30.0, 180.0}, {45.0, 60.0, 180.0}, {45.0, 65.0, 0.0}, {20.0, 50.0, 90.0}}) {
    const double a = EvalOne(*iso, Dir(ti, 0), Dir(to, po)), b = EvalOne(*solved, Dir(ti, 0), Dir(to, po));
    ASSERT_GT(b, 0);
    worst = std::max(worst, std::abs(a - b) / b);
  }
  EXPECT_LT(worst, 1e-6);
}

// The split into exact single scattering and a grid remainder is consistent: with every kernel scaled by s
// (the extinction kept), the single scattering is s times that at s = 1 and the remainder, light scattered at
// least twice, is O(s^2). An inconsistent subtraction (the grid's own single scattering not matching what is
// added exactly) would leave an O(s) term in the remainder. Specular substrate, so that no event but the
// layer's scattering is diffuse.
TEST(FastModelTest, RemainderIsSecondOrderInTheScattering) {
  Paint p = TwoLayerPearl();
  p.substrate.kind = SubstrateKind::kConductor;
  p.substrate.material = "Al";
  auto parts = [&](double s, std::vector<double>* single, std::vector<double>* rest) {
    FastModelOptions o = Options();
    o.scattering_scale = s;
    o.fourier_tolerance = 1e-10;  // relative to the largest term, which is single scattering, O(s)
    std::vector<SpectralBrdf::Query> q;
    for (auto [ti, to, po] :
         {std::tuple{45.0, 30.0, 180.0}, {45.0, 60.0, 180.0}, {45.0, 20.0, 0.0}, {30.0, 50.0, 100.0}})
      q.push_back({Dir(ti, 0), Dir(to, po)});
    single->assign(q.size(), 0);
    rest->assign(q.size(), 0);
    Make(p, o)->EvalParts(q, *single, *rest);
  };
  std::vector<double> s1, r1, s2, r2, s0, r0;
  parts(1e-3, &s1, &r1);
  parts(2e-3, &s2, &r2);
  parts(1.0, &s0, &r0);
  for (size_t i = 0; i < s1.size(); ++i) {
    ASSERT_GT(s1[i], 0);
    ASSERT_GT(r1[i], 0);
    EXPECT_NEAR(s2[i] / s1[i], 2.0, 1e-9) << "geometry " << i;
    EXPECT_NEAR(s1[i] / s0[i], 1e-3, 1e-12) << "geometry " << i;
    EXPECT_NEAR(r2[i] / r1[i], 4.0, 0.05) << "geometry " << i;
    EXPECT_LT(r1[i] / s1[i], 1e-2) << "geometry " << i;
  }
}

// Refining the quadrature, the Fourier tolerance and the initial sublayer converges.
TEST(FastModelTest, ConvergesUnderRefinement) {
  const Paint p = TwoLayerPearl(10);
  auto eval = [&](int nodes, double tol, double tau0) {
    FastModelOptions o = Options();
    o.escape_nodes = nodes;
    o.trapped_nodes = nodes / 2;
    o.fourier_tolerance = tol;
    o.sublayer_optical_depth = tau0;
    auto m = Make(p, o);
    std::vector<double> v;
    for (const auto& g : AstmE2194Geometries())
      v.push_back(EvalOne(*m, DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)));
    return v;
  };
  const auto ref = eval(24, 1e-6, 1.0 / 4096);
  auto err = [&](const std::vector<double>& v) {
    double e = 0;
    for (size_t i = 0; i < v.size(); ++i) e = std::max(e, std::abs(v[i] - ref[i]) / ref[i]);
    return e;
  };
  const double e8 = err(eval(8, 1e-4, 1.0 / 512)), e16 = err(eval(16, 1e-5, 1.0 / 2048));
  std::cout << "max relative error vs 24 nodes: 8 nodes " << e8 << ", 16 nodes " << e16 << "\n";
  EXPECT_LT(e16, e8 + 1e-12);
  EXPECT_LT(e8, 0.01);
  EXPECT_LT(e16, 0.002);
}

// The sharp/smooth split adds up to the whole: the split model with its default coarse grid against
// the same paint solved on a fine grid with the real lobes and no split.
// The grid holds the real flake lobes. Widening them on a coarse grid (the default until 2026-12-14, to
// 60° / escape_nodes = 5° on 12 nodes) made the multiply scattered remainder trap too much light by total
// internal reflection: a metallic coat over a grey primer with sigma = 3° read 2-4x too bright away from
// the specular direction (against the implicit-flake Monte Carlo, docs/model-accuracy.md). The default
// must agree with an explicitly fine grid (32 nodes), and the widened one must not (so that this test can
// fail). Lobes narrower than 30° / escape_nodes refine the escape cone to ceil(30° / sigma) nodes.
TEST(FastModelTest, NarrowLobesAreHeldByTheGrid) {
  Paint p;
  Layer coat = MakeLayer(20, 1.5);
  coat.flakes.push_back(MirrorFlake(0.05, 3, 0.9, 0.3));
  p.layers.push_back(coat);
  p.substrate.kind = SubstrateKind::kLambertian;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(0.3);
  auto def = Make(p, Options());
  EXPECT_EQ(def->options().escape_nodes, 10);  // 30° / 3°
  EXPECT_EQ(def->options().trapped_nodes, 8);  // the default: the refinement is in the escape cone
  FastModelOptions fine = Options();
  fine.escape_nodes = 32;
  fine.trapped_nodes = 16;
  auto reference = Make(p, fine);
  FastModelOptions widened = Options();
  widened.escape_nodes = 12;
  widened.grid_min_sigma_deg = 5;  // the former default: 60° / 12 nodes
  auto coarse = Make(p, widened);
  double worst_widened = 0;
  for (const auto& g : AstmE2194Geometries()) {
    const Vector3 wi = DirectionFromDeg(g.geometry.in), wo = DirectionFromDeg(g.geometry.out);
    const double ref = EvalOne(*reference, wi, wo);
    EXPECT_NEAR(EvalOne(*def, wi, wo), ref, 0.01 * ref) << "aspecular " << g.aspecular_deg;
    worst_widened = std::max(worst_widened, std::abs(EvalOne(*coarse, wi, wo) - ref) / ref);
  }
  EXPECT_GT(worst_widened, 0.5);

  // Narrower lobes refine the grid; a fit keeps the start composition's grid for every composition it
  // tries.
  Paint narrow = p;
  narrow.layers[0].flakes[0].orientation_sigma_deg = 1.5;
  EXPECT_EQ(Make(narrow, Options())->options().escape_nodes, 20);
  EXPECT_EQ(Make(narrow, Options())->options().trapped_nodes, 8);
  const FastModelOptions fixed = FixedGridFor(narrow, Options());
  EXPECT_EQ(fixed.escape_nodes, 20);
  EXPECT_FALSE(fixed.refine_for_narrow_lobes);
  Paint narrower = narrow;
  narrower.layers[0].flakes[0].orientation_sigma_deg = 1.45;  // would refine to ceil(20.7) = 21 nodes
  EXPECT_EQ(Make(narrower, fixed)->options().escape_nodes, 20);
  EXPECT_EQ(Make(narrower, Options())->options().escape_nodes, 21);
  narrower.layers[0].flakes[0].orientation_sigma_deg = 0.5;  // capped at max_auto_escape_nodes
  EXPECT_EQ(Make(narrower, Options())->options().escape_nodes, 40);
}

// A fit's model must be smooth in the composition (docs/fit.md, "Derivatives"). Two things in the model
// are integers chosen per composition, and FixedGridFor fixes both at the start composition's choice.
// The cuts of the direction grid: the clear coat and the base coat of TwoLayerPearl share the index 1.5,
// one cut; as the clear coat's index parts from it, a per-composition grid gains a cut and a segment of
// trapped nodes, and the values jump. The fixed grid keeps one cut and the values stay smooth.
TEST(FastModelTest, FixedGridIsSmoothWhereTwoIndicesPart) {
  const Paint p = TwoLayerPearl();
  std::vector<Geometry> geos;  // also fix the Fourier orders, as a fit does, so that only the cuts can jump
  for (const auto& g : AstmE2194Geometries()) geos.push_back(g.geometry);
  const FastModelOptions fixed = FixedGridFor(p, Options(), geos);
  ASSERT_EQ(fixed.grid_cut_layers.size(), p.layers.size() + 1);
  EXPECT_FALSE(fixed.grid_cut_layers[0]);  // 1.5: the base coat's, the largest scattering index
  const double h = 1e-5;
  auto second_difference = [&](const FastModelOptions& o, const Vector3& wi, const Vector3& wo) {
    double f[3];
    for (int k = 0; k < 3; ++k) {
      Paint q = p;
      q.layers[0].binder.cauchy_a = 1.5 + (k - 1) * h;
      f[k] = EvalOne(*Make(q, o), wi, wo);
    }
    return std::abs(f[0] - 2 * f[1] + f[2]) / f[1];
  };
  double worst_fixed = 0, worst_free = 0;
  for (const auto& g : AstmE2194Geometries()) {
    const Vector3 wi = DirectionFromDeg(g.geometry.in), wo = DirectionFromDeg(g.geometry.out);
    worst_fixed = std::max(worst_fixed, second_difference(fixed, wi, wo));
    worst_free = std::max(worst_free, second_difference(Options(), wi, wo));
  }
  // Smooth: f'' h^2 with h = 1e-5 is ~1e-10 of f (measured 6e-11); the per-composition grid jumps by 6e-4.
  EXPECT_LT(worst_fixed, 1e-8);
  EXPECT_GT(worst_free, 1e-6);

  // At the start composition, asked for the geometries it was fixed for (the counts belong to that
  // request), the fixed model is the start's own: the same values to the last bit.
  std::vector<SpectralBrdf::Query> queries;
  for (const Geometry& g : geos) queries.push_back({DirectionFromDeg(g.in), DirectionFromDeg(g.out)});
  std::vector<double> f_fixed(queries.size()), f_free(queries.size());
  Make(p, fixed)->EvalBatch(queries, f_fixed, {});
  Make(p, Options())->EvalBatch(queries, f_free, {});
  for (size_t q = 0; q < queries.size(); ++q) EXPECT_EQ(f_fixed[q], f_free[q]) << "geometry " << q;
}

// The Fourier orders: the series stops where two orders change no requested value by more than the
// tolerance, so the count moves with the composition (by one order where it does, a jump of up to the
// tolerance). Given the geometries, FixedGridFor fixes the start's count for every composition.
TEST(FastModelTest, FixedOrdersAreTheStartsAtEveryComposition) {
  const Paint p = TwoLayerPearl();
  const FastModelOptions o = Options(4);
  std::vector<Geometry> geos;
  for (const auto& g : AstmE2194Geometries()) geos.push_back(g.geometry);
  std::vector<SpectralBrdf::Query> queries;
  for (const Geometry& g : geos) queries.push_back({DirectionFromDeg(g.in), DirectionFromDeg(g.out)});
  std::vector<double> f(queries.size() * o.wavelengths.size());
  auto counts = [&](const Paint& q, const FastModelOptions& opt) {
    auto m = Make(q, opt);
    m->EvalBatch(queries, f, {});
    return m->last_fourier_orders_by_wavelength();
  };
  const std::vector<int> start = counts(p, o);
  ASSERT_EQ(start.size(), o.wavelengths.size());
  const FastModelOptions fixed = FixedGridFor(p, o, geos);
  EXPECT_EQ(fixed.fourier_orders, start);
  EXPECT_TRUE(FixedGridFor(p, o).fourier_orders.empty());  // no geometries: adaptive
  bool adaptive_moves = false;
  for (double sigma : {4.0, 6.0, 12.0, 20.0}) {
    Paint q = p;
    q.layers[1].flakes[0].orientation_sigma_deg = sigma;
    EXPECT_EQ(counts(q, fixed), start) << "sigma " << sigma;
    adaptive_moves = adaptive_moves || counts(q, o) != start;
  }
  EXPECT_TRUE(adaptive_moves);  // else this test would not see the difference

  FastModelOptions bad = o;
  bad.fourier_orders = {3, 3};  // not one per wavelength
  EXPECT_FALSE(FastModel::Create(p, bad).ok());
  bad.fourier_orders = {3, 3, 3, bad.max_fourier_orders + 1};
  EXPECT_FALSE(FastModel::Create(p, bad).ok());
}

TEST(FastModelTest, SplitMatchesFineGridWithoutSplit) {
  const Paint p = TwoLayerPearl(12);
  FastModelOptions fine = Options();
  fine.exact_single_scattering = false;
  fine.escape_nodes = 24;
  fine.trapped_nodes = 8;
  fine.max_fourier_orders = 160;
  fine.azimuth_samples = 512;
  fine.fourier_tolerance = 1e-6;
  auto ref = Make(p, fine);
  FastModelOptions split = Options();
  split.correlated_paths = false;  // the grid alone has independent paths
  auto fast = Make(p, split);
  for (const auto& g : AstmE2194Geometries()) {
    const Vector3 wi = DirectionFromDeg(g.geometry.in), wo = DirectionFromDeg(g.geometry.out);
    const double a = EvalOne(*fast, wi, wo), b = EvalOne(*ref, wi, wo);
    EXPECT_NEAR(a, b, 0.02 * b) << "aspecular " << g.aspecular_deg;
  }
}

// The rendering table holds, at every (theta_in, theta_out, phi_out) of its axes, what Eval gives there
// alone (a separate model, so nothing is shared with the table's solve), in the documented layout, and is
// reciprocal on its own axes (theta_in and theta_out are the same list).
TEST(FastModelTest, TableMatchesEval) {
  const Paint p = TwoLayerPearl();
  // The Fourier series stops on the values each solve is asked for, so a table and a single query differ
  // by up to about the tolerance; a tight one makes that negligible.
  FastModelOptions o = Options(3);
  o.fourier_tolerance = 1e-8;
  o.max_fourier_orders = 64;
  auto m = Make(p, o);
  const int nt = 5, np = 8, nw = 3;
  const FastTable table = m->BuildTable(nt, np);
  ASSERT_EQ(table.theta_deg.size(), static_cast<size_t>(nt));
  ASSERT_EQ(table.phi_deg.size(), static_cast<size_t>(np));
  ASSERT_EQ(table.f.size(), static_cast<size_t>(nt * nt * np * nw));
  EXPECT_EQ(table.theta_deg.front(), 0);
  EXPECT_LT(table.theta_deg.back(), 90);
  auto single = Make(p, o);
  auto at = [&](int a, int b, int c, int l) {
    return table.f[((static_cast<size_t>(a) * nt + b) * np + c) * nw + l];
  };
  for (int a = 0; a < nt; ++a)
    for (int b = 0; b < nt; ++b)
      for (int c = 0; c < np; c += 3) {
        const auto f = single->EvalSpectrum(DirectionFromDeg({table.theta_deg[a], 0}),
                                            DirectionFromDeg({table.theta_deg[b], table.phi_deg[c]}));
        for (int l = 0; l < nw; ++l) {
          EXPECT_GE(at(a, b, c, l), 0);
          EXPECT_NEAR(at(a, b, c, l), f[l], 1e-6 * std::max(f[l], 1e-3))
              << a << " " << b << " " << c << " " << l;
          // Reciprocity on the table's own axes: (a, 0) -> (b, phi) equals (b, 0) -> (a, -phi).
          const int mirror = (np - c) % np;
          EXPECT_NEAR(at(a, b, c, l), at(b, a, mirror, l), 1e-4 * std::max(at(a, b, c, l), 1e-3))
              << a << " " << b << " " << c;
        }
      }
}

TEST(FastModelTest, BatchEqualsSingleAndIsThreadIndependent) {
  const Paint p = TwoLayerPearl();
  FastModelOptions o = Options(7);
  auto m1 = Make(p, o);
  o.threads = 3;
  auto m3 = Make(p, o);
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries())
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  std::vector<double> f1(q.size() * 7), f3(q.size() * 7);
  m1->EvalBatch(q, f1, {});
  m3->EvalBatch(q, f3, {});
  for (size_t i = 0; i < f1.size(); ++i) EXPECT_EQ(f1[i], f3[i]);
  // A repeated single query reuses the batch's solve and gives the same numbers.
  const auto single = m1->EvalSpectrum(q[2].wi, q[2].wo);
  for (int l = 0; l < 7; ++l) EXPECT_EQ(single[l], f1[2 * 7 + l]);
}

TEST(FastModelTest, TableIsThreadIndependent) {
  // A table's queries are evaluated on the worker threads too (6 x 6 x 12 = 432 of them, beyond the 64
  // per worker below which they stay on the calling thread); every entry must be the one-thread value.
  const Paint p = TwoLayerPearl();
  FastModelOptions o = Options(5);
  const FastTable t1 = Make(p, o)->BuildTable(6, 12);
  o.threads = 3;
  const FastTable t3 = Make(p, o)->BuildTable(6, 12);
  ASSERT_EQ(t1.f.size(), t3.f.size());
  ASSERT_EQ(t1.f.size(), static_cast<size_t>(6 * 6 * 12 * 5));
  for (size_t i = 0; i < t1.f.size(); ++i) ASSERT_EQ(t1.f[i], t3.f[i]) << i;
}

// Random directions over the hemisphere (incidence and viewing), a fixed seed.
std::vector<SpectralBrdf::Query> RandomQueries(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SpectralBrdf::Query> q;
  for (int i = 0; i < n; ++i)
    q.push_back(
        {Dir(Degrees(std::acos(u(rng))), 360 * u(rng)), Dir(Degrees(std::acos(u(rng))), 360 * u(rng))});
  return q;
}

// A metallic coat: narrow mirror-flake lobes (the remainder's sharpest features) over a black substrate.
Paint Metallic() {
  Paint p;
  p.layers.push_back(MakeLayer(30, 1.5));
  Layer base = MakeLayer(15, 1.5);
  base.flakes.push_back(MirrorFlake(0.05, 3, 0.9));
  base.pigments.push_back(MakePigment(0.01, 1.0, 0.5, 0.2));
  p.layers.push_back(base);
  p.substrate.kind = SubstrateKind::kBlack;
  return p;
}

// A batch with more distinct polar angles than max_exact_polar_angles takes its remainder from one solve on
// polar nodes, interpolated in both polar angles, and its single scattering at each direction: it agrees
// with the same directions solved one by one as nodes of their own solves (the only way before).
TEST(FastModelTest, ManyDirectionsAgreeWithTheirOwnNodes) {
  const std::vector<SpectralBrdf::Query> q = RandomQueries(50, 11);
  // A flake medium with the weakest top interface that still takes the polar nodes (binder index 1.1).
  Paint bare;
  bare.layers.push_back(MakeLayer(20, 1.1));
  bare.layers[0].flakes.push_back(PearlFlake(0.2, 15));
  bare.substrate.kind = SubstrateKind::kBlack;
  for (const Paint& p : {TwoLayerPearl(8), Metallic(), bare}) {
    FastModelOptions o = Options(3);
    auto batch = Make(p, o);
    const size_t nw = 3;
    std::vector<double> f(q.size() * nw), one(q.size() * nw);
    batch->EvalBatch(q, f, {});
    auto single = Make(p, o);
    for (size_t i = 0; i < q.size(); ++i)
      single->EvalBatch(std::span<const SpectralBrdf::Query>(&q[i], 1), std::span<double>(&one[i * nw], nw),
                        {});
    double fmax = 0, worst = 0;
    for (double v : one) fmax = std::max(fmax, v);
    for (size_t i = 0; i < f.size(); ++i) {
      EXPECT_GE(f[i], 0);
      worst = std::max(worst, std::abs(f[i] - one[i]) / std::max(one[i], 1e-3 * fmax));
    }
    std::cout << "polar nodes against each direction's own solve: max relative difference " << worst << "\n";
    // Measured: 1.7e-4 (pearl), 8.2e-4 (metallic, sigma 3°), 3.7e-4 (index 1.1). The metallic's does
    // not move with the number of polar nodes (8.3e-4 at 20, 24 and 32): it is the Fourier series stopping
    // on each node pair's own value where a single direction's solve stops on its one value.
    EXPECT_LT(worst, 2e-3);
  }
}

// Without a top interface the remainder is singular at grazing and cannot be interpolated: a batch of
// many directions is then solved at its own directions, exactly as with polar_nodes = 0.
TEST(FastModelTest, ManyDirectionsWithoutAnInterfaceAreSolvedAtTheirOwnNodes) {
  Paint bare;
  bare.layers.push_back(MakeLayer(20, 1.0));
  bare.layers[0].flakes.push_back(PearlFlake(0.2, 15));
  bare.substrate.kind = SubstrateKind::kBlack;
  const std::vector<SpectralBrdf::Query> q = RandomQueries(20, 3);  // 40 polar angles
  FastModelOptions o = Options(1);
  std::vector<double> f(q.size()), g(q.size());
  Make(bare, o)->EvalBatch(q, f, {});
  o.polar_nodes = 0;
  Make(bare, o)->EvalBatch(q, g, {});
  for (size_t i = 0; i < q.size(); ++i) EXPECT_EQ(f[i], g[i]) << i;
}

// The polar-node path keeps reciprocity (the same nodes serve incidence and viewing, the interpolation is
// the same in both angles), positivity, and thread independence.
TEST(FastModelTest, ManyDirectionsAreReciprocalAndThreadIndependent) {
  std::vector<SpectralBrdf::Query> q = RandomQueries(30, 5);
  const size_t n = q.size();
  for (size_t i = 0; i < n; ++i) q.push_back({q[i].wo, q[i].wi});
  FastModelOptions o = Options(2);
  const Paint p = TwoLayerPearl(6);
  auto m = Make(p, o);
  std::vector<double> f(q.size() * 2);
  m->EvalBatch(q, f, {});
  for (size_t i = 0; i < n * 2; ++i) {
    const double a = f[i], b = f[n * 2 + i];
    EXPECT_GT(a, 0);
    EXPECT_LT(std::abs(a - b), 1e-6 * std::max(a, b)) << "query " << i / 2;
  }
  o.threads = 3;
  auto m3 = Make(p, o);
  std::vector<double> f3(f.size());
  m3->EvalBatch(q, f3, {});
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(f[i], f3[i]);
}

TEST(FastModelTest, RejectsBadCompositions) {
  Paint p;
  EXPECT_FALSE(FastModel::Create(p, Options()).ok());
  p.layers.push_back(MakeLayer(10, 1.5));
  p.layers[0].flakes.push_back(MirrorFlake(0.1, 0, 0.9));
  auto m = FastModel::Create(p, Options());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("orientation_sigma_deg"), std::string::npos);
  FastModelOptions o = Options();
  o.escape_nodes = 0;
  p.layers[0].flakes.clear();
  EXPECT_FALSE(FastModel::Create(p, o).ok());
}

}  // namespace
}  // namespace nacre::fast
