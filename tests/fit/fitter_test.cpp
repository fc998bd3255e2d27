// The fit's machinery on an analytic stand-in model (stand_in_model.h): recovery, derivatives, bounds,
// robust loss, multi-start, identifiability, covariance, warm start. fast_model_fit_test.cpp repeats
// the recovery with the fast model.
#include "model/fit/fitter.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "model/spectra/bands.h"
#include "model/spectra/color_difference.h"
#include "model/spectra/colorimetry.h"
#include "tests/fit/stand_in_model.h"

namespace nacre {
namespace {

using json = nlohmann::ordered_json;

const WavelengthGrid& Grid() {
  static const WavelengthGrid g = WavelengthGrid::Uniform(400, 700, 20);
  return g;
}
ModelFactory StandInFactory() {
  return [](const Paint& p) { return testing::MakeStandIn(p, Grid()); };
}
ApertureOptions SmallAperture() {
  ApertureOptions a;
  a.rings = 1;
  return a;
}

// The test paint with some values changed: the "truth" the synthetic data come from.
std::string WithValues(const std::vector<std::pair<std::string, double>>& values) {
  json doc = json::parse(testing::kTestPaintJson);
  for (const auto& [path, v] : values) doc[json::json_pointer(ToJsonPointer(*ParseParameterPath(path)))] = v;
  return doc.dump();
}

SampleSet Synthesize(const std::string& truth_json, const std::vector<Geometry>& geometries, double rel_u,
                     std::uint64_t seed) {
  auto paint = ParsePaint(truth_json);
  NACRE_CHECK(paint.ok()) << paint.status().message();
  SyntheticOptions o;
  o.relative_u = rel_u;
  o.seed = seed;
  o.aperture = SmallAperture();
  return SynthesizeSamples(std::make_shared<testing::StandInModel>(*paint, Grid()), geometries, o);
}

std::unique_ptr<Fitter> MakeFitter(const std::vector<std::string>& paths, FitOptions options,
                                   const std::string& bounds = "", ModelFactory factory = StandInFactory()) {
  auto params = ResolveFreeParameters(testing::kTestPaintJson, paths, bounds);
  NACRE_CHECK(params.ok()) << params.status().message();
  options.aperture = SmallAperture();
  auto fitter = Fitter::Create(testing::kTestPaintJson, *params, std::move(factory), options);
  NACRE_CHECK(fitter.ok()) << fitter.status().message();
  return std::move(fitter).value();
}

const std::vector<std::string> kFour = {
    "layers[1].flakes[0].pvc", "layers[1].flakes[0].orientation_sigma_deg",
    "layers[1].flakes[1].stack[0].thickness_nm", "layers[1].pigments[0].pvc"};
const std::vector<double> kFourTruth = {0.045, 10.5, 140, 0.03};

std::string FourTruth() {
  std::vector<std::pair<std::string, double>> v;
  for (size_t i = 0; i < kFour.size(); ++i) v.push_back({kFour[i], kFourTruth[i]});
  return WithValues(v);
}

// Mean ΔE00 (D65, 10°) between the model at the fitted values and at the truth, over the samples'
// geometries: how well the fitted composition reproduces the true colour, free of the data's noise.
double MeanDeltaE00VsTruth(Fitter& fitter, const std::vector<double>& fitted,
                           const std::vector<double>& truth) {
  const auto a = fitter.Predict(fitted), b = fitter.Predict(truth);
  NACRE_CHECK(a.ok() && b.ok());
  const auto c = Colorimetry::Create(Grid());
  const size_t nw = Grid().size(), ns = a->size() / nw;
  double sum = 0;
  for (size_t s = 0; s < ns; ++s) {
    std::vector<double> ra(a->begin() + static_cast<long>(s * nw),
                           a->begin() + static_cast<long>((s + 1) * nw));
    std::vector<double> rb(b->begin() + static_cast<long>(s * nw),
                           b->begin() + static_cast<long>((s + 1) * nw));
    for (double& v : ra) v *= kPi;
    for (double& v : rb) v *= kPi;
    sum += DeltaE2000(XyzToLab(c->ToXyz(ra), c->white()), XyzToLab(c->ToXyz(rb), c->white()));
  }
  return sum / static_cast<double>(ns);
}

void ExpectRecovered(const FitReport& r, const std::vector<double>& truth) {
  ASSERT_EQ(r.parameters.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    const FittedParameter& p = r.parameters[i];
    EXPECT_TRUE(p.identifiable) << p.path << ": " << p.note;
    ASSERT_TRUE(std::isfinite(p.uncertainty)) << p.path;
    EXPECT_GT(p.uncertainty, 0) << p.path;
    EXPECT_LE(std::abs(p.value - truth[i]), 3 * p.uncertainty)
        << p.path << ": " << p.value << " ± " << p.uncertainty << " vs truth " << truth[i];
  }
}

// Samples whose sidecar gives the spectrometer's bands are predicted as the instrument sees them: the
// model through the aperture, then averaged over each band's pixels; bands the pixels do not cover are
// refused.
TEST(Fitter, PredictsThroughTheSamplesSpectralBands) {
  SampleSet set = Synthesize(FourTruth(), AstmGeometries(), 0.01, 5);
  SpectralBands bands;
  for (double p = 392; p <= 708; p += 1) bands.pixel_nm.push_back(p);
  bands.band_nm = 20;
  std::unique_ptr<Fitter> plain = MakeFitter(kFour, FitOptions{});
  ASSERT_TRUE(plain->SetSamples(set).ok());
  set.metadata.bands = bands;
  std::unique_ptr<Fitter> banded = MakeFitter(kFour, FitOptions{});
  ASSERT_TRUE(banded->SetSamples(set).ok());
  const auto at_centres = plain->Predict(kFourTruth), band_means = banded->Predict(kFourTruth);
  ASSERT_TRUE(at_centres.ok() && band_means.ok());

  auto truth = ParsePaint(FourTruth());
  ASSERT_TRUE(truth.ok());
  auto model = std::make_shared<const testing::StandInModel>(*truth, Grid());
  const BandAveragedBrdf seen(std::make_shared<const ApertureAveragedBrdf>(model, SmallAperture()),
                              Grid().nm(), bands);
  std::vector<SpectralBrdf::Query> q;
  for (const BrdfSample& b : set.samples)
    q.push_back({DirectionFromDeg(b.geometry.in), DirectionFromDeg(b.geometry.out)});
  std::vector<double> want(q.size() * Grid().size());
  seen.EvalBatch(q, want, {});
  ASSERT_EQ(band_means->size(), want.size());
  double moved = 0;
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_NEAR((*band_means)[k], want[k], 1e-12 * std::abs(want[k]));
    moved = std::max(moved, std::abs((*band_means)[k] - (*at_centres)[k]) / std::abs((*at_centres)[k]));
  }
  EXPECT_GT(moved, 1e-3) << "the bands should change the prediction";

