#include "model/core/aperture.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"

namespace nacre {
namespace {

// Any unit vector orthogonal to n, and a third completing a right-handed frame.
void OrthonormalBasis(const Vector3& n, Vector3* t, Vector3* b) {
  const Vector3 helper = std::abs(n.z()) < 0.9 ? Vector3(0, 0, 1) : Vector3(1, 0, 0);
  *t = helper.cross(n).normalized();
  *b = n.cross(*t);
}

}  // namespace

ConeQuadrature MakeConeQuadrature(const Vector3& axis, double half_angle_rad, int rings, int nodes_per_ring) {
  ConeQuadrature q;
  const Vector3 n = axis.normalized();
  if (half_angle_rad <= 0 || rings <= 0) {
    q.directions.push_back(n);
    q.weights.push_back(1.0);
    return q;
  }
  Vector3 t, b;
  OrthonormalBasis(n, &t, &b);
  // Split the cone's solid angle (in 1 - cos(theta)) into a central cap and `rings` annuli of equal
  // solid angle; each node carries the solid angle of its cell, placed at the cell's centroid in
  // 1 - cos(theta) (midpoint rule in solid angle).
  const double cap = 1.0 - std::cos(half_angle_rad);
  const int cells = rings + 1;
  const double per_cell = cap / cells;
  q.directions.push_back(n);
  q.weights.push_back(per_cell / cap);
  for (int k = 1; k <= rings; ++k) {
    const double u_mid = per_cell * (k + 0.5);  // midpoint of annulus k in 1 - cos(theta)
    const double cos_t = 1.0 - u_mid;
    const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
    const int m = k * nodes_per_ring;
    for (int j = 0; j < m; ++j) {
      const double phi = 2 * kPi * (j + 0.5 * (k % 2)) / m;
      q.directions.push_back(cos_t * n + sin_t * (std::cos(phi) * t + std::sin(phi) * b));
      q.weights.push_back(per_cell / cap / m);
    }
  }
  return q;
}

ApertureAveragedBrdf::ApertureAveragedBrdf(std::shared_ptr<const SpectralBrdf> inner, ApertureOptions options)
    : inner_(std::move(inner)), options_(options) {
  NACRE_CHECK(inner_ != nullptr);
}

void ApertureAveragedBrdf::Expand(const Query& q, std::vector<Query>* sub,
                                  std::vector<double>* weights) const {
  const ConeQuadrature src = MakeConeQuadrature(q.wi, Radians(options_.source_half_angle_deg), options_.rings,
                                                options_.nodes_per_ring);
  const ConeQuadrature det = MakeConeQuadrature(q.wo, Radians(options_.detector_half_angle_deg),
                                                options_.rings, options_.nodes_per_ring);
  double total = 0;
  for (size_t i = 0; i < src.directions.size(); ++i) {
    if (src.directions[i].z() <= 0) continue;
    for (size_t o = 0; o < det.directions.size(); ++o) {
      if (det.directions[o].z() <= 0) continue;
      sub->push_back({src.directions[i], det.directions[o]});
      weights->push_back(src.weights[i] * det.weights[o]);
      total += src.weights[i] * det.weights[o];
    }
  }
  if (sub->empty()) {  // whole cone below the horizon: evaluate at the axis itself
    sub->push_back(q);
    weights->push_back(1.0);
    return;
  }
  for (double& w : *weights) w /= total;
}

void ApertureAveragedBrdf::Eval(const Vector3& wi, const Vector3& wo, std::span<double> f_out) const {
  const Query q{wi, wo};
  EvalBatch(std::span<const Query>(&q, 1), f_out, {});
}

void ApertureAveragedBrdf::EvalBatch(std::span<const Query> queries, std::span<double> f_out,
                                     std::span<double> u_out) const {
  const size_t nw = wavelengths_nm().size();
  std::vector<Query> sub;
  std::vector<double> weights;
  std::vector<size_t> owner;
  for (size_t q = 0; q < queries.size(); ++q) {
    Expand(queries[q], &sub, &weights);
    owner.resize(sub.size(), q);
  }
  std::vector<double> f_sub(sub.size() * nw);
  std::vector<double> u_sub(u_out.empty() ? 0 : sub.size() * nw);
  inner_->EvalBatch(sub, f_sub, u_sub);
  std::fill(f_out.begin(), f_out.end(), 0.0);
  if (!u_out.empty()) std::fill(u_out.begin(), u_out.end(), 0.0);
  for (size_t s = 0; s < sub.size(); ++s) {
    const size_t q = owner[s];
    for (size_t l = 0; l < nw; ++l) {
      f_out[q * nw + l] += weights[s] * f_sub[s * nw + l];
      // Standard errors of the sub-queries are combined as if independent (variances add with squared
      // weights). Tallies of one Monte Carlo run into neighbouring cones are in fact correlated, so for
      // such models this is an approximation; deterministic models have u = 0 anyway.
      if (!u_out.empty())
        u_out[q * nw + l] += weights[s] * weights[s] * u_sub[s * nw + l] * u_sub[s * nw + l];
    }
  }
  if (!u_out.empty())
    for (double& u : u_out) u = std::sqrt(u);
}

}  // namespace nacre
