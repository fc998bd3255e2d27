// Colorimetry of reflecting samples: reflectance factor spectrum on a WavelengthGrid → CIE XYZ
// (Y = 100 for the perfect reflecting diffuser) for one illuminant and observer.
//
//   auto colorimetry = Colorimetry::Create(WavelengthGrid::Default(), Illuminant::kD65, Observer::k10Deg);
//   Xyz xyz = colorimetry->ToXyz(reflectance);               // reflectance[i] at grid[i], one per node
//   Lab lab = XyzToLab(xyz, colorimetry->white());           // color_space.h
//
// Create() precomputes three weight vectors so that ToXyz is three dot products (no allocation), cheap
// enough for the fast model's per-geometry, per-evaluation use. A Colorimetry is immutable and may be
// shared between threads.
//
// Integration (docs/colour.md has the derivation): the reflectance given at the grid nodes is taken to be
// linear between nodes and constant beyond the grid's ends (the project's convention for tabulated
// spectra, docs/conventions.md); its tristimulus values are then the CIE 15:2004 §7.1 summation at 1 nm
// over 360–780 nm with the CIE 1 nm colour-matching functions and the illuminant at 1 nm (cie.h),
//   X = k Σ_λ S(λ) x̄(λ) R(λ),   k = 100 / Σ_λ S(λ) ȳ(λ).
// Because R(λ) = Σ_i ℓ_i(λ) R_i with the linear ("hat") interpolation basis ℓ_i, this is exactly
// X = Σ_i W_x[i] R_i with W_x[i] = k Σ_λ S(λ) x̄(λ) ℓ_i(λ) — the same construction as ASTM E2022's
// weighting factors, with linear instead of cubic Lagrange interpolation. On the 1 nm grid it is the
// plain CIE 1 nm summation; on every grid the weights of a constant reflectance sum to the white point.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "base/status.h"
#include "model/spectra/cie.h"
#include "model/spectra/spectrum.h"

namespace nacre {

// CIE tristimulus values. For object colours Y = 100 is the perfect reflecting diffuser.
struct Xyz {
  double X = 0, Y = 0, Z = 0;
};

// The wavelength range of the summation (limited by the illuminant tables, which end at 780 nm; the
// CIE tables' 781–830 nm would add at most 1.2e-5 of X and 5e-6 of Y, for A: see docs/colour.md).
inline constexpr double kColorimetryStartNm = 360;
inline constexpr double kColorimetryStopNm = 780;

class Colorimetry {
 public:
  // Fails if the grid has no wavelength inside 360–780 nm (its colour would be undefined).
  static StatusOr<Colorimetry> Create(const WavelengthGrid& grid, Illuminant illuminant = Illuminant::kD65,
                                      Observer observer = Observer::k10Deg);

  // XYZ of a reflectance factor spectrum, reflectance[i] at grid()[i]. The size must equal grid().size()
  // (checked: a mismatch is a bug in the caller). Values are not range-checked: a reflectance factor
  // above 1 (gloss, fluorescence-free sparkle) or a noisy negative value is integrated as given.
  Xyz ToXyz(std::span<const double> reflectance) const;
  // XYZ of a tabulated spectrum, sampled at the grid's nodes first.
  Xyz ToXyz(const PiecewiseLinearSpectrum& reflectance) const;

  // XYZ of the perfect reflecting diffuser (R = 1): the white point XYZn, Y = 100.
  const Xyz& white() const { return white_; }
  const WavelengthGrid& grid() const { return grid_; }
  Illuminant illuminant() const { return illuminant_; }
  Observer observer() const { return observer_; }
  // weights(c)[i]: contribution of reflectance[i] to X (c = 0), Y (1) or Z (2).
  const std::vector<double>& weights(int c) const { return w_[static_cast<size_t>(c)]; }

 private:
  Colorimetry(WavelengthGrid grid, Illuminant illuminant, Observer observer)
      : grid_(std::move(grid)), illuminant_(illuminant), observer_(observer) {}
  WavelengthGrid grid_;
  Illuminant illuminant_;
  Observer observer_;
  std::array<std::vector<double>, 3> w_;
  Xyz white_;
};

// White point XYZn (Y = 100) of an illuminant for an observer, by the same 1 nm summation; equal to
// Colorimetry::Create(any grid, illuminant, observer)->white() to rounding.
Xyz WhitePoint(Illuminant illuminant, Observer observer);

// Chromaticity coordinates x = X / (X + Y + Z), y = Y / (X + Y + Z). Requires X + Y + Z > 0.
std::array<double, 2> Chromaticity(const Xyz& xyz);

}  // namespace nacre
