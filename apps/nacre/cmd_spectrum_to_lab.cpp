// `nacre spectrum-to-lab`: CIE XYZ and CIELAB of a reflectance factor spectrum given as a CSV file.
// Reference: docs/commands/spectrum-to-lab.md; integration and formulas: docs/colour.md.
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "base/text_file.h"
#include "model/spectra/color_space.h"
#include "model/spectra/colorimetry.h"

namespace nacre::cli {
namespace {

struct SpectrumToLabArgs {
  std::string input;
  std::string illuminant = "D65";
  std::string observer = "10";
  std::string grid = "10";
};

// Line number (1-based) of each data row, by the same rule as ParseCsv (blank lines and '#' comments are
// skipped; the first remaining line is the header), so that errors about a row can name its line.
std::vector<int> DataRowLines(const std::string& text) {
  std::vector<int> lines;
  std::istringstream is(text);
  std::string line;
  int n = 0;
  bool header = false;
  while (std::getline(is, line)) {
    ++n;
    const size_t b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    lines.push_back(n);
  }
  return lines;
}

void Run(const SpectrumToLabArgs& args) {
  // Options first, so that a bad option is reported before the file is read.
  auto illuminant_or = IlluminantFromString(args.illuminant);
  if (!illuminant_or.ok()) throw BadInput("--illuminant: " + illuminant_or.status().message());
  const Illuminant illuminant = *illuminant_or;
  auto observer_or = ObserverFromString(args.observer);
  if (!observer_or.ok()) throw BadInput("--observer: " + observer_or.status().message());
  auto grid_or = WavelengthGrid::FromStepName(args.grid);
  if (!grid_or.ok()) throw BadInput("--grid: " + grid_or.status().message());

  std::string text, source = args.input;
  if (args.input == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    text = ss.str();
    source = "<stdin>";
  } else {
    text = ValueOrFail(ReadTextFile(args.input));
  }
  const CsvTable table = ValueOrFail(ParseCsv(text, source, {"nm", "value"}));
  const std::vector<int> lines = DataRowLines(text);
  NACRE_CHECK_EQ(lines.size(), table.rows.size());
  if (table.rows.empty()) throw BadInput(source + ": no data rows; expected nm,value lines");
  const size_t c_nm = static_cast<size_t>(table.Column("nm"));
  const size_t c_v = static_cast<size_t>(table.Column("value"));
  std::vector<double> nm, value;
  for (size_t i = 0; i < table.rows.size(); ++i) {
    const std::string where = source + ":" + std::to_string(lines[i]);
    const double lambda_nm = table.rows[i][c_nm], r = table.rows[i][c_v];
    if (!(lambda_nm > 0)) {
      throw BadInput(where + ": column 'nm' = " + FormatDouble(lambda_nm) + "; expected a wavelength > 0 nm");
    }
    if (!nm.empty() && !(lambda_nm > nm.back())) {
      throw BadInput(where + ": column 'nm' = " + FormatDouble(lambda_nm) + " is not greater than " +
                     FormatDouble(nm.back()) + " on the line before; expected increasing wavelengths");
    }
    if (r < 0) {
      throw BadInput(where + ": column 'value' = " + FormatDouble(r) +
                     "; expected a reflectance factor >= 0");
    }
    nm.push_back(lambda_nm);
    value.push_back(r);
  }
  const WavelengthGrid& grid = *grid_or;
  if (nm.front() > grid.nm().front() || nm.back() < grid.nm().back()) {
    std::cerr << "nacre: warning: " << source << " covers " << FormatDouble(nm.front()) << "–"
              << FormatDouble(nm.back()) << " nm, not all of " << FormatDouble(grid.nm().front()) << "–"
              << FormatDouble(grid.nm().back()) << " nm; its end values are held constant beyond\n";
  }
  const auto spectrum = ValueOrFail(PiecewiseLinearSpectrum::Create(std::move(nm), std::move(value)));
  const Colorimetry colorimetry = ValueOrFail(Colorimetry::Create(grid, illuminant, *observer_or));
  const Xyz xyz = colorimetry.ToXyz(spectrum);
  const Lab lab = XyzToLab(xyz, colorimetry.white());

  std::ostringstream out;
  WriteCsvHeader(out, {"X", "Y", "Z", "L", "a", "b"});
  WriteCsvRow(out, {xyz.X, xyz.Y, xyz.Z, lab.L, lab.a, lab.b});
  WriteStdoutOrFail(out.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<SpectrumToLabArgs>();
  CLI::App* sub = app.add_subcommand(
      "spectrum-to-lab",
      "CIE XYZ (Y = 100 for the perfect diffuser) and CIELAB of a reflectance factor spectrum; prints a "
      "header X,Y,Z,L,a,b and one row");
  sub->add_option("--input", args->input,
                  "CSV file with header nm,value: reflectance factor at increasing wavelengths (nm), linear "
                  "between them, held constant beyond the ends ('-': stdin)")
      ->required();
  AddColourOptions(sub, &args->illuminant, &args->observer);
  AddWavelengthGridOption(sub, &args->grid);
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
