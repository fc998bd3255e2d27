// libFuzzer target for the scene parser: ParseScene must return a scene or a Status naming a place for any
// input, never crash, hang or trip a sanitizer; a valid scene's sizes are within their documented limits.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "render/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto scene = nacre::render::ParseScene(text, "");
  if (!scene.ok()) {
    if (scene.status().message().empty()) std::abort();  // every error must say something
    return 0;
  }
  const nacre::render::Camera& c = scene->camera;
  const double samples = double(c.width) * c.height * c.samples_per_pixel * (scene->light.samples + 2.0);
  if (!(samples <= nacre::render::kMaxRayMapSamples) || scene->objects.empty()) std::abort();
  return 0;
}
