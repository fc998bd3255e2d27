// The fit with the fast model: synthetic data from the fast model through the aperture (1 % noise),
// start values 15 % low, on several of data/paints. Small grid and quadrature so that each fit takes
// seconds; the fit's machinery itself is tested on the stand-in model (fitter_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/fast/fast_model.h"
#include "model/fit/fast_fit.h"
#include "model/fit/fitter.h"
#include "model/spectra/color_difference.h"
#include "model/spectra/colorimetry.h"

namespace nacre {
namespace {

using json = nlohmann::ordered_json;

std::string ReadPaint(const std::string& name) {
  std::ifstream in(std::string(NACRE_DATA_DIR) + "/paints/" + name);
  std::ostringstream s;
  s << in.rdbuf();
  NACRE_CHECK(!s.str().empty()) << name;
  return s.str();
}

fast::FastModelOptions SmallOptions() {
  fast::FastModelOptions o;
  o.wavelengths = WavelengthGrid::Uniform(380, 780, 40);
  o.escape_nodes = 4;
  o.trapped_nodes = 2;
  o.threads = 1;
  return o;
}

// One grid, and one Fourier order count at the ASTM geometries, for the truth and every composition the
// fit tries (fast::FixedGridFor), as `nacre fit` does.
ModelFactory FastFactory(const Paint& grid_paint) {
  return FastFactoryFixedAt(SmallOptions(), grid_paint, AstmGeometries());
}

struct Case {
  std::string paint;
  std::vector<std::string> paths;
};

class FastModelFit : public ::testing::TestWithParam<Case> {};

TEST_P(FastModelFit, RecoversTheComposition) {
  const Case& c = GetParam();
  const std::string truth = ReadPaint(c.paint);
  // Start: every free value 15 % low.
  json doc = json::parse(truth);
  std::vector<double> truth_values;
  for (const std::string& p : c.paths) {
    json::json_pointer ptr(ToJsonPointer(*ParseParameterPath(p)));
    truth_values.push_back(doc[ptr].get<double>());
    doc[ptr] = doc[ptr].get<double>() * 0.85;
  }
  const std::string start = doc.dump();
  ApertureOptions aperture;
  aperture.rings = 0;  // axis only: keeps the test fast; the aperture's blur is covered in the bench
  auto paint = ParsePaint(truth);
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  auto model = FastFactory(*paint)(*paint);
  ASSERT_TRUE(model.ok()) << model.status().message();
  SyntheticOptions so;
  so.relative_u = 0.01;
  so.seed = 21;
  so.aperture = aperture;
  const SampleSet data =
      SynthesizeSamples(std::shared_ptr<const SpectralBrdf>(std::move(model).value()), AstmGeometries(), so);
  auto params = ResolveFreeParameters(start, c.paths);
  ASSERT_TRUE(params.ok()) << params.status().message();
  FitOptions o;
  o.aperture = aperture;
  o.starts = 1;
  auto fitter = Fitter::Create(start, *params, FastFactory(*paint), o);
  ASSERT_TRUE(fitter.ok()) << fitter.status().message();
  ASSERT_TRUE((*fitter)->SetSamples(data).ok());
  auto r = (*fitter)->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  // Colour of the fitted composition against the true one at the measured geometries (the measured
  // colours themselves carry the 1 % noise: ~0.5 ΔE00 on this 11-wavelength grid).
  auto fitted = (*fitter)->Predict(r->values()), ideal = (*fitter)->Predict(truth_values);
  ASSERT_TRUE(fitted.ok() && ideal.ok());
  const auto colorimetry = Colorimetry::Create(SmallOptions().wavelengths);
  ASSERT_TRUE(colorimetry.ok());
  const size_t nw = data.wavelengths_nm.size();
  double mean_de = 0;
  for (size_t s = 0; s < data.samples.size(); ++s) {
    std::vector<double> a(nw), b(nw);
    for (size_t l = 0; l < nw; ++l) {
      a[l] = kPi * (*fitted)[s * nw + l];
      b[l] = kPi * (*ideal)[s * nw + l];
    }
    mean_de += DeltaE2000(XyzToLab(colorimetry->ToXyz(a), colorimetry->white()),
                          XyzToLab(colorimetry->ToXyz(b), colorimetry->white())) /
               static_cast<double>(data.samples.size());
  }
  EXPECT_LE(mean_de, 0.3) << FitReportText(*r);
  EXPECT_LE(r->reduced_chi2, 2.0) << FitReportText(*r);
  for (size_t i = 0; i < c.paths.size(); ++i) {
    const FittedParameter& p = r->parameters[i];
    EXPECT_TRUE(p.identifiable) << p.path << ": " << p.note;
    EXPECT_LE(std::abs(p.value - truth_values[i]), 3 * p.uncertainty)
        << p.path << " " << p.value << " ± " << p.uncertainty << " vs " << truth_values[i] << "\n"
        << FitReportText(*r);
  }
}

// The fit's model is fixed at its start (grid and Fourier orders); when the solution lies where the fast
// model would discretise differently, FitOptions::refresh (MakeFastFitModel, as `nacre fit` uses it)
// rebuilds it there. The truth: the Ershov pearl with both flakes' spread at 2.5°, whose narrow lobes get
// 12 escape nodes instead of the start's 6 (at 5°), and more Fourier orders; the data come from the fast
// model at the truth with its own discretisation, without noise, so that only the model's discretisation
// separates the two fits.
TEST(FastModelFitRefresh, FollowsTheSolutionsDiscretisation) {
  json doc = json::parse(ReadPaint("ershov_pearl_over_blue.json"));
  const std::vector<std::string> paths = {"layers[1].flakes[0].orientation_sigma_deg",
                                          "layers[2].flakes[0].orientation_sigma_deg",
                                          "layers[1].flakes[0].pvc"};
  for (int L : {1, 2}) doc["layers"][L]["flakes"][0]["orientation_sigma_deg"] = 2.5;
  const std::string truth = doc.dump();
  for (int L : {1, 2}) doc["layers"][L]["flakes"][0]["orientation_sigma_deg"] = 5.0;
  const std::string start = doc.dump();
  auto truth_paint = ParsePaint(truth), start_paint = ParsePaint(start);
  ASSERT_TRUE(truth_paint.ok() && start_paint.ok());
  const std::vector<Geometry> geometries = AstmGeometries();
  auto truth_model = fast::MakeFastModel(*truth_paint, SmallOptions());
  ASSERT_TRUE(truth_model.ok()) << truth_model.status().message();
  ApertureOptions aperture;
  aperture.rings = 0;
  SyntheticOptions so;
  so.add_noise = false;
  so.aperture = aperture;
  const SampleSet data =
      SynthesizeSamples(std::shared_ptr<const SpectralBrdf>(std::move(truth_model).value()), geometries, so);
  const std::vector<double> truth_values = {2.5, 2.5, 0.0012};
  auto fit = [&](bool refresh) {
    auto params = ResolveFreeParameters(start, paths);
    NACRE_CHECK(params.ok()) << params.status().message();
    FitOptions o;
    o.aperture = aperture;
    o.starts = 1;
    FastFitModel model = MakeFastFitModel(SmallOptions(), *start_paint, geometries);
    if (refresh) o.refresh = model.refresh;
    auto fitter = Fitter::Create(start, *params, model.factory, o);
    NACRE_CHECK(fitter.ok()) << fitter.status().message();
    NACRE_CHECK((*fitter)->SetSamples(data).ok());
    auto r = (*fitter)->Fit();
    NACRE_CHECK(r.ok()) << r.status().message();
    return std::move(r).value();
  };
  // Largest error of the three values relative to the truth.
  auto worst = [&](const FitReport& r) {
    double w = 0;
    for (size_t i = 0; i < paths.size(); ++i)
      w = std::max(w, std::abs(r.parameters[i].value - truth_values[i]) / truth_values[i]);
    return w;
  };
  // Measured (g++ Release, x86-64-v3): fixed at the start, worst 5.2e-3 and the fitted colour 0.08 ΔE00
  // from the data; following the solution, one refresh, 1.4e-4 and 0.000 ΔE00. (At the tool's default
  // 8 + 8 nodes and 41 wavelengths the fixed fit is much worse: docs/fit.md.)
  const FitReport fixed = fit(false), followed = fit(true);
  EXPECT_EQ(fixed.model_refreshes, 0);
  EXPECT_GT(worst(fixed), 2e-3) << FitReportText(fixed);
  EXPECT_GT(fixed.max_delta_e00, 0.04) << FitReportText(fixed);
  EXPECT_GE(followed.model_refreshes, 1) << FitReportText(followed);
  EXPECT_TRUE(followed.discretisation_settled) << followed.refresh_message;
  EXPECT_LT(worst(followed), 1e-3) << FitReportText(followed);
  EXPECT_LT(followed.max_delta_e00, 0.01) << FitReportText(followed);
  std::printf(
      "worst relative error: fixed at the start %.3g (max ΔE00 %.3f), following the solution %.3g "
      "(max ΔE00 %.3f, %d refreshes)\n",
      worst(fixed), fixed.max_delta_e00, worst(followed), followed.max_delta_e00, followed.model_refreshes);
}

INSTANTIATE_TEST_SUITE_P(
    Paints, FastModelFit,
    ::testing::Values(Case{"silver_metallic.json",
                           {"layers[1].flakes[0].pvc", "layers[1].flakes[0].orientation_sigma_deg"}},
                      Case{"solid_blue.json", {"layers[1].pigments[0].pvc"}},
                      Case{"red_pearl_over_black.json",
                           {"layers[1].flakes[0].pvc", "layers[1].flakes[0].stack[0].thickness_nm"}}),
    [](const ::testing::TestParamInfo<Case>& param_info) {
      std::string n = param_info.param.paint.substr(0, param_info.param.paint.find('.'));
      return n;
    });

}  // namespace
}  // namespace nacre
