// `nacre brdf`: the spectral BRDF of a paint at given geometries, by a paint model chosen by name, as
// spectra, XYZ or CIELAB of the reflectance factor R = pi f. Reference: docs/commands/brdf.md.
//
// Adding a model: give it a name in kModelNames and a branch in MakeModel(); every model is evaluated
// through SpectralBrdf::EvalBatch, which also returns standard errors (zero for deterministic models;
// printed as u_ columns with --with-errors).
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "base/geometry.h"
#include "model/core/brdf.h"
#include "model/fast/fast_model.h"
#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::cli {
namespace {

struct BrdfArgs {
  std::string paint;
  std::string geometry;
  bool astm = false;
  std::string model = "fast";
  std::string output = "spectral";
  std::string illuminant = "D65";
  std::string observer = "10";
  std::string grid = "10";
  int threads = 0;
  bool with_errors = false;
  // Fast model.
  int quadrature = 8;
  double fourier_tolerance = 1e-4;
  bool independent_paths = false;
  // Monte Carlo models (full, mc-implicit).
  double target_rel_error = 0.01;
  double time_budget_s = 0;
  uint64_t seed = 1;
  double cone_deg = 2.0;
  std::string flake_placement = "independent";
};

const char* const kModelNames =
    "fast, full (Monte Carlo, explicit flakes), mc-implicit (Monte Carlo, fast-model physics)";

FlakePlacementMode ParsePlacement(const std::string& s) {
  auto m = FlakePlacementModeFromString(s);
  if (!m.ok()) throw BadInput("--flake-placement: " + m.status().message());
  return *m;
}

// Rows evaluated and written at a time (fast model): 16384 rows of 41 wavelengths are 5 MB of values.
constexpr size_t kRowsPerChunk = 16384;

std::unique_ptr<SpectralBrdf> MakeModel(const BrdfArgs& a, const Paint& paint, const WavelengthGrid& grid,
                                        Progress* progress) {
  if (a.model == "fast") {
    fast::FastModelOptions opt;
    opt.wavelengths = grid;
    opt.threads = a.threads;
    opt.SetQuadrature(a.quadrature);
    opt.fourier_tolerance = a.fourier_tolerance;
    opt.correlated_paths = !a.independent_paths;
    opt.solve_progress = [progress](size_t done, size_t total) {
      progress->Update("wavelengths solved", done, total);
    };
    auto m = fast::MakeFastModel(paint, opt);
    if (!m.ok()) throw BadInput(a.paint + ": " + m.status().message());
    return std::move(m).value();
  }
  if (a.model == "full" || a.model == "mc-implicit") {
    MonteCarloOptions opt;
    opt.flakes = a.model == "full" ? FlakeTreatment::kExplicit : FlakeTreatment::kImplicit;
    opt.wavelengths_nm = grid.nm();
    opt.threads = a.threads;
    opt.seed = a.seed;
    opt.target_rel_error = a.target_rel_error;
    opt.time_budget_s = a.time_budget_s;
    opt.cone_half_angle_deg = a.cone_deg;
    opt.placement = ParsePlacement(a.flake_placement);
    opt.progress = ::isatty(STDERR_FILENO) != 0;
    auto m = MonteCarloBrdf::Create(paint, opt);
    if (!m.ok()) throw BadInput(a.paint + ": " + m.status().message());
    return std::move(m).value();
  }
  throw BadInput("--model: '" + a.model + "'; expected one of: " + kModelNames);
}

// One output row: the geometry, then the values (spectral f, or XYZ / Lab of R = pi f) and, with
// errors, their standard errors. fq and uq are the row's nw values and errors.
void AppendRow(const BrdfArgs& a, const Geometry& g, std::span<const double> fq, std::span<const double> uq,
               const std::optional<Colorimetry>& colorimetry, std::ostream& out) {
  const size_t nw = fq.size();
  std::vector<double> row{g.in.theta_deg, g.in.phi_deg, g.out.theta_deg, g.out.phi_deg};
  if (a.output == "spectral") {
    row.insert(row.end(), fq.begin(), fq.end());
    if (a.with_errors) row.insert(row.end(), uq.begin(), uq.end());
  } else {
    std::vector<double> r(nw);
    for (size_t l = 0; l < nw; ++l) r[l] = kPi * fq[l];
    const Xyz xyz = colorimetry->ToXyz(r);
    std::array<double, 3> v{xyz.X, xyz.Y, xyz.Z};
    if (a.output == "lab") {
      const Lab lab = XyzToLab(xyz, colorimetry->white());
      v = {lab.L, lab.a, lab.b};
    }
    row.insert(row.end(), v.begin(), v.end());
    if (a.with_errors) {
      // Standard errors of XYZ from independent per-wavelength errors of R = pi f.
      std::array<double, 3> ue{};
      for (int c = 0; c < 3; ++c) {
        double s = 0;
        for (size_t l = 0; l < nw; ++l) s += std::pow(colorimetry->weights(c)[l] * kPi * uq[l], 2);
        ue[c] = std::sqrt(s);
      }
      if (a.output == "lab") {
        // Propagate the XYZ covariance (the same per-wavelength errors feed X, Y and Z) through the
        // Jacobian of XYZ -> Lab, taken by central differences.
        double cov[3][3] = {};
        for (size_t l = 0; l < nw; ++l) {
          const double var = std::pow(kPi * uq[l], 2);
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
              cov[i][j] += colorimetry->weights(i)[l] * colorimetry->weights(j)[l] * var;
        }
        double jac[3][3];
        for (int j = 0; j < 3; ++j) {
          const double h = 1e-6 * std::max(1.0, std::abs(j == 0 ? xyz.X : j == 1 ? xyz.Y : xyz.Z));
          Xyz lo = xyz, hi = xyz;
          (j == 0 ? lo.X : j == 1 ? lo.Y : lo.Z) -= h;
          (j == 0 ? hi.X : j == 1 ? hi.Y : hi.Z) += h;
          const Lab a1 = XyzToLab(lo, colorimetry->white()), a2 = XyzToLab(hi, colorimetry->white());
          jac[0][j] = (a2.L - a1.L) / (2 * h);
          jac[1][j] = (a2.a - a1.a) / (2 * h);
          jac[2][j] = (a2.b - a1.b) / (2 * h);
        }
        for (int i = 0; i < 3; ++i) {
          double var = 0;
          for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) var += jac[i][j] * cov[j][k] * jac[i][k];
          ue[static_cast<size_t>(i)] = std::sqrt(std::max(0.0, var));
        }
      }
      row.insert(row.end(), ue.begin(), ue.end());
    }
  }
  WriteCsvRow(out, row);
}