  set.metadata.bands->pixel_nm.resize(100);  // up to 491 nm
  const Status refused = banded->SetSamples(set);
  EXPECT_EQ(refused.message(), "the samples' spectral bands: no pixel within 10 nm of the band at 520 nm");
}

TEST(Fitter, RecoversAKnownCompositionSpectral) {
  // 0.5 % noise: the measured colours themselves scatter by ~0.15 ΔE00 around the truth.
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(24), 0.005, 11);
  FitOptions o;
  o.starts = 4;
  auto fitter = MakeFitter(kFour, o);
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->converged) << r->termination;
  EXPECT_LE(r->mean_delta_e00, 0.3);
  EXPECT_LE(MeanDeltaE00VsTruth(*fitter, r->values(), kFourTruth), 0.1);
  ExpectRecovered(*r, kFourTruth);
  // Noise of the stated u: chi^2 / dof near 1 (dof = 24 * 16 - 4 = 380, sd of chi^2/dof ~ 0.07).
  EXPECT_NEAR(r->reduced_chi2, 1.0, 0.3);
  EXPECT_TRUE(r->covariance_ok);
  EXPECT_EQ(r->jacobian_rank, 4);
  // FITTED.json keeps every other field and parses.
  const std::string fitted = fitter->FittedPaintJson();
  auto paint = ParsePaint(fitted);
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  EXPECT_EQ(paint->layers[1].flakes[1].name, "pearl");
  EXPECT_EQ(paint->layers[1].flakes[1].stack[1].thickness_nm, 250);
  EXPECT_DOUBLE_EQ(paint->layers[1].flakes[1].stack[0].thickness_nm, r->parameters[2].value);
  json fitted_doc = json::parse(fitted), start_doc = json::parse(testing::kTestPaintJson);
  EXPECT_EQ(fitted_doc.begin().key(), "schema");  // key order kept
  EXPECT_EQ(fitted_doc["layers"][0], start_doc["layers"][0]);
}

