#pragma once
// What the campaign commands (run, submit, status, query, plot, repair, aggregate) share: their
// registration functions, the results folder, campaign lookup and number formatting.
#include <spdlog/logger.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "orchestrator/app/cli.h"
#include "orchestrator/app/table.h"
#include "orchestrator/campaign/campaign.h"
#include "orchestrator/exec/runner.h"
#include "orchestrator/store/jobs.h"

namespace tetragel::app {

// Command groups (main.cpp lists them).
void add_run_commands(CLI::App& app, Context& context);      // run, submit
void add_status_command(CLI::App& app, Context& context);    // status
void add_query_commands(CLI::App& app, Context& context);    // query ..., aggregate
void add_plot_command(CLI::App& app, Context& context);      // plot
void add_repair_command(CLI::App& app, Context& context);    // repair
void add_diagnose_command(CLI::App& app, Context& context);  // diagnose (cmd_diagnose.cpp)
void add_verify_command(CLI::App& app, Context& context);    // verify (cmd_verify.cpp)
// query calibration, query validation (cmd_calibration.cpp), under `query`.
void add_calibration_queries(CLI::App& query, Context& context);

// The calibration campaign's state and result as JSON (query calibration and its plot): stage,
// active and fixed parameters, points, per-iteration best, ANOVA, the best point with its mean
// curve and the target curve on the aggregation grid.
nlohmann::json calibration_document(store::Database& db, const store::CampaignInfo& campaign);
// Per rate of the campaign: the mean simulated curve against the recording set's replicate mean,
// RMSLE (both forms) over the window and the strain of the largest log ratio. The set is the
// validation campaign's own unless `recordings` names one (required for other kinds).
// A campaign completed from the database before submission: a validation's default rates (every
// monotonic rate of its recording set but the calibration rate); a calibration's target checked.
// UsageError (exit 2) when the recording set or its rate is missing.
campaign::Campaign resolve_with_database(store::Database& db, const campaign::Campaign& campaign);
// Runs the campaign to its end if it is a calibration (printing its summary in `format`) and
// returns the exit code; nullopt for the other kinds.
std::optional<int> run_if_calibration(store::Database& db, const std::string& name,
                                      exec::Executor& executor, const exec::RunOptions& options,
                                      spdlog::logger& log, Format format, bool quiet);
nlohmann::json validation_document(store::Database& db, const store::CampaignInfo& campaign,
                                   const std::string& recordings);

// `tetragel run FILE --quiet [--workers N]` in this process (0 workers: one per core): submits
// the campaign and runs it to its end; returns run's exit code (0 when every job is done).
int run_campaign_file(const std::string& file, std::size_t workers, const Context& context);
// `tetragel diagnose --campaign C... --recordings SET --report DIR [--quasi-static]` in this
// process, printing nothing; returns the report.json document it wrote.
nlohmann::json diagnose_into_report(const std::vector<std::string>& campaigns,
                                    const std::string& recordings,
                                    const std::filesystem::path& report, const Context& context,
                                    bool quasi_static = false);

// A script shipped in the source tree's scripts/ (next to schemas/, whose path the build
// records): the plot scripts.
std::filesystem::path shipped_script(const std::string& file_name);
// Runs argv[0] with its arguments (no shell) and waits: its exit status, 127 when it cannot be
// executed, 128 + the signal when it was killed.
int run_program(const std::vector<std::string>& argv);

// --results DIR; empty means the folder of the database (results/ for the default database).
std::filesystem::path results_root(const Context& context, const std::string& results_option);
void add_results_option(CLI::App& command, std::string& results);

// How to open the results database: WAL on local disks, the rollback journal where WAL's shared
// memory is unsafe (the database's folder is on NFS, SMB, Lustre, GPFS, BeeGFS, Ceph or FUSE).
// TETRAGEL_DB_JOURNAL=wal|delete overrides the detection.
store::DatabaseOptions database_options(const Context& context);
// Opens (creating) the results database with those options and migrates it.
store::Database open_database(const Context& context);
// Opens an existing results database (a status or query must not create one).
store::Database open_existing_database(const Context& context);

// The named campaign, or the only one when `name` is empty; UsageError otherwise (listing the
// campaigns there are).
store::CampaignInfo resolve_campaign(store::JobStore& store, const std::string& name);

// A logger writing to results_root/<campaign>/campaign.log (appending), and warnings and
// errors to stderr unless quiet.
std::shared_ptr<spdlog::logger> campaign_logger(const std::filesystem::path& results_root,
                                                const std::string& campaign, bool quiet);

// Numbers in tables: 4 significant digits in table format (columns mix newtons, pascals and
// counts), full precision in CSV and JSON.
Cell number(std::optional<double> value, Format format);
Cell count(std::size_t value);

// Rates as given on a command line match stored ones within 1e-9 mm/s.
bool same_rate(double a, double b);

}  // namespace tetragel::app
