// ParsePaint: the example paints parse, every kind of bad input gives the documented message (path and
// expected range), JSON syntax errors name line and column, and the schema file is the one compiled in.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "model/optics/materials.h"
#include "model/paint/paint.h"
#include "model/paint/spectrum_library.h"

namespace nacre {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A valid one-layer paint; tests splice a bad fragment into it with nlohmann::json patches.
nlohmann::json BasePaint() {
  return nlohmann::json::parse(R"({
    "schema": "nacre.paint/1",
    "name": "base",
    "layers": [
      { "name": "clear", "thickness_um": 40, "binder": { "n": 1.5 } },
      { "name": "base", "thickness_um": 15, "binder": { "n": 1.5 },
        "pigments": [ { "name": "blue", "pvc": 0.005, "g": 0.0,
                        "absorption_per_um": { "nm": [380, 480, 580, 680, 780], "values": [40, 5, 60, 120, 80] },
                        "scattering_per_um": 2.0 } ],
        "flakes": [ { "name": "pearl", "kind": "interference", "pvc": 0.02,
                      "thickness_um": 0.42, "diameter_um": 15, "orientation_sigma_deg": 5,
                      "stack": [ { "material": "TiO2_rutile", "thickness_nm": 60 },
                                 { "material": "mica", "thickness_nm": 300 },
                                 { "material": "TiO2_rutile", "thickness_nm": 60 } ] },
                    { "name": "alu", "kind": "mirror", "material": "Al", "pvc": 0.01,
                      "thickness_um": 0.3, "diameter_um": 20, "orientation_sigma_deg": 8 } ],
        "depth_profile": { "pvc_scale_top": 1.0, "pvc_scale_bottom": 1.0 } }
    ],
    "substrate": { "kind": "lambertian", "albedo": 0.3 }
  })");
}

TEST(PaintParse, BaseParsesWithEveryField) {
  auto paint = ParsePaint(BasePaint().dump());
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  ASSERT_EQ(paint->layers.size(), 2u);
  const Layer& base = paint->layers[1];
  EXPECT_EQ(base.name, "base");
  EXPECT_DOUBLE_EQ(base.thickness_um, 15);
  EXPECT_DOUBLE_EQ(base.binder.n(550), 1.5);
  ASSERT_EQ(base.pigments.size(), 1u);
  // Linear between nodes and held constant beyond the ends (docs/composition.md).
  EXPECT_DOUBLE_EQ(base.pigments[0].absorption_per_um(430), 22.5);
  EXPECT_DOUBLE_EQ(base.pigments[0].absorption_per_um(300), 40);
  EXPECT_DOUBLE_EQ(base.pigments[0].absorption_per_um(900), 80);
  EXPECT_DOUBLE_EQ(base.pigments[0].scattering_per_um(500), 2);
  EXPECT_TRUE(base.pigments[0].density_is_default);
  EXPECT_DOUBLE_EQ(base.pigments[0].density_kg_m3, kDefaultPigmentDensityKgM3);
  ASSERT_EQ(base.flakes.size(), 2u);
  EXPECT_EQ(base.flakes[0].kind, FlakeKind::kInterference);
  ASSERT_EQ(base.flakes[0].stack.size(), 3u);
  EXPECT_EQ(base.flakes[0].stack[1].material, "mica");
  EXPECT_DOUBLE_EQ(base.flakes[0].StackThicknessNm(), 420);
  EXPECT_EQ(base.flakes[1].kind, FlakeKind::kMirror);
  EXPECT_EQ(base.flakes[1].material, "Al");
  EXPECT_NEAR(base.flakes[1].AreaConcentrationPerUm(), 0.01 / 0.3, 1e-15);
  EXPECT_EQ(paint->substrate.kind, SubstrateKind::kLambertian);
  EXPECT_DOUBLE_EQ(paint->substrate.albedo(600), 0.3);
}

TEST(PaintParse, EveryExamplePaintParses) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(NACRE_DATA_DIR) + "/paints")) {
    if (entry.path().extension() != ".json") continue;
    auto paint = LoadPaint(entry.path().string());
    EXPECT_TRUE(paint.ok()) << paint.status().message();
    if (paint.ok()) {
      EXPECT_FALSE(paint->name.empty());
      EXPECT_FALSE(paint->layers.empty());
    }
    ++count;
  }
  EXPECT_GE(count, 5);
}

