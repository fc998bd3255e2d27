// full_bench: cost of the Monte Carlo models. (1) Time to reach a target relative standard error (default
// 1 %) at the six ASTM E2194 geometries for each paint given (default: every data/paints/*.json), full and
// implicit flakes, on the default 41-wavelength grid. (2) --error-vs-time PAINT: the relative error reached
// against run time for doubling path counts (the 1/sqrt(t) law and where it stops holding).
// Usage: full_bench [--target 0.01] [--budget-s 120] [--threads N] [PAINT.json ...]
//        full_bench --error-vs-time PAINT.json [--mode full|implicit] [--max-log2 22]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "model/full/monte_carlo.h"
#include "model/paint/paint.h"

namespace nacre {
namespace {

std::vector<SpectralBrdf::Query> Astm() {
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries()) {
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  }
  return q;
}

int Main(int argc, char** argv) {
  double target = 0.01, budget = 120;
  int threads = 0, max_log2 = 22;
  std::string evt, mode = "full";
  std::vector<std::string> paints;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--target" && i + 1 < argc)
      target = std::atof(argv[++i]);
    else if (a == "--budget-s" && i + 1 < argc)
      budget = std::atof(argv[++i]);
    else if (a == "--threads" && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (a == "--error-vs-time" && i + 1 < argc)
      evt = argv[++i];
    else if (a == "--mode" && i + 1 < argc)
      mode = argv[++i];
    else if (a == "--max-log2" && i + 1 < argc)
      max_log2 = std::atoi(argv[++i]);
    else if (!a.empty() && a[0] != '-')
      paints.push_back(a);
    else {
      std::cerr << "bad argument " << a << "\n";
      return 2;
    }
  }
  const auto q = Astm();
  if (!evt.empty()) {
    auto paint = LoadPaint(evt);
    if (!paint.ok()) return std::cerr << paint.status().message() << "\n", 2;
    std::printf("paths,seconds,max_rel_error,rel_error_x_sqrt_seconds\n");
    for (int k = 14; k <= max_log2; ++k) {
      MonteCarloOptions o;
      o.flakes = mode == "full" ? FlakeTreatment::kExplicit : FlakeTreatment::kImplicit;
      o.target_rel_error = 0;
      o.min_paths = o.max_paths = 1ull << k;
      o.threads = threads;
      auto m = MonteCarloBrdf::Create(*paint, o);
      if (!m.ok()) return std::cerr << m.status().message() << "\n", 2;
      const MonteCarloResult r = (*m)->Run(q);
      const auto& s = r.stats[0];
      std::printf("%llu,%.3f,%.5f,%.5f\n", static_cast<unsigned long long>(s.paths), s.seconds,
                  s.max_rel_error, s.max_rel_error * std::sqrt(s.seconds));
      std::fflush(stdout);
    }
    return 0;
  }
  if (paints.empty()) {
    for (const auto& e : std::filesystem::directory_iterator(std::string(NACRE_DATA_DIR) + "/paints")) {
      if (e.path().extension() == ".json") paints.push_back(e.path().string());
    }
    std::sort(paints.begin(), paints.end());
  }
  std::printf(
      "| paint | model | paths | seconds | max rel. error | reached %.3g |\n|---|---|---|---|---|---|\n",
      target);
  for (const auto& path : paints) {
    auto paint = LoadPaint(path);
    if (!paint.ok()) {
      std::cerr << paint.status().message() << "\n";
      continue;
    }
    for (FlakeTreatment t : {FlakeTreatment::kExplicit, FlakeTreatment::kImplicit}) {
      MonteCarloOptions o;
      o.flakes = t;
      o.target_rel_error = target;
      o.time_budget_s = budget;
      o.max_paths = 1ull << 30;
      o.threads = threads;
      auto m = MonteCarloBrdf::Create(*paint, o);
      if (!m.ok()) {
        std::cerr << path << ": " << m.status().message() << "\n";
        continue;
      }
      const MonteCarloResult r = (*m)->Run(q);
      const auto& s = r.stats[0];
      std::printf("| %s | %s | %llu | %.1f | %.4f | %s |\n", std::filesystem::path(path).filename().c_str(),
                  (*m)->Name().c_str(), static_cast<unsigned long long>(s.paths), s.seconds, s.max_rel_error,
                  s.reached_target ? "yes" : "no (budget)");
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) { return nacre::Main(argc, argv); }
