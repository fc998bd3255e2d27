// FlakeOptics / FlakeOpticsTable: agreement with direct thin-film and Fresnel values, energy bounds,
// the two-sided average for asymmetric stacks, and the table's interpolation error.
#include "model/paint/flake_optics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "model/optics/fresnel.h"
#include "model/optics/materials.h"
#include "model/optics/thin_film.h"

namespace nacre {
namespace {

Flake Interference(std::vector<Film> stack) {
  Flake f;
  f.name = "test";
  f.kind = FlakeKind::kInterference;
  f.pvc = 0.01;
  f.stack = std::move(stack);
  double t = 0;
  for (const Film& film : f.stack) t += film.thickness_nm;
  f.thickness_um = t / 1000;
  f.diameter_um = 15;
  f.orientation_sigma_deg = 5;
  return f;
}

Flake Mirror(const std::string& material) {
  Flake f;
  f.name = "mirror";
  f.kind = FlakeKind::kMirror;
  f.material = material;
  f.pvc = 0.01;
  f.thickness_um = 0.3;
  f.diameter_um = 20;
  f.orientation_sigma_deg = 8;
  return f;
}

Binder BinderN(double n) {
  Binder b;
  b.cauchy_a = n;
  return b;
}

TEST(FlakeOptics, InterferenceMatchesThinFilmStack) {
  const Flake flake = Interference({{"TiO2_rutile", 60}, {"mica", 300}, {"TiO2_rutile", 60}});
  auto optics = FlakeOptics::Create(flake, BinderN(1.5));
  ASSERT_TRUE(optics.ok()) << optics.status().message();
  EXPECT_FALSE(optics->asymmetric());
  auto stack = ThinFilmStack::Parse("1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5");
  ASSERT_TRUE(stack.ok()) << stack.status().message();
  for (double nm : {400.0, 550.0, 700.0}) {
    for (double c : {1.0, 0.7, 0.3, 0.05}) {
      const FlakeRT rt = optics->Evaluate(nm, c);
      const ThinFilmResult ref = stack->Evaluate(nm, c);
      EXPECT_NEAR(rt.R, ref.R_unpolarized(), 1e-12) << nm << " " << c;
      EXPECT_NEAR(rt.T, ref.T_unpolarized(), 1e-12) << nm << " " << c;
      EXPECT_LE(rt.R + rt.T, 1 + 1e-12);
    }
  }
}

TEST(FlakeOptics, QuarterWaveFilmMatchesClosedForm) {
  // A quarter-wave film of index n1 between media n0 = ns at normal incidence:
  // R = ((n0 ns - n1^2) / (n0 ns + n1^2))^2 (Macleod, Thin-Film Optical Filters, 4th ed., sec. 2.3).
  const double nm = 550;
  const double n1 = FindMaterial("TiO2_rutile")->Index(nm).real();
  const Flake flake = Interference({{"TiO2_rutile", nm / (4 * n1)}});
  auto optics = FlakeOptics::Create(flake, BinderN(1.5));
  ASSERT_TRUE(optics.ok());
  const double expected = std::pow((1.5 * 1.5 - n1 * n1) / (1.5 * 1.5 + n1 * n1), 2);
  EXPECT_NEAR(optics->Evaluate(nm, 1.0).R, expected, 1e-9);
  // Lossless: R + T = 1.
  const FlakeRT rt = optics->Evaluate(nm, 1.0);
  EXPECT_NEAR(rt.R + rt.T, 1.0, 1e-9);
}

TEST(FlakeOptics, MirrorIsConductorFresnelFromTheBinder) {
  const Flake f = Mirror("Al");
  auto optics = FlakeOptics::Create(f, BinderN(1.5));
  ASSERT_TRUE(optics.ok());
  const std::complex<double> N = FindMaterial("Al")->Index(550);
  // Normal incidence: R = ((n - nb)^2 + k^2) / ((n + nb)^2 + k^2) (Born & Wolf, sec. 14.2).
  const double nb = 1.5;
  const double r0 = (std::pow(N.real() - nb, 2) + std::pow(N.imag(), 2)) /
                    (std::pow(N.real() + nb, 2) + std::pow(N.imag(), 2));
  EXPECT_NEAR(optics->Evaluate(550, 1.0).R, r0, 1e-12);
  EXPECT_EQ(optics->Evaluate(550, 0.4).T, 0.0);
  EXPECT_NEAR(optics->Evaluate(550, 0.4).R, FresnelConductor(0.4, N / nb), 1e-15);
  // Aluminium in a binder reflects less than in air (the binder lowers the index contrast).
  EXPECT_LT(r0, FresnelConductor(1.0, N));
}

TEST(FlakeOptics, MirrorReflectanceSpectrumIsAngleIndependent) {
  Flake f = Mirror("");
  f.reflectance = PiecewiseLinearSpectrum::Create({400, 700}, {0.2, 0.8}).value();
  auto optics = FlakeOptics::Create(f, BinderN(1.5));
  ASSERT_TRUE(optics.ok());
  EXPECT_DOUBLE_EQ(optics->Evaluate(550, 1.0).R, 0.5);
  EXPECT_DOUBLE_EQ(optics->Evaluate(550, 0.1).R, 0.5);
  EXPECT_EQ(optics->Evaluate(550, 0.1).T, 0.0);
}

TEST(FlakeOptics, AsymmetricStackAveragesBothFaces) {
  const Flake flake = Interference({{"TiO2_rutile", 80}, {"mica", 300}, {"Fe2O3", 40}});
  auto optics = FlakeOptics::Create(flake, BinderN(1.5));
  ASSERT_TRUE(optics.ok());
  EXPECT_TRUE(optics->asymmetric());
  auto stack = ThinFilmStack::Parse("1.5|TiO2_rutile:80|mica:300|Fe2O3:40|1.5");
  ASSERT_TRUE(stack.ok());
  const double c = 0.8, nm = 500;
  const ThinFilmResult front = stack->Evaluate(nm, c, StackSide::kFront);
  const ThinFilmResult back = stack->Evaluate(nm, c, StackSide::kBack);
  // The absorbing hematite film makes the two faces differ.
  EXPECT_GT(std::abs(front.R_unpolarized() - back.R_unpolarized()), 1e-3);
  const FlakeRT rt = optics->Evaluate(nm, c);
  EXPECT_NEAR(rt.R, 0.5 * (front.R_unpolarized() + back.R_unpolarized()), 1e-12);
  EXPECT_NEAR(rt.T, front.T_unpolarized(), 1e-9);  // reciprocity: same T from both sides
  EXPECT_LT(rt.R + rt.T, 1.0);                     // absorbing
}

TEST(FlakeOpticsTable, InterpolatesCloseToDirectValuesAndBoundsEnergy) {
  const Flake flake = Interference({{"TiO2_rutile", 115}, {"mica", 350}, {"TiO2_rutile", 115}});
  auto optics = FlakeOptics::Create(flake, BinderN(1.5));
  ASSERT_TRUE(optics.ok());
  const WavelengthGrid grid = WavelengthGrid::Default();
  const FlakeOpticsTable table = FlakeOpticsTable::Build(*optics, grid);
  ASSERT_EQ(table.cos_count(), 256u);
  EXPECT_DOUBLE_EQ(table.cos_nodes().front(), 0.0);
  EXPECT_DOUBLE_EQ(table.cos_nodes().back(), 1.0);
  double max_error = 0, sum_error = 0;
  int count = 0;
  for (size_t i = 0; i < grid.size(); i += 2) {
    for (int k = 0; k <= 997; ++k) {
      const double c = k / 997.0;
      const FlakeRT direct = optics->Evaluate(grid[i], c);
      const FlakeRT tab = table.At(i, c);
      max_error = std::max({max_error, std::abs(direct.R - tab.R), std::abs(direct.T - tab.T)});
      sum_error += std::abs(direct.R - tab.R);
      ++count;
      EXPECT_GE(tab.R, 0);
      EXPECT_GE(tab.T, 0);
      EXPECT_LE(tab.R + tab.T, 1 + 1e-12);
    }
    // At the nodes the table is exact.
    for (size_t j = 0; j < table.cos_count(); j += 17) {
      const double c = table.cos_nodes()[j];
      EXPECT_NEAR(table.At(i, c).R, optics->Evaluate(grid[i], c).R, 1e-12);
    }
  }
  // 256 nodes: measured mean 9e-5, max 0.011 (in a sharp dip near cos 0.15; see flake_optics.h).
  EXPECT_LT(sum_error / count, 2e-4);
  EXPECT_LT(max_error, 0.015);
  // Out-of-range cosines are clamped.
  EXPECT_DOUBLE_EQ(table.At(0, 1.5).R, table.At(0, 1.0).R);
  EXPECT_DOUBLE_EQ(table.At(0, -0.5).R, table.At(0, 0.0).R);
}

TEST(FlakeOptics, GrazingIncidenceReflectsEverything) {
  const Flake flake = Interference({{"TiO2_rutile", 60}, {"mica", 300}, {"TiO2_rutile", 60}});
  auto optics = FlakeOptics::Create(flake, BinderN(1.5));
  ASSERT_TRUE(optics.ok());
  EXPECT_NEAR(optics->Evaluate(550, 0.0).R, 1.0, 1e-9);
  EXPECT_NEAR(optics->Evaluate(550, 0.0).T, 0.0, 1e-9);
}

}  // namespace
}  // namespace nacre
