// `nacre sparkle`: the sparkle and graininess figures of a paint, from a simulated texture camera looking
// along the normal of a flat sample: directional light at 15°, 45° and 75° incidence (sparkle) and diffuse
// light (graininess). Prints a CSV; writes the images (OpenEXR and an sRGB PNG preview) when asked. The
// glints, the camera and the figures: docs/sparkle.md.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "base/threads.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/sparkle/texture_camera.h"
#include "model/spectra/color_space.h"
#include "render/shade.h"

namespace nacre::cli {
namespace {

struct SparkleArgs {
  std::string paint;
  double pixel_um = 10;
  double field_mm = 10;
  uint64_t seed = 1;
  std::string images;
  double source_half_angle_deg = 0.5;
  double grain_cell_um = sparkle::kGrainCellUm;
  int threads = 0;
};

// The glints' colours need less than the models' 10 nm: 20 nm over 380-780 nm.
WavelengthGrid SparkleGrid() { return WavelengthGrid::Uniform(380, 780, 20); }

void PrepareImageFolder(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw BadInput("--images: " + dir + ": not a folder");
  if (!fs::exists(dir, ec) && !fs::create_directories(dir, ec))
    throw BadInput("--images: " + dir + ": cannot create the folder: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0) throw BadInput("--images: " + dir + ": the folder is not writable");
}

void WriteImages(const sparkle::TextureImage& t, const Colorimetry& c, const std::string& dir,
                 const std::string& name) {
  render::Image img;
  img.width = t.width;
  img.height = t.height;
  img.rgb.resize(3 * static_cast<size_t>(t.width) * t.height);
  for (size_t p = 0; p < img.rgb.size(); p += 3) {
    const Rgb rgb =
        XyzToLinearSrgb({100.0 * t.xyz[p], 100.0 * t.xyz[p + 1], 100.0 * t.xyz[p + 2]}, c.white());
    img.rgb[p] = static_cast<float>(rgb.r);
    img.rgb[p + 1] = static_cast<float>(rgb.g);
    img.rgb[p + 2] = static_cast<float>(rgb.b);
  }
  const std::string base = (std::filesystem::path(dir) / name).string();
  Status s = render::WriteExr(img, base + ".exr");
  if (!s.ok()) throw BadInput("--images: " + s.message());
  // The preview's exposure puts the background at 0.18 (the median, not the log-average the glints pull up).
  const double median = sparkle::MedianY(t);
  const double ev = median > 0 ? std::log2(0.18 / median) : 0;
  s = render::WritePng(img.width, img.height, render::ToneMap(img, &ev), base + ".png");
  if (!s.ok()) throw BadInput("--images: " + s.message());
}

void Run(const SparkleArgs& a) {
  const sparkle::TextureCamera camera{a.pixel_um, a.field_mm};
  const int side = camera.Side();
  if (side < 8 || side > sparkle::kMaxTextureSide)
    throw BadInput("--field-mm / --pixel-um: the image would be " + std::to_string(side) +
                   " pixels across; expected 8 to " + std::to_string(sparkle::kMaxTextureSide));
  if (!a.images.empty()) PrepareImageFolder(a.images);
  const Paint paint = ValueOrFail(LoadPaint(a.paint));
  const int threads = ThreadCount(a.threads);
  fast::FastModelOptions opt;
  opt.wavelengths = SparkleGrid();
  opt.threads = threads;
  auto model = fast::MakeFastModel(paint, opt);
  if (!model.ok()) throw BadInput(a.paint + ": " + model.status().message());
  sparkle::FieldOptions fo;
  fo.seed = a.seed;
  auto field = sparkle::FlakeField::Create(paint, SparkleGrid(), fo);
  if (!field.ok()) throw BadInput(a.paint + ": " + field.status().message());
  if (field->empty())
    std::cerr << "nacre: sparkle: " << a.paint << " has no flakes: no glints, every figure is 0\n";
  const Colorimetry colorimetry =
      ValueOrFail(Colorimetry::Create(SparkleGrid(), Illuminant::kD65, Observer::k10Deg));

  std::ostringstream csv;
  csv << "illumination,sparkle_area,sparkle_intensity,sparkle_grade,graininess\n";
  auto report = [&](const std::string& name, const sparkle::TextureImage& t) {
    std::cerr << "nacre: sparkle: " << name << ": " << t.glints << " glints of " << t.flakes
              << " flakes; mean Y " << FormatDouble(t.mean_y) << " (model " << FormatDouble(t.model_y)
              << ", smooth part " << FormatDouble(t.smooth_y) << ")\n";
    if (t.smooth_clamped)
      std::cerr << "nacre: sparkle: " << name
                << ": the glints' mean exceeds the paint model at some wavelength; "
                << "the smooth part is 0 there\n";
    if (!a.images.empty()) WriteImages(t, colorimetry, a.images, name);
  };
  for (const double inc : {15.0, 45.0, 75.0}) {
    sparkle::Illumination light;
    light.incidence_deg = inc;
    light.half_angle_deg = a.source_half_angle_deg;
    const auto t =
        ValueOrFail(sparkle::SimulateTexture(*field, **model, colorimetry, camera, light, threads));
    const sparkle::SparkleFigures f = sparkle::MeasureSparkle(t);
    const std::string name = "sparkle_" + FormatDouble(inc);
    report(name, t);
    csv << FormatDouble(inc) << ',' << FormatDouble(f.area_pct) << ',' << FormatDouble(f.intensity) << ','
        << FormatDouble(f.grade) << ",\n";
  }
  sparkle::Illumination diffuse;
  diffuse.diffuse = true;
  const auto t =
      ValueOrFail(sparkle::SimulateTexture(*field, **model, colorimetry, camera, diffuse, threads));
  report("graininess_diffuse", t);
  csv << "diffuse,,,," << FormatDouble(sparkle::MeasureGraininess(t, a.grain_cell_um)) << '\n';
  WriteStdoutOrFail(csv.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<SparkleArgs>();
  CLI::App* sub = app.add_subcommand(
      "sparkle",
      "Sparkle and graininess of a paint from a simulated texture camera along the normal of a flat sample: "
      "directional light at 15, 45 and 75 degrees (sparkle) and diffuse light (graininess); prints "
      "illumination,sparkle_area,sparkle_intensity,sparkle_grade,graininess (docs/sparkle.md)");
  AddPaintOption(sub, &args->paint)->required();
  sub->add_option("--pixel-um", args->pixel_um, "the camera's pixel on the sample, micrometres")
      ->check(NumberIn(0.5, 1000))
      ->default_val(10);
  sub->add_option("--field-mm", args->field_mm, "side of the square field of view, millimetres")
      ->check(NumberIn(0.01, 100))
      ->default_val(10);
  sub->add_option("--seed", args->seed, "seed of the flakes' placement (the same seed, the same flakes)")
      ->default_val(1);
  sub->add_option(
      "--images", args->images,
      "folder to write the four images to (OpenEXR, linear sRGB, white diffuser = 1; and a PNG preview)");
  sub->add_option("--source-half-angle-deg", args->source_half_angle_deg,
                  "angular radius of the directional source, degrees")
      ->check(NumberIn(0.05, 10))
      ->default_val(0.5);
  sub->add_option("--grain-cell-um", args->grain_cell_um,
                  "graininess: the cells the image is averaged over before its contrast, micrometres")
      ->check(NumberIn(1, 10000))
      ->default_val(sparkle::kGrainCellUm);
  AddThreadsOption(sub, &args->threads, "worker threads (0: all cores)")->default_val(0);
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
