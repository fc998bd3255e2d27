// Runs the built `nacre` binary's colour commands (color-diff, spectrum-to-lab) end to end: outputs,
// bad input with exit status 2 and a one-line message naming the place, and agreement with the library.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "base/csv.h"
#include "model/spectra/color_difference.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"
#include "tests/cli/nacre_process.h"

namespace nacre {
namespace {

namespace fs = std::filesystem;

using Result = testing_cli::ToolResult;

class ColorCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("nacre_color_cli_" + std::to_string(::getpid()) + "_" + info->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  static Result Run(const std::string& args, const std::string& stdin_path = "") {
    return testing_cli::RunTool(NACRE_BIN, args, stdin_path);
  }
  static void ExpectBadInput(const Result& r, const std::string& needle) {
    testing_cli::ExpectBadInput(r, needle);
  }

  fs::path dir_;
};

CsvTable ParseOut(const Result& r) {
  auto t = ParseCsv(r.out, "stdout");
  EXPECT_TRUE(t.ok()) << t.status().message() << "\n" << r.out;
  return t.ok() ? *t : CsvTable{};
}

TEST_F(ColorCliTest, ColorDiffReproducesSharma) {
  // Sharma, Wu & Dalal (2005) Table 1 (data/test/ciede2000_sharma.csv; extra columns pass through).
  const Result r = Run(std::string("color-diff --formula cie2000 --input '") + NACRE_DATA_DIR +
                       "/test/ciede2000_sharma.csv'");
  ASSERT_EQ(r.status, 0) << r.err;
  const CsvTable t = ParseOut(r);
  ASSERT_EQ(t.rows.size(), 34u);
  ASSERT_EQ(t.header.back(), "dE");
  ASSERT_EQ(t.header.size(), 9u);  // pair, L1..b2, dE00, dE
  const int ref = t.Column("dE00"), got = t.Column("dE");
  for (const auto& row : t.rows) EXPECT_NEAR(row[got], row[ref], 5e-5 + 1e-9) << "pair " << row[0];
  // Input columns are echoed as typed (shortest round-trip form).
  EXPECT_NE(r.out.find("1,50,2.6772,-79.7751,50,0,-82.7485,2.0425,"), std::string::npos) << r.out;
}

TEST_F(ColorCliTest, ColorDiffFormulasAndFactors) {
  const std::string in =
      Write("pairs.csv", "# two pairs\nL1,a1,b1,L2,a2,b2\n50,0,0,53,4,0\n40,10,10,44,10,10\n");
  Result r = Run("color-diff --formula cie76 --input '" + in + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  CsvTable t = ParseOut(r);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0][6], 5);  // √(3² + 4²)
  EXPECT_EQ(t.rows[1][6], 4);

