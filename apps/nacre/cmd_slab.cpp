// `nacre slab`: total reflection and transmission of one Henyey–Greenstein slab (van de Hulst's and
// Prahl's test problem) by the fast model's adding-doubling. Reference: docs/commands/slab.md.
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "model/fast/slab.h"

namespace nacre::cli {
namespace {

struct SlabArgs {
  double albedo = 1;
  std::string optical_depth = "1";
  double g = 0;
  double n = 1;
  double slide = 0;
  double mu0 = 1;
  int quadrature = 16;
};

void Run(const SlabArgs& a) {
  fast::SlabSpec s;
  s.albedo = a.albedo;
  if (a.optical_depth == "inf") {
    s.optical_depth = std::numeric_limits<double>::infinity();
  } else {
    try {
      size_t used = 0;
      s.optical_depth = std::stod(a.optical_depth, &used);
      if (used != a.optical_depth.size()) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw BadInput("--optical-depth: '" + a.optical_depth + "' is not a number or 'inf'");
    }
  }
  s.g = a.g;
  s.n = a.n;
  s.n_slide = a.slide;
  s.mu0 = a.mu0;
  s.quadrature = a.quadrature;
  auto r = fast::SolveSlab(s);
  if (!r.ok()) throw BadInput("--" + r.status().message());
  std::ostringstream out;
  WriteCsvHeader(out, {"UR1", "UT1", "URU", "UTU"});
  WriteCsvRow(out, {r->ur1, r->ut1, r->uru, r->utu});
  WriteStdoutOrFail(out.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<SlabArgs>();
  CLI::App* sub = app.add_subcommand(
      "slab",
      "Total reflection and transmission of one Henyey-Greenstein slab in air by adding-doubling; prints "
      "UR1,UT1 (collimated incidence, specular included) and URU,UTU (diffuse incidence)");
  sub->add_option("--albedo", args->albedo, "single-scattering albedo, in [0, 1]")->required();
  sub->add_option("--optical-depth", args->optical_depth, "optical thickness, > 0, or 'inf' (semi-infinite)")
      ->required();
  sub->add_option("--g", args->g, "Henyey-Greenstein asymmetry, in (-1, 1)")->default_val(0);
  sub->add_option("--n", args->n, "refractive index of the slab, in [1, 4]")->default_val(1);
  sub->add_option("--slide", args->slide, "index of a non-absorbing glass slide on each face (0: none)")
      ->default_val(0);
  sub->add_option("--mu0", args->mu0, "cosine of the angle of incidence in air, in (0, 1]")->default_val(1);
  sub->add_option("--quadrature", args->quadrature, "quadrature points per hemisphere, in [2, 256]")
      ->default_val(16);
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
