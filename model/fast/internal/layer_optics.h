// Internal to model/fast. The optics of one layer at one wavelength as the fast model sees it: the
// flakes' orientation distribution and the integrals over it, the flakes' tabulated reflectance, the
// pigments' Henyey-Greenstein phase function, the volume scattering kernel and the extinction along a
// direction. Equations: docs/model.md section 1.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"
#include "model/optics/scattering.h"
#include "model/paint/flake_optics.h"
#include "model/paint/paint.h"

namespace nacre::fast {

inline constexpr int kCosBins =
    129;  // flake optics tabulated on cos(incidence on the flake), uniform in [0, 1]

// ---------------------------------------------------------------------------------------------------
// Flake orientation: D(h) = exp(-theta_h^2 / 2 sigma^2) / Z over the upper hemisphere, int D dw = 1.
struct Orientation {
  double sigma = 0;
  double inv_two_sigma2 = 0;
  double inv_norm = 0;
  double theta_max = 0;  // FlakeOrientationCutoff(sigma)
  double cos_theta_max = 0;
  std::vector<double> x, w;  // Gauss nodes in theta_h on [0, theta_max] (every integral over normals)
  double D(double cos_h) const {
    if (cos_h < cos_theta_max) return 0;  // beyond theta_max, without the acos
    const double th = std::acos(std::min(1.0, cos_h));
    if (th > theta_max) return 0;
    return std::exp(-th * th * inv_two_sigma2) * inv_norm;
  }
};

// Gauss nodes in theta_h used for every integral over flake normals.
constexpr int kThetaNodes = 32;
constexpr int kPhiNodes = 48;  // midpoint rule on [0, pi] (the integrands are even in phi_h)

Orientation MakeOrientation(double sigma_rad);

// Hat-function weights H[b] such that int D(h) |p.h| g(|p.h|) dw_h = sum_b H[b] g(b / (kCosBins - 1)) for
// g linear between bins, for a direction p of polar cosine mu.
void ProjectedCosineWeights(const Orientation& o, double mu, double* h_out);

// ---------------------------------------------------------------------------------------------------
// Optics of one flake at one wavelength, tabulated on cos of the incidence angle on the flake.
struct FlakeTable {
  std::array<double, kCosBins> R{}, T{};
  double RAt(double c) const { return At(R, c); }
  double TAt(double c) const { return At(T, c); }

 private:
  static double At(const std::array<double, kCosBins>& v, double c) {
    const double xb = std::clamp(c, 0.0, 1.0) * (kCosBins - 1);
    const int b = std::min(static_cast<int>(xb), kCosBins - 2);
    const double f = xb - b;
    return v[b] * (1 - f) + v[b + 1] * f;
  }
};

Status CheckFlake(const Flake& flake, const std::string& where);

FlakeTable MakeFlakeTable(const FlakeOptics& optics, double lambda_nm);

// ---------------------------------------------------------------------------------------------------
// The largest |g| of a pigment's Henyey-Greenstein phase function that the solve takes: at |g| -> 1 the
// phase function tends to a delta that no quadrature resolves, and 0.999 is already a lobe of about 2.6°.
inline constexpr double kMaxAbsHgG = 0.999;

// A layer's scatterers at one wavelength (concentrations at profile scale 1).
struct LayerOptics {
  double n = 1.5;
  double sigma_a = 0;                         // pigments' absorption, per um
  double kernel_scale = 1;                    // FastModelOptions::scattering_scale
  std::vector<std::pair<double, double>> hg;  // pigments: (sigma_s per um, g)
  struct FlakeData {
    double c = 0;            // area per volume, per um
    double diameter_um = 0;  // for the correlated paths: SharedDiameter of the flake's distribution
    const Orientation* d_true = nullptr;  // the real spread, and the grid's (widened only on request)
    const Orientation* d_grid = nullptr;
    FlakeTable table;
  };
  std::vector<FlakeData> flakes;
  bool scatters() const { return !hg.empty() || !flakes.empty(); }
};

// Volume scattering kernel sigma_s(p_in -> p_out) per um per sr, propagation directions; grid = true
// uses the grid's lobes (the real ones unless grid_min_sigma_deg widens them).
inline double Kernel(const LayerOptics& lo, const Vector3& p_in, const Vector3& p_out, bool grid) {
  double k = 0;
  if (!lo.hg.empty()) {
    const double c = std::clamp(p_in.dot(p_out), -1.0, 1.0);
    for (const auto& [s, g] : lo.hg) k += lo.kernel_scale * s * HenyeyGreenstein(g, c);
  }
  if (!lo.flakes.empty()) {
    Vector3 h = p_out - p_in;
    const double nrm = h.norm();
    if (nrm > 1e-12) {
      h /= nrm;
      const double cos_h = std::abs(h.z());
      const double cos_inc = std::abs(p_in.dot(h));
      for (const auto& f : lo.flakes) {
        const double d = (grid ? f.d_grid : f.d_true)->D(cos_h);
        if (d > 0) k += lo.kernel_scale * 0.25 * f.c * d * f.table.RAt(cos_inc);
      }
    }
  }
  return k;
}

// True extinction and scattering coefficients (profile scale 1) along one direction, given for each flake
// f its ProjectedCosineWeights along that direction (weights(f): kCosBins values).
template <typename FlakeWeights>
void Coefficients(const LayerOptics& lo, const FlakeWeights& weights, double* sigma_t, double* sigma_s) {
  double st = lo.sigma_a, ss = 0;
  for (const auto& [s, g] : lo.hg) {
    st += s;
    ss += s;
  }
  for (size_t f = 0; f < lo.flakes.size(); ++f) {
    const double* h = weights(f);
    const FlakeTable& tab = lo.flakes[f].table;
    double ext = 0, sca = 0;
    for (int b = 0; b < kCosBins; ++b) {
      ext += h[b] * (1 - tab.T[b]);
      sca += h[b] * tab.R[b];
    }
    st += lo.flakes[f].c * ext;
    ss += lo.flakes[f].c * sca;
  }
  *sigma_t = st;
  *sigma_s = std::min(lo.kernel_scale * ss, st);
}

}  // namespace nacre::fast
