// The optics of one flake embedded in its binder, as the paint models need it: unpolarised reflectance R
// and transmittance T of the flake for light arriving in the binder (index n_binder(λ), real) at cosine
// cos_theta to the flake's normal.
//   - interference flakes: the thin-film stack (model/optics/thin_film.h) with the binder on both sides;
//   - mirror flakes of a material: Fresnel reflectance of the conductor seen from the binder, T = 0 (the
//     flake is optically thick: 0.1 µm of aluminium transmits ~1e-7 at 550 nm);
//   - mirror flakes given by a reflectance spectrum: R(λ) at every angle, T = 0.
// Both faces of a flake are taken to be identical: a flake is two-sided and randomly flipped, so for an
// asymmetric stack R is the mean of the front and back reflectances (T of any stack between identical
// media is the same from both sides, by reciprocity). R + T <= 1, with equality for lossless stacks.
//
// FlakeOptics evaluates directly (one transfer-matrix product per call, no allocation);
// FlakeOpticsTable tabulates R and T on a WavelengthGrid × a cos_theta grid dense near grazing and
// interpolates linearly in cos_theta, for the models' millions of lookups.
#pragma once

#include <cmath>
#include <complex>
#include <vector>

#include "base/status.h"
#include "model/optics/materials.h"
#include "model/optics/thin_film.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"

namespace nacre {

struct FlakeRT {
  double R = 0;
  double T = 0;
};

class FlakeOptics {
 public:
  // From a parsed flake (every material already known) and the binder of its layer.
  static StatusOr<FlakeOptics> Create(const Flake& flake, const Binder& binder);

  // R, T at lambda_nm for cos_theta in [0, 1] (clamped), measured in the binder from the flake's normal.
  FlakeRT Evaluate(double lambda_nm, double cos_theta) const;
  // True when the front and back of the stack differ (R is then the mean of the two sides).
  bool asymmetric() const { return asymmetric_; }
  FlakeKind kind() const { return kind_; }

 private:
  FlakeOptics() = default;
  FlakeKind kind_ = FlakeKind::kMirror;
  Binder binder_;
  std::vector<const Material*> film_materials_;
  std::vector<double> film_thickness_nm_;
  const Material* mirror_material_ = nullptr;
  PiecewiseLinearSpectrum mirror_reflectance_;
  bool asymmetric_ = false;
};

// R and T of a flake on grid × cos_theta nodes. Nodes are cos_j = (j / (n - 1))², j = 0..n-1: spaced
// ~1/n² near grazing where R(cos) bends fastest and ~2/n at normal incidence. Between nodes R and T are
// linear in cos_theta. Interpolation error of R against direct evaluation (tests/paint/flake_optics_test,
// TiO2/mica/TiO2 60|350|60 and 115|350|115 nm in n = 1.5, 380-780 nm, 2001 cosines): mean 9e-5 and max
// 0.011 with 256 nodes (mean 3.4e-4, max 0.033 with 128); the maximum sits in the sharp Brewster-angle /
// interference dips at cos ~ 0.15-0.22 inside the binder (beyond the refraction cone from air).
class FlakeOpticsTable {
 public:
  static constexpr int kDefaultCosCount = 256;
  // Requires cos_count >= 2.
  static FlakeOpticsTable Build(const FlakeOptics& optics, const WavelengthGrid& grid,
                                int cos_count = kDefaultCosCount);

  // R, T at the grid's wavelength index `lambda_index` and cos_theta (clamped to [0, 1]).
  FlakeRT At(size_t lambda_index, double cos_theta) const {
    cos_theta = cos_theta < 0 ? 0 : (cos_theta > 1 ? 1 : cos_theta);
    const double u = std::sqrt(cos_theta) * static_cast<double>(cos_count_ - 1);
    size_t j = static_cast<size_t>(u);
    if (j >= cos_count_ - 1) j = cos_count_ - 2;
    const double c0 = cos_[j], c1 = cos_[j + 1];
    const double t = (cos_theta - c0) / (c1 - c0);
    const size_t k = lambda_index * cos_count_ + j;
    return {R_[k] + t * (R_[k + 1] - R_[k]), T_[k] + t * (T_[k + 1] - T_[k])};
  }
  const WavelengthGrid& grid() const { return grid_; }
  size_t cos_count() const { return cos_count_; }
  const std::vector<double>& cos_nodes() const { return cos_; }

 private:
  FlakeOpticsTable(WavelengthGrid grid, size_t cos_count) : grid_(std::move(grid)), cos_count_(cos_count) {}
  WavelengthGrid grid_;
  size_t cos_count_;
  std::vector<double> cos_;
  std::vector<double> R_, T_;  // [lambda_index * cos_count + j]
};

// The flake's reflectance at normal incidence on the grid: its interference colour's spectrum.
std::vector<double> FlakeNormalReflectance(const FlakeOptics& optics, const WavelengthGrid& grid);

}  // namespace nacre
