// full_accuracy_sweep: the fast model against the full (explicit-flake) Monte Carlo model over a grid of
// flake types, concentrations, diameters, orientation spreads and layer thicknesses, at the six ASTM
// E2194 geometries; the implicit-flake Monte Carlo is run alongside as the check that the fast model
// solves its own equations. Writes one CSV row per case and geometry (stdout or --out FILE), which
// docs/img/full_accuracy.gp plots. Usage:
//   full_accuracy_sweep [--out FILE] [--target 0.02] [--budget-s S] [--max-paths N] [--type T] [--pvc-max P]
//   [--quick]
// (--budget-s: seconds per Monte Carlo run, default 20, or 3 with --quick; --max-paths per run, default 2^22;
// --type, --pvc-max: only the cases of that flake type / at most that pvc)
//   full_accuracy_sweep --rescore OLD.csv [--out FILE]
// (--rescore: keeps the Monte Carlo columns of an earlier run and computes the fast model again, for a
// change of the fast model alone)
// The paint of every case: one flake layer (binder n = 1.5) over a grey Lambertian primer (albedo 0.3).
// f_fast is the fast model as it compares with the full model (correlated paths, FastModelOptions);
// f_fast_independent has every path independent, the physics of the implicit Monte Carlo it is compared
// with in rel_fast_implicit.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"
#include "tests/full/fast_comparison.h"

namespace nacre {
namespace {

struct Case {
  std::string type;  // "metallic" or "pearl"
  double pvc, diameter_um, sigma_deg, thickness_um;
  std::string sweep;
};

// The Monte Carlo's detector cone (half-angle, degrees); the fast model is averaged over the same cone.
constexpr double kConeDeg = 2;

constexpr const char* kHeader =
    "sweep,type,pvc,diameter_um,sigma_deg,thickness_um,aspecular_deg,lambda_nm,f_fast,f_fast_independent,f_"
    "full,"
    "u_full,f_implicit,u_implicit,rel_fast_full,rel_fast_implicit,seconds_full,seconds_implicit";

std::string Row(const Case& c, double aspecular_deg, double lambda_nm, double f_fast, double f_indep,
                double f_full, double u_full, double f_impl, double u_impl, double s_full, double s_impl) {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "%s,%s,%g,%g,%g,%g,%g,%g,%.6g,%.6g,%.6g,%.3g,%.6g,%.3g,%.5f,%.5f,%.2f,%.2f\n",
                c.sweep.c_str(), c.type.c_str(), c.pvc, c.diameter_um, c.sigma_deg, c.thickness_um,
                aspecular_deg, lambda_nm, f_fast, f_indep, f_full, u_full, f_impl, u_impl,
                (f_fast - f_full) / f_full, (f_indep - f_impl) / f_impl, s_full, s_impl);
  return buf;
}

// The fast model over the cone, with correlated paths (against the full model) and without (against the
// implicit one).
bool Fast(const Paint& paint, const std::vector<double>& wl, const std::vector<SpectralBrdf::Query>& q,
          double cone_deg, std::vector<double>* f_fast, std::vector<double>* f_indep) {
  for (bool correlated : {true, false}) {
    auto f = testing::FastOverCone(paint, wl, q, cone_deg, 2, 0, correlated);
    if (!f.ok()) {
      std::cerr << "fast: " << f.status().message() << "\n";
      return false;
    }
    *(correlated ? f_fast : f_indep) = std::move(f).value();
  }
  return true;
}

// --rescore: the Monte Carlo columns of an earlier run, the fast model computed again. Rows of one case
// are consecutive, geometry-major over the six ASTM geometries and the wavelengths in the file.
int Rescore(const std::string& in_path, std::ostream& os) {
  std::ifstream in(in_path);
  if (!in) {
    std::cerr << in_path << ": cannot open\n";
    return 2;
  }
  std::string line;
  std::vector<std::string> names;
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    if (names.empty()) {
      names = cells;
      continue;
    }
    if (cells.size() != names.size()) {
      std::cerr << in_path << ": a row has " << cells.size() << " cells, the header " << names.size() << "\n";
      return 2;
    }
    std::map<std::string, std::string> r;
    for (size_t i = 0; i < names.size(); ++i) r[names[i]] = cells[i];
    rows.push_back(std::move(r));
  }
  os << "# full_accuracy_sweep --rescore " << in_path << ": Monte Carlo columns from that file\n"
     << kHeader << "\n";
  const auto& geos = AstmE2194Geometries();
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : geos) q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  auto num = [](const std::map<std::string, std::string>& r, const char* k) { return std::stod(r.at(k)); };
  for (size_t r0 = 0; r0 < rows.size();) {
    const auto& first = rows[r0];
    const Case c{first.at("type"),        num(first, "pvc"),          num(first, "diameter_um"),
                 num(first, "sigma_deg"), num(first, "thickness_um"), first.at("sweep")};
    size_t r1 = r0;
    std::vector<double> wl;
    while (r1 < rows.size() && rows[r1].at("type") == c.type && num(rows[r1], "pvc") == c.pvc &&
           num(rows[r1], "diameter_um") == c.diameter_um && num(rows[r1], "sigma_deg") == c.sigma_deg &&
           num(rows[r1], "thickness_um") == c.thickness_um && rows[r1].at("sweep") == c.sweep) {
      if (num(rows[r1], "aspecular_deg") == num(first, "aspecular_deg"))
        wl.push_back(num(rows[r1], "lambda_nm"));
      ++r1;
    }
    if (r1 - r0 != geos.size() * wl.size()) {
      std::cerr << in_path << ": case at row " << r0 << " has " << (r1 - r0) << " rows, expected "
                << geos.size() * wl.size() << "\n";
      return 2;
    }
    const Paint paint = testing::SweepPaint(c.type, c.pvc, c.diameter_um, c.sigma_deg, c.thickness_um);
    std::vector<double> f_fast, f_indep;
    if (!Fast(paint, wl, q, kConeDeg, &f_fast, &f_indep)) return 1;
    for (size_t k = 0; k < r1 - r0; ++k) {
      const auto& r = rows[r0 + k];
      const size_t i = k / wl.size(), l = k % wl.size();
      if (num(r, "aspecular_deg") != geos[i].aspecular_deg || num(r, "lambda_nm") != wl[l]) {
        std::cerr << in_path << ": rows of a case out of the geometry-major order\n";
        return 2;
      }
      os << Row(c, geos[i].aspecular_deg, wl[l], f_fast[k], f_indep[k], num(r, "f_full"), num(r, "u_full"),
                num(r, "f_implicit"), num(r, "u_implicit"), num(r, "seconds_full"),
                num(r, "seconds_implicit"));
    }
    os.flush();
    r0 = r1;
  }
  return 0;
}

