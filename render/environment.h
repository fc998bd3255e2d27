// Distant light: an environment (a latitude-longitude RGB image, linear Rec.709 / sRGB primaries, D65
// white, in cd/m^2: RGB (1, 1, 1) is D65 light of luminance 1 cd/m^2) and an optional sun. The built-in
// booth, sky and uniform environments are made here (docs/render.md); a file is an OpenEXR image.
//
// Image convention: column u in [0, 1) is the longitude, u = 0.5 + atan2(x, -z) / 2pi (the image centre
// looks toward -z), row v in [0, 1) the polar angle from +y (the world's up), v = acos(y) / pi; a
// rotation_deg turns the environment about +y.
//
// For sampling the image is split into its smallest value per channel (a constant, sampled by cosine-
// weighted directions around each surface normal, which integrates it exactly for a constant BRDF) and
// the rest, sampled in proportion to its luminance times each pixel's solid angle.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "model/core/status.h"
#include "render/scene.h"

namespace nacre::render {

using Rgb3 = std::array<double, 3>;

// Luminance of linear Rec.709 RGB (ITU-R BT.709 Y weights).
inline double Luminance(const Rgb3& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

class Environment {
 public:
  // From the scene's light (the sun's direction places the sky's sun).
  static StatusOr<Environment> Create(const LightSpec& light);
  // A lat-long image, rgb[(row * width + col) * 3 + c], already scaled; rows from +y down.
  static StatusOr<Environment> FromImage(int width, int height, std::vector<float> rgb, double rotation_deg);

  Rgb3 Radiance(const Vec3& world_dir) const;
  const Rgb3& constant() const { return constant_; }
  bool has_residual() const { return residual_total_ > 0; }
  // A direction drawn from the residual's distribution given two uniform numbers; its pdf (per sr) and
  // residual radiance.
  struct Sample {
    Vec3 dir;
    double pdf;
    Rgb3 residual;
  };
  Sample SampleResidual(double u1, double u2) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_ = 0, height_ = 0;
  std::vector<float> rgb_;
  double rotation_rad_ = 0;
  Rgb3 constant_{};
  std::vector<double> row_cdf_;  // height + 1
  std::vector<double> col_cdf_;  // height * (width + 1)
  std::vector<double> pixel_p_;  // probability of each pixel
  double residual_total_ = 0;
  int Pixel(const Vec3& world_dir) const;
};

// Reads an OpenEXR latitude-longitude image's R, G, B channels; refuses a missing or unreadable file, one
// without R, G and B, or one whose width is not twice its height.
StatusOr<Environment> LoadEnvironmentExr(const std::string& path, double scale, double rotation_deg);

// The built-in environments' levels (docs/render.md): horizontal illuminance of the booth and of the sky.
inline constexpr double kBoothIlluminanceLux = 2000;
inline constexpr double kSkyIlluminanceLux = 15000;

}  // namespace nacre::render
