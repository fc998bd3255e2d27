#include "model/paint/flake_colors.h"

#include <algorithm>

#include "model/optics/materials.h"
#include "model/paint/flake_optics.h"

namespace nacre {

StatusOr<std::vector<FlakeColor>> ComputeFlakeColors(const Paint& paint, const Colorimetry& colorimetry) {
  std::vector<FlakeColor> colors;
  const WavelengthGrid& grid = colorimetry.grid();
  for (size_t li = 0; li < paint.layers.size(); ++li) {
    const Layer& layer = paint.layers[li];
    for (const Flake& flake : layer.flakes) {
      NACRE_ASSIGN_OR_RETURN(auto optics, FlakeOptics::Create(flake, layer.binder));
      FlakeColor c;
      c.layer_index = li;
      c.layer_name = layer.name;
      c.flake_name = flake.name;
      c.kind = flake.kind;
      c.reflectance = FlakeNormalReflectance(optics, grid);
      c.xyz = colorimetry.ToXyz(c.reflectance);
      c.lab = XyzToLab(c.xyz, colorimetry.white());
      c.lch = LabToLch(c.lab);
      const auto peak = std::max_element(c.reflectance.begin(), c.reflectance.end());
      c.r_max = *peak;
      c.lambda_max_nm = grid[static_cast<size_t>(peak - c.reflectance.begin())];
      std::vector<std::string> names;
      if (flake.kind == FlakeKind::kMirror && !flake.reflectance.has_value()) names.push_back(flake.material);
      for (const Film& film : flake.stack) names.push_back(film.material);
      for (const std::string& name : names) {
        const Material* m = FindMaterial(name);
        if (m == nullptr) continue;
        const bool extrapolated =
            std::any_of(grid.nm().begin(), grid.nm().end(), [m](double nm) { return m->IsExtrapolated(nm); });
        if (extrapolated && std::find(c.extrapolated_materials.begin(), c.extrapolated_materials.end(),
                                      name) == c.extrapolated_materials.end()) {
          c.extrapolated_materials.push_back(name);
        }
      }
      colors.push_back(std::move(c));
    }
  }
  return colors;
}

}  // namespace nacre
