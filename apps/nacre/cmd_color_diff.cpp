// `nacre color-diff`: colour differences (ΔE*ab, ΔE*94, CIEDE2000) of the Lab pairs in a CSV file.
// Reference: docs/commands/color-diff.md; formulas: docs/colour.md.
#include <charconv>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "base/range.h"
#include "model/spectra/color_difference.h"

namespace nacre::cli {
namespace {

struct ColorDiffArgs {
  std::string formula = "cie2000";
  std::string input;
  std::string cie94_constants = "graphic-arts";
  double kL = 1, kC = 1, kH = 1;
  CLI::Option* kL_opt = nullptr;
  CLI::Option* kC_opt = nullptr;
  CLI::Option* kH_opt = nullptr;
  CLI::Option* cie94_opt = nullptr;
};

// The stated range of every L*, a*, b* value (docs/commands/color-diff.md): wide enough for any colour
// (L* of a glint ten times the white's reflectance is 234), narrow enough that every formula stays finite
// (a pair 1e308 apart made dE = inf).
constexpr double kMaxAbsLab = 1000;

StatusOr<CsvTable> ReadInput(const std::string& path, const std::vector<std::string>& required) {
  if (path != "-") return ReadCsvFile(path, required);
  std::ostringstream ss;
  ss << std::cin.rdbuf();
  return ParseCsv(ss.str(), "<stdin>", required);
}

// The shortest text that reads back as the same double (so the echoed input columns look as typed,
// "-79.7751" rather than "-79.775099999999995", and lose nothing).
std::string ShortestDouble(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  NACRE_CHECK(r.ec == std::errc()) << "to_chars";
  return std::string(buf, r.ptr);
}

void Run(const ColorDiffArgs& args) {
  const DeltaEFormula formula = ValueOrFail(DeltaEFormulaFromString(args.formula));
  const bool any_k = args.kL_opt->count() + args.kC_opt->count() + args.kH_opt->count() > 0;
  if (formula == DeltaEFormula::kCie76 && any_k)
    throw BadInput("--kL/--kC/--kH: the cie76 formula has no parametric factors; use cie94 or cie2000");
  if (formula != DeltaEFormula::kCie94 && args.cie94_opt->count() > 0)
    throw BadInput("--cie94-constants: applies to --formula cie94 only");

  DeltaE94Params p94 = ValueOrFail(DeltaE94Params::FromName(args.cie94_constants));
  DeltaE2000Params p00;
  // Given factors override the defaults (kL = kC = kH = 1, or kL = 2 for the textiles constants).
  if (args.kL_opt->count()) p94.kL = p00.kL = args.kL;
  if (args.kC_opt->count()) p94.kC = p00.kC = args.kC;
  if (args.kH_opt->count()) p94.kH = p00.kH = args.kH;
  FailIfError(p94.Validate().WithContext("--kL/--kC/--kH"));
  FailIfError(p00.Validate().WithContext("--kL/--kC/--kH"));

  const std::vector<std::string> cols = {"L1", "a1", "b1", "L2", "a2", "b2"};
  const CsvTable table = ValueOrFail(ReadInput(args.input, cols));
  if (table.Column("dE") >= 0) throw BadInput(args.input + ": header already has a 'dE' column");
  int c[6];
  for (int i = 0; i < 6; ++i) c[i] = table.Column(cols[static_cast<size_t>(i)]);

  std::ostringstream out;
  std::vector<std::string> header = table.header;
  header.push_back("dE");
  WriteCsvHeader(out, header);
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const std::vector<double>& row = table.rows[r];
    for (int i = 0; i < 6; ++i) {
      FailIfError(CheckInRange(row[static_cast<size_t>(c[i])], -kMaxAbsLab, kMaxAbsLab,
                               (args.input == "-" ? "<stdin>" : args.input) + ": data row " +
                                   std::to_string(r + 1) + ", column " + cols[static_cast<size_t>(i)]));
    }
    const Lab lab1{row[c[0]], row[c[1]], row[c[2]]};
    const Lab lab2{row[c[3]], row[c[4]], row[c[5]]};
    double dE = 0;
    switch (formula) {
      case DeltaEFormula::kCie76:
        dE = DeltaE76(lab1, lab2);
        break;
      case DeltaEFormula::kCie94:
        dE = DeltaE94(lab1, lab2, p94);
        break;
      case DeltaEFormula::kCie2000:
        dE = DeltaE2000(lab1, lab2, p00);
        break;
    }
    for (double v : row) out << ShortestDouble(v) << ',';
    out << FormatDouble(dE) << '\n';
  }
  WriteStdoutOrFail(out.str());  // all or nothing: no partial output after a bad row
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<ColorDiffArgs>();
  CLI::App* sub = app.add_subcommand(
      "color-diff",
      "Colour difference of each Lab pair in a CSV file (columns L1,a1,b1,L2,a2,b2); prints the "
      "rows with a dE column added");
  sub->add_option("--formula", args->formula, "cie76, cie94 or cie2000 (CIEDE2000)")->capture_default_str();
  sub->add_option("--input", args->input, "CSV file of Lab pairs with header L1,a1,b1,L2,a2,b2 ('-': stdin)")
      ->required();
  args->kL_opt = sub->add_option("--kL", args->kL, "Lightness parametric factor (default 1; 2 for textiles)");
  args->kC_opt = sub->add_option("--kC", args->kC, "Chroma parametric factor (default 1)");
  args->kH_opt = sub->add_option("--kH", args->kH, "Hue parametric factor (default 1)");
  args->cie94_opt =
      sub->add_option("--cie94-constants", args->cie94_constants,
                      "CIE94 application constants: graphic-arts (K1 0.045, K2 0.015) or textiles "
                      "(kL 2, K1 0.048, K2 0.014)")
          ->capture_default_str();
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
