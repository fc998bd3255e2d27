// The implicit-flake Monte Carlo and the fast (adding-doubling) model carry the same physics, so they
// must agree within 3 standard errors + 0.5 % at every geometry tested: an independent check of the
// fast solver's numerics (quadrature, Fourier truncation, doubling, the sharp/smooth split). The fast
// model is averaged over the same detector cone as the Monte Carlo estimate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "tests/full/fast_comparison.h"
#include "tests/full/test_paints.h"
#include "tests/sanitized.h"

namespace nacre {
namespace {

struct Case {
  std::string name;
  Paint paint;
};

std::vector<Case> Cases() {
  using testing::AddMirrorFlake;
  using testing::PigmentSlab;
  std::vector<Case> cases;
  cases.push_back({"pigment slab", PigmentSlab(1.5, 20, 0.3, 0.03, 0.4, SubstrateKind::kLambertian, 0.6)});
  Paint metallic = PigmentSlab(1.5, 15, 0.02, 0.01, 0.2, SubstrateKind::kLambertian, 0.3);
  AddMirrorFlake(&metallic, 0.03, 15, 0.4, 12, 0.8);
  cases.push_back({"mirror flakes", metallic});
  auto file = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/silver_metallic.json");
  if (file.ok()) cases.push_back({"silver_metallic.json", *file});
  return cases;
}

// Runs both models on `paint` at `wl` and expects every value to agree within 3 u + 0.5 %.
void ExpectAgreement(const std::string& name, const Paint& paint, const std::vector<double>& wl,
                     const std::vector<SpectralBrdf::Query>& q, uint64_t max_paths, double sigmas = 3,
                     double max_chi2_per_value = 0) {
  const double cone_deg = 2;
  auto fast_or = testing::FastOverCone(paint, wl, q, cone_deg, 4, 1, /*correlated_paths=*/false);
  ASSERT_TRUE(fast_or.ok()) << name << ": " << fast_or.status().message();
  const std::vector<double>& f_fast = *fast_or;

  MonteCarloOptions mo;
  mo.flakes = FlakeTreatment::kImplicit;
  mo.wavelengths_nm = wl;
  mo.cone_half_angle_deg = cone_deg;
  mo.target_rel_error = 0.01;
  mo.min_paths = 1 << 15;
  mo.max_paths = max_paths;
#ifdef NACRE_SANITIZED
  // Under the sanitizers the same code runs on 4096 paths (the agreement itself, at up to 1e6 paths, took
  // 266 s of the CI's sanitizer pass): too few for the statistics, so only the values' sanity is judged.
  mo.min_paths = mo.max_paths = 1 << 12;
#endif
  auto mc = MonteCarloBrdf::Create(paint, mo);
  ASSERT_TRUE(mc.ok()) << mc.status().message();
  const MonteCarloResult r = (*mc)->Run(q);
  ASSERT_EQ(r.f.size(), f_fast.size()) << name;
#ifdef NACRE_SANITIZED
  for (size_t k = 0; k < r.f.size(); ++k) {
    EXPECT_TRUE(std::isfinite(r.f[k]) && r.f[k] >= 0 && std::isfinite(r.u[k]) && r.u[k] >= 0)
        << name << " value " << k << ": mc " << r.f[k] << " +- " << r.u[k];
    EXPECT_TRUE(std::isfinite(f_fast[k]) && f_fast[k] >= 0)
        << name << " value " << k << ": fast " << f_fast[k];
  }
  return;
#endif
  double chi2 = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    for (size_t l = 0; l < wl.size(); ++l) {
      const size_t k = i * wl.size() + l;
      const double tol = sigmas * r.u[k] + 0.005 * std::abs(f_fast[k]);
      EXPECT_NEAR(r.f[k], f_fast[k], tol)
          << name << " query " << i << " lambda " << wl[l] << ": mc " << r.f[k] << " +- " << r.u[k];
      const double z = (r.f[k] - f_fast[k]) / std::hypot(r.u[k], 0.005 * f_fast[k] / 3);
      chi2 += z * z;
    }
  }
  const double n = static_cast<double>(q.size() * wl.size());
  std::printf("%s: chi2 / n = %.2f over %zu values\n", name.c_str(), chi2 / n, q.size() * wl.size());
  if (max_chi2_per_value > 0) {
    EXPECT_LT(chi2 / n, max_chi2_per_value) << name;
  }
}

TEST(FastAgreementTest, ImplicitMonteCarloMatchesFastModel) {
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries()) {
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  }
  q.push_back({DirectionFromDeg({20, 0}), DirectionFromDeg({50, 90})});
  for (const Case& c : Cases()) ExpectAgreement(c.name, c.paint, {450, 550, 650}, q, 1 << 18);
}

