// Reshading (a program printing tables; not run by CTest). See docs/benchmarks/render.md.
//   bench_render [--threads N] [--resolution-deg R] [--no-sweep] [--sweep-width W] [--no-scenes]
//                [--factors FD FP]   (the theta_d and phi_d steps as multiples of R; default 2 4) [--sparkle]
// 1. A 640 x 480 split sphere (Ershov pearl against a variant with 30 % fewer pearl flakes) in the booth:
//    ray map build time and size; a cold reshade (new paint models, their solve and evaluation included);
//    a warm one (the same models again); a new exposure (the tone map alone); time by stage.
// 2. The same at the same resolution with a 100k-triangle mesh of the sphere instead of the sphere.
// 3. The error that merging directions costs: a W x (3/4 W) image (W = 80 by default) at several
//    --resolution-deg against 0.01° (every light sample its own entry), relative error of the luminance
//    over the sphere's pixels.
// --sparkle: instead, the glints (render/glints.h) of silver_metallic in a close-up (a panel from 50 mm, the
//    scene in mm: every pixel's flakes drawn) and on a sphere of radius 10 cm and 1 m under the sky and sun
//    (most or all footprints over the limit: the sun's glints alone): the flakes met, and the reshade's
//    time without and with --sparkle.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/sparkle/flake_field.h"
#include "render/environment.h"
#include "render/raymap.h"
#include "render/shade.h"
#include "render/tracer.h"

namespace {

using namespace nacre;
using namespace nacre::render;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "bench_render: %s\n", what.c_str());
  std::exit(1);
}
template <typename T>
T Must(StatusOr<T> s) {
  if (!s.ok()) Die(s.status().message());
  return std::move(s).value();
}

std::string SceneJson(int w, int h, const std::string& object) {
  return R"({"schema": "nacre.scene/1",
    "camera": {"position": [0, 0.6, 4], "target": [0, 0, 0], "fov_deg": 32, "width": )" +
         std::to_string(w) + R"(, "height": )" + std::to_string(h) + R"(, "samples_per_pixel": 1},
    "light": {"environment": {"builtin": "booth"}, "samples": 16},
    "objects": [)" +
         object + "]}";
}

// A UV sphere of radius 1 at the origin with n_lat x n_lon quads (two triangles each, one at the poles).
void WriteSphereObj(const std::string& path, int n_lat, int n_lon) {
  std::ofstream out(path);
  out << "v 0 1 0\n";
  for (int i = 1; i < n_lat; ++i)
    for (int j = 0; j < n_lon; ++j) {
      const double t = kPi * i / n_lat, p = 2 * kPi * j / n_lon;
      out << "v " << std::sin(t) * std::cos(p) << ' ' << std::cos(t) << ' ' << std::sin(t) * std::sin(p)
          << '\n';
    }
  out << "v 0 -1 0\n";
  const auto v = [&](int i, int j) { return 2 + (i - 1) * n_lon + (j % n_lon); };
  for (int j = 0; j < n_lon; ++j) out << "f 1 " << v(1, j + 1) << ' ' << v(1, j) << '\n';
  for (int i = 1; i < n_lat - 1; ++i)
    for (int j = 0; j < n_lon; ++j)
      out << "f " << v(i, j) << ' ' << v(i, j + 1) << ' ' << v(i + 1, j + 1) << "\nf " << v(i, j) << ' '
          << v(i + 1, j + 1) << ' ' << v(i + 1, j) << '\n';
  const int south = 2 + (n_lat - 1) * n_lon;
  for (int j = 0; j < n_lon; ++j)
    out << "f " << south << ' ' << v(n_lat - 1, j) << ' ' << v(n_lat - 1, j + 1) << '\n';
}

struct Models {
  std::vector<std::unique_ptr<SpectralBrdf>> owned;
  std::vector<const SpectralBrdf*> slots;
};
Models MakeModels(const RayMap& map, const Paint& a, const Paint& b, int threads) {
  Models m;
  fast::FastModelOptions opt;
  opt.threads = threads;
  m.owned.push_back(Must(fast::MakeFastModel(a, opt)));
  m.owned.push_back(Must(fast::MakeFastModel(b, opt)));
  for (const PaintSlot& s : map.slots) m.slots.push_back(m.owned[s.is_b ? 1 : 0].get());
  return m;
}

