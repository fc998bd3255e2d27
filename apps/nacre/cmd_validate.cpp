// `nacre validate`: checks paint documents against the nacre.paint/1 format (schema and physical ranges).
// Reference: docs/commands/validate.md; format: docs/composition.md.
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "apps/nacre/cli.h"
#include "model/paint/paint.h"

namespace nacre::cli {
namespace {

std::string Plural(size_t n, const char* word) {
  return std::to_string(n) + " " + word + (n == 1 ? "" : "s");
}

std::string Summary(const Paint& paint) {
  size_t pigments = 0, flakes = 0;
  for (const Layer& l : paint.layers) {
    pigments += l.pigments.size();
    flakes += l.flakes.size();
  }
  std::ostringstream os;
  os << "\"" << paint.name << "\", " << Plural(paint.layers.size(), "layer") << ", "
     << Plural(pigments, "pigment") << ", " << Plural(flakes, "flake") << ", "
     << ToString(paint.substrate.kind) << " substrate";
  return os.str();
}

void Run(const std::vector<std::string>& paths) {
  std::vector<std::string> failures;
  for (const std::string& path : paths) {
    auto paint = LoadPaint(path);
    if (paint.ok()) {
      std::cout << path << ": ok (" << Summary(*paint) << ")\n";
    } else {
      failures.push_back(paint.status().message());
    }
  }
  std::cout.flush();
  if (failures.empty()) return;
  // One line per bad file on stderr; the last goes through BadInput so the exit status is 2.
  for (size_t i = 0; i + 1 < failures.size(); ++i) std::cerr << "nacre: " << failures[i] << "\n";
  throw BadInput(failures.back());
}

void Setup(CLI::App& app) {
  auto paths = std::make_shared<std::vector<std::string>>();
  CLI::App* sub = app.add_subcommand(
      "validate",
      "Check paint documents (nacre.paint/1 JSON) against the schema and physical ranges; prints "
      "'PAINT.json: ok (...)' for each, or the error (path: what was expected) and exits 2");
  sub->add_option("paints", *paths, "Paint documents (JSON)")->required();
  sub->callback([paths] { Run(*paths); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
