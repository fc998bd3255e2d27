// `nacre render`: reshades a ray map (or a scene traced on the spot) with paints, evaluating the paint
// model only at the ray map's direction entries; writes an OpenEXR image and optionally a PNG preview.
// Reference: docs/commands/render.md; the method: docs/render.md.
#include <unistd.h>

#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/sparkle/flake_field.h"
#include "render/raymap.h"
#include "render/shade.h"

namespace nacre::cli {
namespace {

struct RenderArgs {
  std::string raymap;
  std::string scene;
  std::string paint;
  std::string paint_b;
  std::string out;
  std::string png;
  std::optional<double> exposure;
  bool spectral = false;
  uint64_t seed = 1;
  int threads = 0;
  double resolution_deg = 0.5;
  bool sparkle = false;
  uint64_t flake_seed = 1;
  double max_flakes_per_pixel = 1024;
};

void Run(const RenderArgs& a) {
  if (a.raymap.empty() == a.scene.empty()) throw BadInput("give exactly one of --raymap and --scene");
  const bool progress = ::isatty(STDERR_FILENO) != 0;
  render::RayMap map;
  if (!a.raymap.empty()) {
    map = ValueOrFail(render::ReadRayMap(a.raymap));
  } else {
    render::RayMapOptions opt;
    opt.seed = a.seed;
    opt.threads = a.threads;
    opt.resolution_deg = a.resolution_deg;
    opt.progress = progress;
    opt.sparkle = a.sparkle;
    map = ValueOrFail(render::TraceSceneFile(a.scene, opt));
  }
  if (a.sparkle && !map.has_sparkle)
    throw BadInput("--sparkle: " + (a.raymap.empty() ? a.scene : a.raymap) +
                   " has no glint records; trace it with nacre raymap --sparkle");
  const std::vector<std::string> paths = render::SlotPaints(map, a.paint, a.paint_b);
  std::map<std::string, std::unique_ptr<SpectralBrdf>> models;
  std::map<std::string, std::unique_ptr<sparkle::FlakeField>> fields;
  std::vector<const SpectralBrdf*> slot_models;
  render::SparkleShade sparkle;
  sparkle.options.max_flakes_per_pixel = a.max_flakes_per_pixel;
  sparkle.options.threads = a.threads;
  for (const std::string& p : paths) {
    auto& m = models[p];
    auto& field = fields[p];
    if (!m) {
      const Paint paint = ValueOrFail(LoadPaint(p));
      fast::FastModelOptions opt;
      opt.threads = a.threads;
      auto made = fast::MakeFastModel(paint, opt);
      if (!made.ok()) throw BadInput(p + ": " + made.status().message());
      m = std::move(made).value();
      if (a.sparkle) {
        sparkle::FieldOptions fo;
        fo.seed = a.flake_seed;
        const WavelengthGrid grid = ValueOrFail(WavelengthGrid::FromValues(m->wavelengths_nm()));
        auto f = sparkle::FlakeField::Create(paint, grid, fo);
        if (!f.ok()) throw BadInput(p + ": " + f.status().message());
        field = std::make_unique<sparkle::FlakeField>(std::move(f).value());
        if (field->empty()) std::cerr << "render: note: " << p << " has no flakes: no glints on it\n";
      }
    }
    slot_models.push_back(m.get());
    sparkle.slot_fields.push_back(field.get());
  }
  if (progress)
    std::cerr << "render: evaluating " << models.size() << " paint(s) at " << map.entries.size()
              << " direction entries\n";
  render::ShadeStats stats;
  render::SpectralImage spectral;
  const render::Image image =
      ValueOrFail(render::Shade(map, slot_models, a.threads, &stats, a.spectral ? &spectral : nullptr,
                                progress, a.sparkle ? &sparkle : nullptr));
  FailIfError(render::WriteExr(image, a.out, a.spectral ? &spectral : nullptr));
  std::ostringstream s;
  s << a.out << ": " << image.width << " x " << image.height << ", " << stats.brdf_entries << " BRDF and "
    << stats.mirror_entries << " mirror entries evaluated, " << stats.samples << " light samples\n";
  if (a.sparkle) {
    const render::GlintStats& g = stats.glints;
    s << "glints: " << g.explicit_pixels << " pixels show their flakes (median "
      << g.median_flakes_per_footprint << " a footprint), " << g.glints << " of " << g.flakes
      << " flakes mirror light";
    if (g.smooth_pixels > 0)
      s << "; " << g.smooth_pixels
        << " pixels shaded smoothly with the sun's glints alone, their footprints holding more than "
        << a.max_flakes_per_pixel << " flakes (--max-flakes-per-pixel)";
    if (stats.clamped_entries > 0) s << "; f - f_S cut at 0 at " << stats.clamped_entries << " entries";
    s << "\n";
  }
  if (!a.png.empty()) {
    double ev = 0;
    const auto rgb8 = render::ToneMap(image, a.exposure ? &*a.exposure : nullptr, &ev);
    FailIfError(render::WritePng(image.width, image.height, rgb8, a.png));
    s << a.png << ": sRGB preview at exposure " << ev << " EV\n";
  }
  WriteStdoutOrFail(s.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* sub = app.add_subcommand(
      "render",
      "Reshade a ray map (or a scene) with paints by the fast model, evaluated only at the ray map's "
      "directions; write linear Rec.709 RGB OpenEXR (a white diffuser under uniform radiance 1 reads "
      "1) and an optional sRGB PNG preview");
  sub->add_option("--raymap", args->raymap, "ray map written by nacre raymap");
  sub->add_option("--scene", args->scene, "scene file (nacre.scene/1), traced first");
  AddPaintOption(sub, &args->paint, "paint for every painted object (the left half of a split sphere)");
  sub->add_option("--paint-b", args->paint_b, "paint for the right half of every split sphere");
  sub->add_option("--out", args->out, "OpenEXR image to write")->required();
  sub->add_option("--png", args->png, "also write an sRGB PNG preview (tone map: docs/render.md)");
  sub->add_option(
         "--exposure", args->exposure,
         "PNG preview: scale by 2^EV before the tone map (default: the log-average luminance to 0.18)")
      ->check(NumberIn(-40, 40));
  sub->add_flag(
      "--spectral", args->spectral,
      "also write the spectral radiance (W m^-2 sr^-1 nm^-1) at the model's wavelengths, in the Spectral "
      "OpenEXR layout (S0.<nm>nm channels)");
  sub->add_option("--seed", args->seed, "with --scene: random seed of the tracing")->default_val(1);
  AddThreadsOption(sub, &args->threads, "worker threads (0: all cores)")->default_val(0);
  AddResolutionDegOption(sub, &args->resolution_deg, "with --scene: as nacre raymap --resolution-deg");
  sub->add_flag(
      "--sparkle", args->sparkle,
      "draw the flakes' glints where a pixel's footprint holds few enough flakes (the ray map must be traced "
      "with --sparkle; docs/render.md \"Sparkle\")");
  sub->add_option("--flake-seed", args->flake_seed,
                  "with --sparkle: seed of the flakes' places (per surface cell)")
      ->default_val(1);
  sub->add_option("--max-flakes-per-pixel", args->max_flakes_per_pixel,
                  "with --sparkle: a pixel whose footprint would hold more flakes is shaded smoothly, with "
                  "the sun's glints "
                  "alone (the cost of a pixel grows with its flakes: about 5 µs each)")
      ->default_val(1024)
      ->check(NumberIn(1, 1e7));
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
