#include "base/csv.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ostream>
#include <sstream>

#include "base/text_file.h"

namespace nacre {
namespace {

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream is(line);
  while (std::getline(is, field, ',')) out.push_back(Trim(field));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

}  // namespace

int CsvTable::Column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

StatusOr<CsvTable> ParseCsv(const std::string& text, const std::string& source,
                            const std::vector<std::string>& required) {
  CsvTable table;
  std::istringstream is(text);
  std::string line;
  int line_no = 0;
  bool have_header = false;
  while (std::getline(is, line)) {
    ++line_no;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    auto fields = SplitFields(t);
    const std::string where = source + ":" + std::to_string(line_no);
    if (!have_header) {
      table.header = fields;
      have_header = true;
      for (const auto& r : required) {
        if (table.Column(r) < 0) {
          std::string expected;
          for (size_t i = 0; i < required.size(); ++i) expected += (i ? "," : "") + required[i];
          return Status::Error(where + ": header lacks column '" + r + "'; expected a header with " +
                               expected);
        }
      }
      continue;
    }
    if (fields.size() != table.header.size()) {
      return Status::Error(where + ": " + std::to_string(fields.size()) + " fields; expected " +
                           std::to_string(table.header.size()) + " as in the header");
    }
    std::vector<double> row(fields.size());
    for (size_t c = 0; c < fields.size(); ++c) {
      const char* begin = fields[c].c_str();
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(begin, &end);
      if (fields[c].empty() || end != begin + fields[c].size() || errno == ERANGE || !std::isfinite(v)) {
        return Status::Error(where + ": column '" + table.header[c] + "' = '" + fields[c] +
                             "'; expected a finite number");
      }
      row[c] = v;
    }
    table.rows.push_back(std::move(row));
    table.line_numbers.push_back(line_no);
  }
  if (!have_header) return Status::Error(source + ": empty; expected a header line and rows");
  return table;
}

StatusOr<CsvTable> ReadCsvFile(const std::string& path, const std::vector<std::string>& required) {
  NACRE_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  return ParseCsv(text, path, required);
}

std::string FormatDouble(double v) {
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void WriteCsvRow(std::ostream& os, const std::vector<double>& values) {
  for (size_t i = 0; i < values.size(); ++i) os << (i ? "," : "") << FormatDouble(values[i]);
  os << '\n';
}

void WriteCsvHeader(std::ostream& os, const std::vector<std::string>& names) {
  for (size_t i = 0; i < names.size(); ++i) os << (i ? "," : "") << names[i];
  os << '\n';
}

}  // namespace nacre
