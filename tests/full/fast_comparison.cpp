#include "tests/full/fast_comparison.h"

#include <memory>
#include <utility>

#include "model/core/aperture.h"
#include "model/fast/fast_model.h"

namespace nacre::testing {

Paint SweepPaint(const std::string& type, double pvc, double diameter_um, double sigma_deg,
                 double thickness_um) {
  Paint p;
  p.name = type;
  Layer l;
  l.name = "flake layer";
  l.thickness_um = thickness_um;
  l.binder.cauchy_a = 1.5;
  Flake f;
  f.name = type;
  f.pvc = pvc;
  f.diameter_um = diameter_um;
  f.orientation_sigma_deg = sigma_deg;
  if (type == "metallic") {
    f.kind = FlakeKind::kMirror;
    f.material = "Al";
    f.thickness_um = 0.3;
  } else {
    f.kind = FlakeKind::kInterference;
    f.stack = {{"TiO2_rutile", 60}, {"mica", 300}, {"TiO2_rutile", 60}};
    f.thickness_um = 0.42;
  }
  l.flakes.push_back(f);
  p.layers.push_back(l);
  p.substrate.kind = SubstrateKind::kLambertian;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(0.3);
  return p;
}

StatusOr<std::vector<double>> FastOverCone(const Paint& paint, const std::vector<double>& wl,
                                           std::span<const SpectralBrdf::Query> q, double cone_deg, int rings,
                                           int threads, bool correlated_paths) {
  fast::FastModelOptions fo;
  fo.correlated_paths = correlated_paths;
  auto grid = WavelengthGrid::FromValues(wl);
  if (!grid.ok()) return grid.status();
  fo.wavelengths = *grid;
  fo.threads = threads;
  auto fm = fast::MakeFastModel(paint, fo);
  if (!fm.ok()) return fm.status();
  ApertureOptions ao;
  ao.source_half_angle_deg = 0;
  ao.detector_half_angle_deg = cone_deg;
  ao.rings = rings;
  const ApertureAveragedBrdf cone(std::shared_ptr<const SpectralBrdf>(std::move(fm).value()), ao);
  std::vector<double> f(q.size() * wl.size());
  cone.EvalBatch(q, f, {});
  return f;
}

}  // namespace nacre::testing
