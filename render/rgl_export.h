// Export of a paint to the RGL measured-BSDF tensor file (Dupuy & Jakob 2018, "An adaptive
// parameterization for efficient material acquisition and rendering", ACM TOG 37(6)), the format that
// pbrt-v4's `measured` material and Mitsuba 3's `measured` plugin read. The file is isotropic (phi_i holds
// one value) and spectral; what each field holds and how it is filled: docs/export.md.
//
// The BRDF written is the paint model's BRDF (the body: everything below the mirror reflection of the top
// surface, sr^-1) plus that top-surface reflection baked in as a rough GGX lobe, since neither renderer can
// put a coat on a measured BSDF. RglBsdf reads a file back and evaluates it as the renderers do, so that a
// file can be checked against the model it came from.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "model/core/brdf.h"
#include "render/tensor_file.h"
#include "render/warp2d.h"

namespace nacre::render {

// The baked top-surface reflection: a GGX (Trowbridge-Reitz) microfacet lobe of this roughness, with the
// body's own top-surface Fresnel reflectance (SpectralBrdf::SurfaceReflectance) at the microfacet and the
// height-correlated Smith shadowing. A body whose SurfaceReflectance is 0 gets no lobe.
struct CoatSpec {
  // GGX alpha. 0.03: D falls to half its peak 1.1 degrees from the normal, a slightly blurred image as a
  // good clear coat gives, with eight nodes of the default ndf grid inside that half maximum
  // (docs/export.md).
  double roughness_alpha = 0.03;
};
inline constexpr double kMinCoatRoughness = 0.005, kMaxCoatRoughness = 1.0;

struct RglOptions {
  // Nodes per side of the luminance and spectra tables (over the unit square of the vndf warp's input).
  size_t resolution = 32;
  // Nodes per side of the ndf, sigma and vndf tables (over (u_theta, u_phi)).
  size_t warp_resolution = 64;
  // Values of the parameter theta_o (the direction toward the camera), evenly spaced in
  // u_theta = sqrt(2 theta / pi) from 0 to kMaxThetaDeg.
  size_t theta_count = 32;
  std::string description = "Nacre paint export";
};
inline constexpr double kMaxThetaDeg = 88.0;
inline constexpr size_t kMinRglResolution = 4, kMaxRglResolution = 4096;
inline constexpr uint64_t kMaxRglBytes = uint64_t{2} << 30;  // 2 GiB of tables: a file a renderer still loads

// Bytes of the tables that MakeRglBsdf would write for a body of `wavelengths` values (float32 elements).
uint64_t RglTableBytes(const RglOptions& options, size_t wavelengths);

// The total BRDF the file approximates, f(wi, wo) per wavelength of body (sr^-1): the body plus the coat
// lobe. wi toward the light, wo toward the camera, both with z > 0.
void EvalExportedBrdf(const SpectralBrdf& body, const CoatSpec& coat, const Vector3& wi, const Vector3& wo,
                      std::span<double> f_out);
// The coat lobe alone (Walter et al. 2007, eq. 20, with Heitz 2014's height-correlated Smith G2).
void EvalCoatLobe(const SpectralBrdf& body, const CoatSpec& coat, const Vector3& wi, const Vector3& wo,
                  std::span<double> f_out);

// The file's fields: description, phi_i, theta_i, wavelengths, ndf, sigma, vndf, luminance, spectra,
// jacobian. Errors name the option: a resolution out of range or whose tables exceed kMaxRglBytes, a
// roughness out of range, a body without wavelengths.
StatusOr<TensorFile> MakeRglBsdf(const SpectralBrdf& body, const CoatSpec& coat, const RglOptions& options);

// A file's tables, parsed once, evaluated as pbrt-v4 and Mitsuba 3 do:
//   f = max(0, spectra(s; phi_o, theta_o, lambda)) ndf(u_wm) / (4 sigma(u_wo) cos theta_i),
//   s = vndf^-1(u_wm; phi_o, theta_o),
// with wo (toward the camera) the parameter and wi (toward the light) the other direction.
class RglBsdf {
 public:
  // Errors name the missing or malformed field (shape, dtype, sizes that do not agree).
  static StatusOr<RglBsdf> Create(const TensorFile& file);

  // f in sr^-1 at `nm` (blended linearly between the file's wavelengths, clamped at its ends). 0 when wi
  // and wo are not on the same side of the surface.
  double Eval(const Vector3& wi, const Vector3& wo, double nm) const;

  // A light direction drawn for wo from uniform u as the renderers' importance sampling does it (pbrt-v4's
  // MeasuredBxDF::Sample_f): s from `luminance`, u_wm from `vndf` at s, wi = reflect(wo, wm); pdf per unit
  // solid angle of wi, (vndf pdf x luminance pdf) / (4 (wo.wm) 2 pi^2 u_theta sin(theta_m)). pdf = 0 when
  // wi falls below the surface.
  struct Sampled {
    Vector3 wi = Vector3::Zero();
    double pdf = 0;
  };
  Sampled Sample(const Vector3& wo, std::array<double, 2> u) const;

  const std::vector<float>& wavelengths_nm() const { return wavelengths_; }
  const std::vector<float>& theta_i() const { return theta_; }
  bool isotropic() const { return isotropic_; }

 private:
  RglBsdf(Warp2D ndf, Warp2D sigma, Warp2D vndf, Warp2D luminance, Warp2D spectra)
      : ndf_(std::move(ndf)),
        sigma_(std::move(sigma)),
        vndf_(std::move(vndf)),
        luminance_(std::move(luminance)),
        spectra_(std::move(spectra)) {}
  Warp2D ndf_, sigma_, vndf_, luminance_, spectra_;
  std::vector<float> wavelengths_, theta_;
  bool isotropic_ = true;
};

// The table coordinates of the format: u = sqrt(2 theta / pi), u = phi / (2 pi) + 1/2, and back.
inline double ThetaToU(double theta) { return std::sqrt(std::max(0.0, theta) * (2.0 / kPi)); }
inline double UToTheta(double u) { return u * u * (kPi / 2); }
inline double PhiToU(double phi) { return phi / (2 * kPi) + 0.5; }
inline double UToPhi(double u) { return (2 * u - 1) * kPi; }

}  // namespace nacre::render
