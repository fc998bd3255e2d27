// `nacre flake-colors`: the interference colour (CIELAB at normal incidence, in the binder) of every flake
// of a paint. Reference: docs/commands/flake-colors.md.
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "model/paint/flake_colors.h"
#include "model/paint/paint.h"
#include "model/spectra/cie.h"

namespace nacre::cli {
namespace {

struct FlakeColorsArgs {
  std::string paint;
  std::string illuminant = "D65";
  std::string observer = "10";
  std::string step = "10";
  bool spectra = false;
};

void Run(const FlakeColorsArgs& args) {
  const Illuminant illuminant = ValueOrFail(IlluminantFromString(args.illuminant));
  const Observer observer = ValueOrFail(ObserverFromString(args.observer));
  const WavelengthGrid grid = ValueOrFail(WavelengthGrid::FromStepName(args.step));
  const Paint paint = ValueOrFail(LoadPaint(args.paint));
  const Colorimetry colorimetry = ValueOrFail(Colorimetry::Create(grid, illuminant, observer));
  auto colors = ComputeFlakeColors(paint, colorimetry);
  if (!colors.ok()) throw InternalError(colors.status().message());

  std::ostringstream out;
  out << "flake colours of \"" << paint.name << "\": reflectance at normal incidence inside the binder, "
      << ToString(illuminant) << ", " << ToString(observer) << " deg observer, " << grid.nm().front() << "-"
      << grid.nm().back() << " nm\n";
  if (colors->empty()) {
    out << "(no flakes)\n";
  } else {
    char line[320];
    std::snprintf(line, sizeof line, "%-5s %-22s %-24s %-12s %8s %8s %8s %8s %7s %7s %6s\n", "layer",
                  "layer name", "flake", "kind", "L*", "a*", "b*", "C*ab", "h_ab", "R_max", "at_nm");
    out << line;
    for (const FlakeColor& c : *colors) {
      std::snprintf(line, sizeof line,
                    "%-5zu %-22.22s %-24.24s %-12s %8.2f %8.2f %8.2f %8.2f %7.1f %7.4f %6.0f\n",
                    c.layer_index + 1, c.layer_name.c_str(), c.flake_name.c_str(), ToString(c.kind), c.lab.L,
                    c.lab.a, c.lab.b, c.lch.C, c.lch.h_deg, c.r_max, c.lambda_max_nm);
      out << line;
    }
    if (args.spectra) {
      out << "\nnm";
      for (const FlakeColor& c : *colors) out << ",L" << c.layer_index + 1 << ":" << c.flake_name;
      out << "\n";
      for (size_t i = 0; i < grid.size(); ++i) {
        out << grid[i];
        for (const FlakeColor& c : *colors) {
          char v[32];
          std::snprintf(v, sizeof v, ",%.6f", c.reflectance[i]);
          out << v;
        }
        out << "\n";
      }
    }
  }
  WriteStdoutOrFail(out.str());
  for (const FlakeColor& c : *colors) {
    for (const std::string& m : c.extrapolated_materials) {
      std::cerr << "nacre: warning: flake \"" << c.flake_name << "\": " << m
                << " is extrapolated beyond its data's wavelength range on part of the grid\n";
    }
  }
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<FlakeColorsArgs>();
  CLI::App* sub = app.add_subcommand(
      "flake-colors",
      "The interference colour of each flake of a paint: CIELAB of its reflectance at normal "
      "incidence inside its binder");
  AddPaintOption(sub, &args->paint, "paint composition (nacre.paint/1 JSON)", PaintArg::kAlsoPositional)
      ->required();
  AddColourOptions(sub, &args->illuminant, &args->observer);
  CLI::Option* grid = AddWavelengthGridOption(sub, &args->step);
  AddDeprecatedSpelling(sub, "--step", grid, &args->step);
  sub->add_flag("--spectra", args->spectra, "Also print every flake's R(lambda) as CSV after the table");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