TEST(PaintParse, SchemaFileIsValidJsonAndIsTheOneCompiledIn) {
  const std::string file = ReadFile(std::string(NACRE_DATA_DIR) + "/schema/paint.schema.json");
  ASSERT_FALSE(file.empty());
  EXPECT_EQ(file, std::string(PaintSchemaJson()));
  const auto schema = nlohmann::json::parse(file);  // throws (fails the test) if not JSON
  EXPECT_EQ(schema["$schema"], "http://json-schema.org/draft-07/schema#");
  EXPECT_EQ(schema["properties"]["schema"]["const"], "nacre.paint/1");
}

TEST(PaintParse, KubelkaMunkConversion) {
  // K = 2 sigma_a, S = (3/4) sigma_s (1 - g) - (1/4) sigma_a (docs/composition.md, van Gemert et al. 1987).
  auto doc = BasePaint();
  auto& p = doc["layers"][1]["pigments"][0];
  p.erase("absorption_per_um");
  p.erase("scattering_per_um");
  p["g"] = 0.5;
  p["km"] = {{"K_per_um", 8.0}, {"S_per_um", 3.0}};
  auto paint = ParsePaint(doc.dump());
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  const Pigment& pig = paint->layers[1].pigments[0];
  const double sa = pig.absorption_per_um(550), ss = pig.scattering_per_um(550);
  EXPECT_DOUBLE_EQ(sa, 4.0);
  EXPECT_NEAR(2 * sa, 8.0, 1e-12);
  EXPECT_NEAR(0.75 * ss * (1 - 0.5) - 0.25 * sa, 3.0, 1e-12);
}

TEST(PaintParse, CauchyBinderAndLibrarySpectra) {
  auto doc = BasePaint();
  doc["layers"][0]["binder"] = {{"cauchy", {{"a", 1.49}, {"b_um2", 0.0045}}}};
  doc["substrate"] = {{"kind", "lambertian"}, {"albedo", "white"}};
  doc["layers"][1]["pigments"][0]["absorption_per_um"] = "example_blue_absorption";
  auto paint = ParsePaint(doc.dump());
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  EXPECT_NEAR(paint->layers[0].binder.n(500), 1.49 + 0.0045 / 0.25, 1e-12);
  EXPECT_DOUBLE_EQ(paint->substrate.albedo(700), 1.0);
  const LibrarySpectrum* blue = FindLibrarySpectrum("example_blue_absorption");
  ASSERT_NE(blue, nullptr);
  EXPECT_DOUBLE_EQ(paint->layers[1].pigments[0].absorption_per_um(630), blue->spectrum(630));
}

TEST(PaintParse, InterferenceFlakeDensityIsThicknessWeighted) {
  auto doc = BasePaint();
  doc["layers"][1]["flakes"][0]["thickness_um"] = 0.5;  // 80 nm beyond the films, at binder density
  doc["layers"][1]["binder"]["density_kg_m3"] = 1000;
  auto paint = ParsePaint(doc.dump());
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  const Flake& f = paint->layers[1].flakes[0];
  const double rho_tio2 = FindMaterial("TiO2_rutile")->density_kg_m3();
  const double rho_mica = FindMaterial("mica")->density_kg_m3();
  EXPECT_NEAR(f.density_kg_m3, (rho_tio2 * 120 + rho_mica * 300 + 1000 * 80) / 500, 1e-9);
  EXPECT_FALSE(f.density_is_default);
  EXPECT_DOUBLE_EQ(paint->layers[1].flakes[1].density_kg_m3, FindMaterial("Al")->density_kg_m3());
}

struct BadCase {
  const char* name;
  const char* pointer;   // JSON pointer into BasePaint() to replace ("" = whole document given by value)
  const char* value;     // JSON text of the replacement; "DELETE" removes the member
  const char* expected;  // substring of the error message
};

class PaintBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(PaintBadInput, GivesPathAndExpectation) {
  const BadCase& c = GetParam();
  auto doc = BasePaint();
  const nlohmann::json::json_pointer ptr(c.pointer);
  if (std::string(c.value) == "DELETE") {
    doc[ptr.parent_pointer()].erase(ptr.back());
  } else {
    doc[ptr] = nlohmann::json::parse(c.value);
  }
  auto paint = ParsePaint(doc.dump());
  ASSERT_FALSE(paint.ok()) << c.name << " was accepted";
  EXPECT_NE(paint.status().message().find(c.expected), std::string::npos)
      << c.name << ": got \"" << paint.status().message() << "\", expected to contain \"" << c.expected
      << "\"";
}

