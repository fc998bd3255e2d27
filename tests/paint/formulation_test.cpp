// ComputeFormulation: fractions sum to 1 per layer, the numbers match a hand computation, the depth
// profile's mean is applied, and every example paint gives a consistent sheet.
#include "model/paint/formulation.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "model/optics/materials.h"
#include "model/paint/paint.h"

namespace nacre {
namespace {

const char* kSimple = R"({
  "schema": "nacre.paint/1", "name": "simple",
  "layers": [
    { "name": "base", "thickness_um": 10, "binder": { "n": 1.5, "density_kg_m3": 1000 },
      "pigments": [ { "name": "white", "pvc": 0.1, "density_kg_m3": 4000,
                      "absorption_per_um": 0, "scattering_per_um": 50 } ],
      "flakes": [ { "name": "alu", "kind": "mirror", "material": "Al", "pvc": 0.05,
                    "thickness_um": 0.3, "diameter_um": 20, "orientation_sigma_deg": 8 } ],
      "depth_profile": { "pvc_scale_top": 0.2, "pvc_scale_bottom": 1.0 } }
  ],
  "substrate": { "kind": "black" }
})";

TEST(Formulation, MatchesHandComputation) {
  auto paint = ParsePaint(kSimple);
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  auto f = ComputeFormulation(*paint, 0.4);
  ASSERT_TRUE(f.ok()) << f.status().message();
  ASSERT_EQ(f->layers.size(), 1u);
  const LayerFormulation& l = f->layers[0];
  // Depth profile 0.2 -> 1.0: mean scale 0.6; pigment 0.06, flakes 0.03, binder 0.91.
  EXPECT_DOUBLE_EQ(l.mean_pvc_scale, 0.6);
  ASSERT_EQ(l.components.size(), 3u);
  const double rho_al = FindMaterial("Al")->density_kg_m3();
  EXPECT_EQ(l.components[0].kind, ComponentKind::kBinder);
  EXPECT_NEAR(l.components[0].volume_fraction, 0.91, 1e-12);
  EXPECT_NEAR(l.components[1].volume_fraction, 0.06, 1e-12);
  EXPECT_NEAR(l.components[2].volume_fraction, 0.03, 1e-12);
  // Per litre of dry film: 910 mL binder = 910 g; 60 mL pigment = 240 g; 30 mL aluminium = 0.03 rho_Al g.
  EXPECT_NEAR(l.components[0].dry_volume_ml_per_l, 910, 1e-9);
  EXPECT_NEAR(l.components[0].dry_mass_g_per_l, 910, 1e-9);
  EXPECT_NEAR(l.components[1].dry_mass_g_per_l, 240, 1e-9);
  EXPECT_NEAR(l.components[2].dry_mass_g_per_l, 0.03 * rho_al, 1e-9);
  const double total = 910 + 240 + 0.03 * rho_al;
  EXPECT_NEAR(l.dry_density_kg_m3, total, 1e-9);
  EXPECT_NEAR(l.components[1].mass_fraction, 240 / total, 1e-12);
  // Wet paint at 40 % volume solids: quantities x 0.4, 600 mL solvent per litre, 25 um wet film.
  EXPECT_NEAR(l.components[1].wet_mass_g_per_l, 96, 1e-9);
  EXPECT_NEAR(l.components[0].wet_volume_ml_per_l, 364, 1e-9);
  EXPECT_NEAR(l.solvent_ml_per_l_wet, 600, 1e-9);
  EXPECT_NEAR(l.wet_thickness_um, 25, 1e-12);
}

TEST(Formulation, RejectsBadSolidsFraction) {
  auto paint = ParsePaint(kSimple);
  ASSERT_TRUE(paint.ok());
  for (double bad : {0.0, -0.5, 1.5}) {
    auto f = ComputeFormulation(*paint, bad);
    ASSERT_FALSE(f.ok()) << bad;
    EXPECT_NE(f.status().message().find("is outside (0, 1]"), std::string::npos);
  }
  EXPECT_TRUE(ComputeFormulation(*paint, 1.0).ok());
}

TEST(Formulation, EveryExampleSumsToOnePerLayer) {
  int paints = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(NACRE_DATA_DIR) + "/paints")) {
    if (entry.path().extension() != ".json") continue;
    auto paint = LoadPaint(entry.path().string());
    ASSERT_TRUE(paint.ok()) << paint.status().message();
    auto f = ComputeFormulation(*paint, 0.35);
    ASSERT_TRUE(f.ok());
    for (const LayerFormulation& l : f->layers) {
      double volume = 0, mass = 0, ml = 0;
      for (const FormulationComponent& c : l.components) {
        EXPECT_GE(c.volume_fraction, 0);
        EXPECT_GT(c.density_kg_m3, 0) << entry.path() << " " << c.name;
        volume += c.volume_fraction;
        mass += c.mass_fraction;
        ml += c.wet_volume_ml_per_l;
      }
      EXPECT_NEAR(volume, 1, 1e-12) << entry.path() << " " << l.name;
      EXPECT_NEAR(mass, 1, 1e-12) << entry.path() << " " << l.name;
      EXPECT_NEAR(ml + l.solvent_ml_per_l_wet, 1000, 1e-9);
    }
    // The JSON form is JSON and carries the same numbers.
    const auto j = nlohmann::json::parse(FormulationJson(*f));
    ASSERT_EQ(j["layers"].size(), f->layers.size());
    EXPECT_DOUBLE_EQ(j["layers"][0]["components"][0]["volume_fraction"].get<double>(),
                     f->layers[0].components[0].volume_fraction);
    EXPECT_FALSE(FormulationText(*f).empty());
    ++paints;
  }
  EXPECT_GE(paints, 5);
}

}  // namespace
}  // namespace nacre
