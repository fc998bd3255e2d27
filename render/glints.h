// The paint's glints in a rendered image (nacre render --sparkle; docs/render.md "Sparkle"). Each camera
// ray's painted hit (a SurfaceRecord of the ray map) sees the flakes of model/sparkle's FlakeField that lie
// in its pixel's footprint on the surface, and each flake mirrors the light of one direction: the
// environment's texel there and the sun's disc when the flake's reflected ray falls into it. A pixel with
// explicit glints is then
//   base + sum over its light samples of (f - f_S)(wi, wo) w + sum over its flakes of c w_flake(λ) L(wr),
// f the paint model's BRDF, f_S the glints' expected BRDF (FlakeField::ExpectedBrdf), w_flake the flake's
// GlintWeight and c the part of the footprint it covers; averaged over many flakes the last sum is the
// f_S that the first one leaves out (model/sparkle/texture_camera.h uses the same split).
//
// The flakes lie in the plane of the records' triplanar surface coordinates, in which a surface element of
// area A has area A |n . axis|: there are that many times fewer flakes in a footprint than on the surface,
// and each one counts 1 / |n . axis| times (exact on average; the glints are a little sparser and brighter
// where the surface is oblique to all three axes, and the pattern changes at the seams between two axes).
// A pixel whose footprint would hold more than GlintOptions::max_flakes_per_pixel flakes is shaded
// smoothly (f): at that distance the glints of the environment average out below a pixel. Those of the
// sun do not (a glint of one flake in a million still outshines the pixel), so such a pixel gets the
// sun's glints minus their expectation f_S E cos(theta): only the flakes whose normals face the sun are
// drawn (FlakeField::ForEachFlakeFacing: bins of normals a quarter of the sun's radius wide, in surface
// cells doubled from 250 µm until a footprint spans about 4 x 4), so that a pixel of millions of flakes
// costs a few hundred random streams. This follows the idea of Jakob et al. 2014 (count only the facets
// that can reach the light); unlike their hierarchy, the flakes of two cell sizes are not the same ones,
// so these glints stay put only while the footprint keeps its cell size (within a factor of 2 in area x 4).
// Light that a flake mirrors is not shadowed by other objects, except that the sun counts only where the
// hit sees it and the environment only where the hit's mirror direction is open (SurfaceRecord::flags).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "base/status.h"
#include "model/sparkle/flake_field.h"
#include "render/raymap.h"

namespace nacre::render {

struct GlintOptions {
  double max_flakes_per_pixel = 1024;
  // Beyond max_flakes_per_pixel (which bounds the cost: about 5 µs a flake), still the sun's glints
  // (ForEachFlakeFacing), less their expectation.
  bool sun_glints_beyond = true;
  int threads = 0;  // 0: all hardware threads
};

struct GlintStats {
  size_t explicit_pixels = 0;  // pixels shaded with their flakes
  size_t smooth_pixels =
      0;  // painted pixels with flakes whose footprint held too many (smooth, and the sun's glints)
  size_t flakes = 0, glints = 0;           // flakes met, and those that mirrored some light
  double median_flakes_per_footprint = 0;  // over the records of flaky paints
  double ms = 0;
};

struct GlintImage {
  std::vector<uint8_t> explicit_pixel;  // per pixel: 1 when its BRDF samples take f - f_S
  // Per pixel and wavelength of `nm`: the glints' light relative to D65 of 1 cd/m^2 (as Shade's spectral
  // sums before their D65 factor); 0 where there are none. In a pixel over the limit, the sun's glints less
  // their expectation (which may be negative).
  std::vector<float> q;
  GlintStats stats;
};

// slot_fields[s]: the flakes of the paint of slot s (null or empty: none); every field on the wavelengths
// nm. The glints are the same for a seed on any number of threads (each pixel is computed alone).
StatusOr<GlintImage> ComputeGlints(const RayMap& map, std::span<const sparkle::FlakeField* const> slot_fields,
                                   const std::vector<double>& nm, const GlintOptions& options);

}  // namespace nacre::render
