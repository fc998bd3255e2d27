#include "apps/nacre/cli.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "base/csv.h"

namespace nacre::cli {
namespace {
std::vector<SetupFn>& Registry() {
  static std::vector<SetupFn> registry;
  return registry;
}
}  // namespace

bool RegisterCommand(SetupFn setup) {
  Registry().push_back(setup);
  return true;
}

namespace {
// Parses an option's text as a double as CLI11 does (the whole text, or not a number).
bool ParseNumber(const std::string& text, double* v) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

// Every floating-point option of every command refuses nan and inf (which CLI11 reads as numbers, and which
// a range check written as `v < lo || v > hi` lets through), before the command sees them.
const CLI::Validator kFinite(
    [](std::string& text) {
      double v = 0;
      if (ParseNumber(text, &v) && !std::isfinite(v)) return text + " is not a finite number";
      return std::string();
    },
    "", "FINITE");

void RefuseNonFiniteNumbers(CLI::App* app) {
  for (CLI::Option* o : app->get_options()) {
    if (o->get_type_name().rfind("FLOAT", 0) == 0) o->check(kFinite);
  }
  for (CLI::App* sub : app->get_subcommands([](CLI::App*) { return true; })) RefuseNonFiniteNumbers(sub);
}
}  // namespace

void SetupAll(CLI::App& app) {
  for (SetupFn fn : Registry()) fn(app);
  RefuseNonFiniteNumbers(&app);
}

std::string UnknownCommandMessage(const CLI::App& app) {
  const CLI::App* at = &app;
  while (!at->get_subcommands().empty()) at = at->get_subcommands().back();
  const std::vector<const CLI::App*> commands = at->get_subcommands([](const CLI::App*) { return true; });
  if (commands.empty() || at->get_require_subcommand_min() == 0) return "";
  std::string names;
  for (const CLI::App* c : commands) names += (names.empty() ? "" : ", ") + c->get_name();
  const std::string parent = at == &app ? "" : at->get_name() + ": ";
  const std::vector<std::string> rest = at->remaining();
  const std::string what = rest.empty() ? "a command is required" : "unknown command " + rest.front();
  return parent + what + "; expected one of: " + names;
}

CLI::Validator NumberIn(double lo, double hi, Ends ends) {
  const bool open_below = ends == Ends::kOpenBelow || ends == Ends::kOpen;
  const bool open_above = ends == Ends::kOpenAbove || ends == Ends::kOpen;
  // "in [lo, hi]", "in (lo, hi]", ... or "> lo" when hi is infinite.
  const std::string interval = std::isinf(hi) ? (open_below ? "> " : ">= ") + FormatDouble(lo)
                                              : std::string(open_below ? "in (" : "in [") + FormatDouble(lo) +
                                                    ", " + FormatDouble(hi) + (open_above ? ")" : "]");
  return CLI::Validator(
      [=](std::string& text) {
        double v = 0;
        if (!ParseNumber(text, &v)) return "'" + text + "' is not a number " + interval;
        if (!std::isfinite(v)) return text + " is not a finite number";
        const bool below = open_below ? !(v > lo) : !(v >= lo);
        const bool above = open_above ? !(v < hi) : !(v <= hi);
        if (below || above) return text + " is not " + interval;
        return std::string();
      },
      interval, "NumberIn");
}

CLI::Option* AddThreadsOption(CLI::App* sub, int* threads, const std::string& help, const std::string& name) {
  return sub->add_option(name, *threads, help)->check(NumberIn(0, 1024));
}
CLI::Option* AddQuadratureOption(CLI::App* sub, int* nodes, const std::string& help,
                                 const std::string& name) {
  return sub->add_option(name, *nodes, help)->check(NumberIn(1, 256));  // fast::FastModelOptions' range
}
CLI::Option* AddFourierToleranceOption(CLI::App* sub, double* tolerance, const std::string& help,
                                       const std::string& name) {
  return sub->add_option(name, *tolerance, help)->check(NumberIn(0, 1, Ends::kOpen));
}
CLI::Option* AddDetectorConeOption(CLI::App* sub, double* half_angle_deg, const std::string& help) {
  CLI::Option* o = sub->add_option("--detector-half-angle-deg", *half_angle_deg, help)
                       ->check(NumberIn(0, 20, Ends::kOpenBelow));
  AddDeprecatedSpelling(sub, "--cone-deg", o, half_angle_deg, NumberIn(0, 20, Ends::kOpenBelow));
  return o;
}

void WarnDeprecated(const std::string& old_name, const std::string& new_name) {
  std::cerr << "nacre: " << old_name << " is deprecated; use " << new_name << std::endl;
}

CLI::Option* AddPaintOption(CLI::App* sub, std::string* path, const std::string& help, PaintArg form) {
  return sub->add_option(form == PaintArg::kAlsoPositional ? "paint,--paint" : "--paint", *path, help);
}

void AddGeometryOptions(CLI::App* sub, std::string* geometry_csv, bool* astm) {
  // Giving both, or neither, is the command's own error, as it may take a third way (scan's --plan).
  sub->add_option(
      "--geometry", *geometry_csv,
      "CSV with header theta_i,phi_i,theta_o,phi_o in degrees (wi toward the light, wo toward the "
      "detector)");
  sub->add_flag("--astm-e2194", *astm, "the six ASTM E2194 multi-angle geometries (45° incidence)");
}

void AddColourOptions(CLI::App* sub, std::string* illuminant, std::string* observer,
                      const std::string& when) {
  const std::string note = when.empty() ? "" : " (" + when + ")";
  sub->add_option("--illuminant", *illuminant, "D65, D50 or A" + note)->default_val("D65");
  sub->add_option("--observer", *observer, "2 (CIE 1931) or 10 (CIE 1964) degrees" + note)->default_val("10");
}

CLI::Option* AddWavelengthGridOption(CLI::App* sub, std::string* step, const std::string& steps) {
  return sub->add_option("--grid", *step, "wavelength step over 380-780 nm: " + steps)->default_val("10");
}

CLI::Option* AddResolutionDegOption(CLI::App* sub, double* resolution_deg, const std::string& help) {
  return sub->add_option("--resolution-deg", *resolution_deg, help)
      ->check(NumberIn(0.01, 10))
      ->default_val(0.5);
}

std::vector<Geometry> ReadGeometries(bool astm, const std::string& geometry_csv) {
  std::vector<Geometry> out;
  if (astm) {
    for (const auto& g : AstmE2194Geometries()) out.push_back(g.geometry);
    return out;
  }
  const CsvTable t = ValueOrFail(ReadCsvFile(geometry_csv, {"theta_i", "phi_i", "theta_o", "phi_o"}));
  const int ti = t.Column("theta_i"), pi = t.Column("phi_i"), to = t.Column("theta_o"),
            po = t.Column("phi_o");
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    Geometry g{{row[ti], row[pi]}, {row[to], row[po]}};
    for (auto [v, name] : {std::pair{g.in.theta_deg, "theta_i"}, {g.out.theta_deg, "theta_o"}})
      if (!(v >= 0 && v < 90))
        throw BadInput(geometry_csv + ": data row " + std::to_string(r + 1) + ", column " + name + " = " +
                       FormatDouble(v) + "; expected a polar angle in [0, 90) degrees");
    out.push_back(g);
  }
  if (out.empty())
    throw BadInput(geometry_csv + ": no geometries; expected rows of theta_i,phi_i,theta_o,phi_o");
  return out;
}

Progress::Progress(std::string prefix)
    : prefix_(std::move(prefix)), start_(std::chrono::steady_clock::now()) {
  if (const char* env = std::getenv("NACRE_PROGRESS_SECONDS")) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(env, &end);
    if (end == env || *end != '\0' || errno != 0 || !(v >= 0) || !std::isfinite(v))
      throw BadInput(std::string("NACRE_PROGRESS_SECONDS: '") + env + "'; expected a number of seconds >= 0");
    quiet_s_ = v;
  }
}

Progress::~Progress() {
  if (printed_)
    std::cerr << prefix_ << ": done in " << static_cast<long>(std::lround(Seconds())) << " s" << std::endl;
}

double Progress::Seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::Update(const std::string& what, size_t done, size_t total) {
  std::lock_guard<std::mutex> lock(mutex_);
  const double t = Seconds();
  if (t < quiet_s_ || (printed_ && t - last_s_ < quiet_s_)) return;
  last_s_ = t;
  printed_ = true;
  std::cerr << prefix_ << ": " << what << ": " << done << " of " << total << ", "
            << static_cast<long>(std::lround(t)) << " s" << std::endl;
}

}  // namespace nacre::cli
