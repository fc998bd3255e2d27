// What the programs and tests that compare the fast model with the Monte Carlo share: the accuracy
// sweep's paint, and the fast model averaged over the Monte Carlo's detector cone.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "base/status.h"
#include "model/core/brdf.h"
#include "model/paint/paint.h"

namespace nacre::testing {

// One flake layer of thickness_um (binder n = 1.5, no pigment) over a grey Lambertian primer (albedo 0.3).
// type "metallic": aluminium mirror flakes, t = 0.3 um; otherwise ("pearl") TiO2 / mica / TiO2
// 60 / 300 / 60 nm interference flakes, t = 0.42 um.
Paint SweepPaint(const std::string& type, double pvc, double diameter_um, double sigma_deg,
                 double thickness_um);

// The fast model of `paint` on the wavelengths wl, averaged over a detector cone of half-angle cone_deg
// (ApertureAveragedBrdf with `rings` rings, no source cone), at every query: f[q * wl.size() + l], the
// quantity the Monte Carlo's cone estimate is compared with. correlated_paths: the fast model's shadow
// hiding (FastModelOptions::correlated_paths), on against the full model, off against the implicit one,
// whose paths are independent.
StatusOr<std::vector<double>> FastOverCone(const Paint& paint, const std::vector<double>& wl,
                                           std::span<const SpectralBrdf::Query> q, double cone_deg, int rings,
                                           int threads, bool correlated_paths);

}  // namespace nacre::testing