// clang-format off
const BadCase kBadCases[] = {
  {"flake pvc too high", "/layers/1/flakes/0/pvc", "1.7", "layers[1].flakes[0].pvc: 1.7 is outside [0, 1)"},
  {"negative pigment pvc", "/layers/1/pigments/0/pvc", "-0.1", "layers[1].pigments[0].pvc: -0.1 is outside [0, 1)"},
  {"layer total pvc", "/layers/1/pigments/0/pvc", "0.98", "layers[1]: total pvc of pigments and flakes 1.01 is outside [0, 1)"},
  {"total with depth profile", "/layers/1/depth_profile/pvc_scale_bottom", "40",
   "layers[1]: total pvc of pigments and flakes 1.4 at the layer's bottom"},
  {"zero thickness", "/layers/0/thickness_um", "0", "layers[0].thickness_um: 0 is outside (0, inf)"},
  {"negative flake thickness", "/layers/1/flakes/1/thickness_um", "-0.3", "layers[1].flakes[1].thickness_um: -0.3 is outside (0, inf)"},
  {"film thickness", "/layers/1/flakes/0/stack/1/thickness_nm", "0", "layers[1].flakes[0].stack[1].thickness_nm: 0 is outside (0, 100000]"},
  {"binder n < 1", "/layers/0/binder/n", "0.9", "layers[0].binder.n: 0.9 is outside [1, 4]"},
  {"cauchy n < 1", "/layers/0/binder", R"({"cauchy": {"a": 1.0, "b_um2": -0.05}})", "layers[0].binder.cauchy: n(360 nm) ="},
  {"binder without index", "/layers/0/binder", "{}", "layers[0].binder: missing the index"},
  {"binder with both", "/layers/0/binder", R"({"n": 1.5, "cauchy": {"a": 1.5}})", "layers[0].binder: give either \"n\" or \"cauchy\""},
  {"g = 1", "/layers/1/pigments/0/g", "1", "layers[1].pigments[0].g: 1 is outside (-1, 1)"},
  {"g = -1.5", "/layers/1/pigments/0/g", "-1.5", "layers[1].pigments[0].g: -1.5 is outside (-1, 1)"},
  {"sigma = 0", "/layers/1/flakes/0/orientation_sigma_deg", "0", "layers[1].flakes[0].orientation_sigma_deg: 0 is outside (0, 90]"},
  {"sigma > 90", "/layers/1/flakes/1/orientation_sigma_deg", "91", "layers[1].flakes[1].orientation_sigma_deg: 91 is outside (0, 90]"},
  {"negative spectrum value", "/layers/1/pigments/0/absorption_per_um/values/2", "-60",
   "layers[1].pigments[0].absorption_per_um.values[2]: -60 is outside [0, inf)"},
  {"negative flat spectrum", "/layers/1/pigments/0/scattering_per_um", "-2", "layers[1].pigments[0].scattering_per_um: -2 is outside [0, inf)"},
  {"decreasing nm", "/layers/1/pigments/0/absorption_per_um/nm/3", "500",
   "layers[1].pigments[0].absorption_per_um.nm[3]: 500 is not greater than the previous 580; expected increasing wavelengths"},
  {"nm/values sizes", "/layers/1/pigments/0/absorption_per_um/values", "[1, 2]",
   "layers[1].pigments[0].absorption_per_um.values: 2 values for 5 wavelengths"},
  {"spectrum of wrong type", "/layers/1/pigments/0/scattering_per_um", "true",
   "layers[1].pigments[0].scattering_per_um: expected a spectrum: a number >= 0"},
  {"unknown library spectrum", "/layers/1/pigments/0/scattering_per_um", "\"chartreuse\"",
   "layers[1].pigments[0].scattering_per_um: \"chartreuse\" is not a library spectrum; expected one of: white, black"},
  {"albedo > 1", "/substrate/albedo", "1.2", "substrate.albedo: 1.2 is outside [0, 1]"},
  {"albedo table > 1", "/substrate/albedo", R"({"nm": [400, 700], "values": [0.5, 1.5]})", "substrate.albedo.values[1]: 1.5 is outside [0, 1]"},
  {"flake reflectance > 1", "/layers/1/flakes/1", R"({"name": "r", "kind": "mirror", "pvc": 0.01, "thickness_um": 0.3, "diameter_um": 20, "orientation_sigma_deg": 8, "reflectance": 1.1})",
   "layers[1].flakes[1].reflectance: 1.1 is outside [0, 1]"},
  {"unknown flake material", "/layers/1/flakes/1/material", "\"unobtainium\"", "layers[1].flakes[1].material: \"unobtainium\" is not a known material; expected one of:"},
  {"mirror of a dielectric", "/layers/1/flakes/1/material", "\"mica\"", "layers[1].flakes[1].material: \"mica\" is not a conductor"},
  {"unknown film material", "/layers/1/flakes/0/stack/0/material", "\"TiO3\"", "layers[1].flakes[0].stack[0].material: \"TiO3\" is not a known material"},
  {"unknown substrate material", "/substrate", R"({"kind": "conductor", "material": "Zz"})", "substrate.material: \"Zz\" is not a known material"},
  {"unknown field in flake", "/layers/1/flakes/0/colour", "\"red\"", "layers[1].flakes[0].colour: unknown field; expected one of:"},
  {"unknown top-level field", "/comment", "\"hi\"", "comment: unknown field; expected one of: "},
  {"unknown field in spectrum", "/layers/1/pigments/0/absorption_per_um/unit", "\"1/um\"",
   "layers[1].pigments[0].absorption_per_um.unit: unknown field"},
  {"missing layer thickness", "/layers/0/thickness_um", "DELETE", "layers[0].thickness_um: missing; expected a number in (0, inf)"},
  {"missing substrate", "/substrate", "DELETE", "substrate: missing"},
  {"wrong schema", "/schema", "\"nacre.paint/2\"", "schema: \"nacre.paint/2\" is not the expected \"nacre.paint/1\""},
  {"string thickness", "/layers/0/thickness_um", "\"40\"", "layers[0].thickness_um: expected a number in (0, inf), got a string"},
  {"unknown flake kind", "/layers/1/flakes/0/kind", "\"glitter\"", "layers[1].flakes[0].kind: \"glitter\" is not one of the expected \"mirror\" or \"interference\""},
  {"unknown substrate kind", "/substrate/kind", "\"wood\"", "substrate.kind: \"wood\" is not one of the expected"},
  {"no layers", "/layers", "[]", "layers: expected an array of at least 1 item(s) of objects, got 0 item(s)"},
  {"layers not array", "/layers", "{}", "layers: expected an array"},
  {"mirror with stack", "/layers/1/flakes/1/stack", R"([{"material": "SiO2", "thickness_nm": 100}])", "layers[1].flakes[1].stack: only interference flakes have a stack"},
  {"mirror without optics", "/layers/1/flakes/1/material", "DELETE", "layers[1].flakes[1]: missing the optics; expected material (a conductor) or reflectance"},
  {"interference without stack", "/layers/1/flakes/0/stack", "DELETE", "layers[1].flakes[0].stack: missing"},
  {"interference with material", "/layers/1/flakes/0/material", "\"Al\"", "layers[1].flakes[0].material: not used by an interference flake"},
  {"stack thicker than flake", "/layers/1/flakes/0/thickness_um", "0.3", "layers[1].flakes[0].thickness_um: 0.3 is less than its stack's total 0.42 um"},
  {"flake not a platelet", "/layers/1/flakes/1/diameter_um", "0.2", "layers[1].flakes[1].thickness_um: 0.3 is not less than diameter_um 0.2"},
  {"pigment without optics", "/layers/1/pigments/0", R"({"name": "x", "pvc": 0.01})", "layers[1].pigments[0]: missing the optics"},
  {"km and absorption", "/layers/1/pigments/0/km", R"({"K_per_um": 1, "S_per_um": 1})", "layers[1].pigments[0].km: give either km or absorption_per_um/scattering_per_um"},
  {"km missing S", "/layers/1/pigments/0", R"({"name": "x", "pvc": 0.01, "km": {"K_per_um": 1}})", "layers[1].pigments[0].km.S_per_um: missing"},
  {"lambertian without albedo", "/substrate", R"({"kind": "lambertian"})", "substrate.albedo: missing; a \"lambertian\" substrate needs an albedo spectrum in [0, 1]"},
  {"black with albedo", "/substrate", R"({"kind": "black", "albedo": 0.2})", "substrate.albedo: not used by a \"black\" substrate"},
  {"transparent n < 1", "/substrate", R"({"kind": "transparent", "n": 0.5})", "substrate.n: 0.5 is outside [1, 4]"},
  {"transparent without n", "/substrate", R"({"kind": "transparent"})", "substrate.n: missing"},
  {"conductor substrate of dielectric", "/substrate", R"({"kind": "conductor", "material": "SiO2"})", "substrate.material: \"SiO2\" is not a conductor"},
  {"negative density", "/layers/1/pigments/0/density_kg_m3", "-5", "layers[1].pigments[0].density_kg_m3: -5 is outside (0, 25000]"},
  {"empty name", "/layers/0/name", "\"\"", "layers[0].name: expected a non-empty string"},
  {"negative depth scale", "/layers/1/depth_profile/pvc_scale_top", "-1", "layers[1].depth_profile.pvc_scale_top: -1 is outside [0, inf)"},
  {"negative diameter sigma", "/layers/1/flakes/0/diameter_sigma_um", "-1", "layers[1].flakes[0].diameter_sigma_um: -1 is outside [0, inf)"},
};
// clang-format on