TEST(Fitter, RecoversAKnownCompositionInLab) {
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(24), 0.005, 12);
  FitOptions o;
  o.space = FitSpace::kLab;
  o.starts = 4;
  auto fitter = MakeFitter(kFour, o);
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LE(r->mean_delta_e00, 0.3);
  EXPECT_LE(MeanDeltaE00VsTruth(*fitter, r->values(), kFourTruth), 0.1);
  ExpectRecovered(*r, kFourTruth);
  EXPECT_EQ(r->fit_dof, 24 * 3 - 4);
}

TEST(Fitter, JacobianMatchesFiniteDifferencesWithAnotherStep) {
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(8), 0.01, 13);
  for (FitSpace space : {FitSpace::kSpectral, FitSpace::kLab}) {
    for (Differences d : {Differences::kCentral, Differences::kForward}) {
      FitOptions o;
      o.space = space;
      o.differences = d;
      auto fitter = MakeFitter(kFour, o);
      ASSERT_TRUE(fitter->SetSamples(data).ok());
      const std::vector<double> x = {0.035, 9.0, 130, 0.045};
      auto J = fitter->Jacobian(x);
      ASSERT_TRUE(J.ok()) << J.status().message();
      const size_t np = x.size(), nr = J->size() / np;
      // Reference: central differences with a 30x larger relative step (Richardson-free; truncation
      // O(h^2) at h = 3e-3 relative is ~1e-5 of the column for this smooth model).
      for (size_t j = 0; j < np; ++j) {
        const double h = 3e-3 * std::abs(x[j]);
        std::vector<double> xp = x, xm = x;
        xp[j] += h;
        xm[j] -= h;
        auto rp = fitter->Residuals(xp), rm = fitter->Residuals(xm);
        ASSERT_TRUE(rp.ok() && rm.ok());
        double norm = 0, err = 0;
        for (size_t i = 0; i < nr; ++i) {
          const double ref = ((*rp)[i] - (*rm)[i]) / (2 * h);
          norm += ref * ref;
          err += std::pow((*J)[i * np + j] - ref, 2);
        }
        const double tol = d == Differences::kCentral ? 1e-4 : 2e-3;
        EXPECT_LT(std::sqrt(err / norm), tol) << ToString(space) << " " << ToString(d) << " column " << j;
      }
    }
  }
}

TEST(Fitter, StaysInsideTheBounds) {
  // The truth's flake pvc (0.045) is above the user's upper bound 0.035: the fit must stop at the bound.
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(16), 0.01, 14);
  FitOptions o;
  o.starts = 3;
  auto fitter = MakeFitter(
      kFour, o, "layers[1].flakes[0].pvc=0.02:0.035,layers[1].flakes[1].stack[0].thickness_nm=100:200");
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->parameters[0].value, 0.035);
  EXPECT_TRUE(r->parameters[0].at_bound);
  EXPECT_NE(r->parameters[0].note.find("upper bound"), std::string::npos);
  for (const StartResult& s : r->starts) {
    for (size_t j = 0; j < s.solution.size(); ++j) {
      EXPECT_GE(s.solution[j], r->parameters[j].lower);
      EXPECT_LE(s.solution[j], r->parameters[j].upper);
      EXPECT_GE(s.start[j], r->parameters[j].lower);
      EXPECT_LE(s.start[j], r->parameters[j].upper);
    }
  }
}

