#include "orchestrator/app/cli.h"

#include <map>

namespace tetragel::app {

void add_format_option(CLI::App& command, Format& format) {
  static const std::map<std::string, Format> kFormats{
      {"table", Format::kTable}, {"csv", Format::kCsv}, {"json", Format::kJson}};
  command.add_option("--format", format, "Output format: table (default), csv or json")
      ->transform(CLI::CheckedTransformer(kFormats, CLI::ignore_case));
}

void add_database_option(CLI::App& command, Context& context) {
  command.add_option("--db", context.database, "Results database (SQLite)")->capture_default_str();
}

}  // namespace tetragel::app
