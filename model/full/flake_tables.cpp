#include "model/full/flake_tables.h"

#include <cmath>

#include "base/geometry.h"
#include "model/optics/scattering.h"

namespace nacre::full {

StatusOr<FlakeTables> FlakeTables::Create(const Flake& flake, const Binder& binder,
                                          const std::vector<double>& wavelengths_nm) {
  FlakeTables t;
  if (!(flake.thickness_um > 0)) return Status::Error("thickness_um must be > 0");
  if (!(flake.diameter_um > 0)) return Status::Error("diameter_um must be > 0");
  if (!(flake.orientation_sigma_deg >= 0 && flake.orientation_sigma_deg < 90)) {
    return Status::Error("orientation_sigma_deg must be in [0, 90)");
  }
  t.c_per_um_ = flake.AreaConcentrationPerUm();
  t.radius_um_ = 0.5 * flake.diameter_um;
  t.sigma_rad_ = Radians(flake.orientation_sigma_deg);

  // Orientation: pdf of theta proportional to exp(-theta^2 / 2 sigma^2) sin(theta) on [0, theta_max].
  if (t.sigma_rad_ > 0) {
    const double theta_max = FlakeOrientationCutoff(t.sigma_rad_);
    const int n = 2048;
    t.theta_nodes_.resize(n + 1);
    t.cdf_.resize(n + 1);
    double acc = 0, prev = 0;
    for (int i = 0; i <= n; ++i) {
      const double th = theta_max * i / n;
      const double p = FlakeOrientationShape(th, t.sigma_rad_) * std::sin(th);
      if (i > 0) acc += 0.5 * (p + prev) * (theta_max / n);
      prev = p;
      t.theta_nodes_[i] = th;
      t.cdf_[i] = acc;
    }
    for (double& c : t.cdf_) c /= acc;
    t.d_norm_ = 1 / (2 * kPi * acc);
  }

  NACRE_ASSIGN_OR_RETURN(auto optics, FlakeOptics::Create(flake, binder));
  NACRE_ASSIGN_OR_RETURN(auto grid, WavelengthGrid::FromValues(wavelengths_nm));
  t.table_ = FlakeOpticsTable::Build(optics, grid);
  return t;
}

double FlakeTables::D(double theta_h) const {
  if (sigma_rad_ <= 0) return 0;
  return d_norm_ * FlakeOrientationShape(theta_h, sigma_rad_);
}

double FlakeTables::SampleTheta(double u) const {
  if (sigma_rad_ <= 0) return 0;
  const auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
  if (it == cdf_.begin()) return 0;
  if (it == cdf_.end()) return theta_nodes_.back();
  const size_t i = static_cast<size_t>(it - cdf_.begin());
  const double c0 = cdf_[i - 1], c1 = cdf_[i];
  const double f = c1 > c0 ? (u - c0) / (c1 - c0) : 0;
  return theta_nodes_[i - 1] + f * (theta_nodes_[i] - theta_nodes_[i - 1]);
}

void FlakeTables::BuildImplicitExtinction(int n_wavelengths) {
  const size_t nw = static_cast<size_t>(n_wavelengths);
  sigma_per_c_.assign(nw * kSigmaMuNodes, 0);
  std::vector<double> acc(nw);
  for (int i = 0; i < kSigmaMuNodes; ++i) {
    const double mu = static_cast<double>(i) / (kSigmaMuNodes - 1);
    const Vector3 w(std::sqrt(std::max(0.0, 1 - mu * mu)), 0, mu);
    std::fill(acc.begin(), acc.end(), 0.0);
    if (sigma_rad_ <= 0) {
      for (size_t l = 0; l < nw; ++l) acc[l] = mu * (1 - T(static_cast<int>(l), mu));
    } else {
      // Midpoint rule over theta in [0, theta_max] and phi in [0, pi] (the integrand is even in phi).
      const double theta_max = FlakeOrientationCutoff(sigma_rad_);
      const int nt = 96, np = 48;
      for (int a = 0; a < nt; ++a) {
        const double th = theta_max * (a + 0.5) / nt;
        const double wt = D(th) * std::sin(th) * (theta_max / nt) * (2 * kPi / (2 * np)) * 2;
        for (int b = 0; b < np; ++b) {
          const double ph = kPi * (b + 0.5) / np;
          const double c = std::abs(w.dot(DirectionFromAngles(th, ph)));
          for (size_t l = 0; l < nw; ++l) acc[l] += wt * c * (1 - T(static_cast<int>(l), c));
        }
      }
    }
    for (size_t l = 0; l < nw; ++l) sigma_per_c_[l * kSigmaMuNodes + i] = acc[l];
  }
}

double FlakeTables::ExtinctionPerC(int l, double abs_mu) const {
  const double x = std::clamp(abs_mu, 0.0, 1.0) * (kSigmaMuNodes - 1);
  const int i = std::min(static_cast<int>(x), kSigmaMuNodes - 2);
  const double f = x - i;
  const double* row = &sigma_per_c_[static_cast<size_t>(l) * kSigmaMuNodes];
  return row[i] + f * (row[i + 1] - row[i]);
}

}  // namespace nacre::full
