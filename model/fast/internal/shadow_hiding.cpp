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

// Gauss nodes on each of the two pieces of the depth integral before the last blocker saturates
// (CorrelatedPathIntegral), and the e-folds of the integrand the first piece covers.
constexpr int kDepthNodes = 6;
constexpr double kFirstPieceDecays = 4;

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

double CorrelatedPathIntegral(double K, double z0, double h, double d,
                              std::span<const SharedBlockers> blockers) {
  double z_sat = 0;  // below z0: where the last blocker type saturates
  bool any = false;
  for (const SharedBlockers& b : blockers) {
    if (!(b.b > 0) || !(b.diameter_um > 0)) continue;
    any = true;
    z_sat = std::max(z_sat, d > 0 ? b.diameter_um / d - z0 : std::numeric_limits<double>::infinity());
  }
  if (!any) return PathIntegral(K, h);
  auto E = [&](double z) {  // the shared part's exponent at depth z below the top of the layer
    double e = 0;
    for (const SharedBlockers& b : blockers)
      if (b.b > 0 && b.diameter_um > 0) e += b.b * SharedDepth(z, d, b.diameter_um);
    return e;
  };
  auto slope = [&](double z) {  // E'(z)
    double e = 0;
    for (const SharedBlockers& b : blockers)
      if (b.b > 0 && b.diameter_um > 0) e += b.b * (d > 0 ? OverlapFraction(z * d / b.diameter_um) : 1.0);
    return e;
  };
  const double e0 = E(z0);
  const double zs = std::clamp(z_sat, 0.0, h);
  // [0, zs] in two pieces, the first over about kFirstPieceDecays e-folds of the integrand: on each, Gauss
  // nodes in the variable that makes exp(-k z) uniform for k the integrand's decay rate at its start, so
  // that what is left varies slowly (the shared part's curvature) and the nodes sit where the light is.
  double sum = 0;
  if (zs > 0) {
    const double k_top = std::max(0.0, K - slope(z0));
    const double split = k_top > 0 ? std::min(zs, kFirstPieceDecays / k_top) : zs;
    const Nodes& n = DepthNodes();
    for (int piece = 0; piece < 2; ++piece) {
      const double za = piece == 0 ? 0 : split, zb = piece == 0 ? split : zs;
      if (!(zb > za)) continue;
      const double k = std::max(0.0, K - slope(z0 + za));
      const double len = zb - za;
      const double span = -std::expm1(-k * len);  // 1 - exp(-k len)
      const double W = PathIntegral(k, len);
      double acc = 0;
      for (int j = 0; j < kDepthNodes; ++j) {
        const double dz = k * len > 1e-9 ? -std::log1p(-n.t[j] * span) / k : n.t[j] * len;
        const double z = za + dz;
        acc += n.w[j] * std::exp(E(z0 + z) - e0 - K * z + k * dz);
      }
      sum += W * acc;
    }
  }
  if (zs < h) sum += std::exp(E(z0 + zs) - e0 - K * zs) * PathIntegral(K, h - zs);
  return std::exp(e0) * sum;
}

double SharedDiameter(double mean_um, double sigma_um) {
  const double m2 = mean_um * mean_um + sigma_um * sigma_um;
  return m2 > 0 ? (mean_um * mean_um * mean_um + 3 * mean_um * sigma_um * sigma_um) / m2 : 0;
}

}  // namespace nacre::fast
