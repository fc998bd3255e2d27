// ApertureAveragedBrdf: a BRDF as an instrument sees it. A real gonioreflectometer's source has a
// divergence and its detector a finite aperture (both cones, given by half-angles); the measured value is
// the BRDF averaged over both cones, which blurs sharp peaks such as flake glints. The simulated rig
// measures through it, and the fit predicts through it, so that measured and model peaks are comparable.
//
// The average is a fixed product quadrature over each cone: a centre node plus rings of nodes, weighted by
// solid angle (uniform weighting over the cone), so the result is deterministic and smooth in the
// directions. With zero half-angles it is the wrapped BRDF itself.
#pragma once

#include <memory>
#include <vector>

#include "model/core/brdf.h"

namespace nacre {

struct ApertureOptions {
  double source_half_angle_deg = 0.5;    // collimated lamp's divergence
  double detector_half_angle_deg = 1.0;  // detector's acceptance cone
  int rings = 2;                         // rings of nodes per cone (0: centre only)
  int nodes_per_ring = 6;                // nodes on the innermost ring; ring k has k * nodes_per_ring
};

// Unit directions and weights (summing to 1) that average uniformly over the cone of half-angle
// `half_angle_rad` around `axis`.
struct ConeQuadrature {
  std::vector<Vector3> directions;
  std::vector<double> weights;
};
ConeQuadrature MakeConeQuadrature(const Vector3& axis, double half_angle_rad, int rings, int nodes_per_ring);

class ApertureAveragedBrdf : public SpectralBrdf {
 public:
  // Does not take ownership semantics beyond the shared pointer: `inner` must outlive nothing else.
  ApertureAveragedBrdf(std::shared_ptr<const SpectralBrdf> inner, ApertureOptions options);

  const std::vector<double>& wavelengths_nm() const override { return inner_->wavelengths_nm(); }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const override;
  void EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                 std::span<double> u_out) const override;
  void SurfaceReflectance(double cos_theta, std::span<double> r_out) const override {
    inner_->SurfaceReflectance(cos_theta, r_out);
  }
  std::string Name() const override { return "aperture(" + inner_->Name() + ")"; }
  const ApertureOptions& options() const { return options_; }

 private:
  // The queries (and weights) that make up one averaged query. Directions below the horizon are dropped
  // and the remaining weights renormalised.
  void Expand(const Query& q, std::vector<Query>* sub, std::vector<double>* weights) const;

  std::shared_ptr<const SpectralBrdf> inner_;
  ApertureOptions options_;
};

}  // namespace nacre
