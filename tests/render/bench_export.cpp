// The RGL measured-BSDF export (a program printing a table; not run by CTest). See docs/benchmarks/render.md.
//   bench_export [--threads N] [--resolutions N1 N2 ...] [--theta-count T] [--warp-resolution G]
//                [--min-aspecular-deg A]
//   (default: 2 threads; resolutions 32 64; T and G as RglOptions: 32, 64; A = 5)
// For two example paints (silver metallic, Ershov pearl over blue) and each resolution: the time to build
// the fast model (once per paint), the export time (MakeRglBsdf, the model's evaluations included), the
// file's size, and its relative error against the model plus the baked coat lobe (sum over wavelengths of
// |f_file - f| / sum f at 300 random geometries, theta up to 80°, at least 5° from the mirror direction, or
// --min-aspecular-deg).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "render/rgl_export.h"

namespace {

using namespace nacre;
using namespace nacre::render;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "bench_export: %s\n", what.c_str());
  std::exit(1);
}

std::array<double, 2> Errors(const SpectralBrdf& body, const CoatSpec& coat, const RglBsdf& file,
                             double min_aspecular_deg) {
  std::mt19937 rng(7);  // the geometries of rgl_export_test
  std::uniform_real_distribution<double> u(0, 1);
  auto dir = [&] {
    const double c = 1 - u(rng) * (1 - std::cos(Radians(80)));
    return DirectionFromAngles(std::acos(c), 2 * kPi * u(rng));
  };
  const std::vector<double>& nm = body.wavelengths_nm();
  std::vector<SpectralBrdf::Query> q;
  while (q.size() < 300) {
    const Vector3 wi = dir(), wo = dir();
    if (Vector3(-wi.x(), -wi.y(), wi.z()).dot(wo) > std::cos(Radians(min_aspecular_deg))) continue;
    q.push_back({wi, wo});
  }
  std::vector<double> f(q.size() * nm.size()), c(nm.size()), rel;
  body.EvalBatch(q, f, {});
  for (size_t p = 0; p < q.size(); ++p) {
    EvalCoatLobe(body, coat, q[p].wi, q[p].wo, c);
    double diff = 0, sum = 0;
    for (size_t l = 0; l < nm.size(); ++l) {
      diff += std::abs(file.Eval(q[p].wi, q[p].wo, nm[l]) - (f[p * nm.size() + l] + c[l]));
      sum += f[p * nm.size() + l] + c[l];
    }
    rel.push_back(diff / sum);
  }
  std::sort(rel.begin(), rel.end());
  return {rel[rel.size() / 2], rel[rel.size() * 95 / 100]};
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2;
  std::vector<size_t> resolutions;
  RglOptions base;
  double min_aspecular_deg = 5;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--threads") == 0 && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--theta-count") == 0 && i + 1 < argc) {
      base.theta_count = std::strtoul(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--warp-resolution") == 0 && i + 1 < argc) {
      base.warp_resolution = std::strtoul(argv[++i], nullptr, 10);
    } else if (std::strcmp(argv[i], "--min-aspecular-deg") == 0 && i + 1 < argc) {
      min_aspecular_deg = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--resolutions") == 0) {
      while (i + 1 < argc && argv[i + 1][0] != '-')
        resolutions.push_back(std::strtoul(argv[++i], nullptr, 10));
    } else {
      Die(std::string("unknown argument ") + argv[i]);
    }
  }
  if (resolutions.empty()) resolutions = {32, 64};
  std::printf(
      "paint,resolution,theta_count,warp_resolution,model_s,export_s,bytes,median_rel_error,p95_rel_error\n");
  for (const char* name : {"silver_metallic", "ershov_pearl_over_blue"}) {
    auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/" + name + ".json");
    if (!paint.ok()) Die(paint.status().message());
    fast::FastModelOptions opt;
    opt.threads = threads;
    const auto t0 = Clock::now();
    auto model = fast::MakeFastModel(*paint, opt);
    if (!model.ok()) Die(model.status().message());
    const double model_s = Seconds(t0);
    for (size_t n : resolutions) {
      RglOptions o = base;
      o.resolution = n;
      const CoatSpec coat;
      const auto t1 = Clock::now();
      auto file = MakeRglBsdf(**model, coat, o);
      if (!file.ok()) Die(file.status().message());
      auto bytes = SerializeTensorFile(*file);
      if (!bytes.ok()) Die(bytes.status().message());
      const double export_s = Seconds(t1);
      auto bsdf = RglBsdf::Create(*file);
      if (!bsdf.ok()) Die(bsdf.status().message());
      const auto e = Errors(**model, coat, *bsdf, min_aspecular_deg);
      std::printf("%s,%zu,%zu,%zu,%.2f,%.2f,%zu,%.4f,%.4f\n", name, n, o.theta_count, o.warp_resolution,
                  model_s, export_s, bytes->size(), e[0], e[1]);
      std::fflush(stdout);
    }
  }
  return 0;
}
