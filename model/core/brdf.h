// SpectralBrdf: the one seam between the paint models and everything that uses a BRDF (the simulated
// rig's sample, the comparison of models, the fit, rendering). The fast model, the full Monte Carlo model
// and the white reference tile all implement it.
#pragma once

#include <algorithm>
#include <span>
#include <string>
#include <vector>

#include "base/geometry.h"

namespace nacre {

class SpectralBrdf {
 public:
  virtual ~SpectralBrdf() = default;

  // Wavelengths (nm) at which Eval() returns values, in increasing order.
  virtual const std::vector<double>& wavelengths_nm() const = 0;

  // f(wi, wo, lambda) in sr^-1 for each wavelength, written to f_out (size == wavelengths_nm().size()).
  // wi points toward the light and wo toward the detector, unit vectors with z > 0, in the frame of
  // docs/conventions.md. The mirror reflection of the top surface is excluded; see
  // SurfaceReflectance(). Must be safe to call from several threads at once.
  virtual void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const = 0;

  // Fresnel reflectance of the smooth top surface at incidence cos_theta (the delta peak that Eval()
  // leaves out), one value per wavelength. Zero for a surface without a mirror part.
  virtual void SurfaceReflectance(double cos_theta, std::span<double> r_out) const = 0;

  virtual std::string Name() const = 0;

  // One (wi, wo) pair of a batch.
  struct Query {
    Vector3 wi;
    Vector3 wo;
  };
  // Evaluates many queries at once, which lets a model share work between them (the Monte Carlo model
  // traces one set of paths per incidence direction). Layout: f_out[q * nw + l] for query q and
  // wavelength l, nw = wavelengths_nm().size(). When u_out is not empty (same layout) it receives the
  // standard error of each value: zero for deterministic models. The default calls Eval() per query.
  virtual void EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                         std::span<double> u_out) const {
    const size_t nw = wavelengths_nm().size();
    for (size_t q = 0; q < queries.size(); ++q) {
      Eval(queries[q].wi, queries[q].wo, f_out.subspan(q * nw, nw));
      if (!u_out.empty()) std::fill_n(u_out.begin() + static_cast<long>(q * nw), nw, 0.0);
    }
  }

  // Convenience: Eval() into a new vector. (A different name, so that overriding Eval() in a derived
  // class does not hide it.)
  std::vector<double> EvalSpectrum(const Vector3& wi, const Vector3& wo) const {
    std::vector<double> f(wavelengths_nm().size());
    Eval(wi, wo, f);
    return f;
  }
};

// The queries of geometries given in degrees (Geometry's convention, docs/conventions.md), one per geometry
// in order.
inline std::vector<SpectralBrdf::Query> QueriesFor(std::span<const Geometry> geometries) {
  std::vector<SpectralBrdf::Query> queries;
  queries.reserve(geometries.size());
  for (const Geometry& g : geometries) queries.push_back({DirectionFromDeg(g.in), DirectionFromDeg(g.out)});
  return queries;
}

}  // namespace nacre