void Run(const BrdfArgs& a) {
  if (a.astm == !a.geometry.empty()) throw BadInput("give exactly one of --geometry and --astm-e2194");
  if (a.output != "spectral" && a.output != "xyz" && a.output != "lab")
    throw BadInput("--output: '" + a.output + "'; expected spectral, xyz or lab");
  ParsePlacement(a.flake_placement);  // a bad value is an error whatever the model
  auto illuminant = IlluminantFromString(a.illuminant);
  if (!illuminant.ok()) throw BadInput("--illuminant: " + illuminant.status().message());
  auto observer = ObserverFromString(a.observer);
  if (!observer.ok()) throw BadInput("--observer: " + observer.status().message());
  auto grid = WavelengthGrid::FromStepName(a.grid);
  if (!grid.ok()) throw BadInput("--grid: " + grid.status().message());
  const std::vector<Geometry> geoms = ReadGeometries(a.astm, a.geometry);
  const Paint paint = ValueOrFail(LoadPaint(a.paint));
  Progress progress("nacre: brdf");
  const std::unique_ptr<SpectralBrdf> model = MakeModel(a, paint, *grid, &progress);

  const std::vector<SpectralBrdf::Query> queries = QueriesFor(geoms);
  const size_t nw = model->wavelengths_nm().size();
  std::vector<double> f, u;
  bool computed = false;  // every row at once (Monte Carlo), else chunk by chunk below
  if (const auto* mc = dynamic_cast<const MonteCarloBrdf*>(model.get())) {
    computed = true;
    // The Monte Carlo run itself, for what stopped it: a target that was not reached is said.
    MonteCarloResult r = mc->Run(queries);
    f = std::move(r.f);
    if (a.with_errors) u = std::move(r.u);
    for (const MonteCarloStats& st : r.stats) {
      if (st.reached_target || !(a.target_rel_error > 0)) continue;
      const AnglesDeg in = AnglesFromDirection(st.wi);
      const bool by_paths = st.paths >= mc->options().max_paths * static_cast<uint64_t>(st.wavelength_groups);
      std::cerr << "nacre: brdf: warning: at incidence theta_i = " << FormatDouble(in.theta_deg)
                << ", phi_i = " << FormatDouble(in.phi_deg) << " the target relative error "
                << FormatDouble(a.target_rel_error) << " was not reached: " << std::setprecision(3)
                << st.max_rel_error << " after " << st.paths << " paths in " << st.seconds
                << " s (stopped by " << (by_paths ? "the path limit" : "--time-budget-s") << ")" << std::endl;
    }
  }

  std::vector<std::string> header{"theta_i", "phi_i", "theta_o", "phi_o"};
  std::vector<std::string> value_names;
  if (a.output == "spectral") {
    for (double nm : model->wavelengths_nm()) value_names.push_back("f_" + FormatDouble(nm));
  } else if (a.output == "xyz") {
    value_names = {"X", "Y", "Z"};
  } else {
    value_names = {"L", "a", "b"};
  }
  for (const auto& n : value_names) header.push_back(n);
  if (a.with_errors)
    for (const auto& n : value_names) header.push_back("u_" + n);
  std::ostringstream out;
  WriteCsvHeader(out, header);
  std::optional<Colorimetry> colorimetry;
  if (a.output != "spectral") colorimetry = ValueOrFail(Colorimetry::Create(*grid, *illuminant, *observer));
  // Rows go out as they are computed, kRowsPerChunk at a time, so memory stays flat for any number of
  // rows (issue 18 row 1: 2.2 GB for a million rows when the whole CSV was held) and a long run shows
  // its progress.
  for (size_t first = 0; first < geoms.size(); first += kRowsPerChunk) {
    const size_t n = std::min(kRowsPerChunk, geoms.size() - first);
    std::span<const double> fc, uc;
    if (computed) {
      fc = std::span<const double>(f).subspan(first * nw, n * nw);
      if (a.with_errors) uc = std::span<const double>(u).subspan(first * nw, n * nw);
    } else {
      f.assign(n * nw, 0);
      u.assign(a.with_errors ? n * nw : 0, 0);
      model->EvalBatch(std::span<const SpectralBrdf::Query>(queries).subspan(first, n), f, u);
      fc = f;
      uc = u;
    }
    for (size_t q = 0; q < n; ++q)
      AppendRow(a, geoms[first + q], fc.subspan(q * nw, nw),
                a.with_errors ? uc.subspan(q * nw, nw) : std::span<const double>(), colorimetry, out);
    WriteStdoutOrFail(out.str());
    out.str("");
    if (geoms.size() > kRowsPerChunk) progress.Update("geometries", first + n, geoms.size());
  }
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<BrdfArgs>();
  CLI::App* sub = app.add_subcommand(
      "brdf",
      "Spectral BRDF (sr^-1, top-surface mirror reflection excluded) of a paint at given geometries, or XYZ "
      "/ "
      "CIELAB of the reflectance factor pi f; prints theta_i,phi_i,theta_o,phi_o then the values");
  AddPaintOption(sub, &args->paint)->required();
  AddGeometryOptions(sub, &args->geometry, &args->astm);
  sub->add_option("--model", args->model, std::string("paint model: ") + kModelNames)->default_val("fast");
  sub->add_option("--output", args->output, "spectral (f_<nm> columns), xyz or lab (of R = pi f)")
      ->default_val("spectral");
  AddColourOptions(sub, &args->illuminant, &args->observer, "xyz, lab");
  AddWavelengthGridOption(sub, &args->grid);
  AddThreadsOption(sub, &args->threads, "worker threads (0: all cores)")->default_val(0);
  sub->add_flag("--with-errors", args->with_errors, "also print standard errors (u_ columns; 0 for fast)");
  AddQuadratureOption(sub, &args->quadrature,
                      "fast model: quadrature nodes on the escape cone and on each trapped segment")
      ->default_val(8);
  AddFourierToleranceOption(sub, &args->fourier_tolerance, "fast model: Fourier series tolerance")
      ->default_val(1e-4);
  sub->add_flag(
      "--independent-paths", args->independent_paths,
      "fast model: every path independent, without the correlated paths in flake layers (the physics "
      "of mc-implicit; docs/model.md section 1)");
  sub->add_option("--target-rel-error", args->target_rel_error,
                  "full, mc-implicit: stop when every value's relative standard error is below this")
      ->default_val(0.01);
  sub->add_option(
         "--time-budget-s", args->time_budget_s,
         "full, mc-implicit: stop after this many seconds per incidence (0: none; not deterministic)")
      ->default_val(0);
  sub->add_option("--seed", args->seed,
                  "full, mc-implicit: random seed (same seed, same result on any thread count)")
      ->default_val(1);
  AddDetectorConeOption(sub, &args->cone_deg, "full, mc-implicit: half-angle of the detector cone (degrees)")
      ->default_val(2.0);
  sub->add_option("--flake-placement", args->flake_placement,
                  "full: independent (discs may interpenetrate) or non-overlapping (hard core)")
      ->default_val("independent");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
