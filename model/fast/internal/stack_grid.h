// Internal to model/fast. The direction grid of one wavelength's solve and what the stages of the solve
// share on it: the grid's nodes (quadrature nodes, then the zero-weight user nodes of the request), each
// layer's cosines and coefficients at those nodes (true, and the grid's renormalised extinction), the
// order-0 kernels, the starts of the doublings, and the pieces built from them that several stages read:
// the specular environment of a node, the interfaces' diagonal operators, the substrate's specular
// reflectance. Also the pruning of the nodes that hold no light in a layer. docs/model.md sections 2-3.
#pragma once

#include <Eigen/Core>
#include <array>
#include <complex>
#include <vector>

#include "model/fast/internal/doubling_start.h"
#include "model/fast/internal/layer_optics.h"
#include "model/fast/internal/specular_env.h"
#include "model/fast/quadrature.h"
#include "model/paint/paint.h"

namespace nacre::fast {

// One layer on the direction grid (size N: every node, user nodes included).
struct LayerGrid {
  Eigen::VectorXd mu, sigt, sigs, sigt_grid, alpha;
  // Kernel samples of the node pairs k >= i, [(k (k + 1) / 2 + i) * J + j]: the kernel is symmetric,
  // K(k, i) = K(i, k) at the same azimuth difference (reciprocity; exact for HG and for flakes).
  std::vector<double> samples_r, samples_t;
  double sigt_max = 0;
};

// The state of one wavelength's solve that its stages share.
struct StackGrid {
  const std::vector<LayerSpec>* layers = nullptr;
  const StackIndex* index = nullptr;
  const Substrate* sub = nullptr;
  const std::vector<LayerOptics>* optics = nullptr;  // per layer, at this wavelength
  double lambda = 0;
  int num_layers = 0;
  int num_sub = 0;                     // flattened sublayers
  std::vector<double> n_layer;         // binder index per layer
  std::complex<double> substrate_eta;  // a conductor substrate's index at this wavelength
  DirectionGrid grid;
  int N = 0, ng = 0, n_in = 0, n_out = 0, nu = 0;  // nodes; grid nodes; incidence, viewing, all user nodes
  std::vector<LayerGrid> lg;                       // per layer
  std::vector<std::array<Eigen::MatrixXd, 2>>
      k0;  // per scattering layer: order-0 kernels (reflection, transmission)
  std::vector<Start> starts;
  // For sublayers meant to be solved exactly: the start of the doubling they fall back to, 64 times
  // thinner. The fallback serves the orders the exact solution cannot (a conservative medium's m = 0); its
  // start error would not cancel against the exact orders' (it does, largely, between doubled orders) and a
  // remainder that is a small difference of large Fourier terms would carry it.
  std::vector<Start> starts_fine;

  // The substrate's specular reflectance for a direction of cosine mu in the last layer (index n).
  double SubstrateSpecularAt(double mu, double n) const;
  // The specular environment of node `node`. grid_ext: with the grid's extinction; exact (per flattened
  // sublayer, may be empty): the sublayer was solved exactly in depth, so its unscattered beam carries no
  // start correction.
  SpecularEnv MakeEnv(int node, bool grid_ext, const std::vector<char>& exact) const;
  // Diagonal interface operators at every node between layers La (above) and Lb (below). Layer index -1
  // is air, num_layers the transparent substrate.
  void InterfaceOps(int La, int Lb, Eigen::VectorXd* ra, Eigen::VectorXd* rb, Eigen::VectorXd* t) const;
};

// Specular reflectance of the substrate for a direction of cosine mu in the last layer (index n); eta: a
// conductor substrate's index at the wavelength.
double SubstrateSpecular(const Substrate& sub, std::complex<double> eta, double mu, double n);

// A direction lives in the run of consecutive layers where it exists (s < n). A run that neither reaches
// air (s < 1) nor contains a scatterer nor ends on a scattering or transmitting substrate holds no light
// (it is undriven, trapped between total internal reflections); its nodes are dropped there, which keeps
// every adding step regular. Returns, per layer, whether each node of the grid is alive there.
std::vector<std::vector<char>> LiveNodes(const Paint& paint, const DirectionGrid& grid,
                                         const std::vector<double>& n_layer);

}  // namespace nacre::fast