TEST(Fitter, RobustLossDownweightsAnOutlierGeometry) {
  SampleSet data = Synthesize(FourTruth(), HemisphereScan(24), 0.01, 15);
  // A glint or a dust speck: one geometry reads 40% high at every wavelength.
  const size_t bad = 5;
  for (double& f : data.samples[bad].f) f *= 1.4;
  double err[2];
  int k = 0;
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber}) {
    FitOptions o;
    o.loss = loss;
    o.starts = 1;
    auto fitter = MakeFitter(kFour, o);
    ASSERT_TRUE(fitter->SetSamples(data).ok());
    auto r = fitter->Fit();
    ASSERT_TRUE(r.ok()) << r.status().message();
    double e = 0;
    for (size_t i = 0; i < kFourTruth.size(); ++i)
      e += std::pow((r->parameters[i].value - kFourTruth[i]) / kFourTruth[i], 2);
    err[k++] = std::sqrt(e);
    if (loss == RobustLoss::kHuber) {
      EXPECT_LT(r->geometries[bad].robust_weight, 0.2);
      for (size_t s = 0; s < r->geometries.size(); ++s) {
        if (s != bad) {
          EXPECT_EQ(r->geometries[s].robust_weight, 1.0) << s;
        }
      }
      ExpectRecovered(*r, kFourTruth);
    }
  }
  EXPECT_LT(err[1], 0.5 * err[0]) << "relative parameter error: none " << err[0] << ", huber " << err[1];
}

TEST(Fitter, MultiStartFindsTheInterferenceOrderASingleStartMisses) {
  // Only the pearl's TiO2 film is free. The truth is 240 nm; the start composition has 120 nm. The
  // stand-in's colour is periodic in d with period lambda / (2 n) ~ 80-150 nm over 400-700 nm, so a local
  // solve from 120 nm stops in a wrong minimum.
  const std::string path = "layers[1].flakes[1].stack[0].thickness_nm";
  const SampleSet data = Synthesize(WithValues({{path, 240}}), AstmGeometries(), 0.01, 16);
  FitOptions single;
  single.starts = 1;
  auto f1 = MakeFitter({path}, single);
  ASSERT_TRUE(f1->SetSamples(data).ok());
  auto r1 = f1->Fit();
  ASSERT_TRUE(r1.ok());
  EXPECT_GT(std::abs(r1->parameters[0].value - 240), 20) << r1->parameters[0].value;
  FitOptions multi;
  multi.starts = 6;
  auto f6 = MakeFitter({path}, multi);
  ASSERT_TRUE(f6->SetSamples(data).ok());
  auto r6 = f6->Fit();
  ASSERT_TRUE(r6.ok());
  EXPECT_LE(std::abs(r6->parameters[0].value - 240), 3 * r6->parameters[0].uncertainty)
      << r6->parameters[0].value;
  EXPECT_LT(r6->cost, 0.25 * r1->cost) << FitReportText(*r1) << FitReportText(*r6);
  EXPECT_LE(r6->mean_delta_e00, 0.3);
  EXPECT_GT(r1->mean_delta_e00, 1.0);
  // Deterministic: the same fit again gives the same numbers.
  auto f6b = MakeFitter({path}, multi);
  ASSERT_TRUE(f6b->SetSamples(data).ok());
  EXPECT_EQ(f6b->Fit()->parameters[0].value, r6->parameters[0].value);
}

