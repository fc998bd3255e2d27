// A small split sphere in the built-in booth, traced once, for the live dashboard (docs/dashboard.md): a
// fixed paint on its left half (the nominal) against any paint on its right half (the on-line fit's
// current composition), reshaded by the fast model and tone-mapped at one exposure for every image, so
// that two images compare in brightness as well as in colour.
#pragma once

#include <memory>
#include <string>

#include "model/core/brdf.h"
#include "model/core/status.h"
#include "render/raymap.h"

namespace nacre::cli {

class SplitSphereView {
 public:
  // Traces the sphere (width x height pixels) and builds the left half's model from a nacre.paint/1
  // document. Errors: a paint the fast model refuses.
  static StatusOr<std::unique_ptr<SplitSphereView>> Create(const std::string& left_paint_json, int width = 200,
                                                           int height = 150);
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
