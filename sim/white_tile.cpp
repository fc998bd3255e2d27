#include "sim/white_tile.h"

#include <algorithm>

namespace nacre::sim {

WhiteTile::WhiteTile(const std::vector<double>& wavelengths_nm, const PiecewiseLinearSpectrum& rho)
    : wavelengths_nm_(wavelengths_nm) {
  rho_.reserve(wavelengths_nm_.size());
  for (double nm : wavelengths_nm_) {
    const double r = rho(nm);
    NACRE_CHECK(r >= 0 && r <= 1) << "white tile reflectance " << r << " at " << nm << " nm";
    rho_.push_back(r);
    f_.push_back(r * kInvPi);
  }
}

WhiteTile WhiteTile::Flat(const std::vector<double>& wavelengths_nm, double reflectance) {
  return WhiteTile(wavelengths_nm, PiecewiseLinearSpectrum::Constant(reflectance));
}

void WhiteTile::Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const {
  NACRE_CHECK_EQ(f_out.size(), f_.size());
  if (wi.z() <= 0 || wo.z() <= 0) {
    std::fill(f_out.begin(), f_out.end(), 0.0);
    return;
  }
  std::copy(f_.begin(), f_.end(), f_out.begin());
}

void WhiteTile::SurfaceReflectance(double /*cos_theta*/, std::span<double> r_out) const {
  std::fill(r_out.begin(), r_out.end(), 0.0);
}

}  // namespace nacre::sim
