// A random reciprocal generator of one sublayer, shared by the exact-sublayer tests and bench_dense.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <random>

#include "model/fast/eigen_slab.h"
#include "model/fast/quadrature.h"

namespace nacre::fast {

// F = S_f W, B = S_b W with S symmetric, extinction `absorb` times what scatters out (absorb = 1:
// conservative). Nodes [ng, ng + n_incidence) are incidence user nodes, the next n_viewing viewing ones.
// flat_k: weak coupling with one common extinction, so every mode sits near the beams' exponent.
inline GeneratorSlab RandomGenerator(std::mt19937* rng, int ng, double absorb, bool flat_k,
                                     int n_incidence = 2, int n_viewing = 2) {
  std::uniform_real_distribution<double> u(0, 1);
  const int n = ng + n_incidence + n_viewing;
  GeneratorSlab g;
  g.w.resize(n);
  g.k.resize(n);
  g.role.assign(n, NodeRole::kGrid);
  for (int i = 0; i < n; ++i) {
    g.w[i] = i < ng ? 0.05 + 0.2 * u(*rng) : kUserWeight;
    if (i >= ng) g.role[i] = i < ng + n_incidence ? NodeRole::kIncidence : NodeRole::kViewing;
  }
  Eigen::MatrixXd sf(n, n), sb(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) {
      sf(i, j) = sf(j, i) = u(*rng);
      sb(i, j) = sb(j, i) = u(*rng);
    }
  if (flat_k) sf *= 0.01, sb *= 0.01;
  g.f = sf * g.w.asDiagonal();
  g.b = sb * g.w.asDiagonal();
  double kmax = 0;
  for (int i = 0; i < n; ++i) {
    double out = 0;
    for (int k = 0; k < ng; ++k) out += (sf(k, i) + sb(k, i)) * g.w[k];
    g.k[i] = out * absorb * (1 + u(*rng));
    kmax = std::max(kmax, g.k[i]);
  }
  // Opaque aligned flakes: the same extinction per unit depth along every direction (resonant beams).
  if (flat_k) g.k.setConstant(kmax);
  return g;
}

}  // namespace nacre::fast
