// Fitting a paint composition to measured BRDF samples. The composition stays a JSON document; each free
// parameter is a path into it (parameters.h). An evaluation writes the parameter values into the document,
// re-parses it with ParsePaint (so every evaluation is validated like a user's file), builds the model
// with a ModelFactory (the fast model in the tool; anything implementing SpectralBrdf in tests) and
// predicts every sample through the instrument's aperture (ApertureAveragedBrdf), so that measured and
// model peaks are comparable.
//
// The least-squares problem is solved with Ceres (hidden in fitter.cpp): one residual block per sample
// geometry, residuals (f_model - f_meas) / u per wavelength (FitSpace::kSpectral) or the whitened CIELAB
// difference of R = pi f (FitSpace::kLab), a robust loss per geometry, Ceres bounds, Levenberg–Marquardt,
// derivatives by finite differences (forward by default) that stay inside the bounds. Fit() first screens a
// deterministic Halton set of points in the bounds box and refines the best `starts` of them (the start
// composition is always one): interference colour is periodic in film thickness, so one local solve can stop
// in the wrong order. Refit() is the warm start for on-line fitting during a scan: AddSample(), then Refit()
// from the previous solution. docs/fit.md gives the weighting, the loss scale, the identifiability criterion
// and the measured speed.
//
// A Fitter is not thread-safe; use one per thread.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "base/status.h"
#include "model/core/aperture.h"
#include "model/core/brdf.h"
#include "model/fit/parameters.h"
#include "model/fit/samples.h"
#include "model/paint/paint.h"
#include "model/spectra/cie.h"
#include "model/spectra/color_space.h"

