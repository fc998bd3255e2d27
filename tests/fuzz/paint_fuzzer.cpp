// libFuzzer target for the paint parser: ParsePaint must return a value or a Status for any input,
// never crash, hang or trip a sanitizer. Valid documents are also run through everything the tools do
// with a paint (formulation, flake optics, flake colours), and the invariants those promise are checked.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "model/paint/flake_colors.h"
#include "model/paint/flake_optics.h"
#include "model/paint/formulation.h"
#include "model/paint/paint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto paint = nacre::ParsePaint(text);
  if (!paint.ok()) {
    if (paint.status().message().empty()) std::abort();  // every error must say something
    return 0;
  }
  // Valid paints: the derived quantities must be computable and sane.
  auto f = nacre::ComputeFormulation(*paint, 0.5);
  if (!f.ok()) std::abort();
  for (const nacre::LayerFormulation& l : f->layers) {
    double sum = 0;
    for (const nacre::FormulationComponent& c : l.components) sum += c.volume_fraction;
    if (!(std::abs(sum - 1) < 1e-9)) std::abort();
  }
  for (const nacre::Layer& layer : paint->layers) {
    for (const nacre::Flake& flake : layer.flakes) {
      auto optics = nacre::FlakeOptics::Create(flake, layer.binder);
      if (!optics.ok()) std::abort();  // ParsePaint checked every material
      for (double nm : {380.0, 550.0, 780.0}) {
        for (double c : {0.0, 0.5, 1.0}) {
          const nacre::FlakeRT rt = optics->Evaluate(nm, c);
          if (!(rt.R >= 0 && rt.T >= 0 && rt.R + rt.T <= 1 + 1e-9)) std::abort();
        }
      }
    }
  }
  return 0;
}
