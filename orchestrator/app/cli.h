#pragma once
// What every `tetragel` command group shares: exit codes, the output format option, the
// results-database option and the registration hook main.cpp calls.
//
// Adding a command group (run, status, query, plot, ...): write app/cmd_NAME.cpp with a
// function `void add_NAME_commands(CLI::App&, Context&)` that adds its subcommands and sets
// context.action in their callbacks, declare it below and add one row to kCommandGroups in
// main.cpp. Nothing else changes.
#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>
#include <stdexcept>
#include <string>

#include "orchestrator/store/migrations.h"

namespace tetragel::app {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,       // anything that is not the user's input: I/O, database, a bug
  kExitInvalidInput = 2,  // bad arguments or bad files; the message says what and where
};

// Thrown by a command for an invalid argument combination; main prints it and exits with 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Format { kTable, kCsv, kJson };

struct Context {
  std::string database{store::kDefaultDatabasePath};
  // The selected command's work, set by its parse callback and run by main after parsing, so
  // that parse errors never leave half-done work.
  std::function<int()> action;
  // The whole command line, for provenance (synthetic data records how it was made).
  std::string command_line;
};

// --format table|csv|json (table by default).
void add_format_option(CLI::App& command, Format& format);
// --db PATH (default results/tetragel.db).
void add_database_option(CLI::App& command, Context& context);

// Command groups.
void add_recordings_commands(CLI::App& app, Context& context);
void add_synth_command(CLI::App& app, Context& context);

}  // namespace tetragel::app
