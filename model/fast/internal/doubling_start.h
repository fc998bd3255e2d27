// Internal to model/fast. The start of the doubling of one scattering sublayer at one wavelength: the
// thickness d0 = d / 2^nd of an optically thin start, its unscattered transmission corrected for the light
// the single-scattering start misses (so that the discrete problem conserves energy), and its reflection
// and transmission without their kernel (the path integrals, the same for every Fourier order).
// docs/model.md section 2.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "model/fast/internal/specular_env.h"

namespace nacre::fast {

struct LayerGrid;
struct LayerOptics;

struct Start {
  double d0 = 0;
  int nd = 0;
  Eigen::VectorXd kk, e;
  // The thin start's R and T without their kernel: R(k, i) = pr(k, i) K_r,m(k, i), and likewise T
  // (plus diag e). They do not depend on the Fourier order, so the path integrals are done once.
  Eigen::MatrixXd pr, pt;
  // The same without the path integrals: the generator per unit thickness (SolveSlabExactly).
  Eigen::MatrixXd pre;
};

// Start of the doubling of sublayer sl of a layer (g on the grid, optics lo, order-0 kernels k0; w the
// nodes' weights, ng grid nodes): thickness d0 = d / 2^nd with optical depth at most tau0 along every
// node, and the unscattered transmission E of the thin start (the same for every Fourier order: it is the
// delta part). size_only: just the thickness d0 and the number of doublings nd (a sublayer that will be
// solved exactly, or doubled from the finer start, never reads the rest of this one).
void ThinStart(const LayerGrid& g, const LayerOptics& lo, const std::array<Eigen::MatrixXd, 2>& k0,
               const std::vector<double>& w, int ng, const Sublayer& sl, double tau0, Start* s0,
               bool size_only);

}  // namespace nacre::fast
