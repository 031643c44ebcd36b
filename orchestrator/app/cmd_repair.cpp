// tetragel repair [--campaign NAME] [--dry-run]
// Checks the store against the result files and fixes what is safe to fix, one line per finding:
//   database      PRAGMA integrity_check and foreign_key_check (reported; not fixable here)
//   stale         running jobs whose owner is gone or silent -> re-queued
//   done jobs     result missing, truncated or not matching its SHA-256 (every file is hashed)
//                 -> results removed, job re-queued (the next run redoes it)
//   partial       <job>.h5.tmp.<pid> left by a solver that died while writing (pid gone) -> removed
//   unrecorded    <job>.h5 of a job that is not done (its attempt died after the rename, before
//                 the record) -> kept; the next attempt replaces it
//   orphan        .h5 files no job of the campaign names -> kept, reported
//   aggregates    brought up to date
#include <iostream>
#include <memory>
#include <regex>
#include <set>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/stats/aggregate.h"

namespace tetragel::app {
namespace {

namespace fs = std::filesystem;

struct RepairArgs {
  std::string campaign;
  std::string results;
  bool dry_run = false;
  int grace_s = 120;
  Format format = Format::kTable;
};

int run_repair(const RepairArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  Table t{{{"check"}, {"subject"}, {"action"}, {"detail"}}, {}};
  bool unfixable = false;
  auto add = [&](const std::string& check, const std::string& subject, const std::string& action,
                 const std::string& detail) {
    t.rows.push_back(row_of(check, subject, action, detail));
  };
  const char* fix = args.dry_run ? "would re-queue" : "re-queued";

  {
    store::Statement integrity = db.prepare("PRAGMA integrity_check");
    while (integrity.step()) {
      const std::string line = integrity.column_text(0);
      if (line != "ok") unfixable = true;
      add("database", db.path().string(), line == "ok" ? "ok" : "CORRUPT", line);
    }
    store::Statement keys = db.prepare("PRAGMA foreign_key_check");
    while (keys.step()) {
      unfixable = true;
      add("database", keys.column_text(0), "BROKEN REFERENCE",
          "row " + keys.column_text(1) + " refers to a missing row of " + keys.column_text(2));
    }
  }

  const store::ReapOptions reap{std::chrono::seconds(args.grace_s),
                                store::owner_alive_on_this_host};
  for (const store::Requeue& r : args.dry_run ? store.stale_jobs(reap) : store.reap(reap)) {
    add("stale", r.job_id, fix, r.reason);
  }

  std::vector<store::CampaignInfo> campaigns;
  if (args.campaign.empty()) {
    campaigns = store.campaigns();
  } else {
    campaigns.push_back(resolve_campaign(store, args.campaign));
  }
  const fs::path root = results_root(context, args.results);
  const std::regex partial_name(R"((.*)\.h5\.tmp\.([0-9]+))");
  for (const store::CampaignInfo& c : campaigns) {
    for (const store::Requeue& r :
         store.verify_done(c.id, store::VerifyMode::kFull, !args.dry_run)) {
      add("done jobs", r.job_id, fix, r.reason);
    }
    // Files in the campaign's folder against what the store says of them.
    std::set<std::string> recorded, known;
    for (const store::JobRow& j : store.jobs(c.id)) {
      known.insert(j.job_id);
      if (!j.result_path.empty()) {
        recorded.insert(fs::path(j.result_path).lexically_normal().string());
      }
    }
    const fs::path dir = root / c.record.name;
    if (!fs::is_directory(dir)) continue;
    for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
      if (!e.is_regular_file()) continue;
      const std::string name = e.path().filename().string();
      std::smatch m;
      if (std::regex_match(name, m, partial_name)) {
        if (store::process_running(std::stoll(m[2].str()))) {
          add("partial", e.path().string(), "kept", "its writer (pid " + m[2].str() + ") runs");
        } else {
          if (!args.dry_run) fs::remove(e.path());
          add("partial", e.path().string(), args.dry_run ? "would remove" : "removed",
              "left by a solver that died while writing");
        }
        continue;
      }
      if (e.path().extension() != ".h5") continue;
      const std::string job = e.path().stem().string();
      if (recorded.count(fs::absolute(e.path()).lexically_normal().string()) > 0) continue;
      if (known.count(job) > 0) {
        add("unrecorded", e.path().string(), "kept",
            "job " + short_id(job) + " is not done; its next attempt replaces the file");
      } else {
        add("orphan", e.path().string(), "kept",
            "no job of campaign '" + c.record.name + "' has this id");
      }
    }
    if (!args.dry_run) {
      std::size_t rewritten = 0;
      for (const stats::GroupReport& g : stats::aggregate_campaign(db, c.id)) {
        rewritten += g.rewritten ? 1 : 0;
      }
      if (rewritten > 0) {
        add("aggregates", c.record.name, "refreshed",
            std::to_string(rewritten) + " group(s) were out of date");
      }
    }
  }
  if (args.format == Format::kTable) {
    std::cout << (args.dry_run ? "repair (dry run) of " : "repair of ") << db.path().string()
              << ": " << t.rows.size() << " finding(s)\n\n";
  }
  print(std::cout, t, args.format,
        nlohmann::json{{"database", context.database}, {"dry_run", args.dry_run}});
  return unfixable ? kExitFailure : kExitOk;
}

}  // namespace

void add_repair_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<RepairArgs>();
  CLI::App* repair = app.add_subcommand(
      "repair",
      "Check the store against the result files (missing, truncated, checksum mismatch, partial "
      "and orphan files, stale running jobs) and fix what is safe to fix, reporting each action");
  repair->add_option("--campaign", args->campaign, "One campaign (default: all)");
  repair->add_flag("--dry-run,-n", args->dry_run, "Report only; change nothing");
  repair
      ->add_option("--grace", args->grace_s,
                   "Running jobs silent for longer than this [s] count as stale (default 120)")
      ->check(CLI::Range(2, 86400));
  add_results_option(*repair, args->results);
  add_format_option(*repair, args->format);
  add_database_option(*repair, context);
  repair->callback([args, &context] {
    context.action = [args, &context] { return run_repair(*args, context); };
  });
}

}  // namespace tetragel::app
