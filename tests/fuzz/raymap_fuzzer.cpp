// libFuzzer target for ray map files: the input is taken as a payload and given a header with the right
// magic, version, size and checksum (a random file would stop at the checksum), so that the fuzzer reaches
// the payload's own checks. ParseRayMap must refuse it or return a ray map that shades without fault.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "base/hash.h"
#include "model/core/brdf.h"
#include "model/spectra/spectrum.h"
#include "render/raymap.h"
#include "render/shade.h"

namespace {

class Grey final : public nacre::SpectralBrdf {
 public:
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const nacre::Vector3&, const nacre::Vector3&, std::span<double> f) const override {
    for (double& v : f) v = 0.1;
  }
  void SurfaceReflectance(double, std::span<double> r) const override {
    for (double& v : r) v = 0.04;
  }
  std::string Name() const override { return "grey"; }

 private:
  std::vector<double> nm_ = nacre::WavelengthGrid::Default().nm();
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string payload(reinterpret_cast<const char*>(data), size);
  const uint64_t h = nacre::Fnv1a64(payload);  // the checksum render/raymap.h defines
  std::string file = "NACRERAY";
  const uint32_t version = nacre::render::kRayMapVersion, zero = 0;
  const uint64_t n = payload.size();
  file.append(reinterpret_cast<const char*>(&version), 4).append(reinterpret_cast<const char*>(&zero), 4);
  file.append(reinterpret_cast<const char*>(&n), 8).append(reinterpret_cast<const char*>(&h), 8);
  file += payload;
  auto map = nacre::render::ParseRayMap(file, "fuzz");
  if (!map.ok()) {
    if (map.status().message().empty()) std::abort();
    return 0;
  }
  if (size_t(map->width) * map->height > 1u << 16) return 0;  // keep each run short
  const Grey grey;
  std::vector<const nacre::SpectralBrdf*> models(map->slots.size(), &grey);
  if (!nacre::render::Shade(*map, models, 1).ok()) std::abort();
  return 0;
}
