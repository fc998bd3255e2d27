// The paint composition: the C++ form of a "nacre.paint/1" JSON document (docs/composition.md).
// ParsePaint() validates the document against the schema and physical ranges and resolves every spectrum
// (numbers, tables, library names, Kubelka–Munk coefficients) into PiecewiseLinearSpectrum, so that the
// models see only plain, checked data. Layers run from the air side down.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "base/status.h"
#include "model/spectra/spectrum.h"

namespace nacre {

// Binder index by Cauchy's formula n(λ) = a + b/λ² + c/λ⁴ with λ in µm; {"n": 1.5} gives a = 1.5.
struct Binder {
  double cauchy_a = 1.5;
  double cauchy_b_um2 = 0;
  double cauchy_c_um4 = 0;
  double density_kg_m3 = 1100;
  double n(double lambda_nm) const {
    const double l2 = (lambda_nm * 1e-3) * (lambda_nm * 1e-3);
    return cauchy_a + cauchy_b_um2 / l2 + cauchy_c_um4 / (l2 * l2);
  }
};

// Absorbing/scattering pigment, much smaller than the wavelength. Coefficients are per µm at pvc = 1
// and scale linearly with pvc; the phase function is Henyey–Greenstein with asymmetry g.
struct Pigment {
  std::string name;
  double pvc = 0;
  double g = 0;
  PiecewiseLinearSpectrum absorption_per_um;  // sigma_a at pvc = 1
  PiecewiseLinearSpectrum scattering_per_um;  // sigma_s at pvc = 1
  double density_kg_m3 = 0;
  bool density_is_default = false;  // true when the document gave none (kDefaultPigmentDensityKgM3)
};

// The density assumed for a pigment whose document gives none: typical of organic pigments.
inline constexpr double kDefaultPigmentDensityKgM3 = 1500;
// The density assumed for a mirror flake given only by a reflectance spectrum: aluminium's.
inline constexpr double kDefaultMirrorFlakeDensityKgM3 = 2700;

enum class FlakeKind { kMirror, kInterference };
const char* ToString(FlakeKind kind);  // "mirror", "interference" as in the document

struct Film {
  std::string material;  // a name in the materials library
  double thickness_nm = 0;
};

struct Flake {
  std::string name;
  FlakeKind kind = FlakeKind::kMirror;
  double pvc = 0;
  double thickness_um = 0;
  double diameter_um = 0;
  double diameter_sigma_um = 0;  // standard deviation of the diameter; 0 = all flakes the same size
  double orientation_sigma_deg = 0;
  // Mirror flakes: exactly one of material (a conductor or dielectric in the library) or reflectance.
  std::string material;
  std::optional<PiecewiseLinearSpectrum> reflectance;
  // Interference flakes: the films in order; the binder is on both sides.
  std::vector<Film> stack;
  // Given by the document, or from the material(s): a mirror flake's material; an interference flake's
  // films weighted by thickness, the rest of thickness_um (if any) at the binder's density.
  double density_kg_m3 = 0;
  bool density_is_default = false;  // reflectance-only mirror flake without a density
  double StackThicknessNm() const {
    double t = 0;
    for (const Film& f : stack) t += f.thickness_nm;
    return t;
  }
  // Area concentration c = pvc / thickness (one-sided flake area per unit volume), in µm^-1.
  double AreaConcentrationPerUm() const { return pvc / thickness_um; }
};

// Scales every concentration in the layer linearly from its top (air side) to its bottom.
struct DepthProfile {
  double pvc_scale_top = 1;
  double pvc_scale_bottom = 1;
  // The scale at relative depth s in [0, 1] (0 = top of the layer).
  double ScaleAt(double s) const { return pvc_scale_top + (pvc_scale_bottom - pvc_scale_top) * s; }
  bool IsUniform() const { return pvc_scale_top == pvc_scale_bottom; }
};

struct Layer {
  std::string name;
  double thickness_um = 0;
  Binder binder;
  std::vector<Pigment> pigments;
  std::vector<Flake> flakes;
  DepthProfile depth_profile;
  // Sum of every pigment's and flake's pvc (before the depth profile).
  double TotalPvc() const {
    double t = 0;
    for (const Pigment& p : pigments) t += p.pvc;
    for (const Flake& f : flakes) t += f.pvc;
    return t;
  }
};

enum class SubstrateKind { kLambertian, kBlack, kConductor, kTransparent };
const char* ToString(SubstrateKind kind);  // "lambertian", "black", "conductor", "transparent"

struct Substrate {
  SubstrateKind kind = SubstrateKind::kBlack;
  PiecewiseLinearSpectrum albedo;  // kLambertian
  std::string material;            // kConductor
  double n = 1.0;                  // kTransparent: index of the medium below
};

struct Paint {
  std::string name;
  std::vector<Layer> layers;  // from the air side down
  Substrate substrate;
};

// Parses and validates a "nacre.paint/1" document. Errors name the JSON path and the expected range, e.g.
// "layers[1].flakes[0].pvc: 1.7 is outside [0, 1)".
StatusOr<Paint> ParsePaint(std::string_view json_text);
// Reads a file and parses it; errors start with the file name.
StatusOr<Paint> LoadPaint(const std::string& path);
// The JSON Schema every document is validated against (data/schema/paint.schema.json, embedded).
std::string_view PaintSchemaJson();

// A number of a document that the schema types as a number, with the schema's bounds on it (the paint
// studio's sliders, docs/studio.md).
struct PaintNumberField {
  std::string path;                 // as the validator names it: "layers[1].pigments[0].pvc"
  std::vector<std::string> tokens;  // its keys and indices from the root
  double value = 0;
  std::optional<double> min, max;
  bool min_exclusive = false, max_exclusive = false;
};
// Every such number of a JSON document, in document order (the document need not be valid: the numbers
// the schema can place are listed). Fails when the text is not JSON.
StatusOr<std::vector<PaintNumberField>> PaintNumberFields(std::string_view json_text);

}  // namespace nacre
