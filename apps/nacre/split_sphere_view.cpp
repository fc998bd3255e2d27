#include "apps/nacre/split_sphere_view.h"

#include <vector>

#include "model/fast/fast_model.h"
#include "model/paint/paint.h"
#include "render/environment.h"
#include "render/scene.h"
#include "render/shade.h"
#include "render/tracer.h"

namespace nacre::cli {
namespace {

StatusOr<std::unique_ptr<SpectralBrdf>> ModelOf(const std::string& paint_json) {
  NACRE_ASSIGN_OR_RETURN(const Paint paint, ParsePaint(paint_json));
  fast::FastModelOptions opt;
  opt.threads = 1;
  return fast::MakeFastModel(paint, opt);
}

}  // namespace

StatusOr<std::unique_ptr<SplitSphereView>> SplitSphereView::Create(const std::string& left_paint_json,
                                                                   int width, int height) {
  std::unique_ptr<SplitSphereView> v(new SplitSphereView);
  NACRE_ASSIGN_OR_RETURN(v->left_, ModelOf(left_paint_json));
  SplitSphereFraming framing;
  framing.width = width;
  framing.height = height;
  // The paint files are never read (the models are passed in).
  NACRE_ASSIGN_OR_RETURN(const render::Scene scene,
                         render::ParseScene(SplitSphereSceneJson("a.json", "b.json", framing), ""));
  NACRE_ASSIGN_OR_RETURN(const render::Environment env, render::Environment::Create(scene.light));
  NACRE_ASSIGN_OR_RETURN(const render::Tracer tracer, render::Tracer::Create(scene));
  render::RayMapOptions opt;
  opt.threads = 1;
  opt.resolution_deg = 1;
  NACRE_ASSIGN_OR_RETURN(v->map_, render::BuildRayMap(scene, env, tracer, opt));
  return v;
}

StatusOr<std::string> SplitSphereView::Png(const std::string& right_paint_json) {
  NACRE_ASSIGN_OR_RETURN(const std::unique_ptr<SpectralBrdf> right, ModelOf(right_paint_json));
  std::vector<const SpectralBrdf*> slots;
  for (const render::PaintSlot& s : map_.slots) slots.push_back(s.is_b ? right.get() : left_.get());
  NACRE_ASSIGN_OR_RETURN(const render::Image image, render::Shade(map_, slots, 1));
  const std::vector<unsigned char> rgb8 = render::ToneMap(image, have_ev_ ? &ev_ : nullptr, &ev_);
  have_ev_ = true;
  return render::EncodePng(image.width, image.height, rgb8);
}

}  // namespace nacre::cli
