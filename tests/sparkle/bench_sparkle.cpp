// The texture camera's cost (a program printing a table; not run by CTest). See docs/benchmarks/render.md.
//   bench_sparkle [--threads N] [--field-mm F] [--repeats R]   (default: 2 threads, 10 mm, 5 repeats)
// For silver_metallic.json and white_pearl.json at 10 µm pixels: the flake field's construction (its
// extinction tables), one directional image (45°) and the diffuse image, medians of R runs; the flakes drawn
// per image and the glints.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/sparkle/texture_camera.h"
#include "tests/bench_timing.h"

namespace {

using namespace nacre;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, repeats = 5;
  double field_mm = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--threads"))
      threads = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--field-mm"))
      field_mm = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--repeats"))
      repeats = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "bench_sparkle: unknown option %s\n", argv[i]);
      return 1;
    }
  }
  const WavelengthGrid grid = WavelengthGrid::Uniform(380, 780, 20);
  const Colorimetry colour = *Colorimetry::Create(grid, Illuminant::kD65, Observer::k10Deg);
  std::printf(
      "| paint | field | pixels | flakes per image | field setup (ms) | 45° image (ms) | glints | diffuse "
      "image (ms) |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const char* name : {"silver_metallic", "white_pearl"}) {
    const auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/" + name + ".json");
    if (!paint.ok()) return 1;
    fast::FastModelOptions opt;
    opt.wavelengths = grid;
    opt.threads = threads;
    const auto model = fast::MakeFastModel(*paint, opt);
    if (!model.ok()) return 1;
    std::vector<double> setup, dir, dif;
    size_t flakes = 0, glints = 0;
    for (int r = 0; r < repeats; ++r) {
      auto t0 = Clock::now();
      const auto field = sparkle::FlakeField::Create(*paint, grid, {});
      setup.push_back(Ms(t0));
      sparkle::Illumination light;
      light.incidence_deg = 45;
      t0 = Clock::now();
      const auto a = sparkle::SimulateTexture(*field, **model, colour, {10, field_mm}, light, threads);
      dir.push_back(Ms(t0));
      light.diffuse = true;
      t0 = Clock::now();
      const auto b = sparkle::SimulateTexture(*field, **model, colour, {10, field_mm}, light, threads);
      dif.push_back(Ms(t0));
      flakes = a->flakes;
      glints = a->glints;
    }
    const int side = sparkle::TextureCamera{10, field_mm}.Side();
    std::printf("| %s | %g mm | %d x %d | %zu | %.0f | %.0f | %zu | %.0f |\n", name, field_mm, side, side,
                flakes, bench::Median(setup), bench::Median(dir), glints, bench::Median(dif));
  }
  return 0;
}