TEST(Fitter, FlagsAParameterTheDataCannotSee) {
  // The stand-in ignores flake diameters: that parameter lies in the Jacobian's null space.
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(16), 0.005, 17);
  std::vector<std::string> paths = kFour;
  paths.push_back("layers[1].flakes[0].diameter_um");
  FitOptions o;
  o.starts = 1;
  auto fitter = MakeFitter(paths, o);
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->jacobian_rank, 4);
  EXPECT_FALSE(r->parameters[4].identifiable);
  EXPECT_NE(r->parameters[4].note.find("null space"), std::string::npos) << r->parameters[4].note;
  for (size_t i = 0; i < 4; ++i) EXPECT_TRUE(r->parameters[i].identifiable) << r->parameters[i].path;
  EXPECT_LE(r->mean_delta_e00, 0.3);
}

TEST(Fitter, CovarianceIsTheInverseOfJtJ) {
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(16), 0.01, 18);
  FitOptions o;
  o.loss = RobustLoss::kNone;
  o.starts = 1;
  auto fitter = MakeFitter(kFour, o);
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok());
  auto J = fitter->Jacobian(r->values());
  ASSERT_TRUE(J.ok());
  const long np = 4, nr = static_cast<long>(J->size()) / np;
  const Eigen::MatrixXd Jm =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(J->data(), nr,
                                                                                               np);
  const Eigen::MatrixXd C = (Jm.transpose() * Jm).inverse();
  for (long i = 0; i < np; ++i) {
    EXPECT_NEAR(r->parameters[static_cast<size_t>(i)].uncertainty, std::sqrt(C(i, i)),
                1e-6 * std::sqrt(C(i, i)));
    for (long j = 0; j < np; ++j) {
      EXPECT_NEAR(r->correlation[static_cast<size_t>(i)][static_cast<size_t>(j)],
                  C(i, j) / std::sqrt(C(i, i) * C(j, j)), 1e-6);
    }
  }
}

TEST(Fitter, WarmStartFollowsAScan) {
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(24), 0.01, 19);
  FitOptions o;
  o.starts = 4;
  auto fitter = MakeFitter(kFour, o);
  SampleSet first = data;
  first.samples.resize(12);
  ASSERT_TRUE(fitter->SetSamples(first).ok());
  auto r0 = fitter->Fit();
  ASSERT_TRUE(r0.ok());
  long refit_evaluations = 0;
  StatusOr<FitReport> r = r0;
  for (size_t s = 12; s < data.samples.size(); ++s) {
    ASSERT_TRUE(fitter->AddSample(data.samples[s]).ok());
    r = fitter->Refit();
    ASSERT_TRUE(r.ok()) << r.status().message();
    refit_evaluations = std::max(refit_evaluations, r->model_evaluations);
  }
  EXPECT_EQ(fitter->num_samples(), 24u);
  EXPECT_EQ(r->geometries.size(), 24u);
  ExpectRecovered(*r, kFourTruth);
  // Each warm refit costs far less than the global fit.
  EXPECT_LT(refit_evaluations, r0->model_evaluations / 2);
  // A sample with the wrong number of values is refused and changes nothing.
  BrdfSample bad = data.samples[0];
  bad.f.pop_back();
  EXPECT_FALSE(fitter->AddSample(bad).ok());
  EXPECT_EQ(fitter->num_samples(), 24u);
}

// A stand-in for a model whose discretisation is fixed at one composition (the fast model in a fit,
// fast::FixedGridFor): exact at the aluminium flakes' spread sigma_fixed and wrong away from it, as if the
// spread were sigma + 0.1 (sigma - sigma_fixed).
ModelFactory FixedAtSigma(double sigma_fixed) {
  return [sigma_fixed](const Paint& p) {
    Paint q = p;
    double& s = q.layers[1].flakes[0].orientation_sigma_deg;
    s += 0.1 * (s - sigma_fixed);
    return testing::MakeStandIn(q, Grid());
  };
}
double AlSigma(const Paint& p) { return p.layers[1].flakes[0].orientation_sigma_deg; }

