// The interference colour of every flake of a paint: CIELAB of the flake's reflectance spectrum R(λ) at
// normal incidence inside its binder (FlakeOptics at cos_theta = 1), under an illuminant and observer.
// This is the colour of the flake itself seen face-on in the film, not of the paint: no clearcoat
// interface, no pigment absorption, no multiple scattering.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"
#include "model/paint/paint.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre {

struct FlakeColor {
  size_t layer_index = 0;  // 0-based, from the air side
  std::string layer_name;
  std::string flake_name;
  FlakeKind kind = FlakeKind::kMirror;
  Xyz xyz;
  Lab lab;
  LCh lch;
  std::vector<double> reflectance;  // R(λ) on the colorimetry's grid
  double r_max = 0;
  double lambda_max_nm = 0;  // where R peaks on the grid
  // Materials of the flake used outside their data's wavelength range on the grid (may be empty).
  std::vector<std::string> extrapolated_materials;
};

StatusOr<std::vector<FlakeColor>> ComputeFlakeColors(const Paint& paint, const Colorimetry& colorimetry);

}  // namespace nacre
