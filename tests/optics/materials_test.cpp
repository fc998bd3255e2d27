// Tests of the materials library (model/optics/materials.h) and the medium parser (medium.h): check values
// of the dispersion formulas, the embedded tables against the data files, interpolation and hold beyond
// the tables' ends, extrapolation flags, densities and error messages.
#include "model/optics/materials.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "base/csv.h"
#include "model/optics/medium.h"

namespace nacre {
namespace {

const Material& Get(const char* name) {
  const Material* m = FindMaterial(name);
  EXPECT_NE(m, nullptr) << name;
  if (m == nullptr) std::abort();
  return *m;
}

TEST(MaterialsTest, RutileCheckValues) {
  // data/optical_constants/FORMULAS.md: rutile n_o / n_e at 0.45, 0.55, 0.65 um (Devore 1951), 4 decimals.
  const double lambda[] = {450, 550, 650};
  const double n_o[] = {2.8126, 2.6479, 2.5742};
  const double n_e[] = {3.1635, 2.9529, 2.8599};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(Get("TiO2_rutile").Index(lambda[i]).real(), n_o[i], 5e-5) << lambda[i];
    EXPECT_NEAR(Get("TiO2_rutile_e").Index(lambda[i]).real(), n_e[i], 5e-5) << lambda[i];
    EXPECT_EQ(Get("TiO2_rutile").Index(lambda[i]).imag(), 0);
  }
}

TEST(MaterialsTest, SellmeierCheckValues) {
  // Fused silica n_d = 1.4585 at 587.6 nm (Malitson 1965, Table); sapphire n_o = 1.7680 at 589.3 nm
  // (Malitson & Dodge 1972).
  EXPECT_NEAR(Get("SiO2").Index(587.56).real(), 1.4585, 1e-4);
  EXPECT_NEAR(Get("Al2O3").Index(589.3).real(), 1.7680, 1e-4);
  // Anatase (Bodurov 2016 formula) lies between the bulk uniaxial indices' range of a film, ~2.4-2.6.
  const double n_anatase = Get("TiO2_anatase").Index(550).real();
  EXPECT_GT(n_anatase, 2.3);
  EXPECT_LT(n_anatase, 2.6);
  EXPECT_EQ(Get("mica").Index(550), ComplexIndex(1.58, 0));
  EXPECT_EQ(Get("binder").Index(400), ComplexIndex(1.5, 0));
}

TEST(MaterialsTest, ExtrapolationFlags) {
  const Material& rutile = Get("TiO2_rutile");
  EXPECT_TRUE(rutile.IsExtrapolated(380));
  EXPECT_TRUE(rutile.IsExtrapolated(429.9));
  EXPECT_FALSE(rutile.IsExtrapolated(430));
  EXPECT_FALSE(rutile.IsExtrapolated(780));
  EXPECT_NE(rutile.source().find("430"), std::string::npos);
  EXPECT_TRUE(Get("TiO2_anatase").IsExtrapolated(380));
  EXPECT_TRUE(Get("TiO2_anatase").IsExtrapolated(700));
  EXPECT_FALSE(Get("SiO2").IsExtrapolated(380));
  EXPECT_TRUE(Get("Al").IsExtrapolated(300));
  EXPECT_FALSE(Get("Al").IsExtrapolated(340));
  EXPECT_TRUE(Get("Ag").IsExtrapolated(900));
  // The formula is still evaluated below its range (dispersion keeps rising toward the UV).
  EXPECT_GT(rutile.Index(400).real(), rutile.Index(430).real());
}

// Reads an n,k table from the data folder (the copy the binary embeds) to check the embedding.
CsvTable ReadTable(const std::string& file) {
  StatusOr<CsvTable> t =
      ReadCsvFile(std::string(NACRE_DATA_DIR) + "/optical_constants/" + file, {"nm", "n", "k"});
  EXPECT_TRUE(t.ok()) << t.status().message();
  return t.ok() ? *t : CsvTable{};
}

TEST(MaterialsTest, TablesMatchDataFilesAndInterpolate) {
  const std::pair<const char*, const char*> tables[] = {{"Al", "Al_McPeak2015.csv"},
                                                        {"Ag", "Ag_McPeak2015.csv"},
                                                        {"Cu", "Cu_McPeak2015.csv"},
                                                        {"Fe2O3", "Fe2O3_hematite_Querry1985_o.csv"}};
  for (const auto& [name, file] : tables) {
    const Material& m = Get(name);
    const CsvTable t = ReadTable(file);
    ASSERT_GT(t.rows.size(), 10u) << file;
    for (size_t i = 0; i < t.rows.size(); ++i) {
      const auto& row = t.rows[i];
      EXPECT_EQ(m.Index(row[0]), ComplexIndex(row[1], row[2])) << name << " at " << row[0];
      if (i + 1 < t.rows.size()) {
        // Linear between rows: the midpoint is the mean.
        const auto& next = t.rows[i + 1];
        const ComplexIndex mid = m.Index(0.5 * (row[0] + next[0]));
        EXPECT_NEAR(mid.real(), 0.5 * (row[1] + next[1]), 1e-12) << name;
        EXPECT_NEAR(mid.imag(), 0.5 * (row[2] + next[2]), 1e-12) << name;
      }
    }
    // Held constant beyond the ends.
    EXPECT_EQ(m.Index(200), ComplexIndex(t.rows.front()[1], t.rows.front()[2])) << name;
    EXPECT_EQ(m.Index(2000), ComplexIndex(t.rows.back()[1], t.rows.back()[2])) << name;
    EXPECT_EQ(m.valid_min_nm(), t.rows.front()[0]);
    EXPECT_EQ(m.valid_max_nm(), t.rows.back()[0]);
  }
  // A spot value from the McPeak table (Al_McPeak2015.csv, row 340 nm): n = 0.267481852, k = 3.550147397.
  EXPECT_EQ(Get("Al").Index(340), ComplexIndex(0.267481852, 3.550147397));
  EXPECT_EQ(Get("Al").kind(), MaterialKind::kConductor);
  EXPECT_EQ(Get("Fe2O3").kind(), MaterialKind::kDielectric);
}

TEST(MaterialsTest, EveryMaterialIsPhysical) {
  const auto names = MaterialNames();
  EXPECT_EQ(names.size(), 11u);
  for (const std::string& name : names) {
    const Material* m = FindMaterial(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_EQ(m->name(), name);
    EXPECT_GT(m->density_kg_m3(), 900) << name;
    EXPECT_LT(m->density_kg_m3(), 11000) << name;
    EXPECT_FALSE(m->source().empty()) << name;
    for (double nm = 300; nm <= 900; nm += 5) {
      const ComplexIndex n = m->Index(nm);
      EXPECT_TRUE(std::isfinite(n.real()) && n.real() > 0) << name << " " << nm;
      EXPECT_GE(n.imag(), 0) << name << " " << nm;
    }
  }
  // Densities (kg/m^3) as documented in docs/optics.md.
  EXPECT_EQ(Get("TiO2_rutile").density_kg_m3(), 4230);
  EXPECT_EQ(Get("TiO2_anatase").density_kg_m3(), 3890);
  EXPECT_EQ(Get("mica").density_kg_m3(), 2830);
  EXPECT_EQ(Get("Ag").density_kg_m3(), 10490);
}

TEST(MaterialsTest, UnknownMaterial) {
  EXPECT_EQ(FindMaterial("unobtainium"), nullptr);
  EXPECT_EQ(FindMaterial("tio2_rutile"), nullptr);  // names are case-sensitive
  const StatusOr<const Material*> m = LookupMaterial("unobtainium");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("unknown material 'unobtainium'"), std::string::npos);
  EXPECT_NE(m.status().message().find("TiO2_rutile"), std::string::npos);
  EXPECT_NE(m.status().message().find("binder"), std::string::npos);
}

TEST(MediumTest, ParsesNumbersComplexIndicesAndNames) {
  EXPECT_EQ(*ParseComplexIndex("1.5"), ComplexIndex(1.5, 0));
  EXPECT_EQ(*ParseComplexIndex(" 0.96+6.69i "), ComplexIndex(0.96, 6.69));
  EXPECT_EQ(*ParseComplexIndex("1.5+0i"), ComplexIndex(1.5, 0));
  EXPECT_EQ(*ParseComplexIndex("2e0+1e-3i"), ComplexIndex(2, 1e-3));
  StatusOr<Medium> rutile = ParseMedium("TiO2_rutile");
  ASSERT_TRUE(rutile.ok());
  EXPECT_EQ(rutile->material(), FindMaterial("TiO2_rutile"));
  EXPECT_EQ(rutile->Index(550), FindMaterial("TiO2_rutile")->Index(550));
  EXPECT_TRUE(rutile->IsExtrapolated(400));
  StatusOr<Medium> metal = ParseMedium("0.96+6.69i");
  ASSERT_TRUE(metal.ok());
  EXPECT_EQ(metal->material(), nullptr);
  EXPECT_FALSE(metal->IsLossless(550));
  EXPECT_EQ(metal->ToString(), "0.96+6.69i");
  EXPECT_EQ(ParseMedium("1.5")->ToString(), "1.5");
  EXPECT_EQ(FormatComplexIndex({0.1 + 0.2, 3}), "0.30000000000000004+3i");  // round-trips exactly
}

TEST(MediumTest, RejectsBadText) {
  struct Case {
    const char* text;
    const char* must_contain;
  };
  const Case cases[] = {
      {"1.2-0.3i", "k = -0.3 < 0"},
      {"1.2-0.3i", "k >= 0"},
      {"", "expected a number"},
      {"1.5x", "expected a number"},
      {"1.5+2", "n+ki"},
      {"1.5+i", "n+ki"},
      {"1.5+2ii", "n+ki"},
      {"-1.5", "n = -1.5 < 0"},
      {"0", "not a medium"},
      {"8.88888888e-126", "must be at least 0.001"},
      {"1e-4+1e-4i", "must be at least 0.001"},
      {"nan", "unknown material"},
      {"1e999", "expected a number"},
      {"Unobtainium", "unknown material 'Unobtainium'"},
  };
  for (const Case& c : cases) {
    StatusOr<Medium> m = ParseMedium(c.text);
    ASSERT_FALSE(m.ok()) << c.text;
    EXPECT_NE(m.status().message().find(c.must_contain), std::string::npos)
        << "'" << c.text << "' -> " << m.status().message();
  }
}

}  // namespace
}  // namespace nacre
