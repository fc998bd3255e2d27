#include "tests/full/test_paints.h"

namespace nacre::testing {

Paint PigmentSlab(double n, double d_um, double sigma_s, double sigma_a, double g, SubstrateKind substrate,
                  double albedo) {
  Paint p;
  p.name = "test";
  Layer l;
  l.name = "layer";
  l.thickness_um = d_um;
  l.binder.cauchy_a = n;
  if (sigma_s > 0 || sigma_a > 0) {
    Pigment pig;
    pig.name = "pigment";
    pig.pvc = 1;
    pig.g = g;
    pig.scattering_per_um = PiecewiseLinearSpectrum::Constant(sigma_s);
    pig.absorption_per_um = PiecewiseLinearSpectrum::Constant(sigma_a);
    l.pigments.push_back(pig);
  }
  p.layers.push_back(l);
  p.substrate.kind = substrate;
  p.substrate.albedo = PiecewiseLinearSpectrum::Constant(albedo);
  return p;
}

void AddMirrorFlake(Paint* paint, double pvc, double diameter_um, double thickness_um, double sigma_deg,
                    double reflectance) {
  Flake f;
  f.name = "flake";
  f.kind = FlakeKind::kMirror;
  f.pvc = pvc;
  f.diameter_um = diameter_um;
  f.thickness_um = thickness_um;
  f.orientation_sigma_deg = sigma_deg;
  f.reflectance = PiecewiseLinearSpectrum::Constant(reflectance);
  paint->layers[0].flakes.push_back(f);
}

void AddPearlFlake(Paint* paint, double pvc, double diameter_um, double sigma_deg) {
  Flake f;
  f.name = "pearl";
  f.kind = FlakeKind::kInterference;
  f.pvc = pvc;
  f.diameter_um = diameter_um;
  f.thickness_um = 0.42;
  f.orientation_sigma_deg = sigma_deg;
  f.stack = {{"TiO2_rutile", 60}, {"mica", 300}, {"TiO2_rutile", 60}};
  paint->layers[0].flakes.push_back(f);
}

}  // namespace nacre::testing
