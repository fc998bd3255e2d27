// Runs the `nacre thin-film` command (path in NACRE_TOOL) as a user would: its CSV must equal the library's
// evaluation of the same stack at full precision, and bad input must exit 2 with one line on stderr naming
// the offending token.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "base/csv.h"
#include "model/optics/thin_film.h"
#include "tests/cli/nacre_process.h"

namespace nacre {
namespace {

using testing_cli::CountLines;
using testing_cli::ToolResult;

ToolResult RunThinFilm(const std::string& args) {
  return testing_cli::RunTool(NACRE_TOOL, "thin-film " + args);
}

TEST(ThinFilmCliTest, OutputEqualsLibrary) {
  const std::string stack_text = "1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5";
  const ToolResult r = RunThinFilm("--stack '" + stack_text + "' --nm 450,500:600:25 --theta-i 30");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  StatusOr<CsvTable> table = ParseCsv(r.out, "stdout", {"nm", "R_s", "R_p", "R", "T_s", "T_p", "T"});
  ASSERT_TRUE(table.ok()) << table.status().message() << "\n" << r.out;
  ASSERT_EQ(table->rows.size(), 6u);
  EXPECT_EQ(table->header, (std::vector<std::string>{"nm", "R_s", "R_p", "R", "T_s", "T_p", "T"}));
  const double expected_nm[] = {450, 500, 525, 550, 575, 600};
  const ThinFilmStack stack = *ThinFilmStack::Parse(stack_text);
  const double cos_theta = std::cos(30 * std::numbers::pi / 180);
  for (size_t i = 0; i < 6; ++i) {
    const auto& row = table->rows[i];
    EXPECT_EQ(row[0], expected_nm[i]);
    const ThinFilmResult e = stack.Evaluate(expected_nm[i], cos_theta);
    // Full precision ("%.17g") round-trips the doubles exactly.
    EXPECT_EQ(row[1], e.R.s);
    EXPECT_EQ(row[2], e.R.p);
    EXPECT_EQ(row[3], e.R_unpolarized());
    EXPECT_EQ(row[4], e.T.s);
    EXPECT_EQ(row[5], e.T.p);
    EXPECT_EQ(row[6], e.T_unpolarized());
    EXPECT_NEAR(row[3] + row[6], 1, 1e-13);
  }
}

TEST(ThinFilmCliTest, DefaultsBackSideAbsorptanceAndWarning) {
  // Default grid 380:780:10 (41 rows) at normal incidence; rutile below 430 nm is flagged on stderr.
  const ToolResult r =
      RunThinFilm("--stack '1|TiO2_rutile:100|0.96+6.69i:15|1.52' --side back --absorptance");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos);
  EXPECT_EQ(CountLines(r.err), 1);
  StatusOr<CsvTable> table = ParseCsv(r.out, "stdout", {"nm", "R", "T", "A_s", "A_p", "A"});
  ASSERT_TRUE(table.ok()) << table.status().message();
  ASSERT_EQ(table->rows.size(), 41u);
  EXPECT_EQ(table->rows.front()[0], 380);
  EXPECT_EQ(table->rows.back()[0], 780);
  const int c_r = table->Column("R"), c_t = table->Column("T"), c_a = table->Column("A");
  for (const auto& row : table->rows) {
    EXPECT_NEAR(row[static_cast<size_t>(c_r)] + row[static_cast<size_t>(c_t)] + row[static_cast<size_t>(c_a)],
                1, 1e-13);
    EXPECT_GT(row[static_cast<size_t>(c_a)], 0);
  }
}

TEST(ThinFilmCliTest, BadInputExitsTwoNamingTheToken) {
  struct Case {
    std::string args;
    std::string must_contain;
  };
  const Case cases[] = {
      {"--stack '1.5|TiO2_rutile|1.5'", "element 2 'TiO2_rutile'"},
      {"--stack '1.5|1.2-0.3i:5|1.5'", "k = -0.3 < 0"},
      {"--stack '1.5|unobtainium:5|1.5'", "unknown material 'unobtainium'"},
      {"--stack '1.5'", "separated by '|'"},
      {"--stack '0.96+6.69i|1.5' --nm 500", "lossless"},
      {"--stack '1|Al|1.5' --nm 500", "element 2 'Al'"},
      {"--stack '1|1.5' --nm 380:x:10", "--nm item 1 '380:x:10'"},
      {"--stack '1|1.5' --nm 500,-3", "--nm item 2 '-3'"},
      {"--stack '1|1.5' --nm 700:400:10", "START <= STOP"},
      {"--stack '1|1.5' --theta-i 95", "--theta-i 95"},
      {"--stack '1|1.5' --side top", "--side 'top'"},
      {"--nm 500", "--stack"},
  };
  for (const Case& c : cases) {
    const ToolResult r = RunThinFilm(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_EQ(r.out, "") << c.args;
    EXPECT_EQ(CountLines(r.err), 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.must_contain), std::string::npos) << c.args << " -> " << r.err;
  }
}

}  // namespace
}  // namespace nacre
