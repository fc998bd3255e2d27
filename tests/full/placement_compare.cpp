// full_placement_compare: the full (explicit-flake) Monte Carlo model with independent flake positions
// (discs may interpenetrate) against the hard-core placement (random sequential addition of
// non-overlapping discs), next to the fast model, for Al mirror flakes (t 0.3 um, sigma 10 deg) in a 20 um
// layer over a grey Lambertian primer, at the six ASTM E2194 geometries. Prints markdown tables: the
// values with their standard errors and relative differences, then the placement time per realisation.
// Usage:
//   full_placement_compare [--target 0.02] [--max-paths N] [--threads N] [--wavelengths 550[,...]]
//                          [--cases pvc:D,...]   (default 0.05:15,0.2:15,0.02:50,0.05:50,0.2:50)
// A case whose concentration the hard core cannot reach is listed with the refusal and not compared.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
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
  double pvc, diameter_um;
};

std::vector<double> ParseList(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) v.push_back(std::atof(item.c_str()));
  return v;
}

int Main(int argc, char** argv) {
  double target = 0.02, max_paths = 1 << 22;
  int threads = 2;
  std::vector<double> wl = {550};
  std::vector<Case> cases = {{0.05, 15}, {0.2, 15}, {0.02, 50}, {0.05, 50}, {0.2, 50}};
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    if (!std::strcmp(argv[i], "--target") && more) {
      target = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--max-paths") && more) {
      max_paths = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--threads") && more) {
      threads = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--wavelengths") && more) {
      wl = ParseList(argv[++i]);
    } else if (!std::strcmp(argv[i], "--cases") && more) {
      cases.clear();
      std::stringstream ss(argv[++i]);
      for (std::string item; std::getline(ss, item, ',');) {
        const size_t colon = item.find(':');
        if (colon == std::string::npos) {
          std::cerr << "--cases: '" << item << "'; expected pvc:D\n";
          return 2;
        }
        cases.push_back(
            {std::atof(item.substr(0, colon).c_str()), std::atof(item.substr(colon + 1).c_str())});
      }
    } else {
      std::cerr << "usage: full_placement_compare [--target REL] [--max-paths N] [--threads N] "
                   "[--wavelengths NM,...] [--cases pvc:D,...]\n";
      return 2;
    }
  }
  const double cone_deg = 2;
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries()) {
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  }
  const size_t nw = wl.size();
  std::printf(
      "Al mirror flakes, t 0.3 um, sigma 10 deg, layer 20 um, n 1.5, grey primer 0.3; cone %g deg; "
      "target rel. error %g, at most %.0f paths\n\n",
      cone_deg, target, max_paths);
  std::printf(
      "| pvc | D (um) | aspecular | nm | f_fast | f_full independent | f_full non-overlapping | "
      "hard/indep - 1 | fast/indep - 1 | fast/hard - 1 |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  std::ostringstream timing;
  timing << "| pvc | D (um) | placement | discs / realisation | realisations | ms / realisation | "
            "redrawn | run (s) |\n|---|---|---|---|---|---|---|---|\n";
  for (const Case& c : cases) {
    // The sweep's metallic paint (Al mirror flakes, sigma 10 deg, a 20 um layer).
    const Paint paint = testing::SweepPaint("metallic", c.pvc, c.diameter_um, 10, 20);
    auto fast_or = testing::FastOverCone(paint, wl, q, cone_deg, 2, threads, /*correlated_paths=*/true);
    if (!fast_or.ok()) {
      std::cerr << "fast: " << fast_or.status().message() << "\n";
      return 1;
    }
    const std::vector<double>& f_fast = *fast_or;
    MonteCarloResult r[2];
    const FlakePlacementMode modes[2] = {FlakePlacementMode::kIndependent,
                                         FlakePlacementMode::kNonOverlapping};
    {
      // A concentration the hard core cannot reach is refused before any path: listed, not compared.
      MonteCarloOptions mo;
      mo.wavelengths_nm = wl;
      mo.placement = FlakePlacementMode::kNonOverlapping;
      auto probe = MakeFullModel(paint, mo);
      if (!probe.ok()) {
        char buf[512];
        std::snprintf(buf, sizeof(buf), "| %g | %g | non-overlapping | refused: %s | | | | |\n", c.pvc,
                      c.diameter_um, probe.status().message().c_str());
        timing << buf;
        continue;
      }
    }
    for (int k = 0; k < 2; ++k) {
      MonteCarloOptions mo;
      mo.wavelengths_nm = wl;
      mo.cone_half_angle_deg = cone_deg;
      mo.target_rel_error = target;
      mo.max_paths = static_cast<uint64_t>(max_paths);
      mo.threads = threads;
      mo.placement = modes[k];
      auto full = MakeFullModel(paint, mo);
      if (!full.ok()) {
        std::cerr << "full (" << ToString(modes[k]) << "): " << full.status().message() << "\n";
        return 1;
      }
      r[k] = (*full)->Run(q);
      const MonteCarloStats& s = r[k].stats[0];
      const double cell = std::max({16 * c.diameter_um, 8 * 20.0, 100.0});
      const double discs = c.pvc / (0.25 * kPi * c.diameter_um * c.diameter_um * 0.3) * cell * cell * 20;
      char buf[256];
      std::snprintf(buf, sizeof(buf), "| %g | %g | %s | %.0f | %llu | %.2f | %llu | %.1f |\n", c.pvc,
                    c.diameter_um, ToString(modes[k]), discs, static_cast<unsigned long long>(s.realisations),
                    1e3 * s.placement_seconds / static_cast<double>(std::max<uint64_t>(1, s.realisations)),
                    static_cast<unsigned long long>(s.placement_retries), s.seconds);
      timing << buf;
      std::cerr << "pvc " << c.pvc << " D " << c.diameter_um << " " << ToString(modes[k]) << ": " << s.paths
                << " paths, " << s.seconds << " s, rel. error " << s.max_rel_error << "\n";
    }
    for (size_t i = 0; i < q.size(); ++i) {
      for (size_t l = 0; l < nw; ++l) {
        const size_t k = i * nw + l;
        const double fi = r[0].f[k], ui = r[0].u[k], fh = r[1].f[k], uh = r[1].u[k];
        const double ratio = fh / fi - 1;
        const double u_ratio = (fh / fi) * std::hypot(ui / fi, uh / fh);
        std::printf(
            "| %g | %g | %g | %g | %.4g | %.4g ± %.2g | %.4g ± %.2g | %+.1f ± %.1f %% | %+.1f %% | %+.1f %% "
            "|\n",
            c.pvc, c.diameter_um, AstmE2194Geometries()[i].aspecular_deg, wl[l], f_fast[k], fi, ui, fh, uh,
            100 * ratio, 100 * u_ratio, 100 * (f_fast[k] / fi - 1), 100 * (f_fast[k] / fh - 1));
      }
    }
    std::fflush(stdout);
  }
  std::printf("\n%s", timing.str().c_str());
  return 0;
}

}  // namespace
}  // namespace nacre

int main(int argc, char** argv) { return nacre::Main(argc, argv); }
