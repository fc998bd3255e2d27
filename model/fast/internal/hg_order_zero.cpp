#include "model/fast/internal/hg_order_zero.h"

#include <cmath>

#include "base/geometry.h"
#include "model/optics/scattering.h"

namespace nacre::fast {

double CompleteEllipticE(double m, double one_minus_m) {
  // a_{n+1} = (a_n + b_n) / 2, b_{n+1} = sqrt(a_n b_n), c_{n+1} = (a_n - b_n) / 2 from a_0 = 1,
  // b_0 = sqrt(1 - m), c_0^2 = m: K = pi / (2 a_N) and E = K (1 - sum_n 2^(n-1) c_n^2).
  if (!(one_minus_m > 0)) return 1;
  double a = 1, b = std::sqrt(one_minus_m), sum = 0.5 * m, weight = 0.5;
  for (int it = 0; it < 40 && a - b > 1e-16 * a; ++it) {
    const double c = 0.5 * (a - b);
    const double a_next = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = a_next;
    weight *= 2;
    sum += weight * c * c;
  }
  return kPi / (2 * a) * (1 - sum);
}

double HenyeyGreensteinOrderZero(double g, double z, double r) {
  const double b = 2 * std::abs(g) * r;
  if (!(b > 0)) return HenyeyGreenstein(g, z);
  // a - b = (1 - |g|)^2 + 2 |g| (1 - r - sign(g) z), written so that it keeps its digits where the
  // scattering angle's range reaches 0 (a direction onto itself, g -> 1).
  const double ag = std::abs(g);
  const double a_minus_b = (1 - ag) * (1 - ag) + 2 * ag * (1 - r - std::copysign(1.0, g) * z);
  const double a_plus_b = a_minus_b + 2 * b;
  const double e = CompleteEllipticE(2 * b / a_plus_b, a_minus_b / a_plus_b);
  return (1 - g * g) * e / (2 * kPi * kPi * a_minus_b * std::sqrt(a_plus_b));
}

}  // namespace nacre::fast
