// `nacre export`: a paint for other renderers. --format rgl-bsdf writes the RGL measured-BSDF tensor file
// (Dupuy & Jakob 2018) that pbrt-v4's `measured` material and Mitsuba 3's `measured` plugin read: the
// paint's fast model with its clear coat baked in as a rough GGX lobe. What the file holds and what is
// lost: docs/export.md.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"
#include "render/rgl_export.h"
#include "render/tensor_file.h"

namespace nacre::cli {
namespace {

struct ExportArgs {
  std::string paint;
  std::string format = "rgl-bsdf";
  std::string out;
  int resolution = 32;
  std::string grid = "10";
  double coat_roughness = 0.03;
  int threads = 0;
  int quadrature = 8;
  double fourier_tolerance = 1e-4;
};

// Bad input when `path` cannot be written: a directory, or a folder that does not exist or is not
// writable. Checked before the (long) export; the write itself is checked again at the end.
void CheckWritable(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw BadInput("--out: " + path + ": is a directory; expected a file");
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  if (!fs::is_directory(dir, ec))
    throw BadInput("--out: " + path + ": cannot write: no folder " + dir.string());
  if (::access(dir.c_str(), W_OK) != 0)
    throw BadInput("--out: " + path + ": cannot write: the folder is not writable");
  if (fs::exists(path, ec) && ::access(path.c_str(), W_OK) != 0)
    throw BadInput("--out: " + path + ": cannot write: the file is not writable");
}

void Run(const ExportArgs& a) {
  if (a.format != "rgl-bsdf") throw BadInput("--format: unknown format " + a.format + "; expected rgl-bsdf");
  auto grid = WavelengthGrid::FromStepName(a.grid);
  if (!grid.ok() || a.grid == "1") throw BadInput("--grid: '" + a.grid + "'; expected 10 or 5");
  render::RglOptions o;
  o.resolution = static_cast<size_t>(a.resolution);
  const uint64_t bytes = render::RglTableBytes(o, grid->size());
  if (bytes > render::kMaxRglBytes)
    throw BadInput("--resolution: " + std::to_string(a.resolution) + " needs tables of " +
                   std::to_string(bytes >> 20) + " MiB; at most " +
                   std::to_string(render::kMaxRglBytes >> 20) + " MiB");
  CheckWritable(a.out);
  const Paint paint = ValueOrFail(LoadPaint(a.paint));
  o.description = "Nacre export of " + std::filesystem::path(a.paint).filename().string() +
                  ": fast model, clear coat baked in as GGX alpha " + FormatDouble(a.coat_roughness) +
                  " (docs/export.md)";
  const auto t0 = std::chrono::steady_clock::now();
  Progress progress("nacre: export");
  fast::FastModelOptions opt;
  opt.wavelengths = *grid;
  opt.threads = a.threads;
  opt.SetQuadrature(a.quadrature);
  opt.fourier_tolerance = a.fourier_tolerance;
  opt.solve_progress = [&progress](size_t done, size_t total) {
    progress.Update("wavelengths solved", done, total);
  };
  auto model = fast::MakeFastModel(paint, opt);
  if (!model.ok()) throw BadInput(a.paint + ": " + model.status().message());
  auto file = render::MakeRglBsdf(**model, render::CoatSpec{a.coat_roughness}, o);
  if (!file.ok()) throw BadInput("--" + file.status().message());
  const Status written = render::WriteTensorFile(a.out, *file);
  if (!written.ok()) throw BadInput("--out: " + written.message());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ostringstream line;
  line << "nacre: export: " << a.out << ": rgl-bsdf, " << file->fields.size() << " fields, spectra 1 x "
       << o.theta_count << " x " << grid->size() << " x " << o.resolution << " x " << o.resolution << ", "
       << std::fixed << std::setprecision(1) << static_cast<double>(std::filesystem::file_size(a.out)) / 1e6
       << " MB, " << seconds << " s";
  std::cerr << line.str() << std::endl;
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* sub = app.add_subcommand(
      "export",
      "Write a paint for other renderers: --format rgl-bsdf, the measured-BSDF tensor file of pbrt-v4's and "
      "Mitsuba 3's `measured` material (fast model, clear coat baked in as a GGX lobe; docs/export.md)");
  AddPaintOption(sub, &args->paint)->required();
  sub->add_option("--format", args->format, "file format: rgl-bsdf")->default_val("rgl-bsdf");
  sub->add_option("--out", args->out, "file to write (e.g. paint.bsdf)")->required();
  sub->add_option("--resolution", args->resolution,
                  "nodes per side of the spectra and luminance tables (file size grows as its square)")
      ->check(NumberIn(static_cast<double>(render::kMinRglResolution),
                       static_cast<double>(render::kMaxRglResolution)))
      ->default_val(32);
  AddWavelengthGridOption(sub, &args->grid, "10 or 5");
  sub->add_option("--coat-roughness", args->coat_roughness, "GGX alpha of the baked clear-coat reflection")
      ->check(NumberIn(render::kMinCoatRoughness, render::kMaxCoatRoughness))
      ->default_val(0.03);
  AddThreadsOption(sub, &args->threads, "worker threads (0: all cores)")->default_val(0);
  AddQuadratureOption(sub, &args->quadrature,
                      "fast model: quadrature nodes on the escape cone and on each trapped segment")
      ->default_val(8);
  AddFourierToleranceOption(sub, &args->fourier_tolerance, "fast model: Fourier series tolerance")
      ->default_val(1e-4);
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
