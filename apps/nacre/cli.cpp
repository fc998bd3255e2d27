#include "apps/nacre/cli.h"

#include <vector>

#include "model/core/csv.h"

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

std::vector<Geometry> ReadGeometries(bool astm, const std::string& geometry_csv) {
  std::vector<Geometry> out;
  if (astm) {
    for (const auto& g : AstmE2194Geometries()) out.push_back(g.geometry);
    return out;
  }
  const CsvTable t = ValueOrFail(ReadCsvFile(geometry_csv, {"theta_i", "phi_i", "theta_o", "phi_o"}));
  const int ti = t.Column("theta_i"), pi = t.Column("phi_i"), to = t.Column("theta_o"), po = t.Column("phi_o");
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    Geometry g{{row[ti], row[pi]}, {row[to], row[po]}};
    for (auto [v, name] : {std::pair{g.in.theta_deg, "theta_i"}, {g.out.theta_deg, "theta_o"}})
      if (!(v >= 0 && v < 90))
        throw BadInput(geometry_csv + ": data row " + std::to_string(r + 1) + ", column " + name + " = " +
                       FormatDouble(v) + "; expected a polar angle in [0, 90) degrees");
    out.push_back(g);
  }
  if (out.empty()) throw BadInput(geometry_csv + ": no geometries; expected rows of theta_i,phi_i,theta_o,phi_o");
  return out;
}

}  // namespace nacre::cli
