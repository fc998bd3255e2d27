// Benchmark of the fit with the fast model (a bench program printing tables; not run by CTest).
//   fit_bench [eval|derivatives|fit|fit-differences|refresh] [--paint FILE] [--grid STEP] [--rings N]
//   [--quadrature N]
//             [--starts N] [--scan N] [--max-iterations N] [--cases SAMPLES:FREE,...] [--differences
//             central|forward]
//             [--cubic-line-search] [--line-search-steps N] [--no-refresh]
// eval:        seconds per model evaluation (build + predict all samples through the aperture), by
//              aperture rings, on the 6 ASTM geometries and a 200-geometry scan.
// derivatives: error of forward and central differences at several relative steps against a Richardson
//              extrapolation of central differences (the reference), on the fast model.
// fit:         fit time and model evaluations, 4 and 8 free parameters, ASTM and 200-sample scans, from
//              synthetic data of the same paint with perturbed values (--cases picks some, e.g. 6:4,200:8;
//              --max-iterations caps each local solve, for a reduced measurement of the slow cases).
// fit-differences: the same fit with forward and with central differences (relative steps 1e-6..1e-4):
//              model evaluations, time, final cost and ΔE00 — what "fastest at equal accuracy" means for a
//              fit.
// refresh:     fits whose solution lies where the model discretises differently from the start (narrower or
//              wider flake lobes, more flakes), with the model fixed at the start and with it following the
//              solution (FitOptions::refresh, as `nacre fit` does); --no-refresh makes the other modes fix
//              it.
// Medians of repeated runs where a run is short; single runs (stated) where a fit takes seconds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/fast/fast_model.h"
#include "model/fit/fast_fit.h"
#include "model/fit/fitter.h"
#include "model/fit/parameters.h"
#include "model/fit/samples.h"
#include "model/paint/paint.h"

