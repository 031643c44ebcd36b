// tetragel status [--campaign NAME] [--format table|csv|json | --json]
#include <iostream>
#include <memory>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/stats/aggregate.h"

namespace tetragel::app {
namespace {

struct StatusArgs {
  std::string campaign;
  Format format = Format::kTable;
  bool json = false;
  bool all_jobs = false;
};

Cell seed_cell(const std::optional<std::uint64_t>& seed) {
  if (!seed) return std::monostate{};
  return static_cast<std::int64_t>(store::seed_to_sql(*seed));
}

std::string aggregates_state(store::Database& db, std::int64_t campaign_id,
                             const store::StateCounts& c) {
  const auto groups = stats::stored_groups(db, campaign_id);
  if (groups.empty()) return c.done > 0 ? "stale" : "none";
  if (!stats::aggregates_current(db, campaign_id)) return "stale";
  for (const auto& g : groups) {
    if (g.partial) return "partial";
  }
  return "complete";
}

int run_overview(store::JobStore& store, Format format, const Context& context) {
  Table table{{{"campaign"},
               {"kind"},
               {"jobs"},
               {"queued"},
               {"running"},
               {"done"},
               {"failed"},
               {"aggregates"},
               {"updated_at"}},
              {}};
  for (const store::CampaignInfo& c : store.campaigns()) {
    const store::StateCounts n = store.counts(c.id);
    table.rows.push_back(row_of(c.record.name, c.record.kind, count(n.total()), count(n.queued),
                                count(n.running), count(n.done), count(n.failed),
                                aggregates_state(store.database(), c.id, n), c.updated_at));
  }
  print(std::cout, table, format,
        format == Format::kJson ? nlohmann::json{{"database", context.database}}
                                : nlohmann::json(nullptr));
  return kExitOk;
}

int run_campaign_status(store::JobStore& store, const StatusArgs& args, Format format,
                        const Context& context) {
  const store::CampaignInfo c = resolve_campaign(store, args.campaign);
  const store::StateCounts n = store.counts(c.id);
  const std::string aggregates = aggregates_state(store.database(), c.id, n);

  Table groups{{{"rate_mm_s"},
                {"protocol"},
                {"param_set"},
                {"jobs"},
                {"queued"},
                {"running"},
                {"done"},
                {"failed"}},
               {}};
  const std::vector<store::GroupCounts> group_counts = store.group_counts(c.id);
  const store::TimeScaleSummary time_scale = store.time_scale_summary(c.id);
  const std::size_t smaller_step_done = store.smaller_step_done(c.id);
  for (const store::GroupCounts& g : group_counts) {
    groups.rows.push_back(row_of(number(g.rate_mm_s, format), g.protocol, short_id(g.param_set_id),
                                 count(g.counts.total()), count(g.counts.queued),
                                 count(g.counts.running), count(g.counts.done),
                                 count(g.counts.failed)));
  }
  Table jobs{{{"job"},
              {"seed"},
              {"rate_mm_s"},
              {"state"},
              {"attempts"},
              {"failures"},
              {"host"},
              {"pid"},
              {"heartbeat_age_s", 1},
              {"error"}},
             {}};
  // A person reading a table wants what needs attention; scripts get every job.
  std::vector<store::JobRow> listed;
  if (format != Format::kTable || args.all_jobs) {
    listed = store.jobs(c.id);
  } else {
    listed = store.jobs(c.id, store::JobState::kRunning);
    for (store::JobRow& j : store.jobs(c.id, store::JobState::kFailed)) {
      listed.push_back(std::move(j));
    }
  }
  if (format == Format::kJson) {
    nlohmann::json group_list = nlohmann::json::array();
    for (const store::GroupCounts& g : group_counts) {
      group_list.push_back({{"rate_mm_s", g.rate_mm_s},
                            {"protocol", g.protocol},
                            {"param_set_id", g.param_set_id},
                            {"jobs", g.counts.total()},
                            {"queued", g.counts.queued},
                            {"running", g.counts.running},
                            {"done", g.counts.done},
                            {"failed", g.counts.failed}});
    }
    nlohmann::json job_list = nlohmann::json::array();
    for (const store::JobRow& j : listed) {
      auto optional = [](const auto& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
      job_list.push_back({{"job_id", j.job_id},
                          {"kind", store::to_string(j.kind)},
                          {"seed", optional(j.seed)},
                          {"rate_mm_s", optional(j.rate_mm_s)},
                          {"state", store::to_string(j.state)},
                          {"attempts", j.attempts},
                          {"failures", j.failures},
                          {"host", j.host},
                          {"pid", optional(j.pid)},
                          {"heartbeat_age_s", optional(j.heartbeat_age_s)},
                          {"exit_status", optional(j.exit_status)},
                          {"signal", optional(j.signal)},
                          {"time_step_factor", optional(j.time_step_factor)},
                          {"error", j.error},
                          {"result_path", j.result_path}});
    }
    const nlohmann::json doc{{"database", context.database},
                             {"campaign", c.record.name},
                             {"kind", c.record.kind},
                             {"description", c.record.description},
                             {"jobs", n.total()},
                             {"queued", n.queued},
                             {"running", n.running},
                             {"done", n.done},
                             {"failed", n.failed},
                             {"aggregates", aggregates},
                             {"retries", c.record.retries},
                             {"on_failure", c.record.on_failure},
                             {"unstable_step_halvings", c.record.unstable_step_halvings},
                             {"smaller_step_done", smaller_step_done},
                             {"time_scale", time_scale.json()},
                             {"groups", std::move(group_list)},
                             {"job_list", std::move(job_list)}};
    std::cout << doc.dump(2) << '\n';
    return kExitOk;
  }
  for (const store::JobRow& j : listed) {
    jobs.rows.push_back(
        row_of(format == Format::kTable ? short_id(j.job_id) : j.job_id, seed_cell(j.seed),
               number(j.rate_mm_s, format), std::string(store::to_string(j.state)),
               static_cast<std::int64_t>(j.attempts), static_cast<std::int64_t>(j.failures), j.host,
               cell(j.pid), cell(j.heartbeat_age_s), j.error));
  }

  if (format == Format::kCsv) {
    print(std::cout, jobs, format);
    return kExitOk;
  }
  std::cout << "campaign '" << c.record.name << "' (" << c.record.kind << "): " << n.done << " of "
            << n.total() << " done, " << n.running << " running, " << n.failed << " failed, "
            << n.queued << " queued; aggregates " << aggregates
            << "; failure policy: " << c.record.retries << " retries, " << c.record.on_failure;
  if (c.record.unstable_step_halvings > 0)
    std::cout << ", up to " << c.record.unstable_step_halvings << " step halvings when unstable";
  std::cout << "\n";
  if (smaller_step_done > 0) {
    std::cout << smaller_step_done
              << " job(s) done with a smaller protocol time step after going unstable "
                 "(attempts.time_step_factor)\n";
  }
  if (time_scale.checked > 0) {
    std::cout << "time-scale check (docs/mechanisms.md §3): " << time_scale.unresolved << " of "
              << time_scale.checked << " realisations with a mechanism not resolved";
    if (time_scale.least) std::cout << ", least " << *time_scale.least << " wave times of the bead";
    std::cout << '\n';
  }
  if (!groups.rows.empty()) {
    std::cout << '\n';
    print(std::cout, groups, format);
  }
  if (!jobs.rows.empty()) {
    std::cout << '\n' << (args.all_jobs ? "jobs:" : "running and failed jobs:") << '\n';
    print(std::cout, jobs, format);
  }
  return kExitOk;
}

int run_status(const StatusArgs& args, const Context& context) {
  const Format format = args.json ? Format::kJson : args.format;
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  if (args.campaign.empty()) return run_overview(store, format, context);
  return run_campaign_status(store, args, format, context);
}

}  // namespace

void add_status_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<StatusArgs>();
  CLI::App* status = app.add_subcommand(
      "status", "Campaigns and their jobs: queued, running, done, failed (with reasons)");
  status->add_option("--campaign", args->campaign, "One campaign in detail");
  status->add_flag("--json", args->json, "Same as --format json");
  status->add_flag("--all", args->all_jobs, "List every job, not only running and failed ones");
  add_format_option(*status, args->format);
  add_database_option(*status, context);
  status->callback([args, &context] {
    context.action = [args, &context] { return run_status(*args, context); };
  });
}

}  // namespace tetragel::app
