#include "orchestrator/app/campaign_cli.h"

#include <linux/magic.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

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

namespace {

// statfs(2) magic numbers of file systems shared between machines; those <linux/magic.h> lacks
// are spelt out.
bool network_file_system(const fs::path& dir) {
  struct statfs st {};
  if (::statfs(dir.c_str(), &st) != 0) return false;
  constexpr long kCifs = 0xFF534D42, kSmb2 = 0xFE534D42, kLustre = 0x0BD00BD0, kGpfs = 0x47504653,
                 kBeegfs = 0x19830326, kCeph = 0x00C36400, kFuse = 0x65735546;
  const long type = static_cast<long>(st.f_type);
  for (long network : {static_cast<long>(NFS_SUPER_MAGIC), static_cast<long>(SMB_SUPER_MAGIC),
                       kCifs, kSmb2, kLustre, kGpfs, kBeegfs, kCeph, kFuse}) {
    if (type == network) return true;
  }
  return false;
}

}  // namespace

store::DatabaseOptions database_options(const Context& context) {
  store::DatabaseOptions options;
  if (const char* forced = std::getenv("TETRAGEL_DB_JOURNAL"); forced != nullptr && *forced) {
    const std::string mode = forced;
    if (mode != "wal" && mode != "delete") {
      throw UsageError("TETRAGEL_DB_JOURNAL must be 'wal' or 'delete', not '" + mode + "'");
    }
    options.journal = mode == "wal" ? store::JournalMode::kWal : store::JournalMode::kDelete;
    return options;
  }
  fs::path dir = fs::absolute(context.database).parent_path();
  while (!dir.empty() && !fs::exists(dir) && dir != dir.root_path()) dir = dir.parent_path();
  if (network_file_system(dir)) options.journal = store::JournalMode::kDelete;
  return options;
}

store::Database open_database(const Context& context) {
  return store::open_results_database(context.database, database_options(context));
}

store::Database open_existing_database(const Context& context) {
  if (!fs::exists(context.database)) {
    throw UsageError("no results database at " + context.database +
                     " (submit a campaign first: tetragel run CAMPAIGN.json, or give --db)");
  }
  store::DatabaseOptions options = database_options(context);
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
