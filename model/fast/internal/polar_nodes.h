// Internal to model/fast. The polar angles at which the fast model solves the smooth remainder of a batch
// with many directions, and the interpolation between them (docs/model.md section 2, "Many directions").
//
// The nodes are Chebyshev–Lobatto points in the polar angle of air, theta in [0, 90°]. The remainder is an
// analytic function of theta there: its Fourier order m goes as sin^m(theta) at normal incidence (an
// analytic function of the direction, not of mu or s alone) and as the Fresnel transmittance, linearly in
// cos(theta), at grazing, where it vanishes. Barycentric interpolation on these points converges
// geometrically for such a function and has no Runge oscillation.
#pragma once

#include <vector>

namespace nacre::fast {

class PolarNodes {
 public:
  // n >= 2 nodes, theta_[0] = 0 (normal) ... theta_[n - 1] = pi / 2 (grazing).
  explicit PolarNodes(int n);
  int size() const { return static_cast<int>(theta_.size()); }
  double theta(int j) const { return theta_[j]; }
  // Interpolation weights at theta (radians, clamped to [0, pi / 2]): value(theta) = sum_j w[j] value_j;
  // they sum to 1, and at a node they are that node's indicator.
  void Weights(double theta, double* w) const;

 private:
  std::vector<double> theta_, bary_;
};

}  // namespace nacre::fast