INSTANTIATE_TEST_SUITE_P(Table, PaintBadInput, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& param_info) {
                           std::string n = param_info.param.name;
                           for (char& ch : n) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return n;
                         });

TEST(PaintParse, FlakeThickerThanLayer) {
  auto doc = BasePaint();
  doc["layers"][1]["thickness_um"] = 0.35;
  auto paint = ParsePaint(doc.dump());
  ASSERT_FALSE(paint.ok());
  EXPECT_NE(paint.status().message().find(
                "layers[1].flakes[0].thickness_um: 0.42 is not less than the layer's thickness_um 0.35"),
            std::string::npos)
      << paint.status().message();
}

struct SyntaxCase {
  const char* text;
  const char* expected;
};

TEST(PaintParse, SyntaxErrorsNameLineAndColumn) {
  const SyntaxCase cases[] = {
      {"{\n  \"schema\": \"nacre.paint/1\",\n  \"name\": \"x\",,\n}", "line 3, column 15: JSON syntax error"},
      {"{\"schema\": \"nacre.paint/1\"", "line 1, column 27: JSON syntax error"},
      {"", "line 1, column 1: JSON syntax error"},
      {"{\n\"a\": tru\n}", "line 2, column "},
  };
  for (const SyntaxCase& c : cases) {
    auto paint = ParsePaint(c.text);
    ASSERT_FALSE(paint.ok()) << c.text;
    EXPECT_NE(paint.status().message().find(c.expected), std::string::npos)
        << "got \"" << paint.status().message() << "\" expected \"" << c.expected << "\"";
  }
}

