#include "model/fast/internal/kernel_samples.h"

#include <algorithm>
#include <cmath>

#include "base/geometry.h"
#include "model/fast/internal/stack_grid.h"
#include "model/optics/scattering.h"

namespace nacre::fast {
namespace {
constexpr double kTwoPi = 2 * kPi;
}  // namespace

std::shared_ptr<const LayerGeom> BuildLayerGeom(const LayerOptics& lo, const DirectionGrid& grid,
                                                const Eigen::VectorXd& mu, int nphi) {
  const int N = grid.size();
  const int J = nphi / 2 + 1;
  auto gm = std::make_shared<LayerGeom>();
  gm->P = static_cast<int>(lo.hg.size());
  gm->F = static_cast<int>(lo.flakes.size());
  const size_t pairs = static_cast<size_t>(N) * (N + 1) / 2;
  const size_t total = 2 * pairs * J;
  gm->hg.assign(total * gm->P, 0.0);
  gm->flake.assign(gm->F, {});
  gm->h.assign(gm->F, std::vector<double>(static_cast<size_t>(N) * kCosBins, 0.0));
  for (int f = 0; f < gm->F; ++f)
    for (int k = 0; k < N; ++k)
      if (mu[k] > 0)
        ProjectedCosineWeights(*lo.flakes[f].d_true, mu[k], &gm->h[f][static_cast<size_t>(k) * kCosBins]);
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < N; ++k) {
      if (mu[k] <= 0) continue;
      const double sk = grid.s[k] / lo.n;
      for (int i = 0; i <= k; ++i) {  // the pair (i, k) is the same kernel (mirror)
        if (mu[i] <= 0) continue;
        const Vector3 p_in(grid.s[i] / lo.n, 0, -mu[i]);
        for (int j = 0; j < J; ++j) {
          const double ph = kTwoPi * j / nphi;
          const Vector3 p_out(sk * std::cos(ph), sk * std::sin(ph), t == 0 ? mu[k] : -mu[k]);
          const size_t idx = (t * pairs + static_cast<size_t>(k) * (k + 1) / 2 + i) * J + j;
          if (gm->P > 0) {
            const double ct = std::clamp(p_in.dot(p_out), -1.0, 1.0);
            for (int q = 0; q < gm->P; ++q) gm->hg[idx * gm->P + q] = HenyeyGreenstein(lo.hg[q].second, ct);
          }
          if (gm->F > 0) {
            Vector3 hv = p_out - p_in;
            const double nrm = hv.norm();
            if (nrm <= 1e-12) continue;
            hv /= nrm;
            for (int f = 0; f < gm->F; ++f) {
              const double dv = lo.flakes[f].d_grid->D(std::abs(hv.z()));
              if (!(dv > 0)) continue;
              // The bin and weight of FlakeTable::RAt, found once for every wavelength.
              const double xb = std::clamp(std::abs(p_in.dot(hv)), 0.0, 1.0) * (kCosBins - 1);
              const int b = std::min(static_cast<int>(xb), kCosBins - 2);
              gm->flake[f].push_back({idx, b, xb - b, dv});
            }
          }
        }
      }
    }
  return gm;
}

void SampleLayerWithoutKernel(const LayerOptics& lo, const std::vector<char>& alive,
                              const DirectionGrid& grid, LayerGrid* gp) {
  LayerGrid& g = *gp;
  const int N = grid.size();
  g.mu.resize(N);
  g.sigt = Eigen::VectorXd::Zero(N);
  g.sigs = Eigen::VectorXd::Zero(N);
  const auto no_flakes = [](size_t) -> const double* { return nullptr; };
  for (int k = 0; k < N; ++k) {
    g.mu[k] = alive[k] ? grid.Mu(k, lo.n) : 0;
    if (g.mu[k] > 0) Coefficients(lo, no_flakes, &g.sigt[k], &g.sigs[k]);
  }
  g.sigt_grid = g.sigt;
  g.alpha = Eigen::VectorXd::Ones(N);
}

void SampleLayer(const LayerOptics& lo, const std::vector<char>& alive, const DirectionGrid& grid, int nphi,
                 std::mutex* shared_mutex, std::shared_ptr<const LayerGeom>* shared, LayerGrid* gp) {
  if (!lo.scatters() && lo.flakes.empty()) {
    SampleLayerWithoutKernel(lo, alive, grid, gp);
    return;
  }
  LayerGrid& g = *gp;
  const int N = grid.size();
  const int J = nphi / 2 + 1;
  g.mu.resize(N);
  g.sigt = Eigen::VectorXd::Zero(N);
  g.sigs = Eigen::VectorXd::Zero(N);
  for (int k = 0; k < N; ++k) g.mu[k] = alive[k] ? grid.Mu(k, lo.n) : 0;
  g.sigt_grid = g.sigt;
  g.alpha = Eigen::VectorXd::Ones(N);
  // Geometry: built once per solve (shared) or per wavelength (dispersive binder).
  std::shared_ptr<const LayerGeom> geo;
  if (shared_mutex) {
    std::lock_guard<std::mutex> lock(*shared_mutex);
    if (!*shared) *shared = BuildLayerGeom(lo, grid, g.mu, nphi);
    geo = *shared;
  } else {
    geo = BuildLayerGeom(lo, grid, g.mu, nphi);
  }
  // Coefficients at this wavelength, from the flakes' projected-cosine weights of the geometry.
  for (int k = 0; k < N; ++k) {
    if (g.mu[k] <= 0) continue;
    const auto weights = [&](size_t f) { return &geo->h[f][static_cast<size_t>(k) * kCosBins]; };
    Coefficients(lo, weights, &g.sigt[k], &g.sigs[k]);
  }
  g.sigt_grid = g.sigt;
  // Samples at this wavelength: the pigments' HG terms (dense), then each flake's sparse terms.
  const size_t pairs = static_cast<size_t>(N) * (N + 1) / 2;
  std::vector<double> all(2 * pairs * J, 0.0);
  if (geo->P > 0)
    for (size_t idx = 0; idx < all.size(); ++idx) {
      double v = 0;
      for (int q = 0; q < geo->P; ++q) v += lo.hg[q].first * geo->hg[idx * geo->P + q];
      all[idx] = lo.kernel_scale * v;
    }
  for (int f = 0; f < geo->F; ++f) {
    const double c4 = lo.kernel_scale * 0.25 * lo.flakes[f].c;
    const FlakeTable& tab = lo.flakes[f].table;
    for (const FlakeSample& e : geo->flake[f])
      all[e.idx] += c4 * e.d * (tab.R[e.bin] * (1 - e.frac) + tab.R[e.bin + 1] * e.frac);
  }
  g.samples_r.assign(all.begin(), all.begin() + static_cast<long>(pairs * J));
  g.samples_t.assign(all.begin() + static_cast<long>(pairs * J), all.end());
}

}  // namespace nacre::fast
