// Tests of ΔE*ab, ΔE*94 and CIEDE2000 (model/spectra/color_difference.h).
#include "model/spectra/color_difference.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "base/csv.h"

namespace nacre {
namespace {

struct SharmaPair {
  int pair;
  Lab lab1, lab2;
  double dE00;
};

// Sharma, Wu & Dalal (2005), Table 1, copied with its sources into data/test/ciede2000_sharma.csv.
std::vector<SharmaPair> LoadSharma() {
  auto t = ReadCsvFile(std::string(NACRE_DATA_DIR) + "/test/ciede2000_sharma.csv",
                       {"pair", "L1", "a1", "b1", "L2", "a2", "b2", "dE00"});
  EXPECT_TRUE(t.ok()) << t.status().message();
  std::vector<SharmaPair> out;
  if (!t.ok()) return out;
  auto col = [&](const char* n) { return static_cast<size_t>(t->Column(n)); };
  for (const auto& r : t->rows) {
    out.push_back({static_cast<int>(r[col("pair")]),
                   {r[col("L1")], r[col("a1")], r[col("b1")]},
                   {r[col("L2")], r[col("a2")], r[col("b2")]},
                   r[col("dE00")]});
  }
  return out;
}

TEST(DeltaE2000, AllSharmaPairs) {
  const auto pairs = LoadSharma();
  ASSERT_EQ(pairs.size(), 34u);
  for (const auto& p : pairs) {
    // The table gives ΔE00 to 4 decimals: agreement to half a unit of the last digit (plus rounding).
    EXPECT_NEAR(DeltaE2000(p.lab1, p.lab2), p.dE00, 5e-5 + 1e-9) << "pair " << p.pair;
    EXPECT_NEAR(DeltaE2000(p.lab2, p.lab1), p.dE00, 5e-5 + 1e-9) << "pair " << p.pair << " swapped";
  }
}

TEST(DeltaE2000, IntermediateTermsOfSharmaPairs) {
  // Sharma, Wu & Dalal (2005) Table 1 (also gsharma/ciede2000/dataNprograms/ciede2000testdata.txt), the
  // intermediate columns for a selection of pairs, 4 decimals:
  //   pair, a1', a2', C1', C2', h1', h2', Δh', ΔH', h̄', G, T, SL, SC, SH, RT, ΔE00
  struct Row {
    int pair;
    double a1p, a2p, C1p, C2p, h1p, h2p, dhp, dHp, hbarp, G, T, SL, SC, SH, RT, dE;
  };
  const Row rows[] = {
      {1, 2.6774, 0.0000, 79.8200, 82.7485, 271.9222, 270.0000, -1.9222, -2.7264, 270.9611, 0.0001, 0.6907,
       1.0000, 4.6578, 1.8421, -1.7042, 2.0425},
      {7, 0.0000, -1.5000, 0.0000, 2.5000, 0.0000, 126.8697, 0.0000, 0.0000, 126.8697, 0.5000, 1.2200, 1.0000,
       1.0562, 1.0229, 0.0000, 2.3669},
      {9, 3.7346, -3.7346, 3.7346, 3.7346, 359.9847, 179.9862, -179.9985, -7.4692, 269.9854, 0.4998, 0.7212,
       1.0000, 1.1681, 1.0404, -0.0022, 7.1792},
      {10, 3.7346, -3.7346, 3.7346, 3.7346, 359.9847, 179.9847, -180.0000, -7.4692, 269.9847, 0.4998, 0.7212,
       1.0000, 1.1681, 1.0404, -0.0022, 7.1792},
      {11, 3.7346, -3.7346, 3.7346, 3.7346, 359.9847, 179.9831, 179.9985, 7.4692, 89.9839, 0.4998, 0.6175,
       1.0000, 1.1681, 1.0346, 0.0000, 7.2195},
      {14, -0.0015, 0.0015, 2.4900, 2.4900, 90.0345, 270.0345, 180.0000, 4.9800, 180.0345, 0.4998, 0.9779,
       1.0000, 1.1121, 1.0365, 0.0000, 4.8045},
      {15, -0.0015, 0.0016, 2.4900, 2.4900, 90.0345, 270.0380, -179.9965, -4.9800, 0.0362, 0.4998, 1.3197,
       1.0000, 1.1121, 1.0493, 0.0000, 4.7461},
      {19, 3.5514, -38.3556, 3.5514, 38.4728, 0.0000, 184.4723, -175.5277, -23.3603, 272.2362, 0.4206, 0.6521,
       1.0251, 1.9455, 1.2055, -0.8219, 31.9030},
      {27, 5.5668, 3.3644, 7.7487, 5.9950, 315.9240, 304.1385, -11.7855, -1.3995, 310.0313, 0.4966, 0.6952,
       1.1586, 1.3092, 1.0717, -0.0032, 1.8731},
      {34, 0.1192, -0.0954, 1.1412, 0.5596, 275.9978, 260.1842, -15.8136, -0.2199, 268.0910, 0.5000, 0.7826,
       1.7246, 1.0383, 1.0100, 0.0000, 0.9082},
  };
  const auto pairs = LoadSharma();
  ASSERT_EQ(pairs.size(), 34u);
  const double tol = 5e-5 + 1e-9;
  for (const Row& r : rows) {
    const SharmaPair& p = pairs[static_cast<size_t>(r.pair - 1)];
    ASSERT_EQ(p.pair, r.pair);
    const auto t = DeltaE2000Detail(p.lab1, p.lab2);
    SCOPED_TRACE("pair " + std::to_string(r.pair));
    EXPECT_NEAR(t.a1p, r.a1p, tol);
    EXPECT_NEAR(t.a2p, r.a2p, tol);
    EXPECT_NEAR(t.C1p, r.C1p, tol);
    EXPECT_NEAR(t.C2p, r.C2p, tol);
    EXPECT_NEAR(t.h1p_deg, r.h1p, tol);
    EXPECT_NEAR(t.h2p_deg, r.h2p, tol);
    EXPECT_NEAR(t.dhp_deg, r.dhp, tol);
    EXPECT_NEAR(t.dHp, r.dHp, tol);
    EXPECT_NEAR(t.h_bar_p_deg, r.hbarp, tol);
    EXPECT_NEAR(t.G, r.G, tol);
    EXPECT_NEAR(t.T, r.T, tol);
    EXPECT_NEAR(t.SL, r.SL, tol);
    EXPECT_NEAR(t.SC, r.SC, tol);
    EXPECT_NEAR(t.SH, r.SH, tol);
    EXPECT_NEAR(t.RT, r.RT, tol);
    EXPECT_NEAR(t.dE, r.dE, tol);
  }
}

TEST(DeltaE2000, Pair14IsOnTheClosedBranch) {
  // Pair 14: the two colours are point-symmetric about the neutral axis, so |h1' − h2'| = 180° exactly.
  // Sharma's rule takes |Δh'| ≤ 180° as the first branch: h̄' = (h1' + h2')/2, Δh' = h2' − h1' = ±180°,
  // giving 4.8045 (pairs 13 and 15, just either side of the branch, give 4.8045 and 4.7461).
  const Lab p1{50, -0.0010, 2.4900}, p2{50, 0.0010, -2.4900};
  const auto t = DeltaE2000Detail(p1, p2);
  EXPECT_NEAR(std::abs(t.h2p_deg - t.h1p_deg), 180, 1e-9);
  EXPECT_NEAR(t.h_bar_p_deg, (t.h1p_deg + t.h2p_deg) / 2, 1e-12) << "the ≤ 180° branch";
  EXPECT_NEAR(t.h_bar_p_deg, 180.0345, 1e-4);  // (90.0345 + 270.0345) / 2
  EXPECT_NEAR(t.dE, 4.8045, 5e-5);
  // Swapping the colours stays on the same branch: same value, bit for bit.
  const auto s = DeltaE2000Detail(p2, p1);
  EXPECT_EQ(s.dE, t.dE);
  EXPECT_EQ(s.h_bar_p_deg, t.h_bar_p_deg);
  EXPECT_EQ(s.dHp, -t.dHp);
  EXPECT_EQ(t.dhp_deg, 180);  // h2' − h1' = +180° exactly, so ΔH' = +2√(C1'C2')
  EXPECT_EQ(s.dhp_deg, -180);
  // Pair 10 lies on the branch the other way round (h1' − h2' = +180°): Δh' = −180°.
  const auto p10 = DeltaE2000Detail({50, 2.4900, -0.0010}, {50, -2.4900, 0.0010});
  EXPECT_EQ(p10.dhp_deg, -180);
  EXPECT_NEAR(p10.h_bar_p_deg, 269.9847, 5e-5);
  EXPECT_EQ(p10.dE, DeltaE2000({50, -2.4900, 0.0010}, {50, 2.4900, -0.0010}));
  // The other side of the branch (pair 15's value) must not be what we return.
  EXPECT_GT(std::abs(t.dE - 4.7461), 0.05);
  // Exactly opposite hues with unequal chroma (so that ΔC' ≠ 0 and the RT·ΔC'·ΔH' term matters), near
  // the blue region where RT is large: still symmetric.
  const Lab q1{40, 10, -40}, q2{45, -20, 80};
  EXPECT_EQ(DeltaE2000(q1, q2), DeltaE2000(q2, q1));
}

TEST(DeltaE2000, IdentityAndSymmetryOnRandomPairs) {
  std::mt19937 rng(2005);
  std::uniform_real_distribution<double> L(0, 100), ab(-128, 128), k(0.5, 3);
  for (int n = 0; n < 5000; ++n) {
    const Lab x{L(rng), ab(rng), ab(rng)}, y{L(rng), ab(rng), ab(rng)};
    const DeltaE2000Params p{k(rng), k(rng), k(rng)};
    EXPECT_EQ(DeltaE2000(x, x, p), 0);
    const double d = DeltaE2000(x, y, p);
    EXPECT_EQ(d, DeltaE2000(y, x, p)) << n;
    EXPECT_GE(d, 0);
    EXPECT_TRUE(std::isfinite(d));
  }
}

TEST(DeltaE2000, ParametricFactorsScaleTheirTerm) {
  // A pure lightness difference: ΔE00 = |ΔL'| / (kL SL), so doubling kL halves it.
  const Lab x{40, 10, 10}, y{45, 10, 10};
  EXPECT_NEAR(DeltaE2000(x, y, {2, 1, 1}), DeltaE2000(x, y) / 2, 1e-12);
  // kC and kH do not change it.
  EXPECT_NEAR(DeltaE2000(x, y, {1, 3, 5}), DeltaE2000(x, y), 1e-12);
}

TEST(DeltaE2000, AchromaticPairs) {
  // Both neutral: only lightness differs; with SL at L̄' = 50 equal to 1, ΔE00 = ΔL.
  EXPECT_NEAR(DeltaE2000({49, 0, 0}, {51, 0, 0}), 2, 1e-12);
  // Sharma pairs 7/8 (one colour neutral) are in the table; check one chromatic to neutral is symmetric.
  EXPECT_EQ(DeltaE2000({50, 0, 0}, {50, -1, 2}), DeltaE2000({50, -1, 2}, {50, 0, 0}));
}

TEST(DeltaE2000, ValidateParams) {
  EXPECT_TRUE(DeltaE2000Params{}.Validate().ok());
  const Status s = DeltaE2000Params{1, 0, 1}.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("kC"), std::string::npos) << s.message();
  EXPECT_FALSE((DeltaE2000Params{std::nan(""), 1, 1}.Validate().ok()));
}

TEST(DeltaE76, IsEuclideanDistance) {
  std::mt19937 rng(1976);
  std::uniform_real_distribution<double> v(-100, 100);
  for (int n = 0; n < 1000; ++n) {
    const Lab x{v(rng), v(rng), v(rng)}, y{v(rng), v(rng), v(rng)};
    const double e =
        std::sqrt((x.L - y.L) * (x.L - y.L) + (x.a - y.a) * (x.a - y.a) + (x.b - y.b) * (x.b - y.b));
    EXPECT_NEAR(DeltaE76(x, y), e, 1e-12 * (1 + e));
    EXPECT_EQ(DeltaE76(x, y), DeltaE76(y, x));
    EXPECT_EQ(DeltaE76(x, x), 0);
  }
  EXPECT_EQ(DeltaE76({50, 0, 0}, {53, 4, 0}), 5);
}

TEST(DeltaE94, ReferenceValues) {
  // colour-science, colour/difference/tests/test_delta_e.py::test_delta_E_CIE1994 (graphic arts, the
  // first colour as the reference): 83.779225500887094, 10.053931954553839, 57.535453706667425; with
  // textiles constants (colour's old default, textiles=True) the first pair gives 88.3355530575.
  const Lab r{100, 21.57210357, 272.22819350};
  EXPECT_NEAR(DeltaE94(r, {100, 426.67945353, 72.39590835}), 83.779225500887094, 1e-7);
  EXPECT_NEAR(DeltaE94(r, {100, 74.05216981, 276.45318193}), 10.053931954553839, 1e-7);
  EXPECT_NEAR(DeltaE94(r, {100, 8.32281957, -73.58297716}), 57.535453706667425, 1e-7);
  EXPECT_NEAR(DeltaE94(r, {100, 426.67945353, 72.39590835}, DeltaE94Params::Textiles()), 88.3355530575, 1e-7);
  const Lab s{100, 426.67945353, 72.39590835};
  // Identity, and a pure lightness difference equals |ΔL| / kL for either constants set.
  EXPECT_EQ(DeltaE94(r, r), 0);
  EXPECT_NEAR(DeltaE94({40, 10, 10}, {44, 10, 10}), 4, 1e-12);
  EXPECT_NEAR(DeltaE94({40, 10, 10}, {44, 10, 10}, DeltaE94Params::Textiles()), 2, 1e-12);
  // Neutral reference: S_C = S_H = 1, so ΔE94 = ΔE76.
  EXPECT_NEAR(DeltaE94({50, 0, 0}, {52, 3, -4}), DeltaE76({50, 0, 0}, {52, 3, -4}), 1e-12);
  // Not symmetric when the chromas differ (the reference sets the weights).
  EXPECT_NE(DeltaE94(r, s), DeltaE94(s, r));
}

TEST(DeltaE94, ParamsFromNameAndValidate) {
  EXPECT_EQ(DeltaE94Params::FromName("textiles").value().kL, 2);
  EXPECT_EQ(DeltaE94Params::FromName("Graphic-Arts").value().K1, 0.045);
  EXPECT_FALSE(DeltaE94Params::FromName("paint").ok());
  DeltaE94Params p;
  p.K2 = -1;
  EXPECT_NE(p.Validate().message().find("K2"), std::string::npos);
}

TEST(DeltaEFormula, Strings) {
  for (auto f : {DeltaEFormula::kCie76, DeltaEFormula::kCie94, DeltaEFormula::kCie2000})
    EXPECT_EQ(DeltaEFormulaFromString(ToString(f)).value(), f);
  EXPECT_EQ(DeltaEFormulaFromString("CIEDE2000").value(), DeltaEFormula::kCie2000);
  EXPECT_FALSE(DeltaEFormulaFromString("cmc").ok());
}

}  // namespace
}  // namespace nacre
