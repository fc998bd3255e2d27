#include "apps/nacre/cli.h"

#include <vector>

namespace nacre::cli {
namespace {
std::vector<SetupFn>& Registry() {
  static std::vector<SetupFn> registry;
  return registry;
}
}  // namespace

bool RegisterCommand(SetupFn setup) {
  Registry().push_back(setup);
  return true;
}

void SetupAll(CLI::App& app) {
  for (SetupFn fn : Registry()) fn(app);
}

}  // namespace nacre::cli
