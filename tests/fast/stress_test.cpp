// Numerical stability of the fast model over a fixed-seed sweep of extreme compositions: no NaN or Inf,
// no negative BRDF, and energy never above 1 + 1e-6, at incidences up to 89.9°.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "base/geometry.h"
#include "model/fast/fast_model.h"

namespace nacre::fast {
namespace {

Paint RandomExtremePaint(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  auto pick = [&](double p) { return u(rng) < p; };
  Paint paint;
  const int layers = 1 + static_cast<int>(u(rng) * 3.99);
  for (int L = 0; L < layers; ++L) {
    Layer l;
    l.thickness_um = std::pow(10.0, -2 + 6 * u(rng));  // 0.01 um .. 10 mm
    l.binder.cauchy_a = 1.0 + 1.5 * u(rng);
    if (pick(0.2)) l.binder.cauchy_b_um2 = 0.01 * u(rng);  // dispersive binder
    const int pigments = static_cast<int>(u(rng) * 2.99);
    for (int q = 0; q < pigments; ++q) {
      Pigment p;
      p.pvc = 0.5 * u(rng);
      p.g = -0.95 + 1.9 * u(rng);
      const double albedo = pick(0.2) ? 1.0 : (pick(0.2) ? 0.0 : u(rng));
      const double ext = std::pow(10.0, -2 + 4 * u(rng));
      p.absorption_per_um = PiecewiseLinearSpectrum::Constant(ext * (1 - albedo));
      p.scattering_per_um = PiecewiseLinearSpectrum::Constant(ext * albedo);
      l.pigments.push_back(p);
    }
    const int flakes = static_cast<int>(u(rng) * 2.99);
    for (int q = 0; q < flakes; ++q) {
      Flake f;
      f.pvc = 0.5 * u(rng);
      f.thickness_um = 0.05 + 2 * u(rng);
      f.diameter_um = 10;
      f.orientation_sigma_deg = 0.5 + 59.5 * u(rng);
      const double k = u(rng);
      if (k < 0.5) {
        f.kind = FlakeKind::kMirror;
        f.reflectance = PiecewiseLinearSpectrum::Constant(pick(0.3) ? 1.0 : u(rng));
      } else if (k < 0.7) {
        f.kind = FlakeKind::kMirror;
        f.material = "Al";
      } else {
        f.kind = FlakeKind::kInterference;
        f.stack = {{"TiO2_rutile", 20 + 150 * u(rng)},
                   {"mica", 100 + 400 * u(rng)},
                   {"TiO2_rutile", 20 + 150 * u(rng)}};
      }
      l.flakes.push_back(f);
    }
    if (pick(0.3)) {
      l.depth_profile.pvc_scale_top = 2 * u(rng);
      l.depth_profile.pvc_scale_bottom = 2 * u(rng);
    }
    paint.layers.push_back(l);
  }
  const double k = u(rng);
  if (k < 0.3) {
    paint.substrate.kind = SubstrateKind::kLambertian;
    paint.substrate.albedo = PiecewiseLinearSpectrum::Constant(pick(0.3) ? 1.0 : u(rng));
  } else if (k < 0.5) {
    paint.substrate.kind = SubstrateKind::kBlack;
  } else if (k < 0.7) {
    paint.substrate.kind = SubstrateKind::kConductor;
    paint.substrate.material = pick(0.5) ? "Al" : "Cu";
  } else {
    paint.substrate.kind = SubstrateKind::kTransparent;
    paint.substrate.n = 1.0 + 1.5 * u(rng);
  }
  return paint;
}

std::string Describe(const Paint& p) {
  std::ostringstream os;
  for (const Layer& l : p.layers) {
    os << "[d " << l.thickness_um << " n " << l.binder.cauchy_a << " b " << l.binder.cauchy_b_um2;
    for (const Pigment& q : l.pigments)
      os << " pig(pvc " << q.pvc << " g " << q.g << " a " << q.absorption_per_um(550) << " s "
         << q.scattering_per_um(550) << ")";
    for (const Flake& f : l.flakes)
      os << " flake(" << ToString(f.kind) << " pvc " << f.pvc << " t " << f.thickness_um << " sigma "
         << f.orientation_sigma_deg << ")";
    os << " profile " << l.depth_profile.pvc_scale_top << ".." << l.depth_profile.pvc_scale_bottom << "] ";
  }
  os << "substrate " << ToString(p.substrate.kind) << " n " << p.substrate.n;
  return os.str();
}

TEST(FastStressTest, ThousandExtremeCompositions) {
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> u(0, 1);
  FastModelOptions o;
  o.escape_nodes = 4;
  o.trapped_nodes = 2;
  o.max_fourier_orders = 6;
  o.azimuth_samples = 32;
  o.profile_sublayers = 3;
  // The sweep is about the numerics on a given grid; narrow lobes would otherwise refine it to 40 nodes.
  o.refine_for_narrow_lobes = false;
  o.wavelengths = WavelengthGrid::Uniform(450, 650, 200);
  int failures = 0;
  double worst_energy = 0;
  for (int c = 0; c < 1000; ++c) {
    const Paint p = RandomExtremePaint(rng);
    auto m = FastModel::Create(p, o);
    ASSERT_TRUE(m.ok()) << "composition " << c << ": " << m.status().message();
    const double ti = u(rng) < 0.1 ? 89.9 : 89.9 * u(rng), to = 89.9 * u(rng);
    const Vector3 wi = DirectionFromDeg({ti, 0}), wo = DirectionFromDeg({to, 360 * u(rng)});
    const std::vector<double> f = (*m)->EvalSpectrum(wi, wo);
    const FastTotals t = (*m)->Totals(Radians(ti));
    for (size_t l = 0; l < f.size(); ++l) {
      const bool bad = !std::isfinite(f[l]) || f[l] < 0 || !std::isfinite(t.r_sci[l]) ||
                       !std::isfinite(t.t[l]) || t.r_sci[l] + t.t[l] > 1 + 1e-6 ||
                       t.rd_sci[l] + t.td[l] > 1 + 1e-6 || t.r_sce[l] < -1e-9;
      worst_energy = std::max(worst_energy, t.r_sci[l] + t.t[l]);
      if (bad && failures++ < 10)
        ADD_FAILURE() << "composition " << c << " lambda " << l << ": f " << f[l] << " R " << t.r_sci[l]
                      << " T " << t.t[l] << " Rd " << t.rd_sci[l] << " Td " << t.td[l] << " theta_i " << ti
                      << "\n"
                      << Describe(p);
    }
  }
  EXPECT_EQ(failures, 0);
  std::cout << "largest R + T over the sweep: " << worst_energy << "\n";
}

}  // namespace
}  // namespace nacre::fast
