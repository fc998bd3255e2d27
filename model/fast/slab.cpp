#include "model/fast/slab.h"

#include <cmath>
#include <limits>

#include "model/fast/fast_model.h"

namespace nacre::fast {

StatusOr<SlabResult> SolveSlab(const SlabSpec& spec) {
  if (!(spec.albedo >= 0 && spec.albedo <= 1)) return Status::Error("albedo: must be in [0, 1]");
  if (!(spec.optical_depth > 0)) return Status::Error("optical depth: must be > 0 or inf");
  if (!(spec.g > -1 && spec.g < 1)) return Status::Error("g: must be in (-1, 1)");
  if (!(spec.n >= 1 && spec.n <= 4)) return Status::Error("n: must be in [1, 4]");
  if (spec.n_slide != 0 && !(spec.n_slide >= 1 && spec.n_slide <= 4))
    return Status::Error("slide: index must be in [1, 4]");
  if (!(spec.mu0 > 0 && spec.mu0 <= 1)) return Status::Error("mu0: must be in (0, 1]");
  if (spec.quadrature < 2 || spec.quadrature > 256) return Status::Error("quadrature: must be in [2, 256]");

  Paint paint;
  Layer slide;
  slide.thickness_um = 1;
  slide.binder.cauchy_a = spec.n_slide;
  Layer slab;
  slab.thickness_um = spec.optical_depth;
  slab.binder.cauchy_a = spec.n;
  Pigment p;
  p.pvc = 1;
  p.g = spec.g;
  p.absorption_per_um = PiecewiseLinearSpectrum::Constant(1 - spec.albedo);
  p.scattering_per_um = PiecewiseLinearSpectrum::Constant(spec.albedo);
  slab.pigments.push_back(p);
  if (spec.n_slide != 0) paint.layers.push_back(slide);
  paint.layers.push_back(slab);
  if (spec.n_slide != 0 && !std::isinf(spec.optical_depth)) paint.layers.push_back(slide);
  paint.substrate.kind = SubstrateKind::kTransparent;
  paint.substrate.n = 1;

  FastModelOptions opt;
  const bool mismatched = spec.n != 1 || (spec.n_slide != 0 && spec.n_slide != 1);
  opt.escape_nodes = mismatched ? (spec.quadrature + 1) / 2 : spec.quadrature;
  opt.trapped_nodes = std::max(1, spec.quadrature / 2);
  opt.sublayer_optical_depth = 1.0 / 4096;
  opt.azimuth_samples = 512;
  opt.wavelengths = WavelengthGrid::Uniform(550, 550, 1);
  auto model = FastModel::Create(paint, opt);
  if (!model.ok()) return model.status();
  const FastTotals t = (*model)->Totals(std::acos(spec.mu0));
  SlabResult r;
  r.ur1 = t.r_sci[0];
  r.ut1 = t.t[0];
  r.uru = t.rd_sci[0];
  r.utu = t.td[0];
  return r;
}

}  // namespace nacre::fast
