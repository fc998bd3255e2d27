// Thin-film stacks: reflectance, transmittance and absorptance of any number of planar layers between two
// semi-infinite media, by the characteristic-matrix (transfer-matrix) method, for s, p and unpolarised
// light at any angle, from either side.
//
// Two levels:
//   - ThinFilmRT(): the hot function, on indices already resolved at one wavelength (a span of FilmLayer).
//     No heap allocation; the fast model calls it ~100 angles x 41 wavelengths per flake.
//   - ThinFilmStack: media named by number, complex index or material ("1.5|TiO2_rutile:60|mica:300|1.5"),
//     resolved at a wavelength with LayersAt() (reusing the caller's vector), or evaluated directly.
//
// Conventions (docs/optics.md): N = n + i k, k >= 0, time dependence e^{-i omega t}. Layers run from the
// front medium (the incident medium for StackSide::kFront) to the back medium. cos_theta_i is the cosine of
// the angle of incidence in the medium the light comes from, in [0, 1]. That medium must be lossless
// (k = 0, n > 0); the other one may absorb, and T is then the power entering it just past the last
// interface. R, T are power ratios per unit area of the stack: R + T + A = 1, A = 0 for lossless stacks.
//
// Method (Macleod, Thin-Film Optical Filters, 4th ed., ch. 2, rewritten for e^{-i omega t}): in layer j,
// q_j = N_j cos theta_j = sqrt(N_j^2 - n_0^2 sin^2 theta_0) with Im q_j >= 0 (a wave decaying along its
// direction of travel in absorbing layers, and the evanescent wave beyond a critical angle: frustrated
// total internal reflection is included), phase delta_j = 2 pi q_j d_j / lambda, tilted admittances
// eta_s = q_j and eta_p = N_j^2 / q_j (units of the vacuum admittance), and
//   M_j = [[cos delta_j, -i sin delta_j / eta_j], [-i eta_j sin delta_j, cos delta_j]],
//   [B, C]^T = M_1 ... M_L [1, eta_exit]^T,
//   r = (eta_0 B - C) / (eta_0 B + C),  T = 4 eta_0 Re(eta_exit) / |eta_0 B + C|^2.
// Each layer matrix is scaled by exp(-Im delta_j) (removed again in T) so that thick absorbing layers and
// deep evanescent ones neither overflow nor lose precision; the p matrices are written with
// sin(delta) / q so that q -> 0 (grazing in a layer) stays finite.
#pragma once

#include <complex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"
#include "model/optics/fresnel.h"
#include "model/optics/medium.h"

namespace nacre {

// One layer at one wavelength: complex index and physical thickness.
struct FilmLayer {
  std::complex<double> n;
  double thickness_nm = 0;
};

enum class StackSide { kFront, kBack };
const char* ToString(StackSide side);

// Power reflectance, transmittance and absorptance for s and p light.
struct ThinFilmResult {
  Polarized R, T, A;
  double R_unpolarized() const { return R.Unpolarized(); }
  double T_unpolarized() const { return T.Unpolarized(); }
  double A_unpolarized() const { return A.Unpolarized(); }
};

// R, T, A of `layers` between media n_front and n_back for light of wavelength lambda_nm (vacuum) arriving
// with cosine cos_theta_i (in [0, 1], clamped) from the side `side`.
// Preconditions (NACRE_CHECK; user input is validated by CheckThinFilm first): the incident medium
// (n_front for kFront, n_back for kBack) is real and > 0; every index has imag >= 0 and is not 0;
// thicknesses are finite and >= 0; lambda_nm > 0.
ThinFilmResult ThinFilmRT(std::complex<double> n_front, std::span<const FilmLayer> layers,
                          std::complex<double> n_back, double lambda_nm, double cos_theta_i,
                          StackSide side = StackSide::kFront);

// Validates the arguments of ThinFilmRT (without cos_theta_i), naming the offending medium or layer.
Status CheckThinFilm(std::complex<double> n_front, std::span<const FilmLayer> layers,
                     std::complex<double> n_back, double lambda_nm, StackSide side);

// A stack of media that are numbers, complex indices or materials, from the front medium to the back one.
class ThinFilmStack {
 public:
  struct Layer {
    Medium medium;
    double thickness_nm = 0;
  };

  // Text form: media separated by '|', from the front (incident) medium to the back (exit) medium; each
  // inner element is a layer "MEDIUM:THICKNESS_NM". A MEDIUM is a number ("1.5"), a complex index
  // ("0.96+6.69i", k >= 0) or a material name ("TiO2_rutile"); see ParseMedium. Example:
  //   "1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5"
  // Errors name the element (1-based position and text) and what was expected.
  static StatusOr<ThinFilmStack> Parse(std::string_view text);
  ThinFilmStack(Medium front, std::vector<Layer> layers, Medium back)
      : front_(std::move(front)), layers_(std::move(layers)), back_(std::move(back)) {}

  const Medium& front() const { return front_; }
  const Medium& back() const { return back_; }
  const std::vector<Layer>& layers() const { return layers_; }
  std::string ToString() const;

  // The layers' indices at lambda_nm, into *out (resized; no allocation once its capacity suffices).
  void LayersAt(double lambda_nm, std::vector<FilmLayer>* out) const;
  // Checks that the stack can be evaluated at lambda_nm from `side` (lossless incident medium, ...).
  Status Check(double lambda_nm, StackSide side) const;
  // Convenience (allocates): R, T, A at one wavelength and angle. Requires Check(...) to be OK.
  ThinFilmResult Evaluate(double lambda_nm, double cos_theta_i, StackSide side = StackSide::kFront) const;
  // True when any material is evaluated outside its data's range at lambda_nm.
  bool IsExtrapolated(double lambda_nm) const;

 private:
  Medium front_;
  std::vector<Layer> layers_;
  Medium back_;
};

}  // namespace nacre
