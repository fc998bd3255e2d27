// Internal to model/fast. The polar angles at which the fast model solves the smooth remainder of a batch
// with many directions, and the interpolation between them (docs/model.md section 2, "Many directions").
//
// The nodes are Chebyshev points (of the first kind: neither end is a node) in the polar angle of air,
// theta in [0, 90°]. The remainder is an analytic function of theta there: its Fourier order m goes as
// sin^m(theta) at normal incidence (an analytic function of the direction, not of mu or s alone) and, at
// grazing, as the Fresnel transmittance of the top (analytic in cos(theta)), or as the radiance of a
// medium without a top interface. Barycentric interpolation on these points converges geometrically for
// such a function on the whole interval, ends included, and has no Runge oscillation. Grazing itself is no
// node: a direction there has no extent in the air above the paint (mu = 0), nor inside a top layer of
// index 1.
#pragma once

#include <vector>

namespace nacre::fast {

class PolarNodes {
 public:
  // n >= 2 nodes, increasing, strictly inside (0, pi / 2).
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
