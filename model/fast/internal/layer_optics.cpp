#include "model/fast/internal/layer_optics.h"

#include "model/fast/quadrature.h"
#include "model/optics/materials.h"

namespace nacre::fast {

Orientation MakeOrientation(double sigma_rad) {
  Orientation o;
  o.sigma = sigma_rad;
  o.inv_two_sigma2 = 1 / (2 * sigma_rad * sigma_rad);
  o.theta_max = FlakeOrientationCutoff(sigma_rad);
  o.cos_theta_max = std::cos(o.theta_max) * (1 - 1e-12);
  GaussLegendre(kThetaNodes, 0, o.theta_max, &o.x, &o.w);
  double z = 0;
  for (int q = 0; q < kThetaNodes; ++q)
    z += o.w[q] * std::exp(-o.x[q] * o.x[q] * o.inv_two_sigma2) * std::sin(o.x[q]);
  o.inv_norm = 1 / ((2 * kPi) * z);
  return o;
}

void ProjectedCosineWeights(const Orientation& o, double mu, double* h_out) {
  std::fill(h_out, h_out + kCosBins, 0.0);
  const std::vector<double>& x = o.x;
  const std::vector<double>& w = o.w;
  const double sin_p = std::sqrt(std::max(0.0, 1 - mu * mu));
  const double dphi = kPi / kPhiNodes;
  for (int q = 0; q < kThetaNodes; ++q) {
    const double st = std::sin(x[q]), ct = std::cos(x[q]);
    const double wq = w[q] * std::exp(-x[q] * x[q] * o.inv_two_sigma2) * o.inv_norm * st * 2 * dphi;
    for (int k = 0; k < kPhiNodes; ++k) {
      const double ph = (k + 0.5) * dphi;
      const double c = std::abs(sin_p * st * std::cos(ph) + mu * ct);
      const double xb = std::min(1.0, c) * (kCosBins - 1);
      const int b = std::min(static_cast<int>(xb), kCosBins - 2);
      const double f = xb - b;
      h_out[b] += wq * c * (1 - f);
      h_out[b + 1] += wq * c * f;
    }
  }
}

Status CheckFlake(const Flake& flake, const std::string& where) {
  if (!(flake.thickness_um > 0)) return Status::Error(where + ".thickness_um: must be > 0");
  if (!(flake.pvc >= 0 && flake.pvc < 1)) return Status::Error(where + ".pvc: must be in [0, 1)");
  if (!(flake.orientation_sigma_deg > 0 && flake.orientation_sigma_deg <= 90))
    return Status::Error(where + ".orientation_sigma_deg: must be in (0, 90]");
  if (flake.kind == FlakeKind::kMirror) {
    if (flake.reflectance) {
      if (flake.reflectance->MinValue() < 0 || flake.reflectance->MaxValue() > 1)
        return Status::Error(where + ".reflectance: values must lie in [0, 1]");
      return Status::Ok();
    }
    if (FindMaterial(flake.material) == nullptr)
      return Status::Error(where + ".material: unknown material \"" + flake.material + "\"");
    return Status::Ok();
  }
  if (flake.stack.empty()) return Status::Error(where + ".stack: an interference flake needs films");
  for (size_t i = 0; i < flake.stack.size(); ++i) {
    if (FindMaterial(flake.stack[i].material) == nullptr)
      return Status::Error(where + ".stack[" + std::to_string(i) + "].material: unknown material \"" +
                           flake.stack[i].material + "\"");
    if (!(flake.stack[i].thickness_nm >= 0))
      return Status::Error(where + ".stack[" + std::to_string(i) + "].thickness_nm: must be >= 0");
  }
  return Status::Ok();
}

FlakeTable MakeFlakeTable(const FlakeOptics& optics, double lambda_nm) {
  FlakeTable t;
  for (int b = 0; b < kCosBins; ++b) {
    const FlakeRT rt = optics.Evaluate(lambda_nm, static_cast<double>(b) / (kCosBins - 1));
    t.R[b] = std::clamp(rt.R, 0.0, 1.0);
    t.T[b] = std::clamp(rt.T, 0.0, 1.0 - t.R[b]);
  }
  return t;
}

}  // namespace nacre::fast
