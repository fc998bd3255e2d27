// ComputeFlakeColors: each flake's normal-incidence reflectance in its binder and its CIELAB.
#include "model/paint/flake_colors.h"

#include <gtest/gtest.h>

#include <cmath>

#include "model/paint/flake_optics.h"
#include "model/paint/paint.h"

namespace nacre {
namespace {

const Colorimetry& D65_10() {
  static const Colorimetry c = Colorimetry::Create(WavelengthGrid::Default()).value();
  return c;
}

TEST(FlakeColors, OneEntryPerFlakeWithItsReflectance) {
  auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/ershov_pearl_over_blue.json");
  ASSERT_TRUE(paint.ok()) << paint.status().message();
  auto colors = ComputeFlakeColors(*paint, D65_10());
  ASSERT_TRUE(colors.ok()) << colors.status().message();
  ASSERT_EQ(colors->size(), 2u);
  EXPECT_EQ((*colors)[0].layer_index, 1u);
  EXPECT_EQ((*colors)[1].layer_index, 2u);
  const Layer& layer = paint->layers[1];
  auto optics = FlakeOptics::Create(layer.flakes[0], layer.binder);
  ASSERT_TRUE(optics.ok());
  const auto r = FlakeNormalReflectance(*optics, WavelengthGrid::Default());
  ASSERT_EQ((*colors)[0].reflectance.size(), r.size());
  for (size_t i = 0; i < r.size(); ++i) EXPECT_DOUBLE_EQ((*colors)[0].reflectance[i], r[i]);
  // Y is the illuminant-weighted mean reflectance x 100: between the spectrum's extremes.
  const double y = (*colors)[0].xyz.Y / 100;
  EXPECT_GT(y, *std::min_element(r.begin(), r.end()));
  EXPECT_LT(y, *std::max_element(r.begin(), r.end()));
  // Rutile's dispersion formula is fitted from 430 nm: flagged as extrapolated on 380-420 nm.
  EXPECT_EQ((*colors)[0].extrapolated_materials, std::vector<std::string>{"TiO2_rutile"});
}

TEST(FlakeColors, AluminiumIsNeutralAndSilverWhitePearlIsPale) {
  auto alu = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/silver_metallic.json");
  ASSERT_TRUE(alu.ok());
  auto c = ComputeFlakeColors(*alu, D65_10());
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->size(), 1u);
  // Aluminium's reflectance is nearly flat over the visible (about 0.85-0.9 in binder): high L*, low chroma.
  EXPECT_GT((*c)[0].lab.L, 90);
  EXPECT_LT((*c)[0].lch.C, 5);
  auto pearl = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/white_pearl.json");
  ASSERT_TRUE(pearl.ok());
  auto p = ComputeFlakeColors(*pearl, D65_10());
  ASSERT_TRUE(p.ok());
  ASSERT_EQ(p->size(), 1u);
  EXPECT_LT((*p)[0].lch.C, 15);
}

TEST(FlakeColors, RedPearlIsRed) {
  auto paint = LoadPaint(std::string(NACRE_DATA_DIR) + "/paints/red_pearl_over_black.json");
  ASSERT_TRUE(paint.ok());
  auto c = ComputeFlakeColors(*paint, D65_10());
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->size(), 1u);
  const double h = (*c)[0].lch.h_deg;
  EXPECT_TRUE(h < 45 || h > 330) << "hue " << h;
  EXPECT_GT((*c)[0].lch.C, 20);
}

}  // namespace
}  // namespace nacre
