// Benchmark program (not run by CTest): time of the colour functions the fast model and the fit call per
// evaluation. Prints a table of medians over repeats. Run: build/bin/spectra_bench
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "model/spectra/color_difference.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"
#include "tests/bench_timing.h"

namespace {

using nacre::bench::MedianNsPerCall;

volatile double g_sink = 0;

}  // namespace

int main() {
  using namespace nacre;
  std::printf("| operation | median ns/call |\n|---|---|\n");
  for (const char* step : {"10", "5", "1"}) {
    const WavelengthGrid grid = WavelengthGrid::FromStepName(step).value();
    (void)Colorimetry::Create(grid);  // first call parses the embedded tables; not timed
    const long n_create = 2000;
    const double create_ns = MedianNsPerCall(
        [&] {
          for (long i = 0; i < n_create; ++i) g_sink = g_sink + Colorimetry::Create(grid)->white().X;
        },
        n_create);
    const Colorimetry c = Colorimetry::Create(grid).value();
    std::vector<double> r(grid.size());
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    for (double& v : r) v = u(rng);
    const long n = 200000;
    const double xyz_ns = MedianNsPerCall(
        [&] {
          for (long i = 0; i < n; ++i) {
            r[0] = static_cast<double>(i & 7) * 0.1;
            g_sink = g_sink + c.ToXyz(r).Y;
          }
        },
        n);
    std::printf("| Colorimetry::Create, %s nm grid (%zu nodes) | %.0f |\n", step, grid.size(), create_ns);
    std::printf("| Colorimetry::ToXyz, %s nm grid | %.1f |\n", step, xyz_ns);
  }
  const Xyz white = WhitePoint(Illuminant::kD65, Observer::k10Deg);
  std::vector<Lab> labs(1024);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> L(0, 100), ab(-100, 100);
  for (Lab& l : labs) l = {L(rng), ab(rng), ab(rng)};
  const long n = 1 << 20;
  std::printf("| XyzToLab | %.1f |\n", MedianNsPerCall(
                                           [&] {
                                             for (long i = 0; i < n; ++i) {
                                               const Lab& l = labs[static_cast<size_t>(i & 1023)];
                                               g_sink = g_sink + XyzToLab({l.L, 50, l.L + 3}, white).a;
                                             }
                                           },
                                           n));
  auto de = [&](auto f) {
    return MedianNsPerCall(
        [&] {
          for (long i = 0; i < n; ++i)
            g_sink = g_sink +
                     f(labs[static_cast<size_t>(i & 1023)], labs[static_cast<size_t>((i * 7 + 3) & 1023)]);
        },
        n);
  };
  std::printf("| DeltaE76 | %.1f |\n", de([](const Lab& a, const Lab& b) { return DeltaE76(a, b); }));
  std::printf("| DeltaE94 | %.1f |\n", de([](const Lab& a, const Lab& b) { return DeltaE94(a, b); }));
  std::printf("| DeltaE2000 | %.1f |\n", de([](const Lab& a, const Lab& b) { return DeltaE2000(a, b); }));
  return 0;
}
