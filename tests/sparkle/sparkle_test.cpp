// model/sparkle: the flake field's draws against the distributions they come from, the glints against
// their own expectation (Poisson), that expectation against the fast model, and the trends the sparkle and
// graininess figures must follow (issue 23).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/sparkle/texture_camera.h"

namespace nacre::sparkle {
namespace {

const WavelengthGrid& Grid() {
  static const WavelengthGrid g = WavelengthGrid::Uniform(380, 780, 20);
  return g;
}

struct FlakeSpec {
  double pvc = 0.05, diameter_um = 18, sigma_deg = 10;
  std::string kind = "mirror";
};

// A clear coat over a basecoat of one flake (aluminium, or a TiO2-on-mica pearl) over a grey primer.
Paint MakePaint(const FlakeSpec& s, const std::string& basecoat_extra = "", bool flakes = true) {
  const std::string optics = s.kind == "mirror" ? R"("kind": "mirror", "material": "Al", "thickness_um": 0.3)"
                                                : R"("kind": "interference", "thickness_um": 0.5,
                                      "stack": [{"material": "TiO2_rutile", "thickness_nm": 60},
                                                {"material": "mica", "thickness_nm": 350},
                                                {"material": "TiO2_rutile", "thickness_nm": 60}])";
  const std::string flake = R"({ "name": "f", )" + optics + R"(, "pvc": )" + std::to_string(s.pvc) +
                            R"(, "diameter_um": )" + std::to_string(s.diameter_um) +
                            R"(, "orientation_sigma_deg": )" + std::to_string(s.sigma_deg) + "}";
  const std::string json = R"({ "schema": "nacre.paint/1", "name": "t", "layers": [
      { "name": "clear", "thickness_um": 40, "binder": { "n": 1.5 } },
      { "name": "base", "thickness_um": 15, "binder": { "n": 1.5 })" +
                           basecoat_extra + (flakes ? R"(, "flakes": [ )" + flake + " ]" : "") + R"( } ],
      "substrate": { "kind": "lambertian", "albedo": 0.2 } })";
  auto p = ParsePaint(json);
  EXPECT_TRUE(p.ok()) << p.status().message();
  return *p;
}

std::unique_ptr<SpectralBrdf> FastOf(const Paint& p, bool correlated = true) {
  fast::FastModelOptions opt;
  opt.wavelengths = Grid();
  opt.correlated_paths = correlated;
  auto m = fast::MakeFastModel(p, opt);
  EXPECT_TRUE(m.ok()) << m.status().message();
  return std::move(m).value();
}

FlakeField FieldOf(const Paint& p, uint64_t seed = 1) {
  FieldOptions o;
  o.seed = seed;
  auto f = FlakeField::Create(p, Grid(), o);
  EXPECT_TRUE(f.ok()) << f.status().message();
  return std::move(f).value();
}

const Colorimetry& Colour() {
  static const Colorimetry c = *Colorimetry::Create(Grid(), Illuminant::kD65, Observer::k10Deg);
  return c;
}

// The drawn normals follow D: a histogram of theta in 2° bins against the integral of
// exp(-theta^2 / 2 sigma^2) sin(theta) over each bin, every bin within 5 binomial standard deviations.
TEST(FlakeFieldTest, NormalsFollowTheOrientationDistribution) {
  const FlakeField field = FieldOf(MakePaint({}));
  const double sigma = Radians(10);
  std::vector<double> hist(40, 0);
  double n = 0;
  field.ForEachFlake(0, 0, 2000, 2000, [&](const FlakeInstance& f) {
    const int b = static_cast<int>(std::acos(f.normal.z()) / Radians(2));
    if (b < 40) hist[static_cast<size_t>(b)] += 1;
    n += 1;
  });
  ASSERT_GT(n, 20000);
  double z = 0;
  std::vector<double> e(40, 0);
  for (int i = 0; i < 80000; ++i) {
    const double t = Radians(80) * (i + 0.5) / 80000,
                 w = std::exp(-t * t / (2 * sigma * sigma)) * std::sin(t);
    z += w;
    e[static_cast<size_t>(t / Radians(2))] += w;
  }
  for (int b = 0; b < 20; ++b) {
    const double p = e[static_cast<size_t>(b)] / z;
    EXPECT_NEAR(hist[static_cast<size_t>(b)] / n, p, 5 * std::sqrt(p * (1 - p) / n))
        << "bin " << 2 * b << "°";
  }
}

