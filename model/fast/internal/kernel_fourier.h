// Internal to model/fast. The Fourier coefficients in the azimuth of the layers' kernels on the direction
// grid: the trapezoidal rule over the azimuth samples of every node pair as one matrix product, unpacked to
// the symmetric N x N matrix of each order; the order-0 kernels renormalised so that the grid scatters
// exactly the true amount from every node (with the grid extinction that makes the discrete problem
// conserve energy); and the orders m >= 1 computed in blocks of consecutive orders. docs/model.md section 2.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

namespace nacre::fast {

struct LayerGrid;
struct LayerOptics;

// Kernel Fourier coefficients of order m per scattering layer (reflection, transmission), unscaled.
using Kernels = std::vector<std::array<Eigen::MatrixXd, 2>>;

// Fourier coefficients of a kernel sampled at J = nphi / 2 + 1 azimuths on N nodes: the trapezoidal rule
// over the J azimuth samples of every pair, as one product of the packed samples (pairs x J, row-major)
// with the orders' cosines (J x orders); column b of the result unpacked to the symmetric N x N matrix of
// that order.
struct KernelFourier {
  int N = 0, J = 0, nphi = 0;
  // Trapezoid weights times cos(m dphi_j), J x count, m = m0 .. m0 + count - 1.
  Eigen::MatrixXd Cosines(int m0, int count) const;
  // The coefficients of orders m0 .. m0 + count - 1 of the packed samples (pairs x count).
  Eigen::MatrixXd Block(const std::vector<double>& samples, int m0, int count) const;
  // Column b of coef as the symmetric N x N matrix.
  Eigen::MatrixXd Unpack(const Eigen::MatrixXd& coef, int b) const;
};

// Order 0 of layer lo's kernels (g's samples: reflection, transmission), and the symmetric
// renormalisation of g.alpha so that the grid (ng nodes of weights w) scatters exactly the true amount
// from every node, with the grid extinction g.sigt_grid that makes the discrete problem conserve energy
// exactly (and g.sigt_max).
std::array<Eigen::MatrixXd, 2> RenormaliseOrderZero(const KernelFourier& fourier, const LayerOptics& lo,
                                                    const std::vector<double>& w, int ng, LayerGrid* g);

// The kernels of every order m of every layer: order 0 as given, orders m >= 1 in blocks of kOrderBlock:
// one matrix product of the samples (N^2 x J) with the block's cosines (J x kOrderBlock) instead of one
// matrix-vector product per order, which streams the samples from memory once per block rather than once
// per order.
class OrderKernels {
 public:
  // optics, lg and k0 (per layer) must outlive this.
  OrderKernels(const KernelFourier& fourier, const std::vector<LayerOptics>& optics,
               const std::vector<LayerGrid>& lg, const Kernels& k0);
  Kernels Of(int m);
  // A layer none of whose sample rows varies with the azimuth (isotropic pigments only) has no kernel of
  // order m >= 1: for those orders it only attenuates, exactly, and is not solved.
  const std::vector<char>& azimuth_free() const { return azimuth_free_; }

 private:
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  static constexpr int kOrderBlock = 8;
  struct OrderBlock {
    int m0 = -1;
    std::array<Eigen::MatrixXd, 2> coef;  // (pairs x kOrderBlock), column b is order m0 + b
    // The pairs whose samples vary with the azimuth, and those samples gathered (rows x J): a sample row
    // that is constant (an isotropic pigment's, or all zero: a narrow lobe's transmission kernel) has no
    // orders m >= 1 (the trapezoid rule's cosines sum to zero), so it is left out of the products.
    std::array<std::vector<int>, 2> varying;
    std::array<RowMajor, 2> gathered;
  };
  KernelFourier fourier_;
  const std::vector<LayerOptics>& optics_;
  const Kernels& k0_;
  std::vector<OrderBlock> blocks_;
  std::vector<char> azimuth_free_;
};

}  // namespace nacre::fast
