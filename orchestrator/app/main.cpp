// tetragel: the campaign orchestrator's command line. Each command group lives in its own
// file (cmd_*.cpp) and is listed once in kCommandGroups; see cli.h.
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/app/cli.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/store/database.h"
#include "solver/version.h"

namespace {

using tetragel::app::Context;

struct CommandGroup {
  const char* name;  // for reading this table; CLI11 has the real names
  void (*add)(CLI::App&, Context&);
};

constexpr CommandGroup kCommandGroups[] = {
    {"recordings", tetragel::app::add_recordings_commands},
    {"synth", tetragel::app::add_synth_command},
    {"run", tetragel::app::add_run_commands},
    {"status", tetragel::app::add_status_command},
    {"query", tetragel::app::add_query_commands},
    {"plot", tetragel::app::add_plot_command},
    {"repair", tetragel::app::add_repair_command},
    {"diagnose", tetragel::app::add_diagnose_command},
    {"verify", tetragel::app::add_verify_command},
};

std::string join_arguments(int argc, char** argv) {
  std::string out = "tetragel";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    out += ' ';
    if (arg.find_first_of(" \t\"'$") != std::string::npos || arg.empty()) {
      out += '\'' + arg + '\'';
    } else {
      out += arg;
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tetragel: DEM campaigns for hydrogel beads, and the laboratory recordings they "
      "are compared with"};
  app.set_version_flag("--version",
                       std::string(tetragel::kSolverVersion) + " (" + tetragel::kSolverBuild + ")");
  app.require_subcommand(1);
  Context context;
  context.command_line = join_arguments(argc, argv);
  for (const CommandGroup& group : kCommandGroups) group.add(app, context);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = app.exit(error);
    return code == 0 ? tetragel::app::kExitOk : tetragel::app::kExitInvalidInput;
  }
  if (!context.action) {
    std::cerr << app.help();
    return tetragel::app::kExitInvalidInput;
  }
  try {
    return context.action();
  } catch (const tetragel::recordings::InvalidInput& error) {
    std::cerr << "error: invalid input\n" << tetragel::recordings::format_issues(error.issues());
    return tetragel::app::kExitInvalidInput;
  } catch (const tetragel::app::UsageError& error) {
    std::cerr << "error: " << error.what() << '\n';
    return tetragel::app::kExitInvalidInput;
  } catch (const tetragel::store::Error& error) {
    std::cerr << "error: database: " << error.what() << '\n';
    return tetragel::app::kExitFailure;
  } catch (const std::exception& error) {
    std::cerr << "error: " << error.what() << '\n';
    return tetragel::app::kExitFailure;
  }
}
