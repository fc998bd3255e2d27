// Benchmark of the paint library's hot paths: building a FlakeOpticsTable, looking R, T up in it versus
// evaluating the thin film directly, and parsing a paint. Prints the median of 7 runs of each.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "model/paint/flake_optics.h"
#include "model/paint/paint.h"
#include "tests/bench_timing.h"

namespace {

// Seconds per call of f, the median of 7 runs.
template <typename F>
double MedianSeconds(F&& f) {
  return nacre::bench::MedianNsPerCall(f, 1, 7) * 1e-9;
}

}  // namespace

int main() {
  using namespace nacre;
  const std::string path = std::string(NACRE_DATA_DIR) + "/paints/white_pearl.json";
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string json = text.str();
  const Paint paint = ParsePaint(json).value();
  const Layer& layer = paint.layers[1];
  const FlakeOptics optics = FlakeOptics::Create(layer.flakes[0], layer.binder).value();
  const WavelengthGrid grid = WavelengthGrid::Default();

  volatile double sink = 0;
  const double t_parse = MedianSeconds([&] { sink = sink + ParsePaint(json)->layers.size(); });
  const double t_build = MedianSeconds([&] {
    const FlakeOpticsTable t = FlakeOpticsTable::Build(optics, grid);
    sink = sink + t.At(0, 0.5).R;
  });
  const FlakeOpticsTable table = FlakeOpticsTable::Build(optics, grid);
  constexpr int kLookups = 1000000;
  const double t_lookup = MedianSeconds([&] {
    double s = 0;
    for (int k = 0; k < kLookups; ++k) s += table.At(static_cast<size_t>(k % 41), (k % 1000) * 1e-3).R;
    sink = sink + s;
  });
  constexpr int kDirect = 100000;
  const double t_direct = MedianSeconds([&] {
    double s = 0;
    for (int k = 0; k < kDirect; ++k)
      s += optics.Evaluate(grid[static_cast<size_t>(k % 41)], (k % 1000) * 1e-3).R;
    sink = sink + s;
  });
  std::printf("%-52s %12s\n", "operation (white_pearl.json, TiO2/mica/TiO2 flake)", "median");
  std::printf("%-52s %9.3f ms\n", "ParsePaint (schema + semantic checks)", t_parse * 1e3);
  std::printf("%-52s %9.3f ms\n", "FlakeOpticsTable::Build (41 wavelengths x 256 cos)", t_build * 1e3);
  std::printf("%-52s %9.2f ns\n", "FlakeOpticsTable::At, per lookup", t_lookup / kLookups * 1e9);
  std::printf("%-52s %9.2f ns\n", "FlakeOptics::Evaluate (direct thin film), per call",
              t_direct / kDirect * 1e9);
  std::printf("%-52s %9.1f x\n", "direct / table", (t_direct / kDirect) / (t_lookup / kLookups));
  return sink == -1 ? 1 : 0;
}
