// `nacre compare-models`: the fast model, the full Monte Carlo model (explicit flakes) and the
// implicit-flake Monte Carlo side by side at given geometries: luminance factor Y of R = pi f, CIELAB,
// relative differences and CIEDE2000 colour differences, as a table or CSV. The fast model is averaged
// over the same detector cone as the Monte Carlo estimates, so that differences are the models', not the
// estimator's. Reference: docs/commands/compare-models.md; the models' accuracy: docs/model-accuracy.md.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "base/geometry.h"
#include "model/core/aperture.h"
#include "model/core/brdf.h"
#include "model/fast/fast_model.h"
#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "model/spectra/color_difference.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::cli {
namespace {

struct CompareArgs {
  std::string paint;
  std::string geometry;
  bool astm = false;
  std::string grid = "10";
  std::string illuminant = "D65";
  std::string observer = "10";
  double cone_deg = 2;
  double target_rel_error = 0.01;
  double time_budget_s = 0;
  uint64_t seed = 1;
  uint64_t max_paths = 1ull << 24;
  int threads = 0;
  bool csv = false;
  bool no_full = false;
  bool no_implicit = false;
  std::string flake_placement = "independent";
};

struct ModelValues {
  std::string name;
  std::vector<double> f, u;  // [q * nw + l]
  double seconds = 0;
  // Compared with the fast model with every path independent (the implicit Monte Carlo's physics), not
  // with the default fast model, whose correlated paths in flake layers the implicit walk does not have.
  bool vs_independent = false;
};

// The options, checked and parsed: what the models and the output are computed from.
struct CompareInputs {
  FlakePlacementMode placement;
  Illuminant illuminant;
  Observer observer;
  WavelengthGrid grid;
  std::vector<Geometry> geoms;
  Paint paint;
  std::vector<SpectralBrdf::Query> queries;
  size_t nw() const { return grid.size(); }
  size_t nq() const { return queries.size(); }
};

// The models' values: models[0] is the default fast model, then the Monte Carlo models in order.
struct ComparedModels {
  std::vector<ModelValues> models;
  std::optional<ModelValues> fast_independent;
  // The fast model Monte Carlo model k is compared with.
  const ModelValues& FastFor(size_t k) const {
    return models[k].vs_independent && fast_independent ? *fast_independent : models[0];
  }
};

struct Colour {
  double Y = 0, uY = 0;
  Lab lab;
};

CompareInputs ParseInputs(const CompareArgs& a) {
  if (a.astm == !a.geometry.empty()) throw BadInput("give exactly one of --geometry and --astm-e2194");
  if (!(a.target_rel_error >= 0)) throw BadInput("--target-rel-error: expected a value >= 0");
  if (!(a.time_budget_s >= 0)) throw BadInput("--time-budget-s: expected a value >= 0");
  if (a.target_rel_error == 0 && a.time_budget_s == 0 && a.max_paths == 0) {
    throw BadInput("--target-rel-error 0 needs --time-budget-s or --max-paths to stop");
  }
  auto placement = FlakePlacementModeFromString(a.flake_placement);
  if (!placement.ok()) throw BadInput("--flake-placement: " + placement.status().message());
  auto illuminant = IlluminantFromString(a.illuminant);
  if (!illuminant.ok()) throw BadInput("--illuminant: " + illuminant.status().message());
  auto observer = ObserverFromString(a.observer);
  if (!observer.ok()) throw BadInput("--observer: " + observer.status().message());
  auto grid = WavelengthGrid::FromStepName(a.grid);
  if (!grid.ok()) throw BadInput("--grid: " + grid.status().message());
  std::vector<Geometry> geoms = ReadGeometries(a.astm, a.geometry);
  Paint paint = ValueOrFail(LoadPaint(a.paint));
  std::vector<SpectralBrdf::Query> queries = QueriesFor(geoms);
  return CompareInputs{*placement,       *illuminant,      *observer,         std::move(grid).value(),
                       std::move(geoms), std::move(paint), std::move(queries)};
}

// The fast model over the Monte Carlo's detector cone; correlated: with its correlated paths in flake
// layers (the default), compared with the full model; without, with the implicit Monte Carlo.
ModelValues FastOverCone(const CompareArgs& a, const CompareInputs& in, bool correlated,
                         const std::string& name) {
  fast::FastModelOptions fo;
  fo.wavelengths = in.grid;
  fo.threads = a.threads;
  fo.correlated_paths = correlated;
  auto fm = fast::MakeFastModel(in.paint, fo);
  if (!fm.ok()) throw BadInput(a.paint + ": " + fm.status().message());
  ApertureOptions ao;
  ao.source_half_angle_deg = 0;
  ao.detector_half_angle_deg = a.cone_deg;
  ao.rings = 4;
  const ApertureAveragedBrdf cone(std::shared_ptr<const SpectralBrdf>(std::move(fm).value()), ao);
  const size_t n = in.nq() * in.nw();
  ModelValues v{name, std::vector<double>(n), std::vector<double>(n, 0.0), 0};
  const auto t0 = std::chrono::steady_clock::now();
  cone.EvalBatch(in.queries, v.f, {});
  v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return v;
}

ModelValues MonteCarlo(const CompareArgs& a, const CompareInputs& in, FlakeTreatment mode) {
  MonteCarloOptions mo;
  mo.flakes = mode;
  mo.wavelengths_nm = in.grid.nm();
  mo.cone_half_angle_deg = a.cone_deg;
  mo.target_rel_error = a.target_rel_error;
  mo.time_budget_s = a.time_budget_s;
  mo.seed = a.seed;
  mo.placement = in.placement;
  mo.max_paths = std::max(a.max_paths, mo.min_paths);
  mo.threads = a.threads;
  mo.progress = isatty(STDERR_FILENO) != 0;
  auto mc = MonteCarloBrdf::Create(in.paint, mo);
  if (!mc.ok()) throw BadInput(a.paint + ": " + mc.status().message());
  const MonteCarloResult r = (*mc)->Run(in.queries);
  ModelValues v{(*mc)->Name(), r.f, r.u, 0};
  v.vs_independent = mode == FlakeTreatment::kImplicit;
  for (const auto& s : r.stats) v.seconds += s.seconds;
  return v;
}

ComparedModels RunModels(const CompareArgs& a, const CompareInputs& in) {
  ComparedModels cm;
  cm.models.push_back(FastOverCone(a, in, true, "fast"));
  if (!a.no_implicit) cm.fast_independent = FastOverCone(a, in, false, "fast-independent");
  if (!a.no_full) cm.models.push_back(MonteCarlo(a, in, FlakeTreatment::kExplicit));
  if (!a.no_implicit) cm.models.push_back(MonteCarlo(a, in, FlakeTreatment::kImplicit));
  return cm;
}

// Y of R = pi f with its standard uncertainty from u, and CIELAB, at geometry q.
Colour ColourOf(const Colorimetry& col, const ModelValues& m, size_t q, size_t nw) {
  std::vector<double> r(nw);
  double s = 0;
  for (size_t l = 0; l < nw; ++l) {
    r[l] = kPi * m.f[q * nw + l];
    s += std::pow(col.weights(1)[l] * kPi * m.u[q * nw + l], 2);
  }
  const Xyz xyz = col.ToXyz(r);
  return Colour{xyz.Y, std::sqrt(s), XyzToLab(xyz, col.white())};
}

// Largest relative spectral difference of model b from model a, over wavelengths where a is not tiny.
double MaxRel(const ModelValues& ref, const ModelValues& b, size_t q, size_t nw) {
  double peak = 0, mx = 0;
  for (size_t l = 0; l < nw; ++l) peak = std::max(peak, std::abs(ref.f[q * nw + l]));
  for (size_t l = 0; l < nw; ++l) {
    const double fr = ref.f[q * nw + l];
    if (std::abs(fr) < 1e-3 * peak) continue;
    mx = std::max(mx, std::abs(b.f[q * nw + l] - fr) / std::abs(fr));
  }
  return mx;
}

void WriteCsv(std::ostream& out, const CompareInputs& in, const ComparedModels& cm, const Colorimetry& col) {
  const std::vector<ModelValues>& models = cm.models;
  std::vector<std::string> header{"theta_i", "phi_i", "theta_o", "phi_o"};
  for (const auto& m : models) {
    for (const char* c : {"Y_", "uY_", "L_", "a_", "b_"}) header.push_back(c + m.name);
  }
  for (size_t k = 1; k < models.size(); ++k) {
    const std::string vs = cm.FastFor(k).name + "_vs_" + models[k].name;
    header.push_back("dY_" + vs);
    header.push_back("maxrel_" + vs);
    header.push_back("dE00_" + vs);
  }
  WriteCsvHeader(out, header);
  for (size_t q = 0; q < in.nq(); ++q) {
    const Geometry& g = in.geoms[q];
    std::vector<double> row{g.in.theta_deg, g.in.phi_deg, g.out.theta_deg, g.out.phi_deg};
    std::vector<Colour> cs;
    for (const auto& m : models) {
      cs.push_back(ColourOf(col, m, q, in.nw()));
      row.insert(row.end(), {cs.back().Y, cs.back().uY, cs.back().lab.L, cs.back().lab.a, cs.back().lab.b});
    }
    for (size_t k = 1; k < models.size(); ++k) {
      const Colour f = ColourOf(col, cm.FastFor(k), q, in.nw());
      row.push_back((f.Y - cs[k].Y) / cs[k].Y);
      row.push_back(MaxRel(models[k], cm.FastFor(k), q, in.nw()));
      row.push_back(DeltaE2000(cs[k].lab, f.lab));
    }
    WriteCsvRow(out, row);
  }
}

// The table's header lines: the paint, the cone, each model's run time, then the column names.
void WriteTableHead(std::ostream& out, const CompareArgs& a, const CompareInputs& in,
                    const ComparedModels& cm) {
  char buf[512];
  out << "# " << in.paint.name << " (" << a.paint << "); cone half-angle " << FormatDouble(a.cone_deg)
      << " deg; Y of R = pi f, " << a.illuminant << " / " << a.observer << " deg\n";
  for (const auto& m : cm.models) {
    std::snprintf(buf, sizeof(buf), "# %-12s %8.2f s\n", m.name.c_str(), m.seconds);
    out << buf;
  }
  if (cm.fast_independent) {
    std::snprintf(buf, sizeof(buf), "# %-12s %8.2f s\n", cm.fast_independent->name.c_str(),
                  cm.fast_independent->seconds);
    out << buf;
  }
  std::snprintf(buf, sizeof(buf), "%-22s %8s", "geometry (ti,pi,to,po)", "Y_fast");
  out << buf;
  for (size_t k = 1; k < cm.models.size(); ++k) {
    std::snprintf(buf, sizeof(buf), " %17s %8s %8s %7s", ("Y_" + cm.models[k].name + " +- u").c_str(), "dY%",
                  "maxrel%", "dE00");
    out << buf;
  }
  out << "\n";
}

void WriteTable(std::ostream& out, const CompareArgs& a, const CompareInputs& in, const ComparedModels& cm,
                const Colorimetry& col) {
  const std::vector<ModelValues>& models = cm.models;
  WriteTableHead(out, a, in, cm);
  char buf[512];
  for (size_t q = 0; q < in.nq(); ++q) {
    const Geometry& g = in.geoms[q];
    std::snprintf(buf, sizeof(buf), "%5.1f,%5.1f,%5.1f,%5.1f %8.3f", g.in.theta_deg, g.in.phi_deg,
                  g.out.theta_deg, g.out.phi_deg, ColourOf(col, models[0], q, in.nw()).Y);
    out << buf;
    for (size_t k = 1; k < models.size(); ++k) {
      const Colour c0 = ColourOf(col, cm.FastFor(k), q, in.nw());
      const Colour ck = ColourOf(col, models[k], q, in.nw());
      std::snprintf(buf, sizeof(buf), " %8.3f +- %6.3f %+8.2f %8.2f %7.2f", ck.Y, ck.uY,
                    100 * (c0.Y - ck.Y) / ck.Y, 100 * MaxRel(models[k], cm.FastFor(k), q, in.nw()),
                    DeltaE2000(ck.lab, c0.lab));
      out << buf;
    }
    out << "\n";
  }
  out << "# dY%: (fast - model) / model of Y; maxrel%: largest |f_fast - f| / f over wavelengths; "
         "dE00: CIEDE2000 between fast and the model\n";
  if (cm.fast_independent) {
    out << "# mc-implicit is compared with the fast model with every path independent (its physics; "
           "Y_fast is the default model, with correlated paths in flake layers)\n";
  }
}

void Run(const CompareArgs& a) {
  const CompareInputs in = ParseInputs(a);
  const ComparedModels cm = RunModels(a, in);
  const Colorimetry col = ValueOrFail(Colorimetry::Create(in.grid, in.illuminant, in.observer));
  std::ostringstream out;
  if (a.csv) {
    WriteCsv(out, in, cm, col);
  } else {
    WriteTable(out, a, in, cm, col);
  }
  WriteStdoutOrFail(out.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* sub = app.add_subcommand("compare-models",
                                     "The fast model, the full Monte Carlo model (explicit flakes) and the "
                                     "implicit-flake Monte Carlo side by "
                                     "side: Y, CIELAB, relative differences and CIEDE2000 per geometry");
  AddPaintOption(sub, &args->paint)->required();
  AddGeometryOptions(sub, &args->geometry, &args->astm);
  AddWavelengthGridOption(sub, &args->grid);
  AddColourOptions(sub, &args->illuminant, &args->observer);
  AddDetectorConeOption(sub, &args->cone_deg, "detector cone half-angle in degrees")->default_val(2);
  sub->add_option("--target-rel-error", args->target_rel_error,
                  "Monte Carlo: stop at this relative standard error of every geometry's spectral mean")
      ->default_val(0.01);
  sub->add_option("--time-budget-s", args->time_budget_s,
                  "Monte Carlo: stop after this many seconds per incidence direction (0: none)")
      ->default_val(0);
  sub->add_option("--max-paths", args->max_paths, "Monte Carlo: at most this many paths per incidence")
      ->default_val(1ull << 24);
  sub->add_option("--seed", args->seed, "Monte Carlo seed")->default_val(1);
  sub->add_option("--flake-placement", args->flake_placement,
                  "full model: independent (discs may interpenetrate) or non-overlapping (hard core)")
      ->default_val("independent");
  AddThreadsOption(sub, &args->threads, "worker threads (0: all cores)")->default_val(0);
  sub->add_flag("--csv", args->csv, "CSV instead of the table");
  sub->add_flag("--no-full", args->no_full, "skip the full (explicit-flake) model");
  sub->add_flag("--no-implicit", args->no_implicit, "skip the implicit-flake Monte Carlo");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
