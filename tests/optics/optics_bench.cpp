// Benchmark program (not run by CTest): time of the hot optics functions, as the fast model uses them.
// Prints a table of medians over repeats of the process CPU time (CLOCK_PROCESS_CPUTIME_ID), so that a
// shared, loaded machine's preemption does not enter the figures. Run: build/bin/optics_bench
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <vector>

#include "model/optics/fresnel.h"
#include "model/optics/thin_film.h"

namespace {

double CpuNs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
}

template <typename F>
double MedianNsPerCall(F&& f, long calls_per_repeat, int repeats = 15) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = CpuNs();
    f();
    const double t1 = CpuNs();
    t.push_back((t1 - t0) / static_cast<double>(calls_per_repeat));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

volatile double g_sink = 0;

}  // namespace

int main() {
  using nacre::FilmLayer;
  constexpr int kAngles = 100, kWavelengths = 41;
  std::vector<double> cosines(kAngles);
  for (int i = 0; i < kAngles; ++i)
    cosines[static_cast<size_t>(i)] = std::cos((i + 0.5) * (std::numbers::pi / 2) / kAngles);

  std::printf("%-58s %12s\n", "operation", "ns/call");
  const long n_fresnel = 1000000;
  double ns = MedianNsPerCall(
      [&] {
        double s = 0;
        for (long i = 0; i < n_fresnel; ++i)
          s += nacre::FresnelDielectric(cosines[static_cast<size_t>(i % kAngles)], 1.5);
        g_sink = s;
      },
      n_fresnel);
  std::printf("%-58s %12.2f\n", "FresnelDielectric (unpolarised)", ns);
  ns = MedianNsPerCall(
      [&] {
        double s = 0;
        for (long i = 0; i < n_fresnel; ++i) {
          s += nacre::FresnelConductor(cosines[static_cast<size_t>(i % kAngles)], {0.96, 6.69});
        }
        g_sink = s;
      },
      n_fresnel);
  std::printf("%-58s %12.2f\n", "FresnelConductor (unpolarised)", ns);

  struct Case {
    const char* name;
    std::vector<FilmLayer> layers;
  };
  const Case cases[] = {
      {"ThinFilmRT, 1 layer (TiO2 on nothing)", {{2.65, 60}}},
      {"ThinFilmRT, 3 layers (TiO2|mica|TiO2 flake)", {{2.65, 60}, {1.58, 300}, {2.65, 60}}},
      {"ThinFilmRT, 7 layers incl. absorbing",
       {{2.65, 60}, {1.58, 300}, {2.65, 60}, {{2.9, 0.3}, 40}, {1.46, 100}, {{0.96, 6.69}, 10}, {2.65, 60}}},
  };
  for (const Case& c : cases) {
    const long calls = kAngles * kWavelengths;
    ns = MedianNsPerCall(
        [&] {
          double s = 0;
          for (int w = 0; w < kWavelengths; ++w) {
            const double lambda = 380 + 10 * w;
            for (double cos_i : cosines) s += nacre::ThinFilmRT(1.5, c.layers, 1.5, lambda, cos_i).R.s;
          }
          g_sink = s;
        },
        calls, 31);
    std::printf("%-58s %12.1f   (one 100 x 41 flake table: %.3f ms)\n", c.name, ns, ns * calls * 1e-6);
  }
  return 0;
}
