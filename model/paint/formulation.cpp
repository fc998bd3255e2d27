#include "model/paint/formulation.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

namespace nacre {

const char* ToString(ComponentKind kind) {
  switch (kind) {
    case ComponentKind::kBinder:
      return "binder";
    case ComponentKind::kPigment:
      return "pigment";
    case ComponentKind::kMirrorFlake:
      return "mirror flake";
    case ComponentKind::kInterferenceFlake:
      return "interference flake";
  }
  return "?";
}

StatusOr<Formulation> ComputeFormulation(const Paint& paint, double solids_fraction) {
  if (!(solids_fraction > 0 && solids_fraction <= 1)) {
    std::ostringstream os;
    os << "solids fraction " << solids_fraction << " is outside (0, 1]";
    return Status::Error(os.str());
  }
  Formulation f;
  f.paint_name = paint.name;
  f.solids_fraction = solids_fraction;
  for (const Layer& layer : paint.layers) {
    LayerFormulation lf;
    lf.name = layer.name;
    lf.dry_thickness_um = layer.thickness_um;
    lf.wet_thickness_um = layer.thickness_um / solids_fraction;
    lf.mean_pvc_scale = 0.5 * (layer.depth_profile.pvc_scale_top + layer.depth_profile.pvc_scale_bottom);
    lf.solvent_ml_per_l_wet = (1 - solids_fraction) * 1000;
    std::vector<FormulationComponent> parts;
    double solids = 0;
    for (const Pigment& p : layer.pigments) {
      FormulationComponent c;
      c.name = p.name;
      c.kind = ComponentKind::kPigment;
      c.volume_fraction = p.pvc * lf.mean_pvc_scale;
      c.density_kg_m3 = p.density_kg_m3;
      c.density_is_default = p.density_is_default;
      parts.push_back(c);
      solids += c.volume_fraction;
    }
    for (const Flake& fl : layer.flakes) {
      FormulationComponent c;
      c.name = fl.name;
      c.kind =
          fl.kind == FlakeKind::kMirror ? ComponentKind::kMirrorFlake : ComponentKind::kInterferenceFlake;
      c.volume_fraction = fl.pvc * lf.mean_pvc_scale;
      c.density_kg_m3 = fl.density_kg_m3;
      c.density_is_default = fl.density_is_default;
      parts.push_back(c);
      solids += c.volume_fraction;
    }
    FormulationComponent binder;
    binder.name = "binder";
    binder.kind = ComponentKind::kBinder;
    binder.volume_fraction = 1 - solids;
    binder.density_kg_m3 = layer.binder.density_kg_m3;
    lf.components.push_back(binder);
    lf.components.insert(lf.components.end(), parts.begin(), parts.end());
    double mass = 0;
    for (FormulationComponent& c : lf.components) {
      c.dry_volume_ml_per_l = c.volume_fraction * 1000;
      c.dry_mass_g_per_l = c.volume_fraction * c.density_kg_m3;
      c.wet_volume_ml_per_l = c.dry_volume_ml_per_l * solids_fraction;
      c.wet_mass_g_per_l = c.dry_mass_g_per_l * solids_fraction;
      mass += c.dry_mass_g_per_l;
    }
    lf.dry_density_kg_m3 = mass;
    for (FormulationComponent& c : lf.components) c.mass_fraction = mass > 0 ? c.dry_mass_g_per_l / mass : 0;
    f.layers.push_back(std::move(lf));
  }
  return f;
}

namespace {
std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}
}  // namespace

std::string FormulationText(const Formulation& f) {
  std::ostringstream out;
  out << "formulation of \"" << f.paint_name << "\" (volume solids " << Fmt("%.3g", f.solids_fraction)
      << "; dry film per litre, wet paint per litre at that solids)\n";
  bool any_default = false;
  for (size_t i = 0; i < f.layers.size(); ++i) {
    const LayerFormulation& l = f.layers[i];
    out << "\nlayer " << i + 1 << " \"" << l.name << "\": dry " << Fmt("%.4g", l.dry_thickness_um)
        << " um, wet " << Fmt("%.4g", l.wet_thickness_um) << " um; dry film density "
        << Fmt("%.1f", l.dry_density_kg_m3) << " kg/m3";
    if (l.mean_pvc_scale != 1) out << "; pvc x " << Fmt("%.4g", l.mean_pvc_scale) << " (depth-profile mean)";
    out << "\n";
    char line[256];
    std::snprintf(line, sizeof line, "  %-28s %-18s %10s %10s %9s %10s %10s %10s\n", "component", "kind",
                  "vol.frac", "mass.frac", "kg/m3", "mL/L dry", "g/L dry", "g/L wet");
    out << line;
    for (const FormulationComponent& c : l.components) {
      std::string name = c.name.size() > 28 ? c.name.substr(0, 25) + "..." : c.name;
      std::string density = Fmt("%.0f", c.density_kg_m3) + (c.density_is_default ? "*" : "");
      any_default = any_default || c.density_is_default;
      std::snprintf(line, sizeof line, "  %-28s %-18s %10.6f %10.6f %9s %10.3f %10.3f %10.3f\n", name.c_str(),
                    ToString(c.kind), c.volume_fraction, c.mass_fraction, density.c_str(),
                    c.dry_volume_ml_per_l, c.dry_mass_g_per_l, c.wet_mass_g_per_l);
      out << line;
    }
    std::snprintf(line, sizeof line, "  %-28s %-18s %10s %10s %9s %10s %10s %10s\n", "solvent (wet only)", "",
                  "", "", "", "", "", (Fmt("%.1f", l.solvent_ml_per_l_wet) + " mL").c_str());
    out << line;
  }
  if (any_default) {
    out << "\n* density not given in the paint: default (pigments " << kDefaultPigmentDensityKgM3
        << " kg/m3, reflectance-only mirror flakes " << kDefaultMirrorFlakeDensityKgM3 << " kg/m3)\n";
  }
  return out.str();
}

std::string FormulationJson(const Formulation& f) {
  nlohmann::ordered_json j;
  j["paint"] = f.paint_name;
  j["solids_fraction"] = f.solids_fraction;
  j["layers"] = nlohmann::ordered_json::array();
  for (const LayerFormulation& l : f.layers) {
    nlohmann::ordered_json jl;
    jl["name"] = l.name;
    jl["dry_thickness_um"] = l.dry_thickness_um;
    jl["wet_thickness_um"] = l.wet_thickness_um;
    jl["mean_pvc_scale"] = l.mean_pvc_scale;
    jl["dry_density_kg_m3"] = l.dry_density_kg_m3;
    jl["solvent_ml_per_l_wet"] = l.solvent_ml_per_l_wet;
    jl["components"] = nlohmann::ordered_json::array();
    for (const FormulationComponent& c : l.components) {
      nlohmann::ordered_json jc;
      jc["name"] = c.name;
      jc["kind"] = ToString(c.kind);
      jc["volume_fraction"] = c.volume_fraction;
      jc["mass_fraction"] = c.mass_fraction;
      jc["density_kg_m3"] = c.density_kg_m3;
      jc["density_is_default"] = c.density_is_default;
      jc["dry_volume_ml_per_l"] = c.dry_volume_ml_per_l;
      jc["dry_mass_g_per_l"] = c.dry_mass_g_per_l;
      jc["wet_volume_ml_per_l"] = c.wet_volume_ml_per_l;
      jc["wet_mass_g_per_l"] = c.wet_mass_g_per_l;
      jl["components"].push_back(jc);
    }
    j["layers"].push_back(jl);
  }
  return j.dump(2) + "\n";
}

}  // namespace nacre
