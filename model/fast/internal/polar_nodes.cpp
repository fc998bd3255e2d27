#include "model/fast/internal/polar_nodes.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "base/geometry.h"

namespace nacre::fast {

PolarNodes::PolarNodes(int n) {
  NACRE_CHECK(n >= 2);
  theta_.resize(n);
  bary_.resize(n);
  for (int j = 0; j < n; ++j) {
    const double a = kPi * (2 * j + 1) / (2 * n);
    theta_[j] = 0.25 * kPi * (1 - std::cos(a));
    // Barycentric weights of the Chebyshev points of the first kind (an affine map does not change them).
    bary_[j] = ((j % 2) ? -1.0 : 1.0) * std::sin(a);
  }
}

void PolarNodes::Weights(double theta, double* w) const {
  const int n = size();
  theta = std::clamp(theta, 0.0, 0.5 * kPi);
  double sum = 0;
  for (int j = 0; j < n; ++j) {
    const double d = theta - theta_[j];
    if (d == 0) {
      std::fill(w, w + n, 0.0);
      w[j] = 1;
      return;
    }
    w[j] = bary_[j] / d;
    sum += w[j];
  }
  for (int j = 0; j < n; ++j) w[j] /= sum;
}

}  // namespace nacre::fast
