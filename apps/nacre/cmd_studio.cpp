// `nacre studio`: the paint studio, a paint's composition edited live in a browser (a slider per numeric
// field, the scene reshaded on each change, multi-angle CIELAB and ΔE00 against a reference, saving).
// Reference: docs/commands/studio.md; how it works and its security rules: docs/studio.md.
#include <csignal>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "apps/nacre/cli.h"
#include "apps/nacre/dashboard/server.h"
#include "apps/nacre/studio/studio.h"

namespace nacre::embedded {
extern const char* const studio_page_html;
extern const char* const studio_page_js;
}  // namespace nacre::embedded

namespace nacre::cli {
namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void OnStudioStopSignal(int) { g_stop = 1; }

// The command line's defaults: the settings that reach the goal (docs/studio.md, "Speed").
struct StudioArgs {
  std::string port = "8090";
  studio::StudioOptions studio = [] {
    studio::StudioOptions o;
    o.resolution_deg = 4;
    o.quadrature = 4;
    o.wavelength_step_nm = 20;
    o.polar_nodes = 8;
    return o;
  }();
};

void Run(const StudioArgs& a) {
  const auto address = ValueOrFail(dashboard::ParseListenAddress(a.port, "--port"));
  std::unique_ptr<studio::Studio> st = ValueOrFail(studio::Studio::Create(a.studio));
  dashboard::ServerOptions so;
  so.listen = address;
  so.name = "studio";
  so.listen_option = "--port";
  so.page_html = embedded::studio_page_html;
  so.page_js = embedded::studio_page_js;
  so.chart_js_path = dashboard::DebianChartJsPath();
  so.max_body = 4096;
  so.routes = st->Routes();
  auto server = ValueOrFail(dashboard::Server::Start(std::move(so), std::make_shared<dashboard::EventLog>()));
  std::cerr << "studio: " << server->Url() << std::endl;
  g_stop = 0;
  const auto old_int = std::signal(SIGINT, OnStudioStopSignal);
  const auto old_term = std::signal(SIGTERM, OnStudioStopSignal);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  server->Stop();
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<StudioArgs>();
  CLI::App* sub = app.add_subcommand(
      "studio",
      "Edit a paint's composition live in a browser: a slider per numeric field, the scene reshaded on "
      "each change, multi-angle CIELAB and dE00 against a reference, spectra; save as nacre.paint/1 or "
      "as the formulation sheet (docs/studio.md). Runs until Ctrl-C or SIGTERM");
  AddPaintOption(sub, &args->studio.paint_path, "paint to edit (nacre.paint/1 JSON)")->required();
  sub->add_option(
      "--scene", args->studio.scene_path,
      "scene (nacre.scene/1); its left halves and whole objects show the edited paint, right halves the "
      "reference paint (or the start paint). Default: a split sphere in the booth, 160 x 120");
  sub->add_option(
      "--reference", args->studio.reference_path,
      "reference: a paint (.json; compared at the ASTM E2194 geometries) or measured samples (.csv, as "
      "nacre scan writes; compared at their geometries). Default: the start paint");
  sub->add_option("--port", args->port,
                  "[HOST:]PORT to listen on; the host defaults to 127.0.0.1, port 0 takes any free one")
      ->capture_default_str();
  sub->add_option("--dir", args->studio.dir,
                  "the folder the studio saves into (nothing is written elsewhere)")
      ->capture_default_str();
  AddThreadsOption(sub, &args->studio.threads,
                   "worker threads of the tracing, the model and the shading (0: all cores)")
      ->default_val(2);
  AddResolutionDegOption(sub, &args->studio.resolution_deg, "as nacre raymap --resolution-deg")
      ->default_val(4);
  AddQuadratureOption(
      sub, &args->studio.quadrature,
      "the fast model's nodes (escape = trapped = N) for every model of the studio (the model's "
      "own defaults are 8 + 8, refined for narrow lobes)")
      ->default_val(4);
  sub->add_option("--wavelength-step", args->studio.wavelength_step_nm,
                  "the models' wavelength step over 380-780 nm (nm)")
      ->default_val(20)
      ->check(NumberIn(1, 100));
  sub->add_option(
         "--polar-nodes", args->studio.polar_nodes,
         "the polar angles (0, or 4 to 128) of the fast model's one solve per change, shared by the image "
         "and the CIELAB "
         "geometries; 0: as the model chooses (16 for the image, the CIELAB geometries solved at their own)")
      ->default_val(8)
      ->check(NumberIn(0, 128));
  sub->add_option("--seed", args->studio.seed, "random seed of the tracing")->default_val(1);
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
