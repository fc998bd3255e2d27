// Reshading a ray map: the paints are evaluated at the ray map's direction entries only (through
// SpectralBrdf::EvalBatch, one batch per paint) and the image is their weighted sum, spectrally at the
// models' wavelengths, then in linear Rec.709 / sRGB RGB (D65 white).
//
// The light is the ray map's: K coefficients over K basis spectra B_k relative to D65 of 1 cd/m^2
// (render/light_spectra.h): for an RGB environment K = 3 and Glassner's (1989) linear upsampling, for a
// spectral one the basis made from its texels. Being linear, the basis commutes with the sums of light
// samples, so each entry folds into one 3 x K matrix.
//
// A pixel is its base light (K coefficients, folded by sum_lambda (T W)(lambda) B_k(lambda); an RGB base is
// its RGB) plus the sum over its samples of M(entry) w, M(entry)_{ck} = sum_lambda (T W)_c(lambda)
// x(lambda) B_k(lambda), W the CIE weights of Colorimetry (D65, 2°), T the XYZ -> linear sRGB map (white ->
// 1), x the BRDF f of the entry's directions (kBrdf) or the clear coat's Fresnel reflectance R_F(theta_o)
// (kMirror: the mirror reflection that the paint BRDF leaves out, docs/conventions.md). A perfect white
// diffuser under uniform radiance 1 reads 1 in every channel.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "base/status.h"
#include "model/core/brdf.h"
#include "render/glints.h"
#include "render/raymap.h"

namespace nacre::render {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;  // 3 per pixel, linear Rec.709 / sRGB primaries, D65 white, rows from the top
};

// Spectral radiance per pixel (--spectral): values[pixel * nm.size() + l] in W m^-2 sr^-1 nm^-1 at nm[l]
// (luminance 683 lm/W x sum L ybar = the RGB image's Y in cd/m^2).
struct SpectralImage {
  std::vector<double> nm;
  std::vector<float> values;
};

struct ShadeStats {
  size_t brdf_entries = 0, mirror_entries = 0, samples = 0;
  double eval_ms = 0;        // the paint models' evaluation (EvalBatch, SurfaceReflectance)
  double tables_ms = 0;      // the entries' 3 x K matrices
  double accumulate_ms = 0;  // the per-pixel sums
  // --sparkle: the glints, and the BRDF entries whose f - f_S was cut at 0 at some wavelength.
  GlintStats glints;
  size_t clamped_entries = 0;
};

// Glints (render/glints.h): the flakes of each slot's paint, null or empty for none.
struct SparkleShade {
  std::vector<const sparkle::FlakeField*> slot_fields;
  GlintOptions options;
};

// slot_models[s]: the paint of the ray map's slot s (several slots may share one model).
// `spectral`: when not null, also the spectral image (every model must then have the same wavelengths).
// `progress`: a line on stderr after each tenth of a large batch.
// `sparkle`: when not null, the glints too (the ray map must have its glint records, and every model the
// same wavelengths as the fields): in the pixels that show their flakes, the BRDF entries of flaky paints
// take f - f_S (cut at 0) and the flakes' light is added.
StatusOr<Image> Shade(const RayMap& map, std::span<const SpectralBrdf* const> slot_models, int threads,
                      ShadeStats* stats = nullptr, SpectralImage* spectral = nullptr, bool progress = false,
                      const SparkleShade* sparkle = nullptr);

// The paint file of each slot: the slot's own, or `paint` for every left-half / whole-object slot and
// `paint_b` for every right-half slot of a split sphere, where given.
std::vector<std::string> SlotPaints(const RayMap& map, const std::string& paint, const std::string& paint_b);

// OpenEXR, 32-bit float R, G, B, with the chromaticities attribute (Rec.709 primaries, D65 white) and
// whiteLuminance 1 (RGB (1, 1, 1) is 1 cd/m^2); with `spectral`, also its layers in the Spectral OpenEXR
// layout of Fichet, Pacanowski & Wilkie (2021, JCGT 10(3)): emissive channels "S0.<nm>nm" with a decimal
// comma and six decimals ("S0.550,000000nm"), spectralLayoutVersion "1.0", emissiveUnits
// "W.m^-2.sr^-1" (per nm, as the values are densities).
Status WriteExr(const Image& image, const std::string& path, const SpectralImage* spectral = nullptr);

// The PNG preview's tone map (docs/render.md): scale by 2^ev (auto: the log-average luminance, Reinhard
// et al. 2002's key, to 0.18), then Reinhard's global operator on the luminance, x / (1 + Y), clipped to
// [0, 1] and sRGB-encoded (IEC 61966-2-1). Returns 8-bit RGB.
std::vector<unsigned char> ToneMap(const Image& image, const double* ev, double* ev_used = nullptr);
Status WritePng(int width, int height, const std::vector<unsigned char>& rgb8, const std::string& path);
// The same PNG as bytes in memory (a web page's image).
StatusOr<std::string> EncodePng(int width, int height, const std::vector<unsigned char>& rgb8);

}  // namespace nacre::render