TEST(PaintParse, DuplicateFieldsAndDeepNestingAreRefused) {
  auto dup = ParsePaint(R"({"schema": "nacre.paint/1", "layers": [{"name": "a", "name": "b"}]})");
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("layers[0].name: duplicate field"), std::string::npos)
      << dup.status().message();
  std::string deep(10000, '[');
  auto nested = ParsePaint(deep);
  ASSERT_FALSE(nested.ok());
  EXPECT_NE(nested.status().message().find("nested deeper than"), std::string::npos)
      << nested.status().message();
}

TEST(PaintParse, HugeNumbersAreRefused) {
  auto doc = BasePaint().dump();
  const std::string from = "\"thickness_um\":40";
  const size_t at = doc.find(from);
  ASSERT_NE(at, std::string::npos);
  doc.replace(at, from.size(), "\"thickness_um\":1e999");
  auto paint = ParsePaint(doc);
  ASSERT_FALSE(paint.ok());
  const std::string column = std::to_string(at + std::string("\"thickness_um\":").size() + 1);
  EXPECT_NE(
      paint.status().message().find("line 1, column " + column + ": JSON number '1e999' is out of range"),
      std::string::npos)
      << paint.status().message();
}

TEST(PaintParse, LoadPaintPrefixesTheFileName) {
  auto missing = LoadPaint("/nonexistent/paint.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().message(), "/nonexistent/paint.json: cannot open the file");
  const std::string path = testing::TempDir() + "/bad_paint.json";
  {
    std::ofstream out(path);
    auto doc = BasePaint();
    doc["layers"][1]["flakes"][0]["pvc"] = 1.7;
    out << doc.dump(2);
  }
  auto bad = LoadPaint(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), path + ": layers[1].flakes[0].pvc: 1.7 is outside [0, 1)");
}

}  // namespace
}  // namespace nacre