TEST(Fitter, RefreshRebuildsTheModelAtTheSolution) {
  const SampleSet data = Synthesize(FourTruth(), HemisphereScan(24), 0.005, 23);
  const double start_sigma = AlSigma(*ParsePaint(testing::kTestPaintJson));
  ASSERT_NE(start_sigma, kFourTruth[1]);
  // The model fixed at the start: the fit converges, but to a spread biased toward the start (the
  // fixed point of s + 0.1 (s - 8) = 10.5 is 10.27), many uncertainties away from the truth.
  FitOptions o;
  o.starts = 1;
  auto fixed = MakeFitter(kFour, o, "", FixedAtSigma(start_sigma));
  ASSERT_TRUE(fixed->SetSamples(data).ok());
  auto r0 = fixed->Fit();
  ASSERT_TRUE(r0.ok()) << r0.status().message();
  EXPECT_GT(std::abs(r0->parameters[1].value - kFourTruth[1]), 5 * r0->parameters[1].uncertainty)
      << r0->parameters[1].value << " ± " << r0->parameters[1].uncertainty;
  EXPECT_EQ(r0->model_refreshes, 0);
  // With the refresh (which, like the fast model's, rebuilds only when the solution's discretisation
  // differs from the one in use: here by more than 0.01° of spread), the model follows the solution.
  std::vector<double> seen;
  auto in_use = std::make_shared<double>(start_sigma);
  o.refresh = [&seen, in_use](const Paint& solution) -> ModelFactory {
    seen.push_back(AlSigma(solution));
    if (std::abs(AlSigma(solution) - *in_use) < 0.01) return {};
    *in_use = AlSigma(solution);
    return FixedAtSigma(*in_use);
  };
  auto fitter = MakeFitter(kFour, o, "", FixedAtSigma(start_sigma));
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r->converged) << r->termination;
  ExpectRecovered(*r, kFourTruth);
  EXPECT_GE(r->model_refreshes, 2);
  EXPECT_LE(r->model_refreshes, o.max_refreshes);
  EXPECT_TRUE(r->discretisation_settled) << r->refresh_message;
  ASSERT_EQ(seen.size(),
            static_cast<size_t>(r->model_refreshes) + 1);   // the last call found nothing to change
  EXPECT_DOUBLE_EQ(seen.front(), r0->parameters[1].value);  // first called at the fixed model's solution
  ASSERT_EQ(r->starts.size(), 1u + static_cast<size_t>(r->model_refreshes));
  EXPECT_FALSE(r->starts[0].after_refresh);
  EXPECT_TRUE(r->starts.back().after_refresh);
  EXPECT_EQ(r->best_start, static_cast<int>(r->starts.size()) - 1);
  EXPECT_NE(FitReportText(*r).find("model rebuilt at the solution"), std::string::npos);
  const json doc = json::parse(FitReportJson(*r));
  EXPECT_EQ(doc["solver"]["model_refreshes"], r->model_refreshes);
  EXPECT_EQ(doc["solver"]["starts"].back()["after_refresh"], true);
  // The warm refit keeps the rebuilt model and refreshes again only where the solution moves.
  auto again = fitter->Refit();
  ASSERT_TRUE(again.ok()) << again.status().message();
  ExpectRecovered(*again, kFourTruth);
  EXPECT_TRUE(again->discretisation_settled);
}

TEST(Fitter, RefreshThatNeverSettlesStopsAndSaysSo) {
  const SampleSet data = Synthesize(FourTruth(), AstmGeometries(), 0.01, 24);
  FitOptions o;
  o.starts = 1;
  o.max_refreshes = 2;
  int calls = 0, last_used = 0;  // which refresh's factory built the last model
  o.refresh = [&calls, &last_used](const Paint&) -> ModelFactory {
    const int k = ++calls;
    return [k, &last_used](const Paint& p) {
      last_used = k;
      return testing::MakeStandIn(p, Grid());
    };
  };
  auto fitter = MakeFitter(kFour, o);
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->model_refreshes, 2);
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(last_used, 3);  // the factory past the cap is the one in use: the report was computed with it
  EXPECT_FALSE(r->discretisation_settled);
  EXPECT_NE(r->refresh_message.find("after 2 refreshes"), std::string::npos) << r->refresh_message;
  EXPECT_NE(FitReportText(*r).find("WARNING: " + r->refresh_message), std::string::npos);
}