namespace nacre {
namespace {

using json = nlohmann::ordered_json;

struct Args {
  std::string what = "all";
  std::string paint = std::string(NACRE_DATA_DIR) + "/paints/ershov_pearl_over_blue.json";
  double grid_step = 20;
  int rings = 1;
  int quadrature = 6;
  int starts = 4;
  int scan = 200;
  int max_iterations = 50;
  std::string cases = "6:4,6:8,200:4,200:8";
  Differences differences = Differences::kForward;
  bool cubic_line_search = false;
  int line_search_steps = -1;  // -1: FitOptions' default
  bool refresh = true;         // the fits rebuild the model at their solution, as `nacre fit` does
};

std::string ReadText(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  NACRE_CHECK(f != nullptr) << path;
  std::string s;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

fast::FastModelOptions BaseOptions(const Args& a) {
  fast::FastModelOptions o;
  o.wavelengths = WavelengthGrid::Uniform(380, 780, a.grid_step);
  o.SetQuadrature(a.quadrature);
  o.threads = 1;
  return o;
}

// The model of the synthetic data: the fast model with its own discretisation at the truth.
ModelFactory Factory(const Args& a, const Paint& grid_paint) {
  return FastFactoryFixedAt(BaseOptions(a), grid_paint);
}

const std::vector<std::string> kPaths8 = {"layers[2].flakes[0].pvc",
                                          "layers[2].flakes[0].orientation_sigma_deg",
                                          "layers[2].flakes[0].stack[1].thickness_nm",
                                          "layers[2].pigments[0].pvc",
                                          "layers[1].flakes[0].pvc",
                                          "layers[2].thickness_um",
                                          "layers[1].flakes[0].orientation_sigma_deg",
                                          "layers[0].binder.n"};

std::string Perturbed(const std::string& text, const std::vector<std::string>& paths, double factor) {
  json doc = json::parse(text);
  for (const std::string& p : paths) {
    json::json_pointer ptr(ToJsonPointer(*ParseParameterPath(p)));
    double v = doc[ptr].get<double>();
    // Indices stay physical: scale n - 1.
    v = p.find("binder.n") != std::string::npos ? 1 + (v - 1) * factor : v * factor;
    doc[ptr] = v;
  }
  return doc.dump();
}

SampleSet Synthesize(const Args& a, const std::string& truth, const std::vector<Geometry>& geos) {
  auto paint = ParsePaint(truth);
  NACRE_CHECK(paint.ok()) << paint.status().message();
  auto model = Factory(a, *paint)(*paint);
  NACRE_CHECK(model.ok()) << model.status().message();
  SyntheticOptions so;
  so.relative_u = 0.01;
  so.seed = 5;
  so.aperture.rings = a.rings;  // the same quadrature as the fit: isolates the fit from aperture error
  return SynthesizeSamples(std::shared_ptr<const SpectralBrdf>(std::move(model).value()), geos, so);
}

// A fitter of `paths` from `start` for data at `geometries` (they fix the model's Fourier orders), with
// the model fixed at `fixed_at` (null: at the start).
std::unique_ptr<Fitter> MakeFitter(const Args& a, const std::string& start,
                                   const std::vector<std::string>& paths, FitOptions o,
                                   const std::vector<Geometry>& geometries, const Paint* fixed_at = nullptr) {
  auto params = ResolveFreeParameters(start, paths);
  NACRE_CHECK(params.ok()) << params.status().message();
  o.aperture.rings = a.rings;
  auto start_paint = ParsePaint(start);
  NACRE_CHECK(start_paint.ok()) << start_paint.status().message();
  // One grid and order count for every composition, fixed at the start and, unless --no-refresh, rebuilt
  // at each solution where it has moved (model/fit/fast_fit.h).
  FastFitModel model = MakeFastFitModel(BaseOptions(a), fixed_at ? *fixed_at : *start_paint, geometries);
  if (a.refresh) o.refresh = model.refresh;
  auto f = Fitter::Create(start, *params, model.factory, o);
  NACRE_CHECK(f.ok()) << f.status().message();
  return std::move(f).value();
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BenchEval(const Args& a, const std::string& paint) {
  std::printf(
      "\nModel evaluation (build + all samples through the aperture), %g nm grid, quadrature %d, 1 thread\n",
      a.grid_step, a.quadrature);
  std::printf(
      "| geometries | aperture rings | nodes per cone | s per evaluation (median of 3) "
      "|\n|---|---|---|---|\n");
  for (int n : {6, a.scan}) {
    const std::vector<Geometry> geos = n == 6 ? AstmGeometries() : HemisphereScan(n);
    for (int rings : {0, 1, 2}) {
      if (n > 6 && rings > 1) continue;
      Args b = a;
      b.rings = rings;
      const SampleSet data = Synthesize(b, paint, geos);
      FitOptions o;
      auto fitter = MakeFitter(b, paint, {kPaths8[0]}, o, geos);
      NACRE_CHECK(fitter->SetSamples(data).ok());
      std::vector<double> t;
      for (int k = 0; k < 3; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        NACRE_CHECK(fitter->Predict({0.0019 * (1 + 0.01 * (k + 1))}).ok());
        t.push_back(Seconds(t0));
      }
      std::sort(t.begin(), t.end());
      std::printf("| %d | %d | %d | %.3f |\n", n, rings, 1 + 3 * rings * (rings + 1), t[1]);
    }
  }
}

void BenchDerivatives(const Args& a, const std::string& paint) {
  std::printf("\nFinite-difference Jacobian vs Richardson reference (6 ASTM geometries, %zu parameters)\n",
              kPaths8.size());
  std::printf(
      "| scheme | relative step | evaluations per Jacobian | max column error (relative) | worst column | "
      "max two-sided column error | median column error |\n"
      "|---|---|---|---|---|---|---|\n");
  const std::vector<Geometry> geos = AstmGeometries();
  const SampleSet data = Synthesize(a, paint, geos);
  FitOptions o;
  auto ref_fitter = MakeFitter(a, paint, kPaths8, o, geos);
  NACRE_CHECK(ref_fitter->SetSamples(data).ok());
  const std::vector<double> x = ref_fitter->values();
  const size_t np = x.size();
  // Reference: Richardson extrapolation of central differences at h and h/2 (h = 1e-3 relative); where a
  // neighbour is not a valid composition (a film as thick as its flake allows), of one-sided differences
  // on the valid side (first order: 2 d(h/2) - d(h)).
  const auto r0 = ref_fitter->Residuals(x);
  NACRE_CHECK(r0.ok()) << r0.status().message();
  std::vector<std::vector<double>> ref(np);
  std::vector<char> two_sided(np, 1);
  for (size_t j = 0; j < np; ++j) {
    const auto at = [&](double dx) {
      std::vector<double> xs = x;
      xs[j] += dx;
      return ref_fitter->Residuals(xs);
    };
    const double h = 1e-3 * std::abs(x[j]);
    const bool plus_ok = at(h).ok(), minus_ok = at(-h).ok();
    NACRE_CHECK(plus_ok || minus_ok) << kPaths8[j] << ": no valid neighbour";
    const auto diff = [&](double hh) {
      std::vector<double> d(r0->size());
      if (plus_ok && minus_ok) {
        const auto rp = at(hh), rm = at(-hh);
        for (size_t i = 0; i < d.size(); ++i) d[i] = ((*rp)[i] - (*rm)[i]) / (2 * hh);
      } else {
        const double s = plus_ok ? 1 : -1;
        const auto r1 = at(s * hh);
        for (size_t i = 0; i < d.size(); ++i) d[i] = ((*r1)[i] - (*r0)[i]) / (s * hh);
      }
      return d;
    };
    const auto d1 = diff(h), d2 = diff(h / 2);
    const double w = plus_ok && minus_ok ? 4.0 / 3 : 2.0, v = plus_ok && minus_ok ? 1.0 / 3 : 1.0;
    ref[j].resize(d1.size());
    for (size_t i = 0; i < d1.size(); ++i) ref[j][i] = w * d2[i] - v * d1[i];
    two_sided[j] = plus_ok && minus_ok;
    if (!(plus_ok && minus_ok))
      std::printf("(reference for %s: one-sided, a neighbour is not valid)\n", kPaths8[j].c_str());
  }
  for (Differences d : {Differences::kForward, Differences::kCentral}) {
    for (double step : {1e-7, 1e-6, 1e-5, 1e-4, 1e-3}) {
      FitOptions fo;
      fo.differences = d;
      fo.relative_step = step;
      auto fitter = MakeFitter(a, paint, kPaths8, fo, geos);
      NACRE_CHECK(fitter->SetSamples(data).ok());
      const long e0 = fitter->model_evaluations();
      const auto J = fitter->Jacobian(x);
      NACRE_CHECK(J.ok());
      const long evals = fitter->model_evaluations() - e0;
      double worst = 0, worst_two_sided = 0;
      size_t worst_j = 0;
      std::vector<double> errors;
      for (size_t j = 0; j < np; ++j) {
        double err = 0, norm = 0;
        for (size_t i = 0; i < ref[j].size(); ++i) {
          err += std::pow((*J)[i * np + j] - ref[j][i], 2);
          norm += ref[j][i] * ref[j][i];
        }
        const double e = std::sqrt(err / std::max(norm, 1e-300));
        if (e > worst) worst = e, worst_j = j;
        if (two_sided[j]) worst_two_sided = std::max(worst_two_sided, e);
        errors.push_back(e);
      }
      std::sort(errors.begin(), errors.end());
      std::printf("| %s | %.0e | %ld | %.2e | %s | %.2e | %.2e |\n", ToString(d), step, evals, worst,
                  kPaths8[worst_j].c_str(), worst_two_sided, errors[errors.size() / 2]);
    }
  }
}

std::vector<std::pair<int, size_t>> Cases(const Args& a) {
  std::vector<std::pair<int, size_t>> out;
  for (const std::string& c : SplitList(a.cases)) {
    const size_t colon = c.find(':');
    NACRE_CHECK(colon != std::string::npos) << "--cases: '" << c << "'; expected SAMPLES:FREE";
    const int n = std::stoi(c.substr(0, colon));
    const size_t np = std::stoul(c.substr(colon + 1));
    NACRE_CHECK(n >= 4 && np >= 1 && np <= kPaths8.size()) << "--cases: '" << c << "'";
    out.push_back({n, np});
  }
  return out;
}

void PrintFitRow(int n, size_t np, const FitReport& r, const char* extra) {
  const double per_it = r.iterations > 0 ? double(r.model_evaluations) / r.iterations : 0;
  int res = 0, jac = 0, ls = 0, starts = 0, refreshed = 0;
  // r.starts also holds the solves again after the model's discretisation was refreshed at the solution.
  for (const StartResult& s : r.starts) {
    ++(s.after_refresh ? refreshed : starts);
    res += s.residual_evaluations;
    jac += s.jacobian_evaluations;
    ls += s.line_search_steps;
  }
  const std::string start_cell =
      refreshed > 0 ? std::to_string(starts) + " + " + std::to_string(refreshed) + " refreshed"
                    : std::to_string(starts);
  std::printf("| %d | %zu | %s | %d | %d / %d / %d | %ld | %.1f | %.1f | %.3f | %.4g | %.3f | %s%s |\n", n,
              np, start_cell.c_str(), r.iterations, res, jac, ls, r.model_evaluations, per_it, r.seconds,
              r.model_evaluations ? r.seconds / r.model_evaluations : 0.0, r.cost, r.mean_delta_e00,
              r.converged ? "yes" : "no", extra);
  std::fflush(stdout);
}

void BenchFit(const Args& a, const std::string& paint) {
  std::printf(
      "\nFits from a start with every free value x 0.85 (n: 1 + 0.85 (n - 1)); synthetic data, 1%% noise;"
      " starts = %d; max %d iterations per solve; %s differences; %s line search, %s trials; one run each\n",
      a.starts, a.max_iterations, ToString(a.differences), a.cubic_line_search ? "cubic" : "quadratic",
      a.line_search_steps >= 0 ? std::to_string(a.line_search_steps).c_str() : "default");
  std::printf(
      "| samples | free | starts | iterations | Ceres cost / Jacobian evaluations / line-search steps |"
      " model evaluations | evaluations per iteration | seconds | s per evaluation | final cost | mean ΔE00 |"
      " converged |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [n, np] : Cases(a)) {
    const std::vector<Geometry> geos = n == 6 ? AstmGeometries() : HemisphereScan(n);
    const SampleSet data = Synthesize(a, paint, geos);
    const std::vector<std::string> paths(kPaths8.begin(), kPaths8.begin() + static_cast<long>(np));
    const std::string start = Perturbed(paint, paths, 0.85);
    FitOptions o;
    o.starts = a.starts;
    o.max_iterations = a.max_iterations;
    o.differences = a.differences;
    o.cubic_line_search = a.cubic_line_search;
    if (a.line_search_steps >= 0) o.line_search_steps = a.line_search_steps;
    auto fitter = MakeFitter(a, start, paths, o, geos);
    NACRE_CHECK(fitter->SetSamples(data).ok());
    auto r = fitter->Fit();
    NACRE_CHECK(r.ok()) << r.status().message();
    PrintFitRow(
        n, np, *r,
        r->iterations >= a.max_iterations * static_cast<int>(r->starts.size()) ? " (iteration cap)" : "");
  }
}

// Forward vs central differences in a whole fit: the cheaper Jacobian (p instead of 2p evaluations) only
// wins if it does not cost iterations or accuracy.
void BenchFitDifferences(const Args& a, const std::string& paint) {
  std::printf(
      "\nForward vs central differences in a fit (start: free values x 0.85; 1 start; max %d iterations)\n",
      a.max_iterations);
  std::printf(
      "| samples | free | scheme | relative step | iterations | model evaluations | evaluations per "
      "iteration |"
      " seconds | s per evaluation | final cost | mean ΔE00 | converged |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [n, np] : Cases(a)) {
    const std::vector<Geometry> geos = n == 6 ? AstmGeometries() : HemisphereScan(n);
    const SampleSet data = Synthesize(a, paint, geos);
    const std::vector<std::string> paths(kPaths8.begin(), kPaths8.begin() + static_cast<long>(np));
    const std::string start = Perturbed(paint, paths, 0.85);
    for (const auto& [d, step] :
         {std::pair{Differences::kCentral, 1e-4}, std::pair{Differences::kForward, 1e-4},
          std::pair{Differences::kForward, 1e-6}}) {
      FitOptions o;
      o.starts = 1;
      o.max_iterations = a.max_iterations;
      o.differences = d;
      o.relative_step = step;
      auto fitter = MakeFitter(a, start, paths, o, geos);
      NACRE_CHECK(fitter->SetSamples(data).ok());
      auto r = fitter->Fit();
      NACRE_CHECK(r.ok()) << r.status().message();
      std::printf("| %d | %zu | %s | %.0e | %d | %ld | %.1f | %.1f | %.3f | %.6g | %.4f | %s |\n", n, np,
                  ToString(d), step, r->iterations, r->model_evaluations,
                  r->iterations > 0 ? double(r->model_evaluations) / r->iterations : 0.0, r->seconds,
                  r->model_evaluations ? r->seconds / r->model_evaluations : 0.0, r->cost, r->mean_delta_e00,
                  r->converged ? "yes" : "no");
      std::fflush(stdout);
    }
  }
}

// Fits of the Ershov pearl's flake spreads and its clear coat's flake concentration from its nominal
// composition (the start) to a truth that the fast model discretises differently: narrower lobes (more
// escape nodes and Fourier orders), wider ones (fewer orders), three times the flakes. The data: the fast
// model at the truth with its own discretisation, 1 % noise, the 6 ASTM geometries. Each fit with the
// model fixed at the start, following the solution (FitOptions::refresh), and fixed at the truth (which
// no user has: it shows what the discretisation alone costs, apart from the problem's own minima).
void BenchRefresh(const Args& a, const std::string& paint) {
  const std::vector<std::string> paths = {"layers[1].flakes[0].orientation_sigma_deg",
                                          "layers[2].flakes[0].orientation_sigma_deg",
                                          "layers[1].flakes[0].pvc"};
  std::printf(
      "\nModel fixed at the start, following the solution, fixed at the truth (%g nm grid, quadrature %d, "
      "%d aperture ring(s), 6 ASTM geometries, 1 %% noise, 1 start, 1 thread; one run each)\n",
      a.grid_step, a.quadrature, a.rings);
  std::printf(
      "| truth | model | refreshes | escape nodes at the end | sigma 1 | sigma 2 | pvc 1 |"
      " worst abs(value - truth) / u | mean ΔE00 | model evaluations | seconds |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Truth {
    const char* name;
    double sigma_factor, pvc_factor;
  };
  auto start_paint = ParsePaint(paint);
  NACRE_CHECK(start_paint.ok());
  for (const Truth& t : {Truth{"sigma 2.5°", 0.5, 1}, Truth{"sigma 10°", 2, 1}, Truth{"pvc 1 x 3", 1, 3}}) {
    json doc = json::parse(paint);
    std::vector<double> truth;
    for (const std::string& p : paths) {
      json::json_pointer ptr(ToJsonPointer(*ParseParameterPath(p)));
      doc[ptr] =
          doc[ptr].get<double>() * (p.find("sigma") != std::string::npos ? t.sigma_factor : t.pvc_factor);
      truth.push_back(doc[ptr].get<double>());
    }
    const std::string truth_json = doc.dump();
    auto truth_paint = ParsePaint(truth_json);
    NACRE_CHECK(truth_paint.ok());
    const SampleSet data = Synthesize(a, truth_json, AstmGeometries());
    for (int mode = 0; mode < 3; ++mode) {  // fixed at the start, following, fixed at the truth
      Args b = a;
      b.refresh = mode == 1;
      FitOptions o;
      o.starts = 1;
      o.max_iterations = a.max_iterations;
      auto fitter = MakeFitter(b, paint, paths, o, AstmGeometries(), mode == 2 ? &*truth_paint : nullptr);
      NACRE_CHECK(fitter->SetSamples(data).ok());
      auto r = fitter->Fit();
      NACRE_CHECK(r.ok()) << r.status().message();
      double worst_z = 0;
      for (size_t i = 0; i < paths.size(); ++i)
        worst_z =
            std::max(worst_z, std::abs(r->parameters[i].value - truth[i]) / r->parameters[i].uncertainty);
      auto at = ParsePaint(fitter->FittedPaintJson());
      NACRE_CHECK(at.ok());
      const Paint& grid_at = mode == 0 ? *start_paint : mode == 2 ? *truth_paint : *at;
      std::printf("| %s | %s | %d%s | %d | %.4g | %.4g | %.4g | %.1f | %.3f | %ld | %.1f |\n", t.name,
                  mode == 0   ? "fixed at the start"
                  : mode == 1 ? "following the solution"
                              : "fixed at the truth",
                  r->model_refreshes, r->discretisation_settled ? "" : " (not settled)",
                  fast::FixedGridFor(grid_at, BaseOptions(a)).escape_nodes, r->parameters[0].value,
                  r->parameters[1].value, r->parameters[2].value, worst_z, r->mean_delta_e00,
                  r->model_evaluations, r->seconds);
      std::fflush(stdout);
    }
  }
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) {
  nacre::Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    const auto next = [&] {
      NACRE_CHECK(i + 1 < argc) << s << " needs a value";
      return std::string(argv[++i]);
    };
    if (s == "--paint")
      a.paint = next();
    else if (s == "--grid")
      a.grid_step = std::stod(next());
    else if (s == "--rings")
      a.rings = std::stoi(next());
    else if (s == "--quadrature")
      a.quadrature = std::stoi(next());
    else if (s == "--starts")
      a.starts = std::stoi(next());
    else if (s == "--scan")
      a.scan = std::stoi(next());
    else if (s == "--max-iterations")
      a.max_iterations = std::stoi(next());
    else if (s == "--cases")
      a.cases = next();
    else if (s == "--cubic-line-search")
      a.cubic_line_search = true;
    else if (s == "--no-refresh")
      a.refresh = false;
    else if (s == "--line-search-steps")
      a.line_search_steps = std::stoi(next());
    else if (s == "--differences") {
      auto d = nacre::DifferencesFromString(next());
      NACRE_CHECK(d.ok()) << d.status().message();
      a.differences = *d;
    } else
      a.what = s;
  }
  const std::string paint = nacre::ReadText(a.paint);
  std::printf("fit_bench %s: paint %s\n", a.what.c_str(), a.paint.c_str());
  if (a.what == "eval" || a.what == "all") nacre::BenchEval(a, paint);
  if (a.what == "derivatives" || a.what == "all") nacre::BenchDerivatives(a, paint);
  if (a.what == "fit" || a.what == "all") nacre::BenchFit(a, paint);
  if (a.what == "fit-differences") nacre::BenchFitDifferences(a, paint);
  if (a.what == "refresh") nacre::BenchRefresh(a, paint);
  return 0;
}
