// A texture camera over a flat painted sample, and the sparkle and graininess figures of its images
// (docs/sparkle.md). The camera looks along the sample's normal with a small aperture (each pixel sees
// one direction) and square pixels; the sample is lit by a collimated disc source at an incidence angle
// in the x-z plane (sparkle), or by uniform diffuse light from the whole hemisphere (graininess), as in a
// sphere. A pixel holds CIE XYZ as a luminance factor: Y = 1 for a perfect white diffuser under the same
// light, D65, 10° observer.
//
// A pixel is the paint's smooth part, the same everywhere, plus the glints of the flakes it shows:
//   directional: beta = pi (f - f_S)(wl, wo) + sum_flakes pi w(λ) a / (Omega cos theta_l), for the flakes
//                whose mirror sends the view ray into the source's disc (solid angle Omega);
//   diffuse:     beta = (R - R_S)(wo) + sum_flakes w(λ) a, for every flake whose reflected ray leaves the
//   paint,
// f the paint model's BRDF, f_S the glints' expected BRDF (FlakeField::ExpectedBrdf), R and R_S their
// directional-hemispherical integrals, w the flake's FlakeField::Reflect weight and a the fraction of the
// pixel it covers (its projected area as a square of the same area centred where the camera sees it).
// The coat's own mirror reflection is not seen (the source and the camera are never at mirror angles here,
// and a sphere's camera port is dark). Overlapping flakes are not hidden by each other: their attenuation
// is the medium's, as in the paint model.
#pragma once

#include <span>
#include <vector>

#include "base/status.h"
#include "model/core/brdf.h"
#include "model/sparkle/flake_field.h"
#include "model/spectra/colorimetry.h"

namespace nacre::sparkle {

// Largest image side the camera accepts (pixels).
inline constexpr int kMaxTextureSide = 8192;

struct TextureCamera {
  double pixel_um = 10;
  double field_mm = 10;
  int Side() const;  // pixels along each side: round(field / pixel)
};

struct Illumination {
  bool diffuse = false;
  double incidence_deg = 45;    // directional: the source's polar angle, azimuth 0
  double half_angle_deg = 0.5;  // directional: the source's angular radius
};

struct TextureImage {
  int width = 0, height = 0;
  double pixel_um = 10;
  std::vector<float> xyz;  // 3 per pixel, rows from y = 0
  // What the pixels add up to: the smooth part's Y, the expected mean Y (the paint model's), the mean Y of
  // the image, the glints' expected and realised mean Y, and how many flakes glinted.
  double smooth_y = 0, model_y = 0, mean_y = 0, glint_expected_y = 0, glint_mean_y = 0;
  double glint_mean_y_stderr = 0;  // of glint_mean_y, from the glints' own spread (Poisson: sqrt(sum g^2))
  size_t glints = 0, flakes = 0;
  bool smooth_clamped = false;  // f_S exceeded the model somewhere (the smooth part was cut at 0 there)
  double Y(int x, int y) const { return xyz[3 * (static_cast<size_t>(y) * width + x) + 1]; }
};

// `model`: the paint's BRDF on field.grid()'s wavelengths (the fast model); `colorimetry` on the same grid.
// `threads` >= 1.
StatusOr<TextureImage> SimulateTexture(const FlakeField& field, const SpectralBrdf& model,
                                       const Colorimetry& colorimetry, const TextureCamera& camera,
                                       const Illumination& light, int threads = 1);

// The median of the image's Y (the upper one of an even count): the figures' background, and the exposure
// of a preview.
double MedianY(const TextureImage& image);

struct SparkleFigures {
  double background_y = 0;  // the image's median Y
  size_t points = 0;        // sparkle points: 8-connected sets of sparkle pixels
  double area_pct = 0;      // sparkle_area: % of the image's pixels that sparkle
  double intensity = 0;     // sparkle_intensity: mean over points of log10(sum (Y - Y_bg) a_pixel / µm²)
  double points_per_mm2 = 0;
  double grade = 0;  // sparkle_grade: points_per_mm2 x intensity
};
// A pixel sparkles when Y >= 10 Y_bg and Y >= 1 (brighter than the white diffuser).
inline constexpr double kSparkleContrast = 10;
SparkleFigures MeasureSparkle(const TextureImage& image);

// graininess: 100 x the coefficient of variation of Y averaged over square cells of side cell_um (at least
// one pixel), under diffuse light.
inline constexpr double kGrainCellUm = 50;
double MeasureGraininess(const TextureImage& image, double cell_um = kGrainCellUm);

}  // namespace nacre::sparkle