// Glints belong to places: the flakes of a region are the same whether it is asked alone or inside a
// larger one, and a change of the paint that is not a flake's (a pigment in the basecoat, which changes
// the attenuation and so the cut depth) keeps every flake above the shallower cut where it was.
TEST(FlakeFieldTest, FlakesStayPutWhenTheRegionOrANonFlakeParameterChanges) {
  const FlakeField a = FieldOf(MakePaint({}));
  const FlakeField b = FieldOf(MakePaint({}, R"(, "pigments": [{ "name": "black", "pvc": 0.05,
      "absorption_per_um": 20, "scattering_per_um": 0 }])"));
  std::vector<FlakeInstance> small, large, pigmented;
  a.ForEachFlake(300, 300, 500, 450, [&](const FlakeInstance& f) { small.push_back(f); });
  a.ForEachFlake(0, 0, 1000, 1000, [&](const FlakeInstance& f) {
    if (f.x_um >= 300 && f.x_um < 500 && f.y_um >= 300 && f.y_um < 450) large.push_back(f);
  });
  b.ForEachFlake(300, 300, 500, 450, [&](const FlakeInstance& f) { pigmented.push_back(f); });
  ASSERT_GT(small.size(), 50u);
  ASSERT_EQ(small.size(), large.size());
  for (size_t i = 0; i < small.size(); ++i) {
    EXPECT_EQ(small[i].x_um, large[i].x_um);
    EXPECT_EQ(small[i].normal, large[i].normal);
  }
  ASSERT_LT(pigmented.size(), small.size());  // the pigment's absorption cuts the field shallower
  ASSERT_GT(pigmented.size(), 10u);
  for (const FlakeInstance& f : pigmented) {
    bool found = false;
    for (const FlakeInstance& g : small)
      found = found || (g.x_um == f.x_um && g.y_um == f.y_um && g.depth_um == f.depth_um &&
                        g.normal == f.normal && g.diameter_um == f.diameter_um);
    EXPECT_TRUE(found) << "flake at " << f.x_um << ", " << f.y_um;
  }
  const FlakeField other_seed = FieldOf(MakePaint({}), 2);
  size_t same = 0;
  other_seed.ForEachFlake(300, 300, 500, 450,
                          [&](const FlakeInstance& f) { same += f.x_um == small[0].x_um; });
  EXPECT_EQ(same, 0u);
}

// Averaged over the field, the glints are their expectation within Poisson noise (4 standard errors of
// the compound Poisson sum), so glints plus the smooth part are the fast model's BRDF: directional light
// (a 5° source, for thousands of glints) at 15° and 45°, and diffuse light; a pearl and aluminium.
TEST(TextureCameraTest, GlintsPlusSmoothPartAverageToTheFastModel) {
  for (const std::string kind : {"mirror", "interference"}) {
    FlakeSpec s;
    s.kind = kind;
    const Paint paint = MakePaint(s);
    const auto model = FastOf(paint);
    const FlakeField field = FieldOf(paint);
    for (const double inc : {15.0, 45.0, -1.0}) {
      Illumination light;
      light.diffuse = inc < 0;
      light.incidence_deg = std::max(inc, 0.0);
      light.half_angle_deg = 5;
      const auto t = SimulateTexture(field, *model, Colour(), {10, 4}, light, 2);
      ASSERT_TRUE(t.ok()) << t.status().message();
      SCOPED_TRACE(kind + " at " + std::to_string(inc));
      EXPECT_FALSE(t->smooth_clamped);
      EXPECT_GT(t->glints, 300u);
      EXPECT_GT(t->glint_expected_y, 0.2 * t->model_y);
      EXPECT_NEAR(t->glint_mean_y, t->glint_expected_y, 4 * t->glint_mean_y_stderr);
      EXPECT_NEAR(t->mean_y, t->model_y, 4 * t->glint_mean_y_stderr + 1e-4 * t->model_y);
    }
  }
}

