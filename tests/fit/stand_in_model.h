// An analytic stand-in for the paint models, for the fit's tests: smooth, cheap, reciprocal, and driven
// by the same Paint fields the fast model uses, so that the fit's plumbing (paths, bounds, aperture,
// losses, multi-start, covariance) is tested independently of the fast model's physics.
//   f = R_d(lambda) / pi + sum over flakes of A_k R_k(lambda) D_k(theta_h) / (4 cos theta_i cos theta_o)
// R_d: a Kubelka–Munk-like albedo of the pigments over the layer thickness; D_k: a normalised Gaussian
// in the half-vector angle with the flakes' orientation_sigma_deg; A_k = pvc * mean depth scale;
// R_k: 0.9 for mirror flakes, and for interference flakes a two-beam interference colour that is
// periodic in the first film's thickness (n = 2.4 at normal incidence, phase 4 pi n d cos / lambda).
#pragma once

#include <cmath>
#include <memory>

#include "model/core/brdf.h"
#include "model/paint/paint.h"
#include "model/spectra/spectrum.h"

namespace nacre::testing {

class StandInModel final : public SpectralBrdf {
 public:
  StandInModel(const Paint& paint, WavelengthGrid grid) : nm_(grid.nm()) {
    const size_t nw = nm_.size();
    rd_.assign(nw, 0);
    double k_sum = 0;
    for (const Layer& layer : paint.layers) {
      for (size_t l = 0; l < nw; ++l) {
        double K = 1e-3, S = 1e-3;
        for (const Pigment& p : layer.pigments) {
          K += p.pvc * p.absorption_per_um(nm_[l]);
          S += p.pvc * p.scattering_per_um(nm_[l]) * (1 - 0.5 * p.g);
        }
        const double opacity = 1 - std::exp(-2 * (K + S) * layer.thickness_um);
        rd_[l] = std::max(rd_[l], 0.9 * S / (S + K) * opacity);
      }
      const double depth_scale =
          0.5 * (layer.depth_profile.pvc_scale_top + layer.depth_profile.pvc_scale_bottom);
      for (const Flake& f : layer.flakes) {
        Lobe lobe;
        lobe.amplitude = f.pvc * depth_scale;
        lobe.sigma_rad = f.orientation_sigma_deg * kPi / 180;
        lobe.colour.assign(nw, 0.9);
        if (f.kind == FlakeKind::kInterference && !f.stack.empty()) {
          const double d = f.stack[0].thickness_nm;
          for (size_t l = 0; l < nw; ++l) {
            lobe.colour[l] = 0.35 + 0.3 * std::cos(4 * kPi * 2.4 * d / nm_[l]);
          }
        }
        lobes_.push_back(lobe);
        k_sum += lobe.amplitude;
      }
    }
    (void)k_sum;
  }

  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    const Vector3 h = (wi + wo).normalized();
    const double th = std::acos(std::clamp(h.z(), -1.0, 1.0));
    const double denom = 4 * wi.z() * wo.z();
    for (size_t l = 0; l < nm_.size(); ++l) f[l] = rd_[l] / kPi;
    for (const Lobe& lobe : lobes_) {
      const double s2 = lobe.sigma_rad * lobe.sigma_rad;
      const double D = std::exp(-th * th / (2 * s2)) / (2 * kPi * s2);
      const double w = lobe.amplitude * D / denom;
      for (size_t l = 0; l < nm_.size(); ++l) f[l] += w * lobe.colour[l];
    }
  }
  void SurfaceReflectance(double, std::span<double> r) const override {
    for (double& v : r) v = 0.04;
  }
  std::string Name() const override { return "stand-in"; }

 private:
  struct Lobe {
    double amplitude = 0;
    double sigma_rad = 0.1;
    std::vector<double> colour;
  };
  std::vector<double> nm_;
  std::vector<double> rd_;
  std::vector<Lobe> lobes_;
};

inline StatusOr<std::unique_ptr<SpectralBrdf>> MakeStandIn(const Paint& paint, const WavelengthGrid& grid) {
  return std::unique_ptr<SpectralBrdf>(new StandInModel(paint, grid));
}

// A two-layer effect paint: clear coat over a base coat with a blue pigment, a TiO2 scatterer, an
// aluminium flake and a TiO2-on-mica interference flake.
inline const char* kTestPaintJson = R"({
  "schema": "nacre.paint/1",
  "name": "test blue pearl",
  "layers": [
    {"name": "clear", "thickness_um": 40, "binder": {"n": 1.5}},
    {"name": "base", "thickness_um": 15, "binder": {"n": 1.5},
     "pigments": [
       {"name": "blue", "pvc": 0.04, "absorption_per_um": "example_blue_absorption"},
       {"name": "white", "pvc": 0.03, "scattering_per_um": "example_tio2_scattering", "g": 0.5}
     ],
     "flakes": [
       {"name": "alu", "kind": "mirror", "pvc": 0.03, "thickness_um": 0.3, "diameter_um": 15,
        "orientation_sigma_deg": 8, "material": "Al"},
       {"name": "pearl", "kind": "interference", "pvc": 0.04, "thickness_um": 0.5, "diameter_um": 12,
        "orientation_sigma_deg": 12,
        "stack": [{"material": "TiO2_rutile", "thickness_nm": 120}, {"material": "mica", "thickness_nm": 250}]}
     ],
     "depth_profile": {"pvc_scale_top": 1.0, "pvc_scale_bottom": 1.0}}
  ],
  "substrate": {"kind": "black"}
})";

}  // namespace nacre::testing
