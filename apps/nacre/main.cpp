// nacre: the command-line tool. The command reference is docs/commands/reference.md (its --help-all).
#include <exception>
#include <iostream>

#include "apps/nacre/cli.h"

int main(int argc, char** argv) {
  CLI::App app{"Nacre: appearance of automotive effect paints (spectral BRDF models, the rig, fitting)",
               "nacre"};
  app.set_version_flag("--version",
                       std::string("nacre ") + NACRE_VERSION + " (built for " + NACRE_ARCH_NOTE + ")");
  app.set_help_all_flag("--help-all", "Print the help of every subcommand (docs/commands/reference.md)");
  app.require_subcommand(1);
  nacre::cli::SetupAll(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::RequiredError& e) {
    // A missing or misspelt command: name it and list the commands ("A subcommand is required" does neither).
    const std::string unknown = nacre::cli::UnknownCommandMessage(app);
    std::cerr << "nacre: " << (unknown.empty() ? std::string(e.what()) + " (see --help)" : unknown)
              << std::endl;
    return nacre::cli::kExitBadInput;
  } catch (const CLI::ParseError& e) {
    // CLI11's own message names the option and what it expected; keep it to one line.
    std::cerr << "nacre: " << e.what() << " (see --help)" << std::endl;
    return nacre::cli::kExitBadInput;
  } catch (const nacre::cli::BadInput& e) {
    std::cerr << "nacre: " << e.what() << std::endl;
    return nacre::cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "nacre: internal error: " << e.what() << std::endl;
    return nacre::cli::kExitInternal;
  }
  return nacre::cli::kExitOk;
}
