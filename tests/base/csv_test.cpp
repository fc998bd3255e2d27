#include "base/csv.h"

#include <gtest/gtest.h>

#include <sstream>

namespace nacre {
namespace {

TEST(CsvTest, ParsesHeaderRowsAndComments) {
  auto t = ParseCsv("# a comment\nL1, a1 ,b1\n1,2,3\n\n4.5,-1e3,0\n", "pairs.csv", {"L1", "b1"});
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ(t->header, (std::vector<std::string>{"L1", "a1", "b1"}));
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[1][1], -1000.0);
  EXPECT_EQ(t->Column("b1"), 2);
  EXPECT_EQ(t->Column("zz"), -1);
}

TEST(CsvTest, ErrorsNameLineAndColumn) {
  auto missing = ParseCsv("nm,value\n", "s.csv", {"nm", "value", "u"});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("s.csv:1: header lacks column 'u'"), std::string::npos)
      << missing.status().message();

  auto bad = ParseCsv("nm,value\n380,0.5\n390,abc\n", "s.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "s.csv:3: column 'value' = 'abc'; expected a finite number");

  auto short_row = ParseCsv("nm,value\n380\n", "s.csv");
  ASSERT_FALSE(short_row.ok());
  EXPECT_EQ(short_row.status().message(), "s.csv:2: 1 fields; expected 2 as in the header");

  EXPECT_FALSE(ParseCsv("nm,value\n380,nan\n", "s.csv").ok());
  EXPECT_FALSE(ParseCsv("nm,value\n380,1e999\n", "s.csv").ok());
  EXPECT_FALSE(ParseCsv("", "s.csv").ok());
  EXPECT_FALSE(ParseCsv("nm,value\n380,\n", "s.csv").ok());
}

TEST(CsvTest, RowsKnowTheirLines) {
  auto t = ParseCsv("# c\na,b\n1,2\n\n3,4\n", "x");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->line_numbers, (std::vector<int>{3, 5}));
}

TEST(CsvTest, ShortestRoundTripFormatting) {
  EXPECT_EQ(FormatDouble(-79.7751), "-79.7751");
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(std::stod(FormatDouble(0.1 + 0.2)), 0.1 + 0.2);
  EXPECT_EQ(FormatDouble(1e-300), "1e-300");
}

TEST(CsvTest, FullPrecisionRoundTrip) {
  const double v = 0.1 + 0.2;
  std::ostringstream os;
  WriteCsvRow(os, {v, 1.0 / 3.0});
  auto t = ParseCsv("a,b\n" + os.str(), "x");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->rows[0][0], v);
  EXPECT_EQ(t->rows[0][1], 1.0 / 3.0);
}

}  // namespace
}  // namespace nacre
