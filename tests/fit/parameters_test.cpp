#include "model/fit/parameters.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/fit/stand_in_model.h"

namespace nacre {
namespace {

TEST(ParameterPath, ParsesKeysAndIndices) {
  auto steps = ParseParameterPath("layers[1].flakes[0].stack[0].thickness_nm");
  ASSERT_TRUE(steps.ok()) << steps.status().message();
  EXPECT_EQ(ToJsonPointer(*steps), "/layers/1/flakes/0/stack/0/thickness_nm");
}

TEST(ParameterPath, RejectsBadSyntax) {
  for (const char* bad : {"", ".pvc", "layers[", "layers[x].pvc", "layers[-1]", "layers..pvc", "layers.",
                          "[0]", "layers[0]pvc", "layers[0].p vc"}) {
    EXPECT_FALSE(ParseParameterPath(bad).ok()) << bad;
  }
}

TEST(DefaultBounds, ByLastKey) {
  const auto bounds = [](const char* path) { return DefaultBounds(*ParseParameterPath(path)); };
  EXPECT_EQ(bounds("layers[1].flakes[0].pvc")->second, 0.5);
  EXPECT_EQ(bounds("layers[1].flakes[0].orientation_sigma_deg")->first, 0.2);
  EXPECT_EQ(bounds("layers[1].flakes[0].stack[0].thickness_nm")->second, 1000);
  EXPECT_EQ(bounds("layers[1].pigments[0].g")->first, -0.95);
  EXPECT_EQ(bounds("layers[1].depth_profile.pvc_scale_bottom")->second, 5);
  EXPECT_TRUE(std::isinf(bounds("layers[1].thickness_um")->second));
  EXPECT_GT(bounds("layers[1].thickness_um")->first, 0);
  // An index into a tabulated spectrum's values takes the spectrum's bounds.
  EXPECT_EQ(bounds("substrate.albedo.values[3]")->second, 1);
  EXPECT_FALSE(bounds("layers[0].name").ok());
}

TEST(ResolveFreeParameters, ResolvesAndOverridesBounds) {
  auto p = ResolveFreeParameters(testing::kTestPaintJson,
                                 {"layers[1].flakes[1].pvc", "layers[1].flakes[1].stack[0].thickness_nm"},
                                 "layers[1].flakes[1].stack[0].thickness_nm=50:400");
  ASSERT_TRUE(p.ok()) << p.status().message();
  ASSERT_EQ(p->size(), 2u);
  EXPECT_EQ((*p)[0].start, 0.04);
  EXPECT_EQ((*p)[0].lower, 0);
  EXPECT_EQ((*p)[0].upper, 0.5);
  EXPECT_FALSE((*p)[0].bounds_from_user);
  EXPECT_EQ((*p)[1].start, 120);
  EXPECT_EQ((*p)[1].lower, 50);
  EXPECT_EQ((*p)[1].upper, 400);
  EXPECT_TRUE((*p)[1].bounds_from_user);
  // One side only keeps the other default.
  auto q = ResolveFreeParameters(testing::kTestPaintJson, {"layers[1].flakes[1].pvc"},
                                 "layers[1].flakes[1].pvc=:0.2");
  ASSERT_TRUE(q.ok());
  EXPECT_EQ((*q)[0].lower, 0);
  EXPECT_EQ((*q)[0].upper, 0.2);
}

TEST(ResolveFreeParameters, BadPathsNameThePath) {
  struct Case {
    std::vector<std::string> paths;
    std::string bounds;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"layers[5].pigments[0].pvc"}, "", "layers[5].pigments[0].pvc\" does not exist"},
      {{"layers[1].flakes[0].material"}, "", "is string"},
      {{"layers[1].flakes"}, "", "is array"},
      {{"layers[1].flakes[0].nosuch"}, "", "does not exist"},
      {{"layers[1].flakes[0].pvc", "layers[1].flakes[0].pvc"}, "", "given twice"},
      {{"layers[1].flakes[0].pvc"}, "layers[1].pigments[0].pvc=0:1", "not one of the --free"},
      {{"layers[1].flakes[0].pvc"}, "layers[1].flakes[0].pvc=0.3:0.1", "expected LO < HI"},
      {{"layers[1].flakes[0].pvc"}, "layers[1].flakes[0].pvc=a:0.1", "is not a number"},
      {{"layers[1].flakes[0].pvc"}, "layers[1].flakes[0].pvc", "expected PATH=LO:HI"},
      {{"layers[1].binder.density_kg_m3x"}, "", "does not exist"},
  };
  for (const Case& c : cases) {
    auto p = ResolveFreeParameters(testing::kTestPaintJson, c.paths, c.bounds);
    ASSERT_FALSE(p.ok()) << c.paths[0];
    EXPECT_NE(p.status().message().find(c.expect), std::string::npos) << p.status().message();
  }
}

TEST(ResolveFreeParameters, ClampsTheStartIntoTheBounds) {
  auto p = ResolveFreeParameters(testing::kTestPaintJson, {"layers[1].flakes[1].stack[0].thickness_nm"},
                                 "layers[1].flakes[1].stack[0].thickness_nm=200:400");
  ASSERT_TRUE(p.ok());
  EXPECT_EQ((*p)[0].start, 200);
}

}  // namespace
}  // namespace nacre
