// `nacre formulation`: the paint as a sheet to make it from (volume fractions, volumes and masses per
// litre, wet film thickness). Reference: docs/commands/formulation.md; definitions: docs/composition.md.
#include <iostream>
#include <memory>
#include <string>

#include "apps/nacre/cli.h"
#include "model/paint/formulation.h"
#include "model/paint/paint.h"

namespace nacre::cli {
namespace {

struct FormulationArgs {
  std::string paint;
  double solids_fraction = kDefaultSolidsFraction;
  bool json = false;
};

void Run(const FormulationArgs& args) {
  const Paint paint = ValueOrFail(LoadPaint(args.paint));
  const Formulation f = ValueOrFail(ComputeFormulation(paint, args.solids_fraction));
  WriteStdoutOrFail(args.json ? FormulationJson(f) : FormulationText(f));
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<FormulationArgs>();
  CLI::App* sub =
      app.add_subcommand("formulation",
                         "Print a paint as a formulation sheet: per layer, each component's volume fraction, "
                         "volume and mass per litre, and the wet film thickness for the volume solids");
  AddPaintOption(sub, &args->paint, "paint composition (nacre.paint/1 JSON)", PaintArg::kAlsoPositional)
      ->required();
  sub->add_option("--solids-fraction", args->solids_fraction,
                  "Volume solids of the wet paint, in (0, 1]: wet thickness = dry thickness / F")
      ->capture_default_str()
      ->check(NumberIn(0, 1, Ends::kOpenBelow));
  sub->add_flag("--json", args->json, "Print the sheet as JSON instead of tables");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
