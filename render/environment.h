// Distant light: an environment and an optional sun. The environment is a latitude-longitude image whose
// texels hold K light coefficients over K basis spectra (render/light_spectra.h): an RGB image (linear
// Rec.709 / sRGB primaries, D65 white, in cd/m^2: RGB (1, 1, 1) is D65 light of luminance 1 cd/m^2) has
// K = 3 and Glassner's basis; a spectral image (Spectral OpenEXR) has a basis made from its own texels (the
// D65 white, its smallest spectrum, then principal components; docs/render.md). The built-in booth, sky and
// uniform environments are made here (docs/render.md); a file is an OpenEXR image.
//
// Image convention: column u in [0, 1) is the longitude, u = 0.5 + atan2(x, -z) / 2pi (the image centre
// looks toward -z), row v in [0, 1) the polar angle from +y (the world's up), v = acos(y) / pi; a
// rotation_deg turns the environment about +y.
//
// For sampling the image is split into a constant (RGB: its smallest value per channel; spectral: its
// smallest value per wavelength, which the basis holds exactly), sampled by cosine-weighted directions
// around each surface normal, which integrates it exactly for a constant BRDF, and the rest, sampled in
// proportion to its luminance times each pixel's solid angle (spectral: the luminance of the texel's
// spectrum as read, by the CIE 1931 ybar, less the constant's).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "base/status.h"
#include "render/light_spectra.h"
#include "render/scene.h"

namespace nacre::render {

using Rgb3 = std::array<double, 3>;

// Luminance of linear Rec.709 RGB (ITU-R BT.709 Y weights).
inline double Luminance(const Rgb3& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// A light value: the first channels() of kMaxLightChannels coefficients (RGB: linear Rec.709).
using LightValues = std::array<double, kMaxLightChannels>;

// The texel (row * width + col) of a latitude-longitude image turned by rotation_rad about +y that the
// world direction falls in (the image convention above).
int LatLongPixel(const Vec3& world_dir, int width, int height, double rotation_rad);

class Environment {
 public:
  // From the scene's light (the sun's direction places the sky's sun).
  static StatusOr<Environment> Create(const LightSpec& light);
  // A lat-long RGB image, rgb[(row * width + col) * 3 + c], already scaled; rows from +y down.
  static StatusOr<Environment> FromImage(int width, int height, std::vector<float> rgb, double rotation_deg);

  const LightBasis& basis() const { return basis_; }
  size_t channels() const { return k_; }
  LightValues Radiance(const Vec3& world_dir) const;
  const LightValues& constant() const { return constant_; }
  bool has_constant() const;
  bool has_residual() const { return residual_total_ > 0; }
  // D65 light of luminance `cd` (cd/m^2, or lux for an irradiance) in this environment's basis.
  LightValues White(double cd) const;
  // A direction drawn from the residual's distribution given two uniform numbers; its pdf (per sr),
  // residual light and the luminance the pdf is proportional to.
  struct Sample {
    Vec3 dir;
    double pdf;
    LightValues residual;
    double luminance;
  };
  Sample SampleResidual(double u1, double u2) const;
  int width() const { return width_; }
  int height() const { return height_; }
  // The image itself: channels() numbers a texel, rows from +y down; and its turn about +y.
  const std::vector<float>& texels() const { return texels_; }
  double rotation_rad() const { return rotation_rad_; }

 private:
  friend StatusOr<Environment> LoadSpectralEnvironment(const std::string&, double, double);
  int width_ = 0, height_ = 0;
  size_t k_ = 3;
  LightBasis basis_;
  std::vector<float> texels_;  // k_ per pixel
  double rotation_rad_ = 0;
  LightValues constant_{};
  std::vector<double> row_cdf_;  // height + 1
  std::vector<double> col_cdf_;  // height * (width + 1)
  std::vector<double> pixel_p_;  // probability of each pixel
  std::vector<double> pixel_y_;  // the residual's luminance of each pixel (cd/m^2)
  double residual_total_ = 0;
  int Pixel(const Vec3& world_dir) const;
  // The sampling tables from each pixel's residual luminance.
  void Tabulate(std::vector<double> residual_luminance);
};

// Reads an OpenEXR latitude-longitude image: its spectral channels if it has any (the Spectral OpenEXR
// layout's emissive S0.<nm>nm, in W m^-2 sr^-1 nm^-1; docs/render.md), else its R, G, B channels. Refuses
// a missing or unreadable file, one with neither, a spectral one with a malformed or repeated wavelength or
// whose wavelengths do not cover 380-780 nm, or one whose width is not twice its height.
StatusOr<Environment> LoadEnvironmentExr(const std::string& path, double scale, double rotation_deg);

// A spectral environment's basis grows until the relative residual of its texels (root of the solid-angle-
// weighted squared radiance error over the same of the radiance, at the model's wavelengths) is at most
// this, or it has kMaxLightChannels spectra (docs/render.md).
inline constexpr double kBasisResidual = 1e-3;

// The built-in environments' levels (docs/render.md): horizontal illuminance of the booth and of the sky.
inline constexpr double kBoothIlluminanceLux = 2000;
inline constexpr double kSkyIlluminanceLux = 15000;

}  // namespace nacre::render
