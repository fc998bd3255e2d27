// Reading and writing the small numeric CSV files Nacre exchanges with users (geometries, colour pairs,
// spectra, BRDF samples). Lines starting with '#' are comments. Errors name the file, line and column.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "base/status.h"

namespace nacre {

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;  // every row has header.size() numbers
  std::vector<int> line_numbers;          // the source line of each row, for messages
  // Index of a column, or -1.
  int Column(const std::string& name) const;
};

// Parses CSV text whose first non-comment line is a header; every later line must hold one finite number
// per column. `source` names the input in error messages. When `required` is not empty, the header must
// contain each of those names (other columns are kept).
StatusOr<CsvTable> ParseCsv(const std::string& text, const std::string& source,
                            const std::vector<std::string>& required = {});
StatusOr<CsvTable> ReadCsvFile(const std::string& path, const std::vector<std::string>& required = {});

// The shortest text that reads back as exactly the same double (std::to_chars), so outputs keep full
// double precision without printing 0.1 as 0.10000000000000001.
std::string FormatDouble(double v);
void WriteCsvRow(std::ostream& os, const std::vector<double>& values);
void WriteCsvHeader(std::ostream& os, const std::vector<std::string>& names);

}  // namespace nacre
