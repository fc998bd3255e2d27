// The angular laws of scattering that both paint models share, each defined once: the pigments'
// Henyey–Greenstein phase function and the flakes' orientation distribution (docs/model.md §1).
#pragma once

#include <algorithm>
#include <cmath>

#include "base/geometry.h"

namespace nacre {

// Henyey–Greenstein phase function per steradian at the cosine of the scattering angle; it integrates to 1
// over the sphere, and g is its mean cosine.
inline double HenyeyGreenstein(double g, double cos_t) {
  const double d = 1 + g * g - 2 * g * cos_t;
  return (1 - g * g) / (4 * kPi * d * std::sqrt(d));
}

// Flake normals: D(h) proportional to exp(-theta_h^2 / 2 sigma^2) per steradian over the upper hemisphere
// (sigma = the composition's orientation_sigma_deg), normalised by each model over [0, cutoff]. It is
// truncated at kOrientationCutoffSigmas sigma (or 90°), where it has fallen to exp(-32) = 1.3e-14 of its
// peak, in both models alike, so that their agreement tests compare one distribution.
inline constexpr double kOrientationCutoffSigmas = 8;
inline double FlakeOrientationCutoff(double sigma_rad) {
  return std::min(kPi / 2, kOrientationCutoffSigmas * sigma_rad);
}
// The unnormalised shape exp(-theta_h^2 / 2 sigma^2).
inline double FlakeOrientationShape(double theta_h, double sigma_rad) {
  return std::exp(-theta_h * theta_h / (2 * sigma_rad * sigma_rad));
}

}  // namespace nacre