// A dense, strongly coloured flake medium traced over many wavelengths at once: pearl flakes at pvc 20 %
// (flake optical depth ~9), no interfaces, black substrate, far from the specular lobe where every path
// has many flake events. Choosing each event's outcome by the plain mean of R and T over wavelengths
// (instead of weighting by the path's current weights) gave heavy-tailed weights here, and the Monte
// Carlo read 15-35 % low at the spectral minima (e.g. 480 and 740 nm at aspecular 110°, 3-4 u).
// 63 values are checked, so each gets 4 u + 0.5 % (at 3 u one value in 63 falls outside by chance in about
// one seed of six), and the mean of the squared normalised differences must stay below 2: the old
// choice gave 4.9 and 6.9 at seeds 1 and 2, the weighted choice 1.5 and 0.7.
TEST(FastAgreementTest, DensePearlOverManyWavelengths) {
  Paint paint = testing::PigmentSlab(1.0, 20, 0, 0, 0, SubstrateKind::kBlack);
  testing::AddPearlFlake(&paint, 0.2, 15, 10);
  std::vector<double> wl;
  for (double l = 380; l <= 780; l += 20) wl.push_back(l);
  const std::vector<SpectralBrdf::Query> q = {
      {DirectionFromDeg({45, 0}), DirectionFromDeg({65, 0})},  // aspecular 110°
      {DirectionFromDeg({45, 0}), DirectionFromDeg({30, 0})},  // aspecular 75°
      {DirectionFromDeg({45, 0}), DirectionFromDeg({0, 0})}};  // aspecular 45°
  ExpectAgreement("dense pearl", paint, wl, q, 1 << 20, 4, 2);
}

// The fast model with its correlated paths against the full model (explicit discs), where the goals of
// docs/model-accuracy.md ask it to be close: the mean over the six ASTM geometries and three wavelengths of
// (fast - full) / full within 5 % for metallic flakes up to 5 % pvc and 2 % for pearl flakes, allowing two
// standard errors of that mean. The same mean for every path independent is printed and must be further
// off by more than three standard errors (the sweep: 15.5 %, 30.4 % and 5.0 % too dark here), so the test
// sees the correction. The sweep's paint (tests/full/fast_comparison.h), short runs, cases where the
// correction is large against their noise (at pvc 0.5 % it is 2-10 %, and a short explicit-flake run's mean
// is off by up to 3 % there: it reads low until its rare bright paths are sampled); the long sweep is a
// documented command (docs/model-accuracy.md).

TEST(FastAgreementTest, CorrelatedPathsMatchTheFullModel) {
#ifdef NACRE_SANITIZED
  // Three explicit-flake runs take 40 s in the Release build and several minutes under the sanitizers,
  // which the CI budget does not have; the code they check runs under the sanitizers in
  // fast_shadow_hiding_test.
  GTEST_SKIP() << "numerical agreement: run in the Release build";
#endif
  struct SweepCase {
    const char* type;
    double pvc, diameter_um, goal;
  };
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries())
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  const std::vector<double> wl = {450, 550, 650};
  for (const SweepCase& c : {SweepCase{"metallic", 0.02, 5, 0.05}, SweepCase{"metallic", 0.02, 50, 0.05},
                             SweepCase{"pearl", 0.05, 5, 0.02}}) {
    const Paint paint = testing::SweepPaint(c.type, c.pvc, c.diameter_um, 10, 20);
    auto on = testing::FastOverCone(paint, wl, q, 2, 2, 0, true);
    auto off = testing::FastOverCone(paint, wl, q, 2, 2, 0, false);
    ASSERT_TRUE(on.ok() && off.ok());
    MonteCarloOptions mo;
    mo.flakes = FlakeTreatment::kExplicit;
    mo.wavelengths_nm = wl;
    mo.cone_half_angle_deg = 2;
    mo.target_rel_error = 0.02;
    mo.max_paths = 1 << 21;
    auto mc = MonteCarloBrdf::Create(paint, mo);
    ASSERT_TRUE(mc.ok()) << mc.status().message();
    const MonteCarloResult r = (*mc)->Run(q);
    double d_on = 0, d_off = 0, u2 = 0;
    const double n = static_cast<double>(r.f.size());
    for (size_t k = 0; k < r.f.size(); ++k) {
      d_on += ((*on)[k] - r.f[k]) / r.f[k] / n;
      d_off += ((*off)[k] - r.f[k]) / r.f[k] / n;
      u2 += std::pow(r.u[k] / r.f[k] / n, 2);
    }
    const double u = std::sqrt(u2);
    std::printf(
        "%s pvc %g D %g: mean (fast - full) / full %+.2f %% correlated, %+.2f %% independent (u %.2f %%)\n",
        c.type, c.pvc, c.diameter_um, 100 * d_on, 100 * d_off, 100 * u);
    EXPECT_LT(std::abs(d_on), c.goal + 2 * u) << c.type << " pvc " << c.pvc;
    EXPECT_GT(std::abs(d_off) - std::abs(d_on), 3 * u) << c.type << " pvc " << c.pvc;
  }
}

}  // namespace
}  // namespace nacre
