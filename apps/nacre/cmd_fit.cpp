// `nacre fit`: fits a paint composition to measured BRDF samples (SAMPLES.csv + its JSON sidecar) with
// the fast model seen through the instrument's aperture; writes the fitted composition (every other field
// of the start kept) and a report. `nacre fit-synth`: synthetic SAMPLES.csv from a composition, for trying
// the fit and for tests. Reference: docs/commands/fit.md; method: docs/fit.md.
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "model/fast/fast_model.h"
#include "model/fit/fitter.h"
#include "model/fit/parameters.h"
#include "model/fit/samples.h"
#include "model/paint/paint.h"

namespace nacre::cli {
namespace {

struct ModelArgs {
  int quadrature = 8;
  double fourier_tolerance = 1e-4;
  int threads = 0;
  int aperture_rings = 1;
  double source_half_angle_deg = -1;    // < 0: from the sidecar, else the rig's default
  double detector_half_angle_deg = -1;
};

void AddModelOptions(CLI::App* sub, ModelArgs* m) {
  sub->add_option("--quadrature", m->quadrature, "Fast model: Gauss nodes on the escape cone (default 8)")
      ->check(CLI::Range(2, 64));
  sub->add_option("--fourier-tolerance", m->fourier_tolerance, "Fast model: Fourier series tolerance (default 1e-4)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--threads", m->threads, "Fast model: worker threads over wavelengths (0 = all; default 0)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--aperture-rings", m->aperture_rings,
                  "Rings of the aperture quadrature per cone (0 = axis only; default 1 = 7 nodes per cone)")
      ->check(CLI::Range(0, 4));
  sub->add_option("--source-half-angle", m->source_half_angle_deg,
                  "Source divergence half-angle in degrees (default: the sidecar's, else 0.5)")
      ->check(CLI::Range(0.0, 10.0));
  sub->add_option("--detector-half-angle", m->detector_half_angle_deg,
                  "Detector acceptance half-angle in degrees (default: the sidecar's, else 1.0)")
      ->check(CLI::Range(0.0, 10.0));
}

ModelFactory FastFactory(const ModelArgs& m, const WavelengthGrid& grid) {
  fast::FastModelOptions opt;
  opt.wavelengths = grid;
  opt.threads = m.threads;
  opt.escape_nodes = m.quadrature;
  opt.trapped_nodes = std::max(2, m.quadrature / 2);
  opt.fourier_tolerance = m.fourier_tolerance;
  return [opt](const Paint& paint) { return fast::MakeFastModel(paint, opt); };
}

std::string ReadFileOrFail(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BadInput(path + ": cannot open the file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFileOrFail(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw BadInput(path + ": cannot write the file");
}

struct FitArgs {
  std::string samples, paint, free, bounds, out, report;
  std::string space = "spectral", loss = "huber", differences = "central";
  double loss_scale = 2.0;
  int starts = 8;
  int max_iterations = 50;
  double relative_step = 1e-4;
  ModelArgs model;
};

void RunFit(const FitArgs& a) {
  FitOptions o;
  o.space = ValueOrFail(FitSpaceFromString(a.space));
  o.loss = ValueOrFail(RobustLossFromString(a.loss));
  o.differences = ValueOrFail(DifferencesFromString(a.differences));
  o.loss_scale = a.loss_scale;
  o.starts = a.starts;
  o.max_iterations = a.max_iterations;
  o.relative_step = a.relative_step;
  SampleSet samples = ValueOrFail(ReadSamples(a.samples));
  o.aperture.rings = a.model.aperture_rings;
  o.aperture.source_half_angle_deg = a.model.source_half_angle_deg >= 0 ? a.model.source_half_angle_deg
                                     : samples.metadata.source_half_angle_deg.value_or(o.aperture.source_half_angle_deg);
  o.aperture.detector_half_angle_deg = a.model.detector_half_angle_deg >= 0 ? a.model.detector_half_angle_deg
                                       : samples.metadata.detector_half_angle_deg.value_or(o.aperture.detector_half_angle_deg);
  if (!samples.metadata.source_half_angle_deg && a.model.source_half_angle_deg < 0) {
    std::cerr << "nacre fit: note: " << SidecarPath(a.samples) << " gives no aperture; assuming source "
              << o.aperture.source_half_angle_deg << "°, detector " << o.aperture.detector_half_angle_deg << "°\n";
  }
  const std::string paint_json = ReadFileOrFail(a.paint);
  {
    auto p = ParsePaint(paint_json);
    if (!p.ok()) throw BadInput(a.paint + ": " + p.status().message());
  }
  auto params = ResolveFreeParameters(paint_json, SplitList(a.free), a.bounds);
  if (!params.ok()) throw BadInput(params.status().message());
  const WavelengthGrid grid = ValueOrFail(WavelengthGrid::FromValues(samples.wavelengths_nm));
  auto fitter = Fitter::Create(paint_json, *params, FastFactory(a.model, grid), o);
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
  ModelArgs model;
};

void RunSynth(const SynthArgs& a) {
  const Paint paint = ValueOrFail(LoadPaint(a.paint));
  const WavelengthGrid grid = ValueOrFail(WavelengthGrid::FromStepName(a.grid));
  std::vector<Geometry> geos;
  if (a.geometries == "astm") {
    geos = AstmGeometries();
  } else if (a.geometries.rfind("scan:", 0) == 0) {
    char* end = nullptr;
    const long n = std::strtol(a.geometries.c_str() + 5, &end, 10);
    if (*end != '\0' || n < 4 || n > 100000) {
      throw BadInput("--geometries: '" + a.geometries + "'; expected scan:N with N in [4, 100000]");
    }
    geos = HemisphereScan(static_cast<int>(n));
  } else {
    throw BadInput("--geometries: '" + a.geometries + "'; expected astm or scan:N");
  }
  SyntheticOptions so;
  so.relative_u = a.relative_u;
  so.absolute_u_floor = a.absolute_u;
  so.seed = a.seed;
  so.aperture.rings = a.model.aperture_rings;
  so.aperture.source_half_angle_deg = a.model.source_half_angle_deg >= 0 ? a.model.source_half_angle_deg : 0.5;
  so.aperture.detector_half_angle_deg = a.model.detector_half_angle_deg >= 0 ? a.model.detector_half_angle_deg : 1.0;
  so.instrument = "nacre fit-synth (" + paint.name + ")";
  auto model = FastFactory(a.model, grid)(paint);
  if (!model.ok()) throw BadInput(a.paint + ": " + model.status().message());
  const SampleSet set = SynthesizeSamples(std::shared_ptr<const SpectralBrdf>(std::move(model).value()), geos, so);
  const Status st = WriteSamples(a.out, set);
  if (!st.ok()) throw BadInput(st.message());
  std::cout << "wrote " << set.samples.size() << " samples to " << a.out << " and " << SidecarPath(a.out) << "\n";
}

void Setup(CLI::App& app) {
  auto* sub = app.add_subcommand("fit", "Fit a paint composition to measured BRDF samples (Ceres; docs/fit.md)");
  auto a = std::make_shared<FitArgs>();
  sub->add_option("--samples", a->samples,
                  "SAMPLES.csv: theta_i,phi_i,theta_o,phi_o,f_<nm>...,u_<nm>... (sidecar SAMPLES.json beside it)")
      ->required();
  sub->add_option("--paint", a->paint, "Start composition (nacre.paint/1 JSON)")->required();
  sub->add_option("--free", a->free,
                  "Comma-separated JSON paths of the free parameters, e.g. layers[1].flakes[0].pvc,"
                  "layers[1].flakes[0].stack[0].thickness_nm")
      ->required();
  sub->add_option("--bounds", a->bounds, "Bounds overriding the defaults: PATH=LO:HI,... (either side may be empty)");
  sub->add_option("--space", a->space, "Residuals: spectral ((f - f_meas)/u) or lab (whitened ΔL, Δa, Δb of R = pi f)")
      ->check(CLI::IsMember({"spectral", "lab"}));
  sub->add_option("--loss", a->loss, "Robust loss per geometry: huber, cauchy or none (default huber)")
      ->check(CLI::IsMember({"huber", "cauchy", "none"}));
  sub->add_option("--loss-scale", a->loss_scale,
                  "RMS normalised residual of a geometry above which the loss downweights it (default 2)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--starts", a->starts, "Local solves from the best screened starts (1 = start composition only; default 8)")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--max-iterations", a->max_iterations, "Iterations per local solve (default 50)")
      ->check(CLI::Range(1, 10000));
  sub->add_option("--differences", a->differences, "Finite differences: central or forward (default central)")
      ->check(CLI::IsMember({"central", "forward"}));
  sub->add_option("--relative-step", a->relative_step, "Finite-difference step relative to a parameter's size (default 1e-4)")
      ->check(CLI::Range(1e-10, 0.05));
  sub->add_option("--out", a->out, "FITTED.json: the start composition with the fitted values")->required();
  sub->add_option("--report", a->report, "REPORT.json: values, uncertainties, correlations, residuals per geometry");
  AddModelOptions(sub, &a->model);
  sub->callback([a] { RunFit(*a); });

  auto* syn = app.add_subcommand("fit-synth", "Synthetic SAMPLES.csv/.json from a composition (fast model, aperture, noise)");
  auto s = std::make_shared<SynthArgs>();
  syn->add_option("--paint", s->paint, "Composition (nacre.paint/1 JSON)")->required();
  syn->add_option("--geometries", s->geometries, "astm (the 6 ASTM E2194 geometries) or scan:N (N-geometry hemisphere scan)");
  syn->add_option("--u", s->relative_u, "Relative standard uncertainty of f (default 0.01)")->check(CLI::Range(0.0, 1.0));
  syn->add_option("--u-floor", s->absolute_u, "Absolute floor of u in sr^-1 (default 1e-4)")->check(CLI::PositiveNumber);
  syn->add_option("--seed", s->seed, "Noise seed (default 1)");
  syn->add_option("--grid", s->grid, "Wavelength step over 380-780 nm: 10, 5 or 1 (default 10)");
  syn->add_option("--out", s->out, "SAMPLES.csv to write (the sidecar goes beside it)")->required();
  AddModelOptions(syn, &s->model);
  syn->callback([s] { RunSynth(*s); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
