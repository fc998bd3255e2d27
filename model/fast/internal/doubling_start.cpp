#include "model/fast/internal/doubling_start.h"

#include <algorithm>
#include <cmath>

#include "base/geometry.h"
#include "model/fast/internal/layer_optics.h"
#include "model/fast/internal/stack_grid.h"
#include "model/fast/path_integrals.h"

namespace nacre::fast {
namespace {
constexpr double kTwoPi = 2 * kPi;
}  // namespace

void ThinStart(const LayerGrid& g, const LayerOptics& lo, const std::array<Eigen::MatrixXd, 2>& k0,
               const std::vector<double>& W, int ng, const Sublayer& sl, double tau0, Start* s0,
               bool size_only) {
  const int N = static_cast<int>(g.mu.size());
  s0->kk.resize(N);
  for (int k = 0; k < N; ++k) s0->kk[k] = g.mu[k] > 0 ? sl.scale * g.sigt_grid[k] / g.mu[k] : 0;
  if (!lo.scatters() || sl.scale <= 0) return;
  // The initial sublayer must be optically thin along every direction, grazing ones included.
  const double sig_max = s0->kk.maxCoeff();
  const double d = sl.thickness_um;
  s0->d0 = d;
  if (std::isinf(d)) {
    s0->d0 = tau0 / std::max(sig_max, 1e-300);
  } else if (sig_max * d > tau0) {
    s0->nd = static_cast<int>(std::ceil(std::log2(sig_max * d / tau0)));
    s0->d0 = std::ldexp(d, -s0->nd);
  }
  if (size_only) return;
  const double d0 = s0->d0;
  // The single-scattering start misses light scattered twice inside the thin sublayer (O(d0^2)); the
  // scattering share of what it attenuated on the way out goes back into the unscattered beam, so that
  // the discrete problem conserves energy (a conservative medium stays conservative through any number
  // of doublings). The grid's own single scattering then uses the matching effective extinction.
  const double inv_n2 = 1 / (lo.n * lo.n);
  const Eigen::MatrixXd& kr = k0[0];
  const Eigen::MatrixXd& kt = k0[1];
  s0->e.setZero(N);
  for (int i = 0; i < N; ++i) {
    if (g.mu[i] <= 0) continue;
    const double e = std::exp(-s0->kk[i] * d0);
    double scattered = 0;
    for (int k = 0; k < ng; ++k) {
      if (g.mu[k] <= 0) continue;
      const double pre = kTwoPi * sl.scale * inv_n2 / (g.mu[i] * g.mu[k]) * W[k];
      scattered += pre * g.alpha[i] * g.alpha[k] *
                   (kr(k, i) * PathIntegral(s0->kk[i] + s0->kk[k], d0) +
                    kt(k, i) * CrossIntegral(s0->kk[i], s0->kk[k], d0));
    }
    const double sig_a = g.sigt[i] - g.sigs[i];
    const double albedo =
        g.sigt_grid[i] > 0 ? std::clamp((g.sigt_grid[i] - sig_a) / g.sigt_grid[i], 0.0, 1.0) : 0;
    const double missing = std::max(0.0, albedo * (1 - e) - scattered);
    s0->e[i] = std::min(1.0, e + albedo * missing);
  }
  s0->pr.setZero(N, N);
  s0->pt.setZero(N, N);
  s0->pre.setZero(N, N);
  for (int i = 0; i < N; ++i) {
    if (g.mu[i] <= 0) continue;
    for (int k = 0; k < N; ++k) {
      if (g.mu[k] <= 0) continue;
      const double pre = kTwoPi * sl.scale * inv_n2 / (g.mu[i] * g.mu[k]) * W[i] * g.alpha[i] * g.alpha[k];
      s0->pre(k, i) = pre;
      s0->pr(k, i) = pre * PathIntegral(s0->kk[i] + s0->kk[k], d0);
      s0->pt(k, i) = pre * CrossIntegral(s0->kk[i], s0->kk[k], d0);
    }
  }
}

}  // namespace nacre::fast
