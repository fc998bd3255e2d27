// The fast model as a fit uses it: one grid and one set of Fourier order counts for every composition the
// solver tries (fast::FixedGridFor), so that the model is smooth in the parameters, fixed first at the
// start composition and then, through FitOptions::refresh, at each solution whose discretisation differs
// from the one in use, until it stops moving (docs/fit.md, "The model's discretisation follows the
// solution"). Header-only: model/fit links the fast model when it is built, and only its users include this.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include "base/geometry.h"
#include "model/fast/fast_model.h"
#include "model/fit/fitter.h"
#include "model/paint/paint.h"

namespace nacre {

struct FastFitModel {
  ModelFactory factory;  // fixed at the start composition
  ModelRefresh refresh;  // for FitOptions::refresh
};

// The fast model with options `o`, for any composition.
inline ModelFactory FastFactoryWith(const fast::FastModelOptions& o) {
  return [o](const Paint& p) { return fast::MakeFastModel(p, o); };
}

// The fast model with the discretisation fast::FixedGridFor gives at `grid_paint` and `geometries`,
// for any composition.
inline ModelFactory FastFactoryFixedAt(const fast::FastModelOptions& base, const Paint& grid_paint,
                                       std::span<const Geometry> geometries = {}) {
  return FastFactoryWith(fast::FixedGridFor(grid_paint, base, geometries));
}

// `base`: the fast model's options before fixing (quadrature, tolerance, wavelengths, threads);
// `geometries`: those of the data (none: the Fourier orders stay adaptive).
inline FastFitModel MakeFastFitModel(const fast::FastModelOptions& base, const Paint& start,
                                     std::span<const Geometry> geometries) {
  FastFitModel fit;
  // The options in use, shared by the refresh's copies: a refresh that returns a factory has made it
  // the one in use (the Fitter takes every factory it returns).
  auto in_use = std::make_shared<fast::FastModelOptions>(fast::FixedGridFor(start, base, geometries));
  fit.factory = FastFactoryWith(*in_use);
  fit.refresh = [base, in_use, g = std::vector<Geometry>(geometries.begin(), geometries.end())](
                    const Paint& solution) -> ModelFactory {
    fast::FastModelOptions here = fast::FixedGridFor(solution, base, g);
    if (fast::SameDiscretisation(here, *in_use)) return {};
    *in_use = here;
    return FastFactoryWith(here);
  };
  return fit;
}

}  // namespace nacre