// What the glints carry on average is the light the flakes scatter once on the direct way, part of the
// fast model's BRDF: for a sparse flake layer alone over a black substrate (optical depth ~0.1, so hardly
// any light is scattered twice) with independent paths (the fast model's correlated-path gain is not in
// the glints), it is the whole of the fast model near the flakes' lobe within 8 %, and never more.
TEST(TextureCameraTest, ExpectedGlintsAreTheFastModelsDirectFlakeLight) {
  for (const std::string kind : {"mirror", "interference"}) {
    const std::string optics = kind == "mirror" ? R"("kind": "mirror", "material": "Al", "thickness_um": 0.3)"
                                                : R"("kind": "interference", "thickness_um": 0.5, "stack": [
          {"material": "TiO2_rutile", "thickness_nm": 60}, {"material": "mica", "thickness_nm": 350},
          {"material": "TiO2_rutile", "thickness_nm": 60}])";
    auto paint = ParsePaint(R"({ "schema": "nacre.paint/1", "name": "sparse", "layers": [
        { "name": "base", "thickness_um": 6, "binder": { "n": 1.5 }, "flakes": [ { "name": "f", )" +
                            optics +
                            R"(, "pvc": 0.005, "diameter_um": 15, "orientation_sigma_deg": 12 } ] } ],
        "substrate": { "kind": "black" } })");
    ASSERT_TRUE(paint.ok()) << paint.status().message();
    const auto model = FastOf(*paint, /*correlated=*/false);
    const FlakeField field = FieldOf(*paint);
    const size_t nw = Grid().size();
    std::vector<double> f(nw), s(nw);
    for (const double ti : {15.0, 30.0, 45.0}) {
      for (const double dt : {0.0, 8.0}) {
        const Vector3 wi = DirectionFromAngles(Radians(ti), 0),
                      wo = DirectionFromAngles(Radians(ti + dt), kPi);
        model->Eval(wi, wo, f);
        field.ExpectedBrdf(wi, wo, s);
        for (size_t l = 0; l < nw; l += 5) {
          SCOPED_TRACE(kind + " " + std::to_string(ti) + "/" + std::to_string(dt) + " at " +
                       std::to_string(Grid()[l]));
          EXPECT_LE(s[l], f[l] * 1.0001);
          EXPECT_GE(s[l], 0.92 * f[l]);
        }
      }
    }
  }
}

SparkleFigures SparkleOf(const Paint& p, double inc = 15, double field_mm = 3) {
  const auto model = FastOf(p);
  Illumination light;
  light.incidence_deg = inc;
  const auto t = SimulateTexture(FieldOf(p), *model, Colour(), {10, field_mm}, light, 2);
  EXPECT_TRUE(t.ok());
  return MeasureSparkle(*t);
}

double GraininessOf(const Paint& p) {
  const auto model = FastOf(p);
  Illumination light;
  light.diffuse = true;
  const auto t = SimulateTexture(FieldOf(p), *model, Colour(), {10, 3}, light, 2);
  EXPECT_TRUE(t.ok());
  return MeasureGraininess(*t);
}

// The trends of issue 23, on 3 mm fields (5 mm for the largest flakes) at 10 µm pixels.
TEST(SparkleTrendTest, IntensityGrowsWithDiameterAtFixedPvc) {
  double last = 0;
  for (const double d : {8.0, 16.0, 32.0}) {
    const SparkleFigures f = SparkleOf(MakePaint({0.1, d, 10}), 15, 5);
    SCOPED_TRACE(d);
    EXPECT_GE(f.points, 8u);
    EXPECT_GT(f.intensity, last + 0.15);
    last = f.intensity;
  }
}

TEST(SparkleTrendTest, AreaGrowsWithConcentration) {
  double last = 0;
  for (const double pvc : {0.01, 0.03, 0.1}) {
    const SparkleFigures f = SparkleOf(MakePaint({pvc, 18, 10}));
    SCOPED_TRACE(pvc);
    EXPECT_GT(f.area_pct, 1.3 * last);
    last = f.area_pct;
  }
}

TEST(SparkleTrendTest, SparkleFallsAsTheOrientationSpreadGrows) {
  double last_area = 1e9, last_grade = 1e9;
  for (const double sigma : {5.0, 10.0, 20.0}) {
    const SparkleFigures f = SparkleOf(MakePaint({0.05, 18, sigma}));
    SCOPED_TRACE(sigma);
    EXPECT_LT(f.area_pct, 0.8 * last_area);
    EXPECT_LT(f.grade, 0.8 * last_grade);
    last_area = f.area_pct;
    last_grade = f.grade;
  }
}

TEST(SparkleTrendTest, GraininessGrowsWithDiameter) {
  double last = 0;
  for (const double d : {8.0, 16.0, 32.0}) {
    const double g = GraininessOf(MakePaint({0.05, d, 10}));
    SCOPED_TRACE(d);
    EXPECT_GT(g, 1.2 * last);
    last = g;
  }
}

TEST(SparkleTrendTest, APaintWithoutFlakesHasNoSparkle) {
  const Paint p = MakePaint({}, R"(, "pigments": [{ "name": "blue", "pvc": 0.05, "absorption_per_um": 1,
      "scattering_per_um": 3 }])",
                            /*flakes=*/false);
  EXPECT_TRUE(FieldOf(p).empty());
  for (const double inc : {15.0, 45.0, 75.0}) {
    const SparkleFigures f = SparkleOf(p, inc);
    EXPECT_EQ(f.points, 0u);
    EXPECT_EQ(f.area_pct, 0);
    EXPECT_EQ(f.grade, 0);
    EXPECT_GT(f.background_y, 0);  // the pigments' smooth colour is there
  }
  EXPECT_LT(GraininessOf(p), 1e-3);  // float rounding of a uniform image
}

}  // namespace
}  // namespace nacre::sparkle
