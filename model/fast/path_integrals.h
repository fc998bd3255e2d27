// Depth integrals of exponentials through a homogeneous slab, written to stay accurate when the
// exponents are small, equal, or the slab is infinite. Shared by the thin start of the doubling and by
// the exact-in-depth slab solution (eigen_slab.h).
#pragma once

#include <cmath>
#include <limits>

namespace nacre::fast {

// -expm1(-x d) / x = int_0^d exp(-x z) dz, with its limits (d for x -> 0, 1/x for d = inf).
inline double PathIntegral(double x, double d) {
  if (std::isinf(d)) return x > 0 ? 1 / x : std::numeric_limits<double>::infinity();
  const double xd = x * d;
  if (std::abs(xd) < 1e-9) return d * (1 - 0.5 * xd);
  return -std::expm1(-xd) / x;
}

// int_0^d exp(-a z) exp(-b (d - z)) dz (0 for d = inf).
inline double CrossIntegral(double a, double b, double d) {
  if (std::isinf(d)) return 0;
  return a >= b ? std::exp(-b * d) * PathIntegral(a - b, d) : std::exp(-a * d) * PathIntegral(b - a, d);
}

}  // namespace nacre::fast
