// Internal to model/fast. One layer's volume scattering kernel sampled on the direction grid at one
// wavelength: the node cosines where the layer holds light, the true extinction and scattering
// coefficients at every node, and the kernel at every node pair and every azimuth sample (the pigments'
// Henyey-Greenstein terms and the flakes' lobes). The wavelength-independent part of the samples (the
// geometry) is built once per solve and shared by every wavelength when no binder is dispersive.
// docs/model.md section 2.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <vector>

#include "model/fast/internal/layer_optics.h"
#include "model/fast/quadrature.h"

namespace nacre::fast {

struct LayerGrid;

// The wavelength-independent part of a layer's kernel samples and projected-cosine weights, shared by
// all wavelengths when no binder is dispersive (the nodes are then the same at every wavelength).
// Samples are indexed idx = (t * pairs + k (k + 1) / 2 + i) * J + j for the node pairs k >= i (pairs =
// N (N + 1) / 2), t = 0 reflection, 1 transmission.
struct FlakeSample {
  size_t idx;
  int bin;      // flake optics bin below |p_in . h|
  double frac;  // linear weight of bin + 1
  double d;     // D_grid(h)
};
struct LayerGeom {
  int P = 0, F = 0;
  std::vector<double> hg;                       // [idx * P + p]
  std::vector<std::vector<FlakeSample>> flake;  // per flake: the samples where D_grid > 0, idx ascending
  std::vector<std::vector<double>> h;           // per flake: [k * kCosBins + b]
};

// The geometry of layer lo's kernel on `grid` (mu: the layer's node cosines, 0 where a node is not alive)
// at nphi azimuth samples over the circle, of which J = nphi / 2 + 1 are kept (the kernel is even in the
// azimuth).
std::shared_ptr<const LayerGeom> BuildLayerGeom(const LayerOptics& lo, const DirectionGrid& grid,
                                                const Eigen::VectorXd& mu, int nphi);

// Fills g for a layer sampled without its kernel: the cosines at the nodes alive in it and its true
// coefficients without flakes (all a layer that does not scatter needs; SampleLayer's first case).
void SampleLayerWithoutKernel(const LayerOptics& lo, const std::vector<char>& alive,
                              const DirectionGrid& grid, LayerGrid* g);

// Fills g (every field but alpha's renormalisation and sigt_max) for layer lo: cosines at the nodes alive
// in it, true coefficients, and the kernel samples at this wavelength. shared_mutex not null: the geometry
// is shared between wavelengths in *shared (built by the first wavelength that needs it).
void SampleLayer(const LayerOptics& lo, const std::vector<char>& alive, const DirectionGrid& grid, int nphi,
                 std::mutex* shared_mutex, std::shared_ptr<const LayerGeom>* shared, LayerGrid* g);

}  // namespace nacre::fast
