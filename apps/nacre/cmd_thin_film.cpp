// `nacre thin-film`: reflectance and transmittance of a thin-film stack (transfer-matrix method) for s, p
// and unpolarised light at one angle over a list of wavelengths, as CSV.
// Reference: docs/commands/thin-film.md; conventions and formulas: docs/optics.md.
#include <charconv>
#include <cmath>
#include <iostream>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "apps/nacre/cli.h"
#include "base/csv.h"
#include "model/optics/thin_film.h"

namespace nacre::cli {
namespace {

constexpr size_t kMaxWavelengths = 1000000;

struct ThinFilmArgs {
  std::string stack;
  std::string nm = "380:780:10";
  double theta_deg = 0;
  std::string side = "front";
  bool absorptance = false;
};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool ParseNumber(std::string_view s, double* v) {
  s = Trim(s);
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return !s.empty() && ec == std::errc() && p == s.data() + s.size() && std::isfinite(*v);
}

// "550", "450,550,650", "380:780:10" (start:stop:step, stop included when on the grid) and mixtures
// "400,500:600:50". Errors name the item (1-based) and what was expected.
StatusOr<std::vector<double>> ParseWavelengthList(std::string_view text) {
  std::vector<double> out;
  size_t start = 0, item = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const size_t end = comma == std::string_view::npos ? text.size() : comma;
    const std::string_view token = text.substr(start, end - start);
    ++item;
    const std::string where = "--nm item " + std::to_string(item) + " '" + std::string(token) + "'";
    if (token.find(':') == std::string_view::npos) {
      double v = 0;
      if (!ParseNumber(token, &v) || !(v > 0)) {
        return Status::Error(where + ": expected a wavelength > 0 nm or a range START:STOP:STEP");
      }
      out.push_back(v);
    } else {
      const size_t c1 = token.find(':');
      const size_t c2 = token.find(':', c1 + 1);
      double a = 0, b = 0, step = 0;
      if (c2 == std::string_view::npos || token.find(':', c2 + 1) != std::string_view::npos ||
          !ParseNumber(token.substr(0, c1), &a) || !ParseNumber(token.substr(c1 + 1, c2 - c1 - 1), &b) ||
          !ParseNumber(token.substr(c2 + 1), &step)) {
        return Status::Error(where + ": expected a range START:STOP:STEP in nm, e.g. 380:780:10");
      }
      if (!(a > 0) || !(b >= a) || !(step > 0)) {
        return Status::Error(where + ": expected 0 < START <= STOP and STEP > 0");
      }
      const double count = std::floor((b - a) / step + 1e-9) + 1;
      if (count > static_cast<double>(kMaxWavelengths)) {
        return Status::Error(where + ": more than " + std::to_string(kMaxWavelengths) + " wavelengths");
      }
      for (long i = 0; i < static_cast<long>(count); ++i) out.push_back(a + static_cast<double>(i) * step);
    }
    if (out.size() > kMaxWavelengths) {
      return Status::Error("--nm: more than " + std::to_string(kMaxWavelengths) + " wavelengths");
    }
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

void Run(const ThinFilmArgs& args) {
  StatusOr<ThinFilmStack> stack_or = ThinFilmStack::Parse(args.stack);
  if (!stack_or.ok()) throw BadInput("--stack: " + stack_or.status().message());
  const ThinFilmStack& stack = *stack_or;
  StatusOr<std::vector<double>> nm_or = ParseWavelengthList(args.nm);
  if (!nm_or.ok()) throw BadInput(nm_or.status().message());
  const std::vector<double>& nm = *nm_or;
  if (!(args.theta_deg >= 0 && args.theta_deg <= 90)) {
    throw BadInput("--theta-i " + FormatDouble(args.theta_deg) +
                   ": expected an angle of incidence in [0, 90] degrees");
  }
  StackSide side = StackSide::kFront;
  if (args.side == "back") {
    side = StackSide::kBack;
  } else if (args.side != "front") {
    throw BadInput("--side '" + args.side + "': expected front or back");
  }
  for (double lambda_nm : nm) {
    const Status s = stack.Check(lambda_nm, side);
    if (!s.ok()) throw BadInput("--stack: " + s.message());
  }

  // Extrapolated materials: one warning line, the program still answers.
  std::vector<double> extrapolated;
  for (double lambda_nm : nm) {
    if (stack.IsExtrapolated(lambda_nm)) extrapolated.push_back(lambda_nm);
  }
  if (!extrapolated.empty()) {
    std::cerr << "nacre: warning: a material of the stack is used outside the range of its data at "
              << extrapolated.size() << " of " << nm.size() << " wavelengths ("
              << FormatDouble(extrapolated.front()) << " nm ...); see `docs/optics.md` for the ranges\n";
  }

  const double cos_theta = std::cos(args.theta_deg * std::numbers::pi / 180);
  std::ostringstream out;
  std::vector<std::string> header = {"nm", "R_s", "R_p", "R", "T_s", "T_p", "T"};
  if (args.absorptance) header.insert(header.end(), {"A_s", "A_p", "A"});
  WriteCsvHeader(out, header);
  std::vector<FilmLayer> layers;
  std::vector<double> row;
  for (double lambda_nm : nm) {
    stack.LayersAt(lambda_nm, &layers);
    const ThinFilmResult r = ThinFilmRT(stack.front().Index(lambda_nm), layers, stack.back().Index(lambda_nm),
                                        lambda_nm, args.theta_deg == 90 ? 0.0 : cos_theta, side);
    row = {lambda_nm, r.R.s, r.R.p, r.R_unpolarized(), r.T.s, r.T.p, r.T_unpolarized()};
    if (args.absorptance) row.insert(row.end(), {r.A.s, r.A.p, r.A_unpolarized()});
    WriteCsvRow(out, row);
  }
  WriteStdoutOrFail(out.str());
}

void Setup(CLI::App& app) {
  auto args = std::make_shared<ThinFilmArgs>();
  CLI::App* sub = app.add_subcommand(
      "thin-film",
      "Reflectance and transmittance of a thin-film stack (transfer-matrix method) for s, p and unpolarised "
      "light; prints CSV nm,R_s,R_p,R,T_s,T_p,T");
  sub->add_option("--stack", args->stack,
                  "Media from the incident to the exit medium separated by '|', inner ones as "
                  "MEDIUM:THICKNESS_NM; a MEDIUM is a number, n+ki (k >= 0) or a material name, e.g. "
                  "1.5|TiO2_rutile:60|mica:300|TiO2_rutile:60|1.5")
      ->required();
  sub->add_option("--nm", args->nm,
                  "Wavelengths in nm: comma-separated values and/or ranges START:STOP:STEP (STOP included)")
      ->capture_default_str();
  CLI::Option* theta =
      sub->add_option("--theta-i", args->theta_deg,
                      "Angle of incidence in degrees from the normal, in the incident medium, 0-90")
          ->capture_default_str();
  AddDeprecatedSpelling(sub, "--theta-deg", theta, &args->theta_deg);
  sub->add_option("--side", args->side,
                  "front: light arrives through the first medium of --stack; back: through the last")
      ->capture_default_str();
  sub->add_flag("--absorptance", args->absorptance, "Also print A_s,A_p,A = 1 - R - T");
  sub->callback([args] { Run(*args); });
}

}  // namespace
}  // namespace nacre::cli

NACRE_REGISTER_COMMAND(nacre::cli::Setup);
