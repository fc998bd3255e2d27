// The formulation sheet: a paint as the lab makes it (the source paper's "save the composition in a form
// fit for manufacture"). Per layer, each component's volume fraction of the dry film, its volume and mass
// per litre of dry film and per litre of wet paint, and the wet film thickness for a volume-solids
// fraction. Definitions (docs/composition.md#formulation):
//   - concentrations are the layer's mean over depth: pvc × (pvc_scale_top + pvc_scale_bottom) / 2
//     (the depth profile is linear);
//   - binder volume fraction = 1 − Σ mean pvc; the fractions of a layer sum to 1;
//   - per litre of dry film: volume = fraction × 1000 mL, mass = fraction × density (kg/m³ = g/L);
//   - per litre of wet paint at volume solids F: the dry quantities × F, plus (1 − F) × 1000 mL solvent;
//   - wet film thickness = dry thickness / F.
#pragma once

#include <string>
#include <vector>

#include "base/status.h"
#include "model/paint/paint.h"

namespace nacre {

enum class ComponentKind { kBinder, kPigment, kMirrorFlake, kInterferenceFlake };
const char* ToString(ComponentKind kind);  // "binder", "pigment", "mirror flake", "interference flake"

struct FormulationComponent {
  std::string name;
  ComponentKind kind = ComponentKind::kBinder;
  double volume_fraction = 0;  // of the dry film
  double mass_fraction = 0;    // of the dry film
  double density_kg_m3 = 0;
  bool density_is_default = false;
  double dry_volume_ml_per_l = 0;
  double dry_mass_g_per_l = 0;
  double wet_volume_ml_per_l = 0;
  double wet_mass_g_per_l = 0;
};

struct LayerFormulation {
  std::string name;
  double dry_thickness_um = 0;
  double wet_thickness_um = 0;
  double mean_pvc_scale = 1;     // depth-profile mean applied to every pvc
  double dry_density_kg_m3 = 0;  // of the dry film (= g per litre of dry film)
  double solvent_ml_per_l_wet = 0;
  std::vector<FormulationComponent> components;  // binder first, then pigments, then flakes
};

struct Formulation {
  std::string paint_name;
  double solids_fraction = 0;
  std::vector<LayerFormulation> layers;
};

inline constexpr double kDefaultSolidsFraction = 0.5;

// Fails unless 0 < solids_fraction <= 1.
StatusOr<Formulation> ComputeFormulation(const Paint& paint, double solids_fraction = kDefaultSolidsFraction);
// The sheet as text (a table per layer) and as JSON (docs/commands/formulation.md gives both formats).
std::string FormulationText(const Formulation& formulation);
std::string FormulationJson(const Formulation& formulation);

}  // namespace nacre
