// `nacre fit`: fits a paint composition to measured BRDF samples (SAMPLES.csv + its JSON sidecar) with
// the fast model seen through the instrument's aperture; writes the fitted composition (every other field
// of the start kept) and a report. `nacre fit-synth`: synthetic SAMPLES.csv from a composition, for trying
// the fit and for tests. Reference: docs/commands/fit.md; method: docs/fit.md.
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "apps/nacre/fit_options.h"
#include "model/fast/fast_model.h"
#include "model/fit/fitter.h"
#include "model/fit/parameters.h"
#include "model/fit/samples.h"
#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"

namespace nacre::cli {
namespace {

struct ModelArgs {
  FitModelArgs fast;
  double source_half_angle_deg = -1;  // < 0: from the sidecar, else the rig's default
  double detector_half_angle_deg = -1;
};

void AddModelOptions(CLI::App* sub, ModelArgs* m) {
  AddFitModelOptions(sub, &m->fast);
  CLI::Option* source =
      sub->add_option("--source-half-angle-deg", m->source_half_angle_deg,
                      "Source divergence half-angle in degrees (default: the sidecar's, else 0.5)")
          ->check(NumberIn(0, 10));
  AddDeprecatedSpelling(sub, "--source-half-angle", source, &m->source_half_angle_deg, NumberIn(0, 10));
  CLI::Option* detector =
      sub->add_option("--detector-half-angle-deg", m->detector_half_angle_deg,
                      "Detector acceptance half-angle in degrees (default: the sidecar's, else 1.0)")
          ->check(NumberIn(0, 10));
  AddDeprecatedSpelling(sub, "--detector-half-angle", detector, &m->detector_half_angle_deg, NumberIn(0, 10));
}

struct FitArgs {
  std::string samples, paint, out, report;
  FitSolverArgs solver;
  ModelArgs model;
};

void RunFit(const FitArgs& a) {
  FitOptions o = MakeFitOptions(a.solver);
  SampleSet samples = ValueOrFail(ReadSamples(a.samples));
  o.aperture.rings = a.model.fast.aperture_rings;
  o.aperture.source_half_angle_deg =
      a.model.source_half_angle_deg >= 0
          ? a.model.source_half_angle_deg
          : samples.metadata.source_half_angle_deg.value_or(o.aperture.source_half_angle_deg);
  o.aperture.detector_half_angle_deg =
      a.model.detector_half_angle_deg >= 0
          ? a.model.detector_half_angle_deg
          : samples.metadata.detector_half_angle_deg.value_or(o.aperture.detector_half_angle_deg);
  if (!samples.metadata.source_half_angle_deg && a.model.source_half_angle_deg < 0) {
    std::cerr << "nacre fit: note: " << SidecarPath(a.samples) << " gives no aperture; assuming source "
              << o.aperture.source_half_angle_deg << "°, detector " << o.aperture.detector_half_angle_deg
              << "°\n";
  }
  const FitStart start = LoadFitStart(a.paint, a.solver);
  const WavelengthGrid grid = ValueOrFail(WavelengthGrid::FromValues(samples.wavelengths_nm));
  std::vector<Geometry> geometries;
  for (const BrdfSample& sample : samples.samples) geometries.push_back(sample.geometry);
  ModelFactory factory = FastFitFactory(a.model.fast, grid, start.paint, geometries, &o);  // sets o.refresh
  auto fitter = Fitter::Create(start.paint_json, start.parameters, std::move(factory), o);
  if (!fitter.ok()) throw BadInput(a.paint + ": " + fitter.status().message());
  auto set = (*fitter)->SetSamples(std::move(samples));
  if (!set.ok()) throw BadInput(a.samples + ": " + set.message());
  auto report = (*fitter)->Fit();
  if (!report.ok()) throw InternalError(report.status().message());
  WriteFileOrFail(a.out, (*fitter)->FittedPaintJson());
  if (!a.report.empty()) WriteFileOrFail(a.report, FitReportJson(*report));
  std::cout << FitReportText(*report);
}

struct SynthArgs {
  std::string paint, geometries = "astm", out;
  double relative_u = 0.01, absolute_u = 1e-4;
  std::uint64_t seed = 1;
  std::string grid = "10";
  std::string model_name = "fast";
  double target_rel_error = 0.01;
  double time_budget_s = 0;
  ModelArgs model;
};

// Truth from the full Monte Carlo model (explicit flakes): its detector cone is the aperture (a
// collimated source, the cone's half-angle as the detector's); no noise is added beyond the Monte Carlo's
// own, and u combines its standard error with the stated instrument u: u^2 = u_mc^2 + (u_rel f)^2 + floor^2.
SampleSet SynthesizeFull(const SynthArgs& a, const Paint& paint, const WavelengthGrid& grid,
                         const std::vector<Geometry>& geos) {
  MonteCarloOptions opt;
  opt.flakes = FlakeTreatment::kExplicit;
  opt.wavelengths_nm = grid.nm();
  opt.threads = a.model.fast.threads;
  opt.seed = a.seed;
  opt.target_rel_error = a.target_rel_error;
  opt.time_budget_s = a.time_budget_s;
  opt.cone_half_angle_deg = a.model.detector_half_angle_deg > 0 ? a.model.detector_half_angle_deg : 2.0;
  opt.progress = ::isatty(STDERR_FILENO) != 0;
  auto mc = MonteCarloBrdf::Create(paint, opt);
  if (!mc.ok()) throw BadInput(a.paint + ": " + mc.status().message());
  const std::vector<SpectralBrdf::Query> queries = QueriesFor(geos);
  const size_t nw = grid.nm().size();
  std::vector<double> f(queries.size() * nw), u(f.size());
  (*mc)->EvalBatch(queries, f, u);
  SampleSet set;
  set.wavelengths_nm = grid.nm();
  for (size_t q = 0; q < geos.size(); ++q) {
    BrdfSample b{geos[q], {}, {}};
    for (size_t l = 0; l < nw; ++l) {
      const double fv = f[q * nw + l], umc = u[q * nw + l];
      b.f.push_back(fv);
      b.u.push_back(std::sqrt(umc * umc + std::pow(a.relative_u * fv, 2) + a.absolute_u * a.absolute_u));
    }
    set.samples.push_back(std::move(b));
  }
  set.metadata.instrument = "nacre fit-synth --model full (" + paint.name + ", target relative error " +
                            std::to_string(a.target_rel_error) + ", seed " + std::to_string(a.seed) + ")";
  set.metadata.source_half_angle_deg = 0.0;
  set.metadata.detector_half_angle_deg = opt.cone_half_angle_deg;
  return set;
}

void RunSynth(const SynthArgs& a) {
  const Paint paint = ValueOrFail(LoadPaint(a.paint));
  const WavelengthGrid grid = ValueOrFail(WavelengthGrid::FromStepName(a.grid));
  // The count N of "prefix:N", within [lo, hi]; -1 if the value has another prefix.
  auto count_after = [&](const std::string& prefix, long lo, long hi) -> int {
    if (a.geometries.rfind(prefix, 0) != 0) return -1;
    char* end = nullptr;
    const long n = std::strtol(a.geometries.c_str() + prefix.size(), &end, 10);
    if (*end != '\0' || n < lo || n > hi) {
      throw BadInput("--geometries: '" + a.geometries + "'; expected " + prefix + "N with N in [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return static_cast<int>(n);
  };
  std::vector<Geometry> geos;
  if (a.geometries == "astm") {
    geos = AstmGeometries();
  } else if (const int n = count_after("scan:", 4, 100000); n >= 0) {
    geos = HemisphereScan(n);
  } else if (const int m = count_after("astm+plane:", 1, 1000); m >= 0) {
    geos = AstmWithPlaneSweep(m);
  } else {
    throw BadInput("--geometries: '" + a.geometries + "'; expected astm, scan:N or astm+plane:N");
  }
  if (a.model_name == "full") {
    const SampleSet set = SynthesizeFull(a, paint, grid, geos);
    const Status st = WriteSamples(a.out, set);
    if (!st.ok()) throw BadInput(st.message());
    std::cout << "wrote " << set.samples.size() << " samples (full model) to " << a.out << " and "
              << SidecarPath(a.out) << "\n";
    return;
  }
  SyntheticOptions so;
  so.relative_u = a.relative_u;
  so.absolute_u_floor = a.absolute_u;
  so.seed = a.seed;
  so.aperture.rings = a.model.fast.aperture_rings;
  so.aperture.source_half_angle_deg =
      a.model.source_half_angle_deg >= 0 ? a.model.source_half_angle_deg : 0.5;
  so.aperture.detector_half_angle_deg =
      a.model.detector_half_angle_deg >= 0 ? a.model.detector_half_angle_deg : 1.0;
  so.instrument = "nacre fit-synth (" + paint.name + ")";
  auto model = FastFactory(a.model.fast, grid, paint)(paint);
  if (!model.ok()) throw BadInput(a.paint + ": " + model.status().message());
  const SampleSet set =
      SynthesizeSamples(std::shared_ptr<const SpectralBrdf>(std::move(model).value()), geos, so);
  const Status st = WriteSamples(a.out, set);
  if (!st.ok()) throw BadInput(st.message());
  std::cout << "wrote " << set.samples.size() << " samples to " << a.out << " and " << SidecarPath(a.out)
            << "\n";
}

void Setup(CLI::App& app) {
  auto* sub =
      app.add_subcommand("fit", "Fit a paint composition to measured BRDF samples (Ceres; docs/fit.md)");
  auto a = std::make_shared<FitArgs>();
  sub->add_option(
         "--samples", a->samples,
         "SAMPLES.csv: theta_i,phi_i,theta_o,phi_o,f_<nm>...,u_<nm>... (sidecar SAMPLES.json beside it)")
      ->required();
  AddPaintOption(sub, &a->paint, "start composition (nacre.paint/1 JSON)")->required();
  AddFitSolverOptions(sub, &a->solver, "", /*required_free=*/true);
  sub->add_option("--out", a->out, "FITTED.json: the start composition with the fitted values")->required();
  sub->add_option("--report", a->report,
                  "REPORT.json: values, uncertainties, correlations, residuals per geometry");
  AddModelOptions(sub, &a->model);
  sub->callback([a] { RunFit(*a); });

  auto* syn = app.add_subcommand("fit-synth",
                                 "Synthetic SAMPLES.csv/.json from a composition (fast model with aperture "
                                 "and noise, or the full model)");
  auto s = std::make_shared<SynthArgs>();
  AddPaintOption(syn, &s->paint)->required();
  syn->add_option(
      "--geometries", s->geometries,
      "astm (the 6 ASTM E2194 geometries), scan:N (N-geometry hemisphere scan) or astm+plane:N (the "
      "ASTM geometries and N in their plane of incidence)");
  syn->add_option("--u", s->relative_u, "Relative standard uncertainty of f (default 0.01)")
      ->check(NumberIn(0, 1));
  syn->add_option("--u-floor", s->absolute_u, "Absolute floor of u in sr^-1 (default 1e-4)")
      ->check(NumberIn(0, kInf, Ends::kOpenBelow));
  syn->add_option("--seed", s->seed, "Noise seed (default 1)");
  AddWavelengthGridOption(syn, &s->grid);
  syn->add_option("--out", s->out, "SAMPLES.csv to write (the sidecar goes beside it)")->required();
  syn->add_option("--model", s->model_name,
                  "fast (default) or full (Monte Carlo, explicit flakes; its detector cone = "
                  "--detector-half-angle-deg, "
                  "default 2, with a collimated source)")
      ->check(CLI::IsMember({"fast", "full"}));
  syn->add_option("--target-rel-error", s->target_rel_error,
                  "full: stop when every value's relative standard error is below this (default 0.01)")
      ->check(NumberIn(0, 1));
  CLI::Option* budget = syn->add_option("--time-budget-s", s->time_budget_s,
                                        "full: stop after this many seconds per incidence (0: none)")
                            ->check(NumberIn(0, kInf));
  AddDeprecatedSpelling(syn, "--time-budget", budget, &s->time_budget_s, NumberIn(0, kInf));
  AddModelOptions(syn, &s->model);
  syn->callback([s] { RunSynth(*s); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
