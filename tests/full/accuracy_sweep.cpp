// full_accuracy_sweep: the fast model against the full (explicit-flake) Monte Carlo model over a grid of
// flake types, concentrations, diameters, orientation spreads and layer thicknesses, at the six ASTM
// E2194 geometries; the implicit-flake Monte Carlo is run alongside as the check that the fast model
// solves its own equations. Writes one CSV row per case and geometry (stdout or --out FILE), which
// docs/img/full_accuracy.gp plots. Usage:
//   full_accuracy_sweep [--out FILE] [--target 0.02] [--budget-s S] [--max-paths N] [--type T] [--pvc-max P] [--quick]
// (--budget-s: seconds per Monte Carlo run, default 20, or 3 with --quick; --max-paths per run, default 2^22;
// --type, --pvc-max: only the cases of that flake type / at most that pvc)
// The paint of every case: one flake layer (binder n = 1.5) over a grey Lambertian primer (albedo 0.3).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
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

int Main(int argc, char** argv) {
  std::string out_path;
  double target = 0.02;
  bool quick = false;
  double budget_s = 0;
  double max_paths = 1 << 22;
  std::string only_type;
  double pvc_max = 1;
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
    } else if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else {
      std::cerr << "usage: full_accuracy_sweep [--out FILE] [--target REL] [--budget-s S] [--max-paths N] [--type metallic|pearl] [--pvc-max P] [--quick]\n";
      return 2;
    }
  }
  std::vector<Case> cases;
  const std::vector<double> pvcs = quick ? std::vector<double>{0.005, 0.05, 0.2}
                                         : std::vector<double>{0.001, 0.005, 0.02, 0.05, 0.1, 0.2};
  const std::vector<double> diameters = quick ? std::vector<double>{5, 50} : std::vector<double>{5, 15, 50};
  for (const char* type : {"metallic", "pearl"}) {
    for (double d : diameters)
      for (double pvc : pvcs) cases.push_back({type, pvc, d, 10, 20, "pvc-diameter"});
    for (double s : {3.0, 25.0}) cases.push_back({type, 0.05, 15, s, 20, "spread"});
    for (double t : {8.0, 60.0}) cases.push_back({type, 0.05, 15, 10, t, "thickness"});
  }
  std::erase_if(cases, [&](const Case& c) { return (!only_type.empty() && c.type != only_type) || c.pvc > pvc_max; });
  const std::vector<double> wl = {450, 550, 650};
  const double cone_deg = 2;
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries()) {
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  }
  std::ofstream file;
  if (!out_path.empty()) file.open(out_path);
  std::ostream& os = out_path.empty() ? std::cout : file;
  os << "# full_accuracy_sweep: fast vs full (explicit flakes) vs implicit MC; cone " << cone_deg
     << " deg; target rel. error " << target << "\n";
  os << "sweep,type,pvc,diameter_um,sigma_deg,thickness_um,aspecular_deg,lambda_nm,f_fast,f_full,u_full,"
        "f_implicit,u_implicit,rel_fast_full,rel_fast_implicit,seconds_full,seconds_implicit\n";
  const auto t_all = std::chrono::steady_clock::now();
  for (const Case& c : cases) {
    const Paint paint = testing::SweepPaint(c.type, c.pvc, c.diameter_um, c.sigma_deg, c.thickness_um);
    auto fast_or = testing::FastOverCone(paint, wl, q, cone_deg, 2, 0);
    if (!fast_or.ok()) {
      std::cerr << "fast: " << fast_or.status().message() << "\n";
      return 1;
    }
    const std::vector<double>& f_fast = *fast_or;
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
        char buf[512];
        std::snprintf(buf, sizeof(buf),
                      "%s,%s,%g,%g,%g,%g,%g,%g,%.6g,%.6g,%.3g,%.6g,%.3g,%.5f,%.5f,%.2f,%.2f\n", c.sweep.c_str(),
                      c.type.c_str(), c.pvc, c.diameter_um, c.sigma_deg, c.thickness_um,
                      AstmE2194Geometries()[i].aspecular_deg, wl[l], f_fast[k], rf.f[k], rf.u[k], ri.f[k],
                      ri.u[k], (f_fast[k] - rf.f[k]) / rf.f[k], (f_fast[k] - ri.f[k]) / ri.f[k],
                      rf.stats[0].seconds, ri.stats[0].seconds);
        os << buf;
      }
    }
    os.flush();
    std::cerr << c.type << " pvc " << c.pvc << " D " << c.diameter_um << " sigma " << c.sigma_deg << " d "
              << c.thickness_um << ": full " << rf.stats[0].paths << " paths " << rf.stats[0].seconds
              << " s, implicit " << ri.stats[0].paths << " paths " << ri.stats[0].seconds << " s\n";
  }
  std::cerr << "total "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count() << " s\n";
  return 0;
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) { return nacre::Main(argc, argv); }