TEST(Fitter, ReportJsonCarriesTheResults) {
  const SampleSet data = Synthesize(FourTruth(), AstmGeometries(), 0.01, 20);
  FitOptions o;
  o.starts = 2;
  auto fitter = MakeFitter(kFour, o);
  ASSERT_TRUE(fitter->SetSamples(data).ok());
  auto r = fitter->Fit();
  ASSERT_TRUE(r.ok());
  const json doc = json::parse(FitReportJson(*r));
  EXPECT_EQ(doc["schema"], "nacre.fit-report/1");
  EXPECT_EQ(doc["parameters"].size(), 4u);
  EXPECT_EQ(doc["parameters"][2]["path"], kFour[2]);
  EXPECT_EQ(doc["geometries"].size(), 6u);
  EXPECT_EQ(doc["geometries"][0]["normalized_residuals"].size(), Grid().size());
  EXPECT_EQ(doc["solver"]["model_evaluations"], r->model_evaluations);
  EXPECT_EQ(doc["covariance"]["correlation"].size(), 4u);
  const std::string text = FitReportText(*r);
  EXPECT_NE(text.find(kFour[0]), std::string::npos);
  EXPECT_NE(text.find("mean ΔE00"), std::string::npos);
}

// The printed report gives both uncertainties, labelled, when chi^2/dof exceeds 1 (issue 18, row 18: the
// demo's fit printed only the unscaled ones, 5 sigma from the truth at chi^2/dof 53), and only the one
// when it does not.
TEST(Fitter, ReportTextLabelsBothUncertaintiesWhenChi2Exceeds1) {
  FitReport r;
  FittedParameter p;
  p.path = "layers[1].flakes[0].pvc";
  p.value = 0.02;
  p.uncertainty = 1e-4;
  p.scaled_uncertainty = 1e-4 * std::sqrt(53.0);
  r.parameters = {p};
  r.correlation = {{1.0}};
  r.reduced_chi2 = 53;
  const std::string text = FitReportText(r);
  EXPECT_NE(text.find("value ± u from the samples' stated u [± u × Birge ratio 7.28 = sqrt(chi2/dof 53)"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("0.02 ± 0.0001 [± 0.00073]"), std::string::npos) << text;
  r.reduced_chi2 = 0.8;
  r.parameters[0].scaled_uncertainty = 1e-4;
  const std::string plain = FitReportText(r);
  EXPECT_EQ(plain.find("[±"), std::string::npos) << plain;
  EXPECT_NE(plain.find("(chi2/dof 0.8 <= 1: no scaling)"), std::string::npos) << plain;
}

TEST(Fitter, RejectsBadSetups) {
  auto params = ResolveFreeParameters(testing::kTestPaintJson, kFour);
  ASSERT_TRUE(params.ok());
  EXPECT_FALSE(Fitter::Create("{", *params, StandInFactory()).ok());
  EXPECT_FALSE(Fitter::Create(testing::kTestPaintJson, {}, StandInFactory()).ok());
  FitOptions o;
  o.starts = 0;
  EXPECT_FALSE(Fitter::Create(testing::kTestPaintJson, *params, StandInFactory(), o).ok());
  // A start that does not validate (flake thicker than its layer) is refused with the parser's message.
  auto broken = Fitter::Create(WithValues({{"layers[1].thickness_um", 0.2}}), *params, StandInFactory());
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.status().message().find("thickness_um"), std::string::npos) << broken.status().message();
  auto fitter = Fitter::Create(testing::kTestPaintJson, *params, StandInFactory());
  ASSERT_TRUE(fitter.ok());
  EXPECT_FALSE((*fitter)->Fit().ok());  // no samples
}

}  // namespace
}  // namespace nacre
