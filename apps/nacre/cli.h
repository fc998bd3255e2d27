// The `nacre` tool's command framework. A subcommand is a file cmd_<name>.cpp that registers a setup
// function at static-initialisation time:
//
//   namespace { void Setup(CLI::App& app) { auto* sub = app.add_subcommand("thin-film", "...");
//                                           sub->callback([...] { ... }); } }
//   NACRE_REGISTER_COMMAND(Setup);
//
// Exit status: 0 success, 2 bad input (one line on stderr saying what is wrong and where), 1 internal
// failure. Inside a callback, bad input is reported by throwing BadInput (or calling Fail with a
// non-OK Status); main() turns it into the line on stderr and exit status 2.
#pragma once

#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/geometry.h"
#include "base/status.h"

namespace nacre::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitBadInput = 2;

struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct InternalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using SetupFn = void (*)(CLI::App& app);
bool RegisterCommand(SetupFn setup);
void SetupAll(CLI::App& app);

// Throws BadInput with the status message when `status` is not OK.
inline void FailIfError(const Status& status) {
  if (!status.ok()) throw BadInput(status.message());
}
template <typename T>
T ValueOrFail(StatusOr<T> s) {
  FailIfError(s.ok() ? Status::Ok() : s.status());
  return std::move(s).value();
}

// Writes a command's whole output to stdout at once (all or nothing: no partial output after a bad row is
// found) and fails as an internal error if stdout cannot take it (a closed pipe, a full disk).
inline void WriteStdoutOrFail(const std::string& text) {
  std::cout << text;
  std::cout.flush();
  if (!std::cout) throw InternalError("writing to stdout failed");
}

// After a parse that failed for want of a (sub)command: "unknown command frobnicate; expected one of: brdf,
// ..." (or "a command is required; ...") for the deepest command parsed; empty when no command is missing.
std::string UnknownCommandMessage(const CLI::App& app);

// Which ends of NumberIn's interval belong to it.
enum class Ends { kClosed, kOpenBelow, kOpenAbove, kOpen };

// The check of a numeric option (a CLI11 validator): a finite number in the interval [lo, hi] (ends as
// given; hi = infinity for no upper bound). Its description states the interval in --help; a failure is
// one line naming the option and the interval ("--quadrature: 0 is not in [1, 256]").
CLI::Validator NumberIn(double lo, double hi, Ends ends = Ends::kClosed);
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// The model options several commands take, each defined here once with its range (`name` gives a prefixed
// spelling, as --fit-threads).
CLI::Option* AddThreadsOption(CLI::App* sub, int* threads, const std::string& help,
                              const std::string& name = "--threads");
CLI::Option* AddQuadratureOption(CLI::App* sub, int* nodes, const std::string& help,
                                 const std::string& name = "--quadrature");
CLI::Option* AddFourierToleranceOption(CLI::App* sub, double* tolerance, const std::string& help,
                                       const std::string& name = "--fourier-tolerance");
// The Monte Carlo detector cone, --detector-half-angle-deg, (0, 20] degrees (--cone-deg until 2026-12-21).
CLI::Option* AddDetectorConeOption(CLI::App* sub, double* half_angle_deg, const std::string& help);

// One name per concept across the commands (docs/commands/README.md, "Option names"): a former spelling of
// `current` (an option already added, writing to `target`) that is still accepted for now, listed under
// "Deprecated" in --help, with `check` (pass the current option's; CLI11 2.1 cannot copy them), and a warning
// on stderr when used ("nacre: --step is deprecated; use --grid"). Giving both spellings is an error.
void WarnDeprecated(const std::string& old_name, const std::string& new_name);
template <typename T>
CLI::Option* AddDeprecatedSpelling(CLI::App* sub, const std::string& old_name, CLI::Option* current,
                                   T* target, const CLI::Validator& check = CLI::Validator()) {
  const std::string new_name = current->get_name();
  // In a "Deprecated" group of --help: CLI11 gives a hidden option (group "") no name in its messages.
  CLI::Option* old = sub->add_option(old_name, *target, "use " + new_name)->group("Deprecated");
  old->check(check);
  old->excludes(current);
  old->each([old_name, new_name](const std::string&) { WarnDeprecated(old_name, new_name); });
  return old;
}
// Option groups that several commands share, each declared here once so that the names, values and help
// agree (docs/commands/README.md, "Option names"):
// - the paint: --paint P.json (`help` for a command-specific role, as fit's start composition); the commands
//   that read nothing but the paint (flake-colors, formulation) also take it as their positional argument;
enum class PaintArg { kOption, kAlsoPositional };
CLI::Option* AddPaintOption(CLI::App* sub, std::string* path,
                            const std::string& help = "paint composition (nacre.paint/1 JSON)",
                            PaintArg form = PaintArg::kOption);
// - the geometries: --geometry G.csv or --astm-e2194 (read with ReadGeometries below);
void AddGeometryOptions(CLI::App* sub, std::string* geometry_csv, bool* astm);
// - the colour: --illuminant D65|D50|A and --observer 2|10 (`when` says when they apply, as "with --output
//   lab"); defaults D65 and 10;
void AddColourOptions(CLI::App* sub, std::string* illuminant, std::string* observer,
                      const std::string& when = "");
// - the wavelength grid: --grid 10|5|1 nm over 380-780 nm (`steps` lists what the command takes), default 10.
CLI::Option* AddWavelengthGridOption(CLI::App* sub, std::string* step,
                                     const std::string& steps = "10, 5 or 1");

// The ray map's merging step (render/raymap.h), [0.01, 10] degrees, default 0.5.
CLI::Option* AddResolutionDegOption(CLI::App* sub, double* resolution_deg, const std::string& help);

// The geometries of a command that takes `--geometry G.csv` (header theta_i,phi_i,theta_o,phi_o, degrees)
// or `--astm-e2194` (astm true: the six ASTM E2194 geometries). A polar angle outside [0, 90) or an empty
// file is bad input naming the row and column.
std::vector<Geometry> ReadGeometries(bool astm, const std::string& geometry_csv);

// Progress of a long job on stderr, for a user who would otherwise see nothing for minutes: silent for the
// first 2 s, then one line at most every 2 s ("nacre: brdf: wavelengths solved: 12 of 41, 9 s"), and a
// closing line ("nacre: brdf: done in 83 s") if anything was printed. The environment variable
// NACRE_PROGRESS_SECONDS (a number >= 0) sets the 2 s, so that tests see every line. Update() may be
// called from any thread.
class Progress {
 public:
  explicit Progress(std::string prefix);
  ~Progress();
  void Update(const std::string& what, size_t done, size_t total);

 private:
  double Seconds() const;
  std::string prefix_;
  std::chrono::steady_clock::time_point start_;
  double quiet_s_ = 2;
  double last_s_ = 0;
  bool printed_ = false;
  std::mutex mutex_;
};

}  // namespace nacre::cli

#define NACRE_CLI_CONCAT_(a, b) a##b
#define NACRE_CLI_CONCAT(a, b) NACRE_CLI_CONCAT_(a, b)
#define NACRE_REGISTER_COMMAND(fn) \
  static const bool NACRE_CLI_CONCAT(nacre_registered_, __LINE__) = ::nacre::cli::RegisterCommand(fn)
