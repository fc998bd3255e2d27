// A small split sphere in the built-in booth, traced once, for the live dashboard (docs/dashboard.md): a
// fixed paint on its left half (the nominal) against any paint on its right half (the on-line fit's
// current composition), reshaded by the fast model and tone-mapped at one exposure for every image, so
// that two images compare in brightness as well as in colour.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "base/status.h"
#include "model/core/brdf.h"
#include "render/raymap.h"

namespace nacre::cli {

// How the split sphere is seen: the image's size, where the camera aims (it stands at [0, 0.6, 4]), its
// vertical field of view and the side of the grey panel under the sphere. The defaults are the dashboard's;
// kStudioFraming is the studio's default scene (apps/nacre/studio), the view of the docs' example pictures
// (scripts/render-paint-pictures): aimed a little lower, wider, on a larger panel.
struct SplitSphereFraming {
  int width = 200, height = 150;
  double target_y = 0, fov_deg = 32, panel_side = 6;
};
inline constexpr SplitSphereFraming kStudioFraming{160, 120, -0.1, 34, 8};

// The scene (nacre.scene/1) of the split sphere in the built-in booth: a unit sphere with `paint` on its left
// half and `paint_b` on its right, over a grey panel, one camera sample a pixel, 16 light samples. Header
// only: the studio's library uses it too.
inline std::string SplitSphereSceneJson(const std::string& paint, const std::string& paint_b,
                                        const SplitSphereFraming& framing = {}) {
  using nlohmann::json;
  const json scene = {{"schema", "nacre.scene/1"},
                      {"camera",
                       {{"position", {0, 0.6, 4}},
                        {"target", {0, framing.target_y, 0}},
                        {"up", {0, 1, 0}},
                        {"fov_deg", framing.fov_deg},
                        {"width", framing.width},
                        {"height", framing.height},
                        {"samples_per_pixel", 1}}},
                      {"light", {{"environment", {{"builtin", "booth"}}}, {"samples", 16}}},
                      {"objects",
                       {{{"shape", "split_sphere"},
                         {"center", {0, 0, 0}},
                         {"radius", 1},
                         {"paint", paint},
                         {"paint_b", paint_b}},
                        {{"shape", "panel"},
                         {"center", {0, -1, 0}},
                         {"normal", {0, 1, 0}},
                         {"size", {framing.panel_side, framing.panel_side}},
                         {"material", "grey"}}}}};
  return scene.dump();
}

class SplitSphereView {
 public:
  // Traces the sphere (SplitSphereSceneJson at the default framing, width x height pixels) and builds the
  // left half's model from a nacre.paint/1 document. Errors: a paint the fast model refuses.
  static StatusOr<std::unique_ptr<SplitSphereView>> Create(const std::string& left_paint_json,
                                                           int width = 200, int height = 150);
  // PNG bytes of the sphere with `right_paint_json` on its right half. The first image fixes the exposure
  // (the log-average luminance to 0.18, docs/render.md); later ones keep it. One thread.
  StatusOr<std::string> Png(const std::string& right_paint_json);

 private:
  SplitSphereView() = default;
  render::RayMap map_;
  std::unique_ptr<SpectralBrdf> left_;
  bool have_ev_ = false;
  double ev_ = 0;
};

}  // namespace nacre::cli
