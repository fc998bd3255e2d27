// Benchmark of the paint studio's goal (docs/studio.md): a slider change visible in < 150 ms on 2 cores.
// It starts a studio on the default scene (a split sphere in the booth, 160 x 120) with the given
// settings and its server on a free loopback port, then drives it as the page does: POST /set of a new
// value of one field, then GET /image.png, timed from before the POST to the last byte of the image.
// Prints one table row per setting: the median and the largest of the end-to-end times over the
// changes, and the median of each part as the studio measured it (model build, shade with its solve,
// tone map, PNG, CIELAB at the reference's geometries).
//
//   bench_studio [--paint P] [--threads N] [--changes N] [--field PATH] [--from K]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/nacre/dashboard/server.h"
#include "apps/nacre/studio/studio.h"
#include "model/spectra/color_difference.h"
#include "tests/bench_timing.h"
// After Eigen (through the studio): OpenSSL's headers, which httplib includes, define a macro that
// breaks Eigen's.
#include <httplib.h>

namespace {

std::vector<nacre::Lab> StartLab(const nacre::studio::Studio& s) {
  std::vector<nacre::Lab> out;
  const nlohmann::json state = nlohmann::json::parse(s.StateJson());
  for (const auto& r : state["rows"])
    out.push_back({r["lab"][0].get<double>(), r["lab"][1].get<double>(), r["lab"][2].get<double>()});
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string paint = std::string(NACRE_DATA_DIR) + "/paints/ershov_pearl_over_blue.json",
              field = "layers[2].pigments[0].pvc";
  int threads = 2, changes = 10;
  size_t first = 0;  // --from K: only the settings from the K-th (0-based) on
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--paint")
      paint = v;
    else if (a == "--threads")
      threads = std::stoi(v);
    else if (a == "--changes")
      changes = std::stoi(v);
    else if (a == "--field")
      field = v;
    else if (a == "--from")
      first = std::stoul(v);
    else {
      std::cerr << "bench_studio: unknown option " << a << "\n";
      return 2;
    }
  }
  struct Setting {
    double resolution_deg;
    int quadrature;
    double step_nm;
    int polar_nodes;
  };
  std::vector<Setting> settings = {{2, 0, 10, 0}, {4, 0, 10, 0}, {4, 4, 20, 0}, {8, 4, 20, 0}, {8, 3, 40, 0},
                                   {4, 4, 20, 8}, {4, 4, 20, 6}, {4, 4, 40, 8}, {4, 3, 20, 8}};
  // The start paint's CIELAB by the fast model at its defaults, each ASTM geometry solved at its own
  // directions: what the settings' CIELAB is compared with (the last column).
  nacre::studio::StudioOptions d;
  d.paint_path = paint;
  d.threads = threads;
  d.resolution_deg = 8;
  auto exact = nacre::studio::Studio::Create(d);
  if (!exact.ok()) {
    std::cerr << exact.status().message() << "\n";
    return 1;
  }
  const std::vector<nacre::Lab> exact_lab = StartLab(**exact);
  std::printf("paint %s, field %s, %d threads, %d changes each\n\n", paint.c_str(), field.c_str(), threads,
              changes);
  std::printf(
      "| resolution (deg) | quadrature | step (nm) | polar nodes | entries | end to end median (ms) | max "
      "(ms) | model | shade | tone map | PNG | CIELAB | start paint: max dE00 from the default model |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (size_t k = first; k < settings.size(); ++k) {
    const Setting& s = settings[k];
    nacre::studio::StudioOptions o;
    o.paint_path = paint;
    o.threads = threads;
    o.resolution_deg = s.resolution_deg;
    o.quadrature = s.quadrature;
    o.wavelength_step_nm = s.step_nm;
    o.polar_nodes = s.polar_nodes;
    auto studio = nacre::studio::Studio::Create(o);
    if (!studio.ok()) {
      std::cerr << studio.status().message() << "\n";
      return 1;
    }
    nacre::dashboard::ServerOptions so;
    so.listen.host = "127.0.0.1";
    so.name = "studio";
    so.max_body = 4096;
    so.routes = (*studio)->Routes();
    auto server = nacre::dashboard::Server::Start(so, std::make_shared<nacre::dashboard::EventLog>());
    if (!server.ok()) {
      std::cerr << server.status().message() << "\n";
      return 1;
    }
    httplib::Client client("127.0.0.1", (*server)->port());
    double lab_error = 0;
    const std::vector<nacre::Lab> lab = StartLab(**studio);
    if (lab.size() != exact_lab.size() || lab.empty()) {
      std::cerr << "bench_studio: no CIELAB\n";
      return 1;
    }
    for (size_t g = 0; g < lab.size(); ++g)
      lab_error = std::max(lab_error, nacre::DeltaE2000(lab[g], exact_lab[g]));
    std::vector<double> end_to_end, model, shade, tone, png, lab_ms;
    for (int c = 0; c < changes; ++c) {
      const double value = 0.002 + 0.0005 * c;
      const std::string body = "{\"path\":\"" + field + "\",\"value\":" + std::to_string(value) + "}";
      const auto t0 = std::chrono::steady_clock::now();
      auto r = client.Post("/set", body, "application/json");
      auto img = client.Get("/image.png");
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (!r || r->status != 200 || !img || img->status != 200) {
        std::cerr << "bench_studio: a change failed: " << (r ? r->body : "no answer") << "\n";
        return 1;
      }
      nacre::studio::Timing t;
      (void)(*studio)->Set(body, &t);  // the same value again: the parts, measured alike
      end_to_end.push_back(ms);
      model.push_back(t.model_ms), shade.push_back(t.shade_ms), tone.push_back(t.tonemap_ms),
          png.push_back(t.png_ms), lab_ms.push_back(t.lab_ms);
    }
    (*server)->Stop();
    std::printf("| %g | %s | %g | %s | %zu | %.0f | %.0f | %.1f | %.0f | %.1f | %.1f | %.0f | %.2f |\n",
                s.resolution_deg, s.quadrature ? std::to_string(s.quadrature).c_str() : "default", s.step_nm,
                s.polar_nodes ? std::to_string(s.polar_nodes).c_str() : "default", (*studio)->EntryCount(),
                nacre::bench::Median(end_to_end), *std::max_element(end_to_end.begin(), end_to_end.end()),
                nacre::bench::Median(model), nacre::bench::Median(shade), nacre::bench::Median(tone),
                nacre::bench::Median(png), nacre::bench::Median(lab_ms), lab_error);
    std::fflush(stdout);
  }
  return 0;
}