namespace nacre {

// Builds the (un-averaged) model of a composition. Returning an error marks the point as infeasible
// (the solver steps back). Its wavelengths need not match the samples': predictions are resampled.
using ModelFactory = std::function<StatusOr<std::unique_ptr<SpectralBrdf>>(const Paint& paint)>;

// A factory whose model has a discretisation fixed at one composition (the fast model's grid and Fourier
// order counts, fast::FixedGridFor, fixed at the start so that the model is smooth in the parameters) is
// only accurate near that composition. A ModelRefresh gets the fit's solution and returns the factory with
// the discretisation fixed there, or an empty function when that is the one in use (FitOptions::refresh).
using ModelRefresh = std::function<ModelFactory(const Paint& solution)>;

enum class FitSpace { kSpectral, kLab };
const char* ToString(FitSpace space);  // "spectral", "lab"
StatusOr<FitSpace> FitSpaceFromString(const std::string& text);

enum class RobustLoss { kNone, kHuber, kCauchy };
const char* ToString(RobustLoss loss);  // "none", "huber", "cauchy"
StatusOr<RobustLoss> RobustLossFromString(const std::string& text);

enum class Differences { kForward, kCentral };
const char* ToString(Differences d);  // "forward", "central"
StatusOr<Differences> DifferencesFromString(const std::string& text);

struct FitOptions {
  FitSpace space = FitSpace::kSpectral;
  RobustLoss loss = RobustLoss::kHuber;
  // A geometry is an outlier when its RMS normalised residual sqrt(|r|^2 / n) exceeds loss_scale: the
  // loss acts on each geometry's |r|^2 with the Ceres scale a = loss_scale * sqrt(n) (n residuals).
  double loss_scale = 2.0;
  int starts = 8;         // local solves in Fit(); 1 = only from the start composition
  int screen_points = 0;  // points screened before the starts are chosen; 0 = max(16 p, 8 starts)
  ApertureOptions aperture;
  // Forward differences with a 1e-6 step: p model evaluations per Jacobian (central: 2p), and on the
  // fast model the same final cost as central 1e-4 in less time (the figures: docs/benchmarks/fit.md,
  // "Fits" and "Derivatives").
  Differences differences = Differences::kForward;
  double relative_step = 1e-6;  // finite-difference step relative to a parameter's typical size
  int max_iterations = 50;      // per local solve
  double function_tolerance = 1e-9;
  double parameter_tolerance = 1e-9;
  // Interpolation of Ceres's projected line search on bounded problems: false = quadratic (cost values
  // only), true = Ceres's default cubic (a gradient, i.e. a finite-difference Jacobian, per trial step).
  bool cubic_line_search = false;
  // Most step-size trials of that line search per iteration (Ceres's default is 20; each trial costs a
  // model evaluation). docs/benchmarks/fit.md ("Line search") measures the choice.
  int line_search_steps = 20;
  Illuminant illuminant = Illuminant::kD65;
  Observer observer = Observer::k10Deg;
  // Singular values of the scaled Jacobian below rank_tolerance * the largest span its null space.
  double rank_tolerance = 1e-7;
  // A parameter is reported not identifiable when its standard uncertainty exceeds this fraction of its
  // typical size (docs/fit.md), or when it takes part in the Jacobian's null space.
  double unidentifiable_relative_u = 0.5;
  // Set: after the local solves, the factory is rebuilt at the solution and the fit solved again from it
  // with the new one, until the refresh returns an empty factory or max_refreshes solves were added
  // (docs/fit.md, "The model's discretisation follows the solution"). Every factory it returns becomes
  // the one in use (a refresh may keep state on that), also the one past max_refreshes, with which the
  // report is then computed.
  ModelRefresh refresh;
  int max_refreshes = 3;
};

struct FittedParameter {
  std::string path;
  double start = 0;
  double value = 0;
  double uncertainty = 0;         // standard uncertainty from the covariance (NaN when unavailable)
  double scaled_uncertainty = 0;  // uncertainty * max(1, sqrt(reduced chi^2)) (Birge ratio)
  double lower = 0, upper = 0;
  bool at_bound = false;
  bool identifiable = true;
  std::string note;  // why it is not identifiable, or that it sits at a bound
};

struct GeometryResidual {
  Geometry geometry;
  Lab measured, model;
  double delta_e00 = 0;
  double chi2 = 0;            // sum over wavelengths of ((f_model - f_meas) / u)^2
  double rms_normalized = 0;  // sqrt(chi2 / wavelengths)
  double max_abs_normalized = 0;
  double robust_weight = 1;        // rho'(|r|^2) of the loss: 1 = full weight
  std::vector<double> normalized;  // (f_model - f_meas) / u per wavelength
};

struct StartResult {
  std::vector<double> start;
  std::vector<double> solution;
  double initial_cost = 0;
  double final_cost = 0;
  int iterations = 0;
  bool from_screen = false;  // false: the start composition (or the previous solution for Refit)
  // true: a solve from the previous best solution with the model's discretisation rebuilt there
  // (FitOptions::refresh).
  bool after_refresh = false;
  // What Ceres asked for: cost-only evaluations and evaluations with the Jacobian (each of those costs
  // up to 2p (central) or p (forward) model evaluations beyond its base point), and line-search steps.
  int residual_evaluations = 0;
  int jacobian_evaluations = 0;
  int line_search_steps = 0;
};

struct FitReport {
  std::vector<FittedParameter> parameters;
  bool covariance_ok = false;
  std::string covariance_message;
  std::vector<std::vector<double>> correlation;  // p x p; NaN when the covariance is unavailable
  std::vector<double> singular_values;           // of the Jacobian in scaled parameters, decreasing
  int jacobian_rank = 0;
  std::vector<GeometryResidual> geometries;
  double mean_delta_e00 = 0, max_delta_e00 = 0;
  double chi2 = 0;          // spectral, over all samples and wavelengths (no robust loss)
  int dof = 0;              // residuals - parameters (spectral)
  double reduced_chi2 = 0;  // chi2 / dof (NaN when dof <= 0)
  double rms_normalized = 0;
  double fit_chi2 = 0;  // sum of squared residuals in the fitting space (spectral or whitened Lab)
  int fit_dof = 0;
  double cost = 0;  // the objective Ceres minimised (1/2 sum of the robust loss)
  FitSpace space = FitSpace::kSpectral;
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale = 0;
  int screen_points = 0;
  std::vector<StartResult> starts;
  int best_start = 0;
  int iterations = 0;  // sum over the local solves
  long model_evaluations = 0;
  double seconds = 0;
  bool converged = false;
  std::string termination;  // Ceres's message for the best start
  // Solves added after FitOptions::refresh rebuilt the model at the solution, and whether the refresh then
  // had nothing to change (false: the discretisation still moved after max_refreshes, or a solve with a
  // rebuilt model failed and the solution before it was kept; refresh_message says which).
  int model_refreshes = 0;
  bool discretisation_settled = true;
  std::string refresh_message;
  std::vector<double> wavelengths_nm;
  std::vector<double> values() const;
};

class Fitter {
 public:
  // `paint_json`: the start composition (its text); `parameters`: from ResolveFreeParameters.
  // Fails if the start does not parse or its model cannot be built.
  static StatusOr<std::unique_ptr<Fitter>> Create(std::string paint_json,
                                                  std::vector<FreeParameter> parameters, ModelFactory factory,
                                                  FitOptions options = {});
  ~Fitter();
  Fitter(const Fitter&) = delete;
  Fitter& operator=(const Fitter&) = delete;

  // Replaces the samples. Wavelengths must lie in 360–780 nm for kLab and for the ΔE00 of the report.
  Status SetSamples(SampleSet samples);
  // Appends one sample with the same wavelengths as the set (an on-line scan's next measurement).
  Status AddSample(BrdfSample sample);
  size_t num_samples() const;

  // Global fit: screen, then local solves from the best starts; the best becomes the current values.
  StatusOr<FitReport> Fit();
  // Local solve from the current values (the previous solution, or the start): the on-line warm start.
  StatusOr<FitReport> Refit();

  const std::vector<FreeParameter>& parameters() const;
  // Current parameter values (the last solution, or the start).
  std::vector<double> values() const;
  Status SetValues(const std::vector<double>& values);
  // The start document with the current values written in; every other field is kept as it was.
  std::string FittedPaintJson() const;

  // For tests and diagnostics, at parameter values x: the model's prediction of every sample
  // (f[s * nw + l]), the stacked residuals the solver sees (before the robust loss), and the Jacobian of
  // those residuals by the solver's finite differences (row-major, residuals x parameters).
  StatusOr<std::vector<double>> Predict(const std::vector<double>& x);
  StatusOr<std::vector<double>> Residuals(const std::vector<double>& x);
  StatusOr<std::vector<double>> Jacobian(const std::vector<double>& x);
  long model_evaluations() const;

 private:
  struct Impl;
  explicit Fitter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The report as JSON (the --report file) and as the text summary the CLI prints.
std::string FitReportJson(const FitReport& report);
std::string FitReportText(const FitReport& report);

}  // namespace nacre
