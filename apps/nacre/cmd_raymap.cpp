// `nacre raymap`: traces a scene (nacre.scene/1) once into a ray map, which `nacre render` reshades with
// any paint. Reference: docs/commands/raymap.md; the method: docs/render.md.
#include <unistd.h>

#include <cstdio>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "render/raymap.h"

namespace nacre::cli {
namespace {

struct RaymapArgs {
  std::string scene;
  std::string out;
  uint64_t seed = 1;
  int threads = 0;
  double resolution_deg = 0.5;
  bool sparkle = false;
};

void Run(const RaymapArgs& a) {
  render::RayMapOptions opt;
  opt.seed = a.seed;
  opt.threads = a.threads;
  opt.resolution_deg = a.resolution_deg;
  opt.progress = ::isatty(STDERR_FILENO) != 0;
  opt.sparkle = a.sparkle;
  const render::RayMap map = ValueOrFail(render::TraceSceneFile(a.scene, opt));
  FailIfError(render::WriteRayMap(map, a.out));
  std::ostringstream s;
  s << a.out << ": " << map.width << " x " << map.height << " pixels, " << map.sample_entry.size()
    << " light samples, " << map.entries.size() << " direction entries, " << map.slots.size() << " paint(s)";
  if (!map.light.rgb())  // how well the spectral environment's basis holds it (docs/render.md)
    s << "; spectral light in " << map.light.channels() << " basis spectra, relative residual "
      << map.light.residual;
  if (map.has_sparkle) s << "; " << map.sparkle.records.size() << " glint records";
  s << "\n";
  WriteStdoutOrFail(s.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<RaymapArgs>();
  CLI::App* sub = app.add_subcommand(
      "raymap",
      "Trace a scene (nacre.scene/1) once into a ray map: per pixel the painted surfaces and the light "
      "reaching them as directions with weights, for `nacre render` to reshade with any paint");
  sub->add_option("--scene", args->scene, "scene file (nacre.scene/1 JSON, docs/render.md)")->required();
  sub->add_option("--out", args->out, "ray map file to write")->required();
  sub->add_option("--seed", args->seed, "random seed (same seed, same ray map on any thread count)")
      ->default_val(1);
  AddThreadsOption(sub, &args->threads, "worker threads (0: all cores)")->default_val(0);
  AddResolutionDegOption(sub, &args->resolution_deg,
                         "merge light directions of one paint within this step of the half-angle (2x in the "
                         "difference angle, 4x in its azimuth)");
  sub->add_flag(
      "--sparkle", args->sparkle,
      "also keep what nacre render --sparkle needs: each camera ray's painted hit (its place on the surface "
      "in the scene's unit_mm, frame and pixel footprint) and the environment the flakes mirror");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