int Main(int argc, char** argv) {
  std::string out_path;
  double target = 0.02;
  bool quick = false;
  double budget_s = 0;
  double max_paths = 1 << 22;
  std::string only_type;
  double pvc_max = 1;
  std::string rescore;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--out") && i + 1 < argc) {
      out_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--target") && i + 1 < argc) {
      target = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--budget-s") && i + 1 < argc) {
      budget_s = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--max-paths") && i + 1 < argc) {
      max_paths = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--type") && i + 1 < argc) {
      only_type = argv[++i];
    } else if (!std::strcmp(argv[i], "--pvc-max") && i + 1 < argc) {
      pvc_max = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--rescore") && i + 1 < argc) {
      rescore = argv[++i];
    } else if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else {
      std::cerr << "usage: full_accuracy_sweep [--out FILE] [--target REL] [--budget-s S] [--max-paths N] "
                   "[--type metallic|pearl] [--pvc-max P] [--quick] [--rescore OLD.csv]\n";
      return 2;
    }
  }
  std::vector<Case> cases;
  const std::vector<double> pvcs =
      quick ? std::vector<double>{0.005, 0.05, 0.2} : std::vector<double>{0.001, 0.005, 0.02, 0.05, 0.1, 0.2};
  const std::vector<double> diameters = quick ? std::vector<double>{5, 50} : std::vector<double>{5, 15, 50};
  for (const char* type : {"metallic", "pearl"}) {
    for (double d : diameters)
      for (double pvc : pvcs) cases.push_back({type, pvc, d, 10, 20, "pvc-diameter"});
    for (double s : {3.0, 25.0}) cases.push_back({type, 0.05, 15, s, 20, "spread"});
    for (double t : {8.0, 60.0}) cases.push_back({type, 0.05, 15, 10, t, "thickness"});
  }
  std::erase_if(
      cases, [&](const Case& c) { return (!only_type.empty() && c.type != only_type) || c.pvc > pvc_max; });
  const std::vector<double> wl = {450, 550, 650};
  const double cone_deg = kConeDeg;
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries()) {
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  }
  std::ofstream file;
  if (!out_path.empty()) file.open(out_path);
  std::ostream& os = out_path.empty() ? std::cout : file;
  if (!rescore.empty()) return Rescore(rescore, os);
  os << "# full_accuracy_sweep: fast vs full (explicit flakes) vs implicit MC; cone " << cone_deg
     << " deg; target rel. error " << target << "\n";
  os << kHeader << "\n";
  const auto t_all = std::chrono::steady_clock::now();
  for (const Case& c : cases) {
    const Paint paint = testing::SweepPaint(c.type, c.pvc, c.diameter_um, c.sigma_deg, c.thickness_um);
    std::vector<double> f_fast, f_indep;
    if (!Fast(paint, wl, q, cone_deg, &f_fast, &f_indep)) return 1;
    MonteCarloOptions mo;
    mo.wavelengths_nm = wl;
    mo.cone_half_angle_deg = cone_deg;
    mo.target_rel_error = target;
    mo.max_paths = static_cast<uint64_t>(max_paths);
    mo.time_budget_s = budget_s > 0 ? budget_s : (quick ? 3 : 20);
    auto full = MakeFullModel(paint, mo);
    auto impl = MakeImplicitMonteCarlo(paint, mo);
    if (!full.ok() || !impl.ok()) {
      std::cerr << "mc: " << (full.ok() ? impl.status() : full.status()).message() << "\n";
      return 1;
    }
    const MonteCarloResult rf = (*full)->Run(q);
    const MonteCarloResult ri = (*impl)->Run(q);
    for (size_t i = 0; i < q.size(); ++i) {
      for (size_t l = 0; l < wl.size(); ++l) {
        const size_t k = i * wl.size() + l;
        os << Row(c, AstmE2194Geometries()[i].aspecular_deg, wl[l], f_fast[k], f_indep[k], rf.f[k], rf.u[k],
                  ri.f[k], ri.u[k], rf.stats[0].seconds, ri.stats[0].seconds);
      }
    }
    os.flush();
    std::cerr << c.type << " pvc " << c.pvc << " D " << c.diameter_um << " sigma " << c.sigma_deg << " d "
              << c.thickness_um << ": full " << rf.stats[0].paths << " paths " << rf.stats[0].seconds
              << " s, implicit " << ri.stats[0].paths << " paths " << ri.stats[0].seconds << " s\n";
  }
  std::cerr << "total " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count()
            << " s\n";
  return 0;
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) { return nacre::Main(argc, argv); }
