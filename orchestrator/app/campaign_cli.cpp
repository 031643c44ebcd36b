#include "orchestrator/app/campaign_cli.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "orchestrator/store/migrations.h"

namespace tetragel::app {

namespace fs = std::filesystem;

fs::path results_root(const Context& context, const std::string& results_option) {
  if (!results_option.empty()) return fs::absolute(results_option);
  const fs::path db = fs::absolute(context.database);
  return db.parent_path();
}

void add_results_option(CLI::App& command, std::string& results) {
  command.add_option("--results", results,
                     "Folder of the result files (results/<campaign>/...); default: the folder "
                     "of the database");
}

store::Database open_existing_database(const Context& context) {
  if (!fs::exists(context.database)) {
    throw UsageError("no results database at " + context.database +
                     " (submit a campaign first: tetragel run CAMPAIGN.json, or give --db)");
  }
  store::DatabaseOptions options;
  options.create = false;
  return store::open_results_database(context.database, options);
}

store::CampaignInfo resolve_campaign(store::JobStore& store, const std::string& name) {
  if (!name.empty()) {
    if (auto found = store.find_campaign(name)) return *found;
  }
  const auto all = store.campaigns();
  if (name.empty() && all.size() == 1) return all.front();
  std::string list;
  for (const auto& c : all) list += (list.empty() ? "" : ", ") + c.record.name;
  if (list.empty()) list = "none";
  if (name.empty()) {
    throw UsageError("which campaign? give --campaign NAME (campaigns in " +
                     store.database().path().string() + ": " + list + ")");
  }
  throw UsageError("no campaign named '" + name + "' in " + store.database().path().string() +
                   " (campaigns: " + list + ")");
}

std::shared_ptr<spdlog::logger> campaign_logger(const fs::path& root, const std::string& campaign,
                                                bool quiet) {
  fs::create_directories(root / campaign);
  std::vector<spdlog::sink_ptr> sinks;
  auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(
      (root / campaign / "campaign.log").string(), false);
  file->set_level(spdlog::level::info);
  sinks.push_back(file);
  if (!quiet) {
    auto err = std::make_shared<spdlog::sinks::stderr_sink_mt>();
    err->set_level(spdlog::level::warn);
    sinks.push_back(err);
  }
  auto logger =
      std::make_shared<spdlog::logger>("tetragel " + campaign, sinks.begin(), sinks.end());
  logger->set_level(spdlog::level::info);
  logger->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  // Every line reaches the file at once: the log must tell what happened even after kill -9.
  logger->flush_on(spdlog::level::info);
  return logger;
}

Cell number(std::optional<double> value, Format format) {
  if (!value || !std::isfinite(*value)) return std::monostate{};
  if (format != Format::kTable) return *value;
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", *value);
  return std::string(buffer);
}

Cell count(std::size_t value) { return static_cast<std::int64_t>(value); }

bool same_rate(double a, double b) { return std::abs(a - b) <= 1e-9; }

}  // namespace tetragel::app
