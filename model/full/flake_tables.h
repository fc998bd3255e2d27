// Per-flake-type tables the Monte Carlo walk reads in its inner loop: the flake's reflectance and
// transmittance in the binder against the cosine of the local angle of incidence (per wavelength), the
// orientation distribution D(h) (Gaussian in the polar angle, per unit solid angle, normalised over the
// upper hemisphere as in docs/model.md, section 1) with a sampler, and, for implicit flakes,
// the direction-dependent extinction sigma_t(mu) / c = \int D(h) |w.h| (1 - T(|w.h|)) dw_h.
#pragma once

#include <algorithm>
#include <optional>
#include <vector>

#include "base/status.h"
#include "model/paint/flake_optics.h"
#include "model/paint/paint.h"

namespace nacre::full {

inline constexpr int kSigmaMuNodes = 65;  // implicit extinction nodes, uniform in |mu| over [0, 1]

class FlakeTables {
 public:
  // Tabulates R and T of `flake` in `binder` at every wavelength (the paint library's FlakeOptics and
  // FlakeOpticsTable, the same as the fast model's).
  static StatusOr<FlakeTables> Create(const Flake& flake, const Binder& binder,
                                      const std::vector<double>& wavelengths_nm);

  double c_per_um() const { return c_per_um_; }
  double radius_um() const { return radius_um_; }
  double sigma_rad() const { return sigma_rad_; }
  bool delta_orientation() const { return sigma_rad_ <= 0; }

  // R and T at wavelength index l and cosine cos_i (in [0, 1]).
  FlakeRT RT(int l, double cos_i) const { return table_->At(static_cast<size_t>(l), cos_i); }
  double R(int l, double cos_i) const { return RT(l, cos_i).R; }
  double T(int l, double cos_i) const { return RT(l, cos_i).T; }
  // D(h) per steradian for a normal of polar angle theta_h (radians, in [0, pi/2]).
  double D(double theta_h) const;
  // The polar angle of a normal drawn from D, from a uniform u in [0, 1).
  double SampleTheta(double u) const;
  // sigma_t(mu) / c for implicit flakes (needs BuildImplicitExtinction()).
  double ExtinctionPerC(int l, double abs_mu) const;
  void BuildImplicitExtinction(int n_wavelengths);

 private:
  double c_per_um_ = 0, radius_um_ = 0, sigma_rad_ = 0;
  double d_norm_ = 0;  // 1 / \int exp(-theta^2 / 2 sigma^2) dw over the hemisphere
  std::vector<double> theta_nodes_, cdf_;
  std::optional<FlakeOpticsTable> table_;
  std::vector<double> sigma_per_c_;  // [l * kSigmaMuNodes + i]
};

}  // namespace nacre::full
