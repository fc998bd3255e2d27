// Tests of the CIE tables, reflectance → XYZ integration and the colour spaces (model/spectra).
#include "model/spectra/colorimetry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "model/spectra/cie.h"
#include "model/spectra/color_space.h"

namespace nacre {
namespace {

const Illuminant kIlluminants[] = {Illuminant::kD65, Illuminant::kD50, Illuminant::kA};
const Observer kObservers[] = {Observer::k2Deg, Observer::k10Deg};

std::vector<WavelengthGrid> Grids() {
  return {WavelengthGrid::Uniform(380, 780, 10), WavelengthGrid::Uniform(380, 780, 5),
          WavelengthGrid::Uniform(380, 780, 1)};
}

TEST(CieTables, EnumStringsRoundTrip) {
  for (Observer o : kObservers) EXPECT_EQ(ObserverFromString(ToString(o)).value(), o);
  for (Illuminant i : kIlluminants) EXPECT_EQ(IlluminantFromString(ToString(i)).value(), i);
  EXPECT_EQ(IlluminantFromString("d65").value(), Illuminant::kD65);
  EXPECT_EQ(IlluminantFromString("a").value(), Illuminant::kA);
  EXPECT_EQ(ObserverFromString("10deg").value(), Observer::k10Deg);
  EXPECT_FALSE(IlluminantFromString("F2").ok());
  EXPECT_NE(IlluminantFromString("F2").status().message().find("D65, D50 or A"), std::string::npos);
  EXPECT_FALSE(ObserverFromString("5").ok());
  EXPECT_FALSE(ObserverFromString("").ok());
}

TEST(CieTables, ObserverTablesAreTheCieOnes) {
  for (Observer o : kObservers) {
    const CmfTable& t = StandardObserverTable(o);
    ASSERT_EQ(t.nm.size(), 471u);
    EXPECT_EQ(t.nm.front(), 360);
    EXPECT_EQ(t.nm.back(), 830);
  }
  // CIE 15:2004 Table T.4 / data/cie: ȳ(555 nm) = 1.000000 for the 1931 observer; 2° x̄(600) = 1.0622.
  const CmfTable& c2 = StandardObserverTable(Observer::k2Deg);
  EXPECT_NEAR(c2.ybar[555 - 360], 1.0, 1e-6);
  EXPECT_NEAR(c2.xbar[600 - 360], 1.0622, 1e-4);
  // The same table object is returned every time (parsed once).
  EXPECT_EQ(&StandardObserverTable(Observer::k10Deg), &StandardObserverTable(Observer::k10Deg));
}

TEST(CieTables, IlluminantsAre100At560) {
  for (Illuminant i : kIlluminants) EXPECT_NEAR(IlluminantSpd(i, 560), 100, 1e-3) << ToString(i);
}

TEST(CieTables, IlluminantAFormulaMatchesItsTable) {
  // The CIE's 5 nm table of A is the Planck formula rounded to 6 significant figures.
  const PiecewiseLinearSpectrum& table = IlluminantTable(Illuminant::kA);
  for (size_t j = 0; j < table.nm().size(); ++j) {
    const double lambda_nm = table.nm()[j];
    EXPECT_NEAR(IlluminantSpd(Illuminant::kA, lambda_nm), table.values()[j], 1e-5 * table.values()[j])
        << lambda_nm << " nm";
  }
}

TEST(Colorimetry, WhitePointsMatchCie15) {
  // Chromaticities of the illuminants, CIE 15:2004 Table T.3 (5 decimals).
  struct Ref {
    Illuminant illuminant;
    Observer observer;
    double x, y;
  };
  const Ref refs[] = {
      {Illuminant::kD65, Observer::k2Deg, 0.31272, 0.32903},
      {Illuminant::kD65, Observer::k10Deg, 0.31382, 0.33100},
      {Illuminant::kD50, Observer::k2Deg, 0.34567, 0.35851},
      {Illuminant::kD50, Observer::k10Deg, 0.34773, 0.35952},
      {Illuminant::kA, Observer::k2Deg, 0.44757, 0.40745},
      {Illuminant::kA, Observer::k10Deg, 0.45117, 0.40594},
  };
  for (const Ref& r : refs) {
    const Xyz w = WhitePoint(r.illuminant, r.observer);
    EXPECT_EQ(w.Y, 100);
    const auto xy = Chromaticity(w);
    // 2e-5: the table's rounding plus our 360–780 nm range (the CIE's runs to 830 nm).
    EXPECT_NEAR(xy[0], r.x, 2e-5) << ToString(r.illuminant) << "/" << ToString(r.observer);
    EXPECT_NEAR(xy[1], r.y, 2e-5) << ToString(r.illuminant) << "/" << ToString(r.observer);
  }
  // XYZn of D65/2° usually quoted from the 1 nm table, e.g. ASTM E308 / CIE 15: 95.047, 100, 108.883.
  const Xyz d65 = WhitePoint(Illuminant::kD65, Observer::k2Deg);
  EXPECT_NEAR(d65.X, 95.047, 5e-3);
  EXPECT_NEAR(d65.Z, 108.883, 5e-3);
}

TEST(Colorimetry, PerfectDiffuserIsTheWhiteOnEveryGrid) {
  for (const WavelengthGrid& grid : Grids()) {
    for (Illuminant i : kIlluminants) {
      for (Observer o : kObservers) {
        auto c = Colorimetry::Create(grid, i, o);
        ASSERT_TRUE(c.ok()) << c.status().message();
        const std::vector<double> one(grid.size(), 1.0);
        const Xyz xyz = c->ToXyz(one);
        const Xyz& w = c->white();
        EXPECT_NEAR(xyz.X, w.X, 1e-10);
        EXPECT_NEAR(xyz.Y, 100, 1e-10);
        EXPECT_NEAR(xyz.Z, w.Z, 1e-10);
        const Lab lab = XyzToLab(xyz, w);
        EXPECT_NEAR(lab.L, 100, 1e-9) << grid.size() << " " << ToString(i) << " " << ToString(o);
        EXPECT_NEAR(lab.a, 0, 1e-9);
        EXPECT_NEAR(lab.b, 0, 1e-9);
      }
    }
  }
}

TEST(Colorimetry, FlatHalfReflectanceHasYFifty) {
  for (const WavelengthGrid& grid : Grids()) {
    auto c = Colorimetry::Create(grid, Illuminant::kD50, Observer::k2Deg).value();
    const std::vector<double> half(grid.size(), 0.5);
    const Xyz xyz = c.ToXyz(half);
    EXPECT_NEAR(xyz.Y, 50, 1e-10);
    EXPECT_NEAR(xyz.X, c.white().X / 2, 1e-10);
    // L* of Y/Yn = 0.5: 116·0.5^(1/3) − 16 (CIE 15:2004 eq. 8.1).
    EXPECT_NEAR(XyzToLab(xyz, c.white()).L, 116 * std::cbrt(0.5) - 16, 1e-10);
  }
}

TEST(Colorimetry, OneNanometreGridIsThePlainCieSummation) {
  // On the 1 nm grid each weight must be k·S(λ)·x̄(λ) at its own wavelength (no spreading).
  const WavelengthGrid grid = WavelengthGrid::Uniform(380, 780, 1);
  auto c = Colorimetry::Create(grid, Illuminant::kD65, Observer::k10Deg).value();
  const CmfTable& cmf = StandardObserverTable(Observer::k10Deg);
  double sum_sy = 0;
  for (int nm = 360; nm <= 780; ++nm) sum_sy += IlluminantSpd(Illuminant::kD65, nm) * cmf.ybar[nm - 360];
  const double k = 100 / sum_sy;
  for (int nm = 381; nm <= 779; nm += 37) {
    const size_t i = static_cast<size_t>(nm - 380);
    EXPECT_NEAR(c.weights(0)[i], k * IlluminantSpd(Illuminant::kD65, nm) * cmf.xbar[nm - 360], 1e-13) << nm;
    EXPECT_NEAR(c.weights(2)[i], k * IlluminantSpd(Illuminant::kD65, nm) * cmf.zbar[nm - 360], 1e-13) << nm;
  }
}

TEST(Colorimetry, GridsAgreeForSmoothSpectraAndConverge) {
  // A smooth reflectance (a gentle sigmoid, like a yellow paint): the coarse grids' linear reconstruction
  // approaches the 1 nm result as the step shrinks.
  auto reflectance = [](double nm) { return 0.05 + 0.8 / (1 + std::exp(-(nm - 520) / 25)); };
  std::vector<Lab> labs;
  for (const WavelengthGrid& grid : Grids()) {
    auto c = Colorimetry::Create(grid).value();
    std::vector<double> r;
    for (double nm : grid.nm()) r.push_back(reflectance(nm));
    labs.push_back(XyzToLab(c.ToXyz(r), c.white()));
  }
  auto dist = [](const Lab& p, const Lab& q) { return std::hypot(p.L - q.L, p.a - q.a, p.b - q.b); };
  const double e10 = dist(labs[0], labs[2]), e5 = dist(labs[1], labs[2]);
  EXPECT_LT(e10, 0.5);
  EXPECT_LT(e5, e10 / 2.5) << "linear interpolation error should fall about 4× per halving";
}

TEST(Colorimetry, ArbitraryGridsAndSpectrumInput) {
  auto grid = WavelengthGrid::FromValues({400, 450, 520, 610, 700}).value();
  auto c = Colorimetry::Create(grid, Illuminant::kA, Observer::k2Deg).value();
  const std::vector<double> one(grid.size(), 1.0);
  EXPECT_NEAR(c.ToXyz(one).Y, 100, 1e-10);
  // ToXyz(PiecewiseLinearSpectrum) samples at the nodes first.
  auto s = PiecewiseLinearSpectrum::Create({400, 700}, {0.2, 0.6}).value();
  const std::vector<double> r = s.Sample(grid);
  const Xyz a = c.ToXyz(s), b = c.ToXyz(r);
  EXPECT_EQ(a.X, b.X);
  EXPECT_EQ(a.Z, b.Z);
  // Weights are non-negative (products of non-negative CMFs, SPD and hat functions).
  for (int ch = 0; ch < 3; ++ch)
    for (double w : c.weights(ch)) EXPECT_GE(w, 0);
}

TEST(Colorimetry, RejectsGridsOutsideTheVisible) {
  auto grid = WavelengthGrid::FromValues({900, 1000}).value();
  auto c = Colorimetry::Create(grid);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("360–780"), std::string::npos) << c.status().message();
}

TEST(Colorimetry, IsLinearInReflectance) {
  auto c = Colorimetry::Create(WavelengthGrid::Default()).value();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> r1(c.grid().size()), r2(c.grid().size()), sum(c.grid().size());
  for (size_t i = 0; i < r1.size(); ++i) {
    r1[i] = u(rng);
    r2[i] = u(rng);
    sum[i] = r1[i] + 2 * r2[i];
  }
  const Xyz a = c.ToXyz(r1), b = c.ToXyz(r2), s = c.ToXyz(sum);
  EXPECT_NEAR(s.X, a.X + 2 * b.X, 1e-10);
  EXPECT_NEAR(s.Y, a.Y + 2 * b.Y, 1e-10);
  EXPECT_NEAR(s.Z, a.Z + 2 * b.Z, 1e-10);
}

TEST(ColorSpace, KnownXyzToLab) {
  // colour-science (colour.XYZ_to_Lab docstring and tests): XYZ (0.20654008, 0.12197225, 0.05136952)
  // with the D65 white at xy (0.3127, 0.3290) gives Lab (41.5278752, 52.6385830, 26.9231792).
  const Xyz white{0.3127 / 0.3290, 1, (1 - 0.3127 - 0.3290) / 0.3290};
  const Lab lab = XyzToLab({0.20654008, 0.12197225, 0.05136952}, white);
  EXPECT_NEAR(lab.L, 41.5278752, 1e-6);
  EXPECT_NEAR(lab.a, 52.6385830, 1e-6);
  EXPECT_NEAR(lab.b, 26.9231792, 1e-6);
  // CIE 15:2004 eq. 8.1: L* = 903.3 (Y/Yn) below the junction, exactly (29/3)³ Y/Yn.
  const Lab dark = XyzToLab({0.001 * white.X, 0.001, 0.001 * white.Z}, white);
  EXPECT_NEAR(dark.L, std::pow(29.0 / 3, 3) * 0.001, 1e-12);
  EXPECT_NEAR(dark.a, 0, 1e-12);
}

TEST(ColorSpace, LabIsContinuousAtTheLinearJunction) {
  const Xyz white = WhitePoint(Illuminant::kD65, Observer::k10Deg);
  const double t0 = std::pow(6.0 / 29, 3);
  const Lab below = XyzToLab({0, t0 * (1 - 1e-12) * white.Y, 0}, white);
  const Lab above = XyzToLab({0, t0 * (1 + 1e-12) * white.Y, 0}, white);
  EXPECT_NEAR(below.L, above.L, 1e-9);
  EXPECT_NEAR(above.L, 8, 1e-9);  // 116·(6/29) − 16 = 8
}

TEST(ColorSpace, LabRoundTrips) {
  const Xyz white = WhitePoint(Illuminant::kA, Observer::k2Deg);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> L(0, 100), ab(-120, 120);
  for (int n = 0; n < 2000; ++n) {
    const Lab lab{L(rng), ab(rng), ab(rng)};
    const Lab back = XyzToLab(LabToXyz(lab, white), white);
    EXPECT_NEAR(back.L, lab.L, 1e-10);
    EXPECT_NEAR(back.a, lab.a, 1e-10);
    EXPECT_NEAR(back.b, lab.b, 1e-10);
    const Lab polar = LchToLab(LabToLch(lab));
    EXPECT_NEAR(polar.a, lab.a, 1e-10);
    EXPECT_NEAR(polar.b, lab.b, 1e-10);
  }
}

TEST(ColorSpace, HueAngleRange) {
  EXPECT_EQ(LabToLch({50, 0, 0}).h_deg, 0);
  EXPECT_NEAR(LabToLch({50, 1, 0}).h_deg, 0, 1e-12);
  EXPECT_NEAR(LabToLch({50, 0, 1}).h_deg, 90, 1e-12);
  EXPECT_NEAR(LabToLch({50, -1, 0}).h_deg, 180, 1e-12);
  EXPECT_NEAR(LabToLch({50, 0, -1}).h_deg, 270, 1e-12);
  EXPECT_NEAR(LabToLch({50, 3, -4}).C, 5, 1e-12);
  const LCh tiny = LabToLch({50, 1, -1e-300});
  EXPECT_GE(tiny.h_deg, 0);
  EXPECT_LT(tiny.h_deg, 360);
  const LCh neg_zero = LabToLch({50, 1, -0.0});
  EXPECT_GE(neg_zero.h_deg, 0);
  EXPECT_LT(neg_zero.h_deg, 360);
}

TEST(ColorSpace, SrgbOfWhites) {
  // The perfect diffuser is (1, 1, 1) under every illuminant and observer (Bradford to the sRGB white).
  for (Illuminant i : kIlluminants) {
    for (Observer o : kObservers) {
      const Xyz w = WhitePoint(i, o);
      const Rgb lin = XyzToLinearSrgb(w, w);
      EXPECT_NEAR(lin.r, 1, 1e-12) << ToString(i) << "/" << ToString(o);
      EXPECT_NEAR(lin.g, 1, 1e-12);
      EXPECT_NEAR(lin.b, 1, 1e-12);
      const Rgb enc = XyzToSrgb(w, w);
      EXPECT_NEAR(enc.r, 1, 1e-12);
      EXPECT_NEAR(enc.b, 1, 1e-12);
    }
  }
  const Xyz s = SrgbWhite();
  const Rgb lin = XyzToLinearSrgb(s, s);
  EXPECT_NEAR(lin.r, 1, 1e-12);
  EXPECT_NEAR(lin.g, 1, 1e-12);
  EXPECT_NEAR(lin.b, 1, 1e-12);
}

TEST(ColorSpace, SrgbMatchesReference) {
  // The matrix is built from the IEC 61966-2-1 primaries and white: the XYZ of each unit primary has the
  // standard's chromaticity exactly, and white maps to (1, 1, 1) (tested above).
  const Xyz white = SrgbWhite();
  const double primaries[3][2] = {{0.64, 0.33}, {0.30, 0.60}, {0.15, 0.06}};
  const Rgb unit[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int c = 0; c < 3; ++c) {
    const auto xy = Chromaticity(LinearSrgbToXyz(unit[c], white));
    EXPECT_NEAR(xy[0], primaries[c][0], 1e-12) << c;
    EXPECT_NEAR(xy[1], primaries[c][1], 1e-12) << c;
  }
  // IEC 61966-2-1 prints RGB → XYZ as 0.4124 0.3576 0.1805 / 0.2126 0.7152 0.0722 / 0.0193 0.1192 0.9505;
  // the derived matrix agrees to that rounding (±3e-4).
  const double iec[3][3] = {{0.4124, 0.3576, 0.1805}, {0.2126, 0.7152, 0.0722}, {0.0193, 0.1192, 0.9505}};
  for (int c = 0; c < 3; ++c) {
    const Xyz col = LinearSrgbToXyz(unit[c], white);
    EXPECT_NEAR(col.X / 100, iec[0][c], 3e-4) << c;
    EXPECT_NEAR(col.Y / 100, iec[1][c], 3e-4) << c;
    EXPECT_NEAR(col.Z / 100, iec[2][c], 3e-4) << c;
  }
  // colour-science (colour/models/rgb/tests/test_common.py::test_XYZ_to_sRGB), which multiplies by the
  // standard's printed 4-decimal XYZ → RGB matrix: XYZ (0.20654008, 0.12197225, 0.05136952) →
  // encoded sRGB (0.70573936, 0.19248266, 0.22354169). The printed matrix differs from the derived one by
  // up to 3e-4, which moves the encoded values by up to 2e-4.
  const Rgb enc = XyzToSrgb({20.654008, 12.197225, 5.136952}, white);
  EXPECT_NEAR(enc.r, 0.70573936, 2e-4);
  EXPECT_NEAR(enc.g, 0.19248266, 2e-4);
  EXPECT_NEAR(enc.b, 0.22354169, 2e-4);
}

TEST(ColorSpace, SrgbTransferFunction) {
  // IEC 61966-2-1: the two pieces meet at 0.0031308 ↔ 0.04045 (continuous to the standard's 4 digits).
  EXPECT_NEAR(SrgbEncode(0.0031308), 0.04045, 1e-5);
  EXPECT_NEAR(SrgbEncode(1), 1, 1e-12);
  EXPECT_EQ(SrgbEncode(0), 0);
  for (double v = -0.5; v <= 1.5; v += 0.01) EXPECT_NEAR(SrgbDecode(SrgbEncode(v)), v, 1e-12) << v;
  EXPECT_TRUE(InSrgbGamut({0.2, 0.5, 1.0}));
  EXPECT_FALSE(InSrgbGamut({-0.01, 0.5, 1.0}));
}

TEST(ColorSpace, SrgbRoundTripUnderOtherWhites) {
  const Xyz white = WhitePoint(Illuminant::kD50, Observer::k10Deg);
  const Xyz xyz{30, 25, 12};
  const Xyz back = LinearSrgbToXyz(XyzToLinearSrgb(xyz, white), white);
  EXPECT_NEAR(back.X, xyz.X, 1e-10);
  EXPECT_NEAR(back.Y, xyz.Y, 1e-10);
  EXPECT_NEAR(back.Z, xyz.Z, 1e-10);
}

TEST(ColorSpace, BradfordMapsWhiteToWhite) {
  const Xyz a = WhitePoint(Illuminant::kA, Observer::k2Deg);
  const Xyz d = WhitePoint(Illuminant::kD65, Observer::k2Deg);
  const Xyz m = BradfordAdapt(a, a, d);
  EXPECT_NEAR(m.X, d.X, 1e-10);
  EXPECT_NEAR(m.Y, d.Y, 1e-10);
  EXPECT_NEAR(m.Z, d.Z, 1e-10);
  // ICC.1 / Lindbloom's published Bradford D65 → D50 matrix, first row 1.0478112, 0.0228866, -0.0501270,
  // is reproduced from the whites (0.95047, 1, 1.08883) → (0.96422, 1, 0.82521).
  const Xyz d65{0.95047, 1, 1.08883}, d50{0.96422, 1, 0.82521};
  const Xyz e1 = BradfordAdapt({1, 0, 0}, d65, d50);
  EXPECT_NEAR(e1.X, 1.0478112, 1e-6);
  const Xyz e2 = BradfordAdapt({0, 1, 0}, d65, d50);
  EXPECT_NEAR(e2.X, 0.0228866, 1e-6);
  const Xyz e3 = BradfordAdapt({0, 0, 1}, d65, d50);
  EXPECT_NEAR(e3.X, -0.0501270, 1e-6);
}

}  // namespace
}  // namespace nacre
