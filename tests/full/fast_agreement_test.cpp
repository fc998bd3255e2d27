// The implicit-flake Monte Carlo and the fast (adding-doubling) model carry the same physics, so they
// must agree within 3 standard errors + 0.5 % at every geometry tested: an independent check of the
// fast solver's numerics (quadrature, Fourier truncation, doubling, the sharp/smooth split). The fast
// model is averaged over the same detector cone as the Monte Carlo estimate.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "model/core/aperture.h"
#include "model/fast/fast_model.h"
#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "tests/full/test_paints.h"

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

TEST(FastAgreementTest, ImplicitMonteCarloMatchesFastModel) {
  const std::vector<double> wl = {450, 550, 650};
  const double cone_deg = 2;
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries()) {
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  }
  q.push_back({DirectionFromDeg({20, 0}), DirectionFromDeg({50, 90})});
  for (const Case& c : Cases()) {
    fast::FastModelOptions fo;
    fo.wavelengths = *WavelengthGrid::FromValues(wl);
    auto fast_model = fast::MakeFastModel(c.paint, fo);
    ASSERT_TRUE(fast_model.ok()) << c.name << ": " << fast_model.status().message();
    ApertureOptions ao;
    ao.source_half_angle_deg = 0;
    ao.detector_half_angle_deg = cone_deg;
    ao.rings = 4;
    const ApertureAveragedBrdf fast_cone(std::shared_ptr<const SpectralBrdf>(std::move(fast_model).value()), ao);
    std::vector<double> f_fast(q.size() * wl.size());
    fast_cone.EvalBatch(q, f_fast, {});

    MonteCarloOptions mo;
    mo.flakes = FlakeTreatment::kImplicit;
    mo.wavelengths_nm = wl;
    mo.cone_half_angle_deg = cone_deg;
    mo.target_rel_error = 0.01;
    mo.min_paths = 1 << 15;
    mo.max_paths = 1 << 18;
    auto mc = MonteCarloBrdf::Create(c.paint, mo);
    ASSERT_TRUE(mc.ok()) << mc.status().message();
    const MonteCarloResult r = (*mc)->Run(q);
    for (size_t i = 0; i < q.size(); ++i) {
      for (size_t l = 0; l < wl.size(); ++l) {
        const size_t k = i * wl.size() + l;
        const double tol = 3 * r.u[k] + 0.005 * std::abs(f_fast[k]);
        EXPECT_NEAR(r.f[k], f_fast[k], tol) << c.name << " query " << i << " lambda " << wl[l]
                                            << ": mc " << r.f[k] << " +- " << r.u[k];
      }
    }
  }
}

}  // namespace
}  // namespace nacre