  // ΔE94 of a pure lightness difference is |ΔL| / kL: 4 (graphic arts), 2 (textiles, kL = 2), 1 (--kL 4).
  r = Run("color-diff --formula cie94 --input '" + in + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(ParseOut(r).rows[1][6], 4, 1e-12);
  r = Run("color-diff --formula cie94 --cie94-constants textiles --input '" + in + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(ParseOut(r).rows[1][6], 2, 1e-12);
  r = Run("color-diff --formula cie94 --cie94-constants textiles --kL 4 --input '" + in + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(ParseOut(r).rows[1][6], 1, 1e-12);

  // The default formula is CIEDE2000; --kL 2 halves a pure lightness difference.
  r = Run("color-diff --input '" + in + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  const double d00 = ParseOut(r).rows[1][6];
  EXPECT_NEAR(d00, DeltaE2000({40, 10, 10}, {44, 10, 10}), 1e-15);
  r = Run("color-diff --kL 2 --input '" + in + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(ParseOut(r).rows[1][6], d00 / 2, 1e-12);

  // stdin.
  r = Run("color-diff --formula cie76 --input -", in);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(ParseOut(r).rows[0][6], 5);
}

// Values outside the stated range [-1000, 1000] are bad input naming the row and column: a pair 1e308
// apart printed dE = inf with exit status 0.
TEST_F(ColorCliTest, ColorDiffRefusesValuesOutsideTheStatedRange) {
  const std::string huge = Write("huge.csv", "L1,a1,b1,L2,a2,b2\n50,0,0,53,4,0\n1e308,0,0,-1e308,0,0\n");
  for (const char* formula : {"cie76", "cie94", "cie2000"}) {
    ExpectBadInput(Run(std::string("color-diff --formula ") + formula + " --input '" + huge + "'"),
                   "huge.csv: data row 2, column L1 = 1e+308 is outside [-1000, 1000]");
  }
  const std::string b2 = Write("b2.csv", "L1,a1,b1,L2,a2,b2\n50,0,0,53,4,-1000.5\n");
  ExpectBadInput(Run("color-diff --input '" + b2 + "'"), "data row 1, column b2 = -1000.5 is outside");
  ExpectBadInput(Run("color-diff --input -", b2), "<stdin>: data row 1, column b2");
  // The ends are accepted and give a finite dE.
  const std::string ends = Write("ends.csv", "L1,a1,b1,L2,a2,b2\n1000,1000,1000,-1000,-1000,-1000\n");
  const Result r = Run("color-diff --formula cie76 --input '" + ends + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NEAR(ParseOut(r).rows[0][6], 2000 * std::sqrt(3.0), 1e-9);
}

TEST_F(ColorCliTest, ColorDiffBadInput) {
  const std::string good = Write("good.csv", "L1,a1,b1,L2,a2,b2\n50,0,0,53,4,0\n");
  ExpectBadInput(Run("color-diff --formula cie3000 --input '" + good + "'"),
                 "expected cie76, cie94 or cie2000");
  ExpectBadInput(Run("color-diff --kC 0 --input '" + good + "'"), "kC = 0");
  ExpectBadInput(Run("color-diff --kH nan --input '" + good + "'"), "kH");
  ExpectBadInput(Run("color-diff --formula cie76 --kL 2 --input '" + good + "'"), "--kL");
  ExpectBadInput(Run("color-diff --cie94-constants textiles --input '" + good + "'"), "--cie94-constants");
  ExpectBadInput(Run("color-diff --formula cie94 --cie94-constants paint --input '" + good + "'"),
                 "textiles");
  ExpectBadInput(Run("color-diff --input '" + (dir_ / "missing.csv").string() + "'"), "cannot open");
  ExpectBadInput(Run("color-diff"), "--input");
  const std::string no_b2 = Write("no_b2.csv", "L1,a1,b1,L2,a2\n50,0,0,53,4\n");
  ExpectBadInput(Run("color-diff --input '" + no_b2 + "'"), "no_b2.csv:1: header lacks column 'b2'");
  const std::string bad_num = Write("bad_num.csv", "L1,a1,b1,L2,a2,b2\n50,0,0,53,4,0\n50,x,0,53,4,0\n");
  ExpectBadInput(Run("color-diff --input '" + bad_num + "'"), "bad_num.csv:3: column 'a1' = 'x'");
  const std::string short_row = Write("short.csv", "L1,a1,b1,L2,a2,b2\n50,0,0,53,4\n");
  ExpectBadInput(Run("color-diff --input '" + short_row + "'"), "short.csv:2: 5 fields; expected 6");
  const std::string has_de = Write("has_de.csv", "L1,a1,b1,L2,a2,b2,dE\n50,0,0,53,4,0,1\n");
  ExpectBadInput(Run("color-diff --input '" + has_de + "'"), "'dE'");
}

TEST_F(ColorCliTest, SpectrumToLabFlatAndWhite) {
  const std::string half = Write("half.csv", "nm,value\n380,0.5\n780,0.5\n");
  Result r = Run("spectrum-to-lab --input '" + half + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  CsvTable t = ParseOut(r);
  ASSERT_EQ(t.header, (std::vector<std::string>{"X", "Y", "Z", "L", "a", "b"}));
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_NEAR(t.rows[0][1], 50, 1e-10);
  EXPECT_NEAR(t.rows[0][3], 116 * std::cbrt(0.5) - 16, 1e-10);
  EXPECT_NEAR(t.rows[0][4], 0, 1e-9);
  EXPECT_NEAR(t.rows[0][5], 0, 1e-9);
  const Xyz d65_10 = WhitePoint(Illuminant::kD65, Observer::k10Deg);  // the defaults
  EXPECT_NEAR(t.rows[0][0], d65_10.X / 2, 1e-10);

  const std::string one = Write("one.csv", "nm,value\n300,1\n900,1\n");
  r = Run("spectrum-to-lab --input '" + one + "' --illuminant a --observer 2 --grid 1");
  ASSERT_EQ(r.status, 0) << r.err;
  t = ParseOut(r);
  const Xyz a2 = WhitePoint(Illuminant::kA, Observer::k2Deg);
  EXPECT_NEAR(t.rows[0][0], a2.X, 1e-9);
  EXPECT_NEAR(t.rows[0][2], a2.Z, 1e-9);
  EXPECT_NEAR(t.rows[0][3], 100, 1e-9);
}

TEST_F(ColorCliTest, SpectrumToLabMatchesLibraryAndWarnsOnShortRange) {
  // A coarse, partial spectrum (a yellowish paint from 400 to 700 nm): resampled linearly onto the 5 nm
  // grid and held constant beyond its ends, exactly as the library does.
  const std::string text = "nm,value\n400,0.05\n450,0.06\n500,0.2\n550,0.55\n600,0.7\n700,0.72\n";
  const std::string in = Write("yellow.csv", text);
  const Result r = Run("spectrum-to-lab --input '" + in + "' --illuminant D50 --observer 2 --grid 5");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("400–700 nm"), std::string::npos) << r.err;
  const CsvTable t = ParseOut(r);
  auto s =
      PiecewiseLinearSpectrum::Create({400, 450, 500, 550, 600, 700}, {0.05, 0.06, 0.2, 0.55, 0.7, 0.72});
  ASSERT_TRUE(s.ok());
  auto c = Colorimetry::Create(WavelengthGrid::Uniform(380, 780, 5), Illuminant::kD50, Observer::k2Deg);
  ASSERT_TRUE(c.ok());
  const Xyz xyz = c->ToXyz(*s);
  const Lab lab = XyzToLab(xyz, c->white());
  // Printed with 17 significant digits: equal to the library's doubles.
  EXPECT_EQ(t.rows[0][0], xyz.X);
  EXPECT_EQ(t.rows[0][1], xyz.Y);
  EXPECT_EQ(t.rows[0][2], xyz.Z);
  EXPECT_EQ(t.rows[0][3], lab.L);
  EXPECT_EQ(t.rows[0][4], lab.a);
  EXPECT_EQ(t.rows[0][5], lab.b);
  EXPECT_GT(lab.b, 30);  // yellow
}

TEST_F(ColorCliTest, SpectrumToLabBadInput) {
  const std::string good = Write("good.csv", "nm,value\n380,0.5\n780,0.5\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + good + "' --illuminant F11"),
                 "--illuminant: illuminant 'F11'");
  ExpectBadInput(Run("spectrum-to-lab --input '" + good + "' --observer 5"), "--observer");
  ExpectBadInput(Run("spectrum-to-lab --input '" + good + "' --grid 2"), "--grid");
  const std::string neg = Write("neg.csv", "# measured\nnm,value\n380,0.5\n\n400,-0.01\n780,0.5\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + neg + "'"), "neg.csv:5: column 'value' = -0.01");
  const std::string order = Write("order.csv", "nm,value\n380,0.5\n500,0.5\n450,0.5\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + order + "'"),
                 "order.csv:4: column 'nm' = 450 is not greater");
  const std::string dup = Write("dup.csv", "nm,value\n380,0.5\n380,0.6\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + dup + "'"), "dup.csv:3");
  const std::string zero = Write("zero.csv", "nm,value\n0,0.5\n380,0.6\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + zero + "'"), "zero.csv:2: column 'nm' = 0");
  const std::string header = Write("header.csv", "lambda,R\n380,0.5\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + header + "'"), "header lacks column 'nm'");
  const std::string empty = Write("empty.csv", "nm,value\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + empty + "'"), "no data rows");
  const std::string text = Write("text.csv", "nm,value\n380,high\n");
  ExpectBadInput(Run("spectrum-to-lab --input '" + text + "'"), "text.csv:2: column 'value' = 'high'");
  ExpectBadInput(Run("spectrum-to-lab --input '" + (dir_ / "nope.csv").string() + "'"), "cannot open");
}

}  // namespace
}  // namespace nacre
