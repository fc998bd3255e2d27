// The fit's command-line options, shared by `nacre fit` (options as they are: --free, --quadrature, ...)
// and `nacre scan`'s on-line refit (the same options with a prefix: --fit-free, --fit-quadrature, ...):
// the fast model's accuracy options, the solver's options, and their translation into a ModelFactory,
// FitOptions and resolved free parameters. Header-only (inline) so that the commands that use it need no
// change to apps/nacre/CMakeLists.txt.
#pragma once

#include <algorithm>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "apps/nacre/cli.h"
#include "base/text_file.h"
#include "model/fast/fast_model.h"
#include "model/fit/fast_fit.h"
#include "model/fit/fitter.h"
#include "model/fit/parameters.h"
#include "model/paint/paint.h"

namespace nacre::cli {

// The fast model as the fit evaluates it.
struct FitModelArgs {
  int quadrature = 8;
  double fourier_tolerance = 1e-4;
  int threads = 0;
  int aperture_rings = 1;
};

// `prefix` is "" for `nacre fit` and "fit-" for `nacre scan` (--fit-quadrature ...).
inline void AddFitModelOptions(CLI::App* sub, FitModelArgs* m, const std::string& prefix = "") {
  const std::string what = prefix.empty() ? "Fast model: " : "On-line fit, fast model: ";
  sub->add_option("--" + prefix + "quadrature", m->quadrature,
                  what + "Gauss nodes on the escape cone and on each trapped segment (default " +
                      std::to_string(m->quadrature) + ")")
      ->check(NumberIn(2, 64));
  AddFourierToleranceOption(sub, &m->fourier_tolerance, what + "Fourier series tolerance (default 1e-4)",
                            "--" + prefix + "fourier-tolerance");
  AddThreadsOption(
      sub, &m->threads,
      what + "worker threads over wavelengths (0 = all; default " + std::to_string(m->threads) + ")",
      "--" + prefix + "threads");
  sub->add_option(
         "--" + prefix + "aperture-rings", m->aperture_rings,
         (prefix.empty() ? std::string() : std::string("On-line fit: ")) +
             "Rings of the aperture quadrature per cone (0 = axis only = 1 node, 1 = 7 nodes; default " +
             std::to_string(m->aperture_rings) + ")")
      ->check(NumberIn(0, 4));
}

// The fast model's options as the command line sets them, before a composition fixes its discretisation.
inline fast::FastModelOptions FastBaseOptions(const FitModelArgs& m, const WavelengthGrid& grid) {
  fast::FastModelOptions opt;
  opt.wavelengths = grid;
  opt.threads = m.threads;
  opt.SetQuadrature(m.quadrature);
  opt.fourier_tolerance = m.fourier_tolerance;
  return opt;
}

// The fast model with the grid of `grid_paint` and, at `geometries` (none: adaptive orders), the Fourier
// orders it needs there, for any composition (fast::FixedGridFor).
inline ModelFactory FastFactory(const FitModelArgs& m, const WavelengthGrid& grid, const Paint& grid_paint,
                                std::span<const Geometry> geometries = {}) {
  return FastFactoryFixedAt(FastBaseOptions(m, grid), grid_paint, geometries);
}

// The fast model for a fit: fixed at the start composition `start` and the data's `geometries`, so that
// it stays smooth in the parameters, and rebuilt at each solution where that discretisation has moved
// (sets o->refresh; model/fit/fast_fit.h).
inline ModelFactory FastFitFactory(const FitModelArgs& m, const WavelengthGrid& grid, const Paint& start,
                                   std::span<const Geometry> geometries, FitOptions* o) {
  FastFitModel fit = MakeFastFitModel(FastBaseOptions(m, grid), start, geometries);
  o->refresh = std::move(fit.refresh);
  return std::move(fit.factory);
}

// The solver's options and the free parameters.
struct FitSolverArgs {
  std::string free, bounds;
  std::string space = "spectral", loss = "huber", differences = "forward";
  double loss_scale = 2.0;
  int starts = 8;
  int max_iterations = 50;
  double relative_step = 1e-6;
  std::string prefix;  // "" or "fit-": how the options are spelt, for the messages that name them
};

// With `prefix` "fit-" (on-line refit) there is no --starts: each refit is one warm-started local solve.
// `required_free`: whether --free is required (it is for `nacre fit`; for `nacre scan` it turns the refit
// on). The help shows the defaults `a` holds.
inline void AddFitSolverOptions(CLI::App* sub, FitSolverArgs* a, const std::string& prefix,
                                bool required_free) {
  const std::string on = prefix.empty() ? "" : "On-line fit: ";
  a->prefix = prefix;
  auto* free =
      sub->add_option("--" + prefix + "free", a->free,
                      on + "Comma-separated JSON paths of the free parameters, e.g. layers[1].flakes[0].pvc,"
                           "layers[1].flakes[0].stack[0].thickness_nm");
  if (required_free) free->required();
  sub->add_option("--" + prefix + "bounds", a->bounds,
                  on + "Bounds overriding the defaults: PATH=LO:HI,... (either side may be empty)");
  sub->add_option("--" + prefix + "space", a->space,
                  on + "Residuals: spectral ((f - f_meas)/u) or lab (whitened ΔL, Δa, Δb of R = pi f)")
      ->check(CLI::IsMember({"spectral", "lab"}));
  sub->add_option("--" + prefix + "loss", a->loss,
                  on + "Robust loss per geometry: huber, cauchy or none (default huber)")
      ->check(CLI::IsMember({"huber", "cauchy", "none"}));
  sub->add_option(
         "--" + prefix + "loss-scale", a->loss_scale,
         on + "RMS normalised residual of a geometry above which the loss downweights it (default 2)")
      ->check(NumberIn(0, kInf, Ends::kOpenBelow));
  if (prefix.empty()) {
    sub->add_option("--starts", a->starts,
                    "Local solves from the best screened starts (1 = start composition only; default 8)")
        ->check(NumberIn(1, 1000));
  }
  sub->add_option(
         "--" + prefix + "max-iterations", a->max_iterations,
         on + (prefix.empty() ? "Iterations per local solve (default 50)"
                              : "Iterations per refit (default " + std::to_string(a->max_iterations) + ")"))
      ->check(NumberIn(1, 10000));
  sub->add_option("--" + prefix + "differences", a->differences,
                  on + "Finite differences: forward or central (default forward)")
      ->check(CLI::IsMember({"central", "forward"}));
  sub->add_option("--" + prefix + "relative-step", a->relative_step,
                  on + "Finite-difference step relative to a parameter's size (default 1e-6)")
      ->check(NumberIn(1e-10, 0.05));
}

inline FitOptions MakeFitOptions(const FitSolverArgs& a) {
  FitOptions o;
  o.space = ValueOrFail(FitSpaceFromString(a.space));
  o.loss = ValueOrFail(RobustLossFromString(a.loss));
  o.differences = ValueOrFail(DifferencesFromString(a.differences));
  o.loss_scale = a.loss_scale;
  o.starts = a.starts;
  o.max_iterations = a.max_iterations;
  o.relative_step = a.relative_step;
  return o;
}

inline std::string ReadFileOrFail(const std::string& path) { return ValueOrFail(ReadTextFile(path)); }

inline void WriteFileOrFail(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw BadInput(path + ": cannot write the file");
}

// Reads and validates the start composition; resolves --free/--bounds against it (bad input names the
// file or the path).
struct FitStart {
  std::string paint_json;
  Paint paint;
  std::vector<FreeParameter> parameters;
};
inline FitStart LoadFitStart(const std::string& paint_path, const FitSolverArgs& a) {
  FitStart s;
  s.paint_json = ReadFileOrFail(paint_path);
  auto p = ParsePaint(s.paint_json);
  if (!p.ok()) throw BadInput(paint_path + ": " + p.status().message());
  s.paint = *p;
  auto params = ResolveFreeParameters(s.paint_json, SplitList(a.free), a.bounds, "--" + a.prefix + "free",
                                      "--" + a.prefix + "bounds");
  if (!params.ok()) throw BadInput(params.status().message());
  s.parameters = std::move(params).value();
  return s;
}

}  // namespace nacre::cli
