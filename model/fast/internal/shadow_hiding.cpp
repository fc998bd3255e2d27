#include "model/fast/internal/shadow_hiding.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "model/fast/path_integrals.h"
#include "model/fast/quadrature.h"

namespace nacre::fast {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Nodes of the depth integral before the last blocker saturates (Gauss-Legendre in the variable that
// makes exp(-K' z) uniform). 16 keep it within 1e-6 of an adaptive reference on the extreme cases of
// shadow_hiding_test.
constexpr int kDepthNodes = 16;

struct Nodes {
  std::vector<double> t, w;
  Nodes() { GaussLegendre(kDepthNodes, 0, 1, &t, &w); }
};
const Nodes& DepthNodes() {
  static const Nodes nodes;
  return nodes;
}

// A_cap(x D) / A, x = s / D in [0, 1].
double OverlapFraction(double x) {
  if (x >= 1) return 0;
  return (2 / kPi) * (std::acos(x) - x * std::sqrt(1 - x * x));
}

}  // namespace

double SharedDepth(double z, double d, double diameter_um) {
  if (!(z > 0)) return 0;
  if (!(diameter_um > 0)) return 0;
  const double x = z * d / diameter_um;
  if (x < 1e-3) return z * (1 - (2 / kPi) * x + x * x * x / (6 * kPi));  // series of g below, no 0 / 0
  if (x >= 1) return 4 * diameter_um / (3 * kPi * d);
  // S = (4 D / (pi d)) g(x), g(x) = int_0^x A_cap(y D) / D^2 dy
  //   = (x acos x - sqrt(1 - x^2) + 1) / 2 - (1 - (1 - x^2)^(3/2)) / 6.
  const double r = std::sqrt(1 - x * x);
  const double g = 0.5 * (x * std::acos(x) - r + 1) - (1 - r * r * r) / 6;
  return 4 * diameter_um / (kPi * d) * g;
}

double SharedDepthFrom(double s0, double h, double d, double diameter_um) {
  if (!(h > 0) || !(diameter_um > 0) || s0 >= diameter_um) return 0;
  if (!(d > 0)) return h * OverlapFraction(s0 / diameter_um);
  const double z0 = s0 / d;
  return SharedDepth(z0 + h, d, diameter_um) - SharedDepth(z0, d, diameter_um);
}

double CorrelatedPathIntegral(double K, double z0, double h, double d, std::span<const SharedBlockers> blockers) {
  double slope = 0;  // E'(z0)
  double z_sat = 0;  // below z0: where the last blocker type saturates
  bool any = false;
  for (const SharedBlockers& b : blockers) {
    if (!(b.b > 0) || !(b.diameter_um > 0)) continue;
    any = true;
    slope += b.b * (d > 0 ? OverlapFraction(z0 * d / b.diameter_um) : 1.0);
    z_sat = std::max(z_sat, d > 0 ? b.diameter_um / d - z0 : std::numeric_limits<double>::infinity());
  }
  if (!any) return PathIntegral(K, h);
  auto E = [&](double z) {
    double e = 0;
    for (const SharedBlockers& b : blockers)
      if (b.b > 0 && b.diameter_um > 0) e += b.b * SharedDepth(z, d, b.diameter_um);
    return e;
  };
  const double e0 = E(z0);
  const double kp = std::max(0.0, K - slope);  // the decay rate at the top of the sublayer
  const double zs = std::clamp(z_sat, 0.0, h);
  double sum = 0;
  if (zs > 0) {
    // z(t) = -log(1 - t (1 - exp(-K' zs))) / K': exp(-K' z) dz = W dt.
    const double span = -std::expm1(-kp * zs);  // 1 - exp(-K' zs)
    const double W = PathIntegral(kp, zs);
    const Nodes& n = DepthNodes();
    double acc = 0;
    for (int j = 0; j < kDepthNodes; ++j) {
      const double z = kp * zs > 1e-9 ? -std::log1p(-n.t[j] * span) / kp : n.t[j] * zs;
      acc += n.w[j] * std::exp(E(z0 + z) - e0 - (K - kp) * z);
    }
    sum += W * acc;
  }
  if (zs < h) sum += std::exp(E(z0 + zs) - e0 - K * zs) * PathIntegral(K, h - zs);
  return std::exp(e0) * sum;
}

double SharedDiameter(double mean_um, double sigma_um) {
  const double m2 = mean_um * mean_um + sigma_um * sigma_um;
  return m2 > 0 ? (mean_um * mean_um * mean_um + 3 * mean_um * sigma_um * sigma_um) / m2 : 0;
}

}  // namespace nacre::fast
