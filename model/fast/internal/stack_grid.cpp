#include "model/fast/internal/stack_grid.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "model/optics/fresnel.h"

namespace nacre::fast {

double SubstrateSpecular(const Substrate& sub, std::complex<double> eta, double mu, double n) {
  switch (sub.kind) {
    case SubstrateKind::kConductor:
      return FresnelConductor(mu, eta / n);
    case SubstrateKind::kTransparent:
      return FresnelDielectric(mu, sub.n / n);
    default:
      return 0;
  }
}

double StackGrid::SubstrateSpecularAt(double mu, double n) const {
  return SubstrateSpecular(*sub, substrate_eta, mu, n);
}

SpecularEnv StackGrid::MakeEnv(int node, bool grid_ext, const std::vector<char>& exact) const {
  std::vector<double> k(num_sub), mu(num_layers);
  for (int L = 0; L < num_layers; ++L) mu[L] = lg[L].mu[node];
  for (int q = 0; q < num_sub; ++q) {
    const int L = index->layer_of[q];
    const Sublayer& sl = (*layers)[L].sublayers[q - index->first[L]];
    k[q] = (grid_ext ? lg[L].sigt_grid[node] : lg[L].sigt[node]) * sl.scale / mu[L];
    const bool exact_q = !exact.empty() && exact[q] == 1;
    const Start& st_q = (!exact.empty() && exact[q] == 2) ? starts_fine[q] : starts[q];
    if (grid_ext && !exact_q && st_q.e.size() > 0 && st_q.e[node] > 0)
      k[q] = -std::log(st_q.e[node]) / st_q.d0;
  }
  const double mu_air = std::sqrt(std::max(0.0, 1 - grid.s[node] * grid.s[node]));
  return MakeSpecularEnv(mu_air, mu, std::move(k), n_layer,
                         SubstrateSpecularAt(mu[num_layers - 1], n_layer[num_layers - 1]), *layers, *index);
}

void StackGrid::InterfaceOps(int La, int Lb, Eigen::VectorXd* ra, Eigen::VectorXd* rb,
                             Eigen::VectorXd* t) const {
  const double n_a = La < 0 ? 1.0 : n_layer[La];
  const double n_b = Lb >= num_layers ? sub->n : n_layer[Lb];
  ra->setZero(N);
  rb->setZero(N);
  t->setZero(N);
  for (int k = 0; k < N; ++k) {
    const bool ea = La < 0 ? grid.s[k] < 1 : lg[La].mu[k] > 0;
    const bool eb = Lb >= num_layers ? grid.s[k] < sub->n : lg[Lb].mu[k] > 0;
    if (ea && eb) {
      const double r = FresnelDielectric(grid.Mu(k, n_a), n_b / n_a);
      (*ra)[k] = (*rb)[k] = r;
      (*t)[k] = 1 - r;
    } else if (ea) {
      (*ra)[k] = 1;
    } else if (eb) {
      (*rb)[k] = 1;
    }
  }
}

std::vector<std::vector<char>> LiveNodes(const Paint& paint, const DirectionGrid& grid,
                                         const std::vector<double>& n_layer) {
  const int num_layers = static_cast<int>(paint.layers.size());
  const Substrate& sub = paint.substrate;
  const bool transparent = sub.kind == SubstrateKind::kTransparent;
  const int N = grid.size();
  std::vector<std::vector<char>> alive(num_layers, std::vector<char>(N, 0));
  std::vector<char> layer_scatters(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    const Layer& layer = paint.layers[L];
    bool scat = false;
    for (const Flake& f : layer.flakes) scat = scat || f.pvc > 0;
    for (const Pigment& p : layer.pigments) scat = scat || (p.pvc > 0 && p.scattering_per_um.MaxValue() > 0);
    layer_scatters[L] = scat;
  }
  for (int k = 0; k < N; ++k) {
    int L = 0;
    while (L < num_layers) {
      if (!grid.ExistsIn(k, n_layer[L])) {
        ++L;
        continue;
      }
      int end = L;
      while (end < num_layers && grid.ExistsIn(k, n_layer[end])) ++end;
      bool live = (L == 0 && grid.s[k] < 1);
      for (int q = L; q < end; ++q) live = live || layer_scatters[q];
      if (end == num_layers)
        live = live || sub.kind == SubstrateKind::kLambertian || (transparent && grid.s[k] < sub.n);
      for (int q = L; q < end; ++q) alive[q][k] = live;
      L = end;
    }
  }
  return alive;
}

}  // namespace nacre::fast
