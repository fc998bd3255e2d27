// `nacre totals`: directional-hemispherical and bihemispherical reflectance and transmittance of a paint
// by the fast model. Reference: docs/commands/totals.md.
#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::cli {
namespace {

struct TotalsArgs {
  std::string paint;
  double theta_i_deg = 8;
  std::string output = "spectral";
  std::string illuminant = "D65";
  std::string observer = "10";
  std::string grid = "10";
  int threads = 0;
  int quadrature = 16;
};

void Run(const TotalsArgs& a) {
  if (!(a.theta_i_deg >= 0 && a.theta_i_deg < 90))
    throw BadInput("--theta-i: " + FormatDouble(a.theta_i_deg) + " is outside [0, 90)");
  if (a.output != "spectral" && a.output != "lab")
    throw BadInput("--output: '" + a.output + "'; expected spectral or lab");
  auto illuminant = IlluminantFromString(a.illuminant);
  if (!illuminant.ok()) throw BadInput("--illuminant: " + illuminant.status().message());
  auto observer = ObserverFromString(a.observer);
  if (!observer.ok()) throw BadInput("--observer: " + observer.status().message());
  auto grid = WavelengthGrid::FromStepName(a.grid);
  if (!grid.ok()) throw BadInput("--grid: " + grid.status().message());
  const Paint paint = ValueOrFail(LoadPaint(a.paint));
  fast::FastModelOptions opt;
  opt.wavelengths = *grid;
  opt.threads = a.threads;
  opt.SetQuadrature(a.quadrature);
  auto model_or = fast::FastModel::Create(paint, opt);
  if (!model_or.ok()) throw BadInput(a.paint + ": " + model_or.status().message());
  const fast::FastTotals t = (*model_or)->Totals(Radians(a.theta_i_deg));
  std::ostringstream out;
  if (a.output == "spectral") {
    WriteCsvHeader(out, {"nm", "R_sci", "R_sce", "T", "Rd_sci", "Td"});
    for (size_t l = 0; l < grid->size(); ++l)
      WriteCsvRow(out, {(*grid)[l], t.r_sci[l], t.r_sce[l], t.t[l], t.rd_sci[l], t.td[l]});
  } else {
    const Colorimetry c = ValueOrFail(Colorimetry::Create(*grid, *illuminant, *observer));
    const Lab sci = XyzToLab(c.ToXyz(t.r_sci), c.white());
    const Lab sce = XyzToLab(c.ToXyz(t.r_sce), c.white());
    WriteCsvHeader(out, {"L_sci", "a_sci", "b_sci", "L_sce", "a_sce", "b_sce"});
    WriteCsvRow(out, {sci.L, sci.a, sci.b, sce.L, sce.a, sce.b});
  }
  WriteStdoutOrFail(out.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<TotalsArgs>();
  CLI::App* sub = app.add_subcommand(
      "totals",
      "Directional-hemispherical reflectance (SCI with the specular parts, SCE without), transmittance and "
      "diffuse-illumination reflectance/transmittance of a paint (fast model); prints "
      "nm,R_sci,R_sce,T,Rd_sci,Td");
  AddPaintOption(sub, &args->paint)->required();
  sub->add_option("--theta-i", args->theta_i_deg, "angle of incidence in degrees, in [0, 90)")
      ->default_val(8);
  sub->add_option("--output", args->output,
                  "spectral (one row per wavelength) or lab (CIELAB of R_sci, R_sce)")
      ->default_val("spectral");
  AddColourOptions(sub, &args->illuminant, &args->observer, "with --output lab");
  AddWavelengthGridOption(sub, &args->grid);
  AddThreadsOption(sub, &args->threads, "worker threads over wavelengths (0: all cores)")->default_val(0);
  AddQuadratureOption(sub, &args->quadrature,
                      "quadrature nodes on the escape cone and on each trapped segment")
      ->default_val(16);
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
