#include "model/fast/internal/kernel_fourier.h"

#include <algorithm>
#include <cmath>

#include "base/geometry.h"
#include "model/fast/internal/layer_optics.h"
#include "model/fast/internal/stack_grid.h"

namespace nacre::fast {
namespace {
constexpr double kTwoPi = 2 * kPi;
}  // namespace

using Eigen::MatrixXd;
using Eigen::VectorXd;

MatrixXd KernelFourier::Cosines(int m0, int count) const {
  MatrixXd c(J, count);
  for (int b = 0; b < count; ++b)
    for (int j = 0; j < J; ++j) {
      const double wj = (j == 0 || j == J - 1) ? 1.0 : 2.0;
      c(j, b) = wj * std::cos((m0 + b) * kTwoPi * j / nphi) / nphi;
    }
  return c;
}

MatrixXd KernelFourier::Block(const std::vector<double>& samples, int m0, int count) const {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const RowMajor> S(samples.data(), static_cast<long>(N) * (N + 1) / 2, J);
  return MatrixXd(S * Cosines(m0, count));
}

MatrixXd KernelFourier::Unpack(const MatrixXd& coef, int b) const {
  MatrixXd k(N, N);
  const double* col = coef.col(b).data();
  for (int r = 0; r < N; ++r)
    for (int c = 0; c <= r; ++c) k(r, c) = k(c, r) = col[static_cast<size_t>(r) * (r + 1) / 2 + c];
  return k;
}

std::array<MatrixXd, 2> RenormaliseOrderZero(const KernelFourier& fourier, const LayerOptics& lo,
                                             const std::vector<double>& W, int ng, LayerGrid* gp) {
  LayerGrid& g = *gp;
  const int N = fourier.N;
  std::array<MatrixXd, 2> k0;
  k0[0] = fourier.Unpack(fourier.Block(g.samples_r, 0, 1), 0);
  k0[1] = fourier.Unpack(fourier.Block(g.samples_t, 0, 1), 0);
  const MatrixXd ksum = k0[0] + k0[1];
  VectorXd wt = VectorXd::Zero(N);  // solid-angle weight of each grid node
  for (int j = 0; j < ng; ++j)
    if (g.mu[j] > 0) wt[j] = kTwoPi * W[j] / (lo.n * lo.n * g.mu[j]);
  VectorXd& a = g.alpha;
  for (int it = 0; it < 60; ++it) {
    double worst = 0;
    for (int i = 0; i < ng; ++i) {
      if (g.mu[i] <= 0 || g.sigs[i] <= 0) continue;
      double r = 0;
      for (int j = 0; j < ng; ++j) r += ksum(j, i) * a[j] * wt[j];
      r *= a[i];
      if (r <= 0) continue;
      const double ratio = g.sigs[i] / r;
      worst = std::max(worst, std::abs(ratio - 1));
      a[i] *= std::sqrt(ratio);
    }
    if (worst < 1e-13) break;
  }
  for (int i = 0; i < N; ++i) {
    if (g.mu[i] <= 0) continue;
    double r = 0;
    for (int j = 0; j < ng; ++j) r += ksum(j, i) * a[j] * wt[j];
    if (i >= ng) {  // user node: exact one-step scaling (it does not feed back on the grid)
      a[i] = (r > 0 && g.sigs[i] > 0) ? g.sigs[i] / r : 0;
      r *= a[i];
    } else {
      r *= a[i];
    }
    g.sigt_grid[i] = std::max(0.0, g.sigt[i] - g.sigs[i] + r);
    g.sigt_max = std::max(g.sigt_max, g.sigt_grid[i]);
  }
  return k0;
}

OrderKernels::OrderKernels(const KernelFourier& fourier, const std::vector<LayerOptics>& optics,
                           const std::vector<LayerGrid>& lg, const Kernels& k0)
    : fourier_(fourier), optics_(optics), k0_(k0) {
  const int num_layers = static_cast<int>(optics.size());
  const int N = fourier.N, J = fourier.J;
  blocks_.resize(num_layers);
  azimuth_free_.assign(num_layers, 0);
  for (int L = 0; L < num_layers; ++L) {
    if (!optics[L].scatters()) continue;
    OrderBlock& blk = blocks_[L];
    for (int t = 0; t < 2; ++t) {
      const std::vector<double>& samples = t == 0 ? lg[L].samples_r : lg[L].samples_t;
      const long pairs = static_cast<long>(N) * (N + 1) / 2;
      for (long r = 0; r < pairs; ++r) {
        const double* row = &samples[static_cast<size_t>(r) * J];
        bool varies = false;
        for (int j = 1; j < J && !varies; ++j) varies = row[j] != row[0];
        if (varies) blk.varying[t].push_back(static_cast<int>(r));
      }
      blk.gathered[t].resize(static_cast<long>(blk.varying[t].size()), J);
      for (size_t q = 0; q < blk.varying[t].size(); ++q)
        blk.gathered[t].row(static_cast<long>(q)) =
            Eigen::Map<const Eigen::RowVectorXd>(&samples[static_cast<size_t>(blk.varying[t][q]) * J], J);
    }
    azimuth_free_[L] = blk.varying[0].empty() && blk.varying[1].empty();
  }
}

Kernels OrderKernels::Of(int m) {
  const int num_layers = static_cast<int>(optics_.size());
  const int N = fourier_.N;
  Kernels km(num_layers);
  for (int L = 0; L < num_layers; ++L) {
    if (!optics_[L].scatters()) continue;
    if (m == 0) {
      km[L] = k0_[L];
      continue;
    }
    if (azimuth_free_[L]) continue;
    OrderBlock& blk = blocks_[L];
    if (blk.m0 < 0 || m < blk.m0 || m >= blk.m0 + kOrderBlock) {
      blk.m0 = m;
      const MatrixXd c = fourier_.Cosines(m, kOrderBlock);
      for (int t = 0; t < 2; ++t) {
        blk.coef[t] = MatrixXd::Zero(static_cast<long>(N) * (N + 1) / 2, kOrderBlock);
        if (blk.varying[t].empty()) continue;
        const MatrixXd v = blk.gathered[t] * c;
        for (size_t q = 0; q < blk.varying[t].size(); ++q)
          blk.coef[t].row(blk.varying[t][q]) = v.row(static_cast<long>(q));
      }
    }
    for (int t = 0; t < 2; ++t) km[L][t] = fourier_.Unpack(blk.coef[t], m - blk.m0);
  }
  return km;
}

}  // namespace nacre::fast
