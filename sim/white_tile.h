// WhiteTile: the rig's white reference tile as a SpectralBrdf: a diffuser of stated directional-hemispherical
// reflectance rho(lambda) (e.g. a sintered-PTFE tile, 0.98 flat), modelled as exactly Lambertian,
// f = rho / pi for every pair of upper-hemisphere directions. A real tile's slight forward scatter at grazing
// angles is not modelled (docs/rig.md says where that matters).
#pragma once

#include <string>
#include <vector>

#include "model/core/brdf.h"
#include "model/spectra/spectrum.h"

namespace nacre::sim {

class WhiteTile final : public SpectralBrdf {
 public:
  // rho: directional-hemispherical reflectance, in [0, 1]; sampled on `wavelengths_nm`.
  WhiteTile(const std::vector<double>& wavelengths_nm, const PiecewiseLinearSpectrum& rho);
  // A flat tile: rho(lambda) = reflectance for every wavelength.
  static WhiteTile Flat(const std::vector<double>& wavelengths_nm, double reflectance = 0.98);

  const std::vector<double>& wavelengths_nm() const override { return wavelengths_nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const override;
  void SurfaceReflectance(double cos_theta, std::span<double> r_out) const override;
  std::string Name() const override { return "white-tile"; }

  // The tile's BRDF value (sr^-1) at wavelength index l: rho[l] / pi.
  double f(size_t l) const { return f_[l]; }
  const std::vector<double>& rho() const { return rho_; }

 private:
  std::vector<double> wavelengths_nm_;
  std::vector<double> rho_;
  std::vector<double> f_;
};

}  // namespace nacre::sim