// The glints' cost: see the file's comment.
void GlintTable(const std::string& data, int threads) {
  const Paint paint = Must(LoadPaint(data + "/paints/silver_metallic.json"));
  fast::FastModelOptions fo;
  fo.threads = threads;
  const auto model = Must(fast::MakeFastModel(paint, fo));
  const auto field_t0 = Clock::now();
  const sparkle::FlakeField field = Must(sparkle::FlakeField::Create(paint, WavelengthGrid::Default(), {}));
  const double field_ms = Ms(field_t0);
  const std::string panel = R"({"schema": "nacre.scene/1", "unit_mm": 1,
    "camera": {"position": [0, 30, 40], "target": [0, 0, 0], "fov_deg": 30, "width": 200, "height": 150},
    "light": {"environment": {"builtin": "booth"}, "sun": {"direction": [0, 0.7, -0.71]}, "samples": 16},
    "objects": [{"shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [60, 60], "paint": "a.json"}]})";
  const auto sphere = [](const char* unit_mm) {
    return std::string(R"({"schema": "nacre.scene/1", "unit_mm": )") + unit_mm + R"(,
    "camera": {"position": [0, 0.6, 4], "target": [0, 0, 0], "fov_deg": 30, "width": 320, "height": 240},
    "light": {"environment": {"builtin": "sky"}, "sun": {"direction": [-0.5, 0.6, 0.6]}, "samples": 16},
    "objects": [{"shape": "sphere", "center": [0, 0, 0], "radius": 1, "paint": "a.json"},
                {"shape": "panel", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [6, 6], "material": "grey"}]})";
  };
  std::printf("silver_metallic, %d threads; its flake field made in %.0f ms (%.0f flakes per mm^2)\n\n",
              threads, field_ms, field.FlakesPerMm2());
  std::printf(
      "| scene | pixels | flakes drawn / sun only | median flakes a footprint | flakes met | glints | "
      "reshade (ms) | with --sparkle (ms) | of which glints |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [name, json] : {std::pair<const char*, std::string>{"panel from 50 mm", panel},
                                   {"sphere, radius 10 cm", sphere("100")},
                                   {"sphere, radius 1 m", sphere("1000")}}) {
    const Scene scene = Must(ParseScene(json, ""));
    const Environment env = Must(Environment::Create(scene.light));
    const Tracer tracer = Must(Tracer::Create(scene));
    RayMapOptions ro;
    ro.threads = threads;
    ro.sparkle = true;
    const RayMap map = Must(BuildRayMap(scene, env, tracer, ro));
    const SpectralBrdf* models[] = {model.get()};
    SparkleShade sp;
    sp.slot_fields = {&field};
    sp.options.threads = threads;
    auto t0 = Clock::now();
    Must(Shade(map, models, threads));
    const double plain_ms = Ms(t0);
    ShadeStats st;
    t0 = Clock::now();
    Must(Shade(map, models, threads, &st, nullptr, false, &sp));
    const double glint_ms = Ms(t0);
    const GlintStats& g = st.glints;
    std::printf("| %s | %u x %u | %zu / %zu | %.0f | %zu | %zu | %.0f | %.0f | %.0f |\n", name, map.width,
                map.height, g.explicit_pixels, g.smooth_pixels, g.median_flakes_per_footprint, g.flakes,
                g.glints, plain_ms, glint_ms, g.ms);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2;
  double resolution = 0.5;
  bool sweep = true, scenes_table = true, sparkle = false;
  int sweep_width = 80;
  double opt_factors[2] = {2, 4};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--resolution-deg") && i + 1 < argc)
      resolution = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-sweep"))
      sweep = false;
    else if (!std::strcmp(argv[i], "--no-scenes"))
      scenes_table = false;
    else if (!std::strcmp(argv[i], "--factors") && i + 2 < argc) {
      opt_factors[0] = std::atof(argv[++i]);
      opt_factors[1] = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--sweep-width") && i + 1 < argc)
      sweep_width = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--sparkle"))
      sparkle = true;
    else
      Die(std::string("unknown argument ") + argv[i]);
  }
  if (sparkle) {
    GlintTable(NACRE_DATA_DIR, threads);
    return 0;
  }
  const std::string dir =
      std::filesystem::temp_directory_path() / ("bench_render." + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string data = NACRE_DATA_DIR;
  const Paint pearl = Must(LoadPaint(data + "/paints/ershov_pearl_over_blue.json"));
  Paint variant = pearl;
  for (Layer& l : variant.layers)
    for (Flake& f : l.flakes) f.pvc *= 0.7;
  std::ofstream(dir + "/a.json") << "{}";  // never read: the bench passes its models directly
  RayMapOptions opt;
  opt.threads = threads;
  opt.resolution_deg = resolution;
  opt.theta_d_factor = opt_factors[0];
  opt.phi_d_factor = opt_factors[1];

  std::printf("threads %d, resolution %.3g deg, theta_d x %.3g, phi_d x %.3g\n\n", threads, resolution,
              opt_factors[0], opt_factors[1]);
  if (scenes_table)
    std::printf(
        "| scene | ray map build (ms) | light samples | entries | file (MB) | cold reshade (ms) | of which "
        "eval | tables | sums | warm reshade (ms) | new exposure (ms) |\n");
  if (scenes_table) std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  WriteSphereObj(dir + "/sphere.obj", 224, 224);
  const struct {
    const char* name;
    std::string object;
  } scenes[] = {
      {"split sphere",
       R"({"shape": "split_sphere", "center": [0, 0, 0], "radius": 1, "paint": "a.json", "paint_b": "b.json"})"},
      {"sphere", R"({"shape": "sphere", "center": [0, 0, 0], "radius": 1, "paint": "a.json"})"},
      {"mesh (sphere, 99,904 triangles)", R"({"shape": "mesh", "file": "sphere.obj", "paint": "a.json"})"},
  };
  for (const auto& sc : scenes) {
    if (!scenes_table) break;
    const Scene scene = Must(ParseScene(SceneJson(640, 480, sc.object), dir));
    const Environment env = Must(Environment::Create(scene.light));
    const Tracer tracer = Must(Tracer::Create(scene));
    auto t0 = Clock::now();
    const RayMap map = Must(BuildRayMap(scene, env, tracer, opt));
    const double build_ms = Ms(t0);
    const double mb = double(SerializeRayMap(map).size()) / 1e6;
    t0 = Clock::now();
    Models models = MakeModels(map, pearl, variant, threads);
    ShadeStats cold;
    const Image img = Must(Shade(map, models.slots, threads, &cold));
    const double cold_ms = Ms(t0);
    t0 = Clock::now();
    ShadeStats warm;
    Must(Shade(map, models.slots, threads, &warm));
    const double warm_ms = Ms(t0);
    t0 = Clock::now();
    const double ev = 1.5;
    const auto rgb8 = ToneMap(img, &ev);
    const double exposure_ms = Ms(t0);
    std::printf("| %s | %.0f | %zu | %zu | %.1f | %.0f | %.0f | %.1f | %.1f | %.1f | %.1f |\n", sc.name,
                build_ms, map.sample_entry.size(), map.entries.size(), mb, cold_ms, cold.eval_ms,
                cold.tables_ms, cold.accumulate_ms, warm_ms, exposure_ms);
    if (std::strcmp(sc.name, "split sphere") == 0) {
      if (!WriteExr(img, dir + "/split.exr").ok() ||
          !WritePng(img.width, img.height, ToneMap(img, nullptr), dir + "/split.png").ok())
        Die("cannot write the images");
    }
    (void)rgb8;
  }
  if (sweep) {
    std::printf(
        "\nMerging directions: %d x %d, against --resolution-deg 0.01 (each sample its own entry)\n\n",
        sweep_width, sweep_width * 3 / 4);
    std::printf(
        "| resolution (deg) | entries | reshade (ms) | mean rel. error | 99th percentile | max "
        "|\n|---|---|---|---|---|---|\n");
    const Scene scene = Must(ParseScene(SceneJson(sweep_width, sweep_width * 3 / 4, scenes[0].object), dir));
    const Environment env = Must(Environment::Create(scene.light));
    const Tracer tracer = Must(Tracer::Create(scene));
    std::vector<float> ref;
    for (double r : {0.01, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1}) {
      RayMapOptions o = opt;
      o.resolution_deg = r;
      const RayMap map = Must(BuildRayMap(scene, env, tracer, o));
      const auto t0 = Clock::now();
      Models models = MakeModels(map, pearl, variant, threads);
      const Image img = Must(Shade(map, models.slots, threads));
      const double ms = Ms(t0);
      if (ref.empty()) {
        ref = img.rgb;
        std::printf("| %.2f (reference) | %zu | %.0f | | | |\n", r, map.entries.size(), ms);
        continue;
      }
      std::vector<double> err;
      for (size_t p = 0; p + 1 < map.pixel_begin.size(); ++p) {
        if (map.pixel_begin[p + 1] == map.pixel_begin[p]) continue;
        const double y = Luminance({img.rgb[3 * p], img.rgb[3 * p + 1], img.rgb[3 * p + 2]});
        const double yr = Luminance({ref[3 * p], ref[3 * p + 1], ref[3 * p + 2]});
        if (yr > 0) err.push_back(std::abs(y - yr) / yr);
      }
      std::sort(err.begin(), err.end());
      double mean = 0;
      for (double e : err) mean += e / double(err.size());
      std::printf("| %.2f | %zu | %.0f | %.2e | %.2e | %.2e |\n", r, map.entries.size(), ms, mean,
                  err[err.size() * 99 / 100], err.back());
    }
  }
  std::printf("\nimages: %s/split.exr, split.png\n", dir.c_str());
  return 0;
}
