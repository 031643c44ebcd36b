// tetragel query envelope | stats | table4 | rate-sweep | jobs   answers from the database
//                (calibration | validation: cmd_calibration.cpp)
// tetragel aggregate                                              brings aggregates up to date
#include <iostream>
#include <memory>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/stats/aggregate.h"

namespace tetragel::app {
namespace {

struct QueryArgs {
  std::string campaign;
  std::optional<double> rate;
  std::vector<double> strains;
  double strain = 0.3;
  std::string state;
  bool no_refresh = false;
  Format format = Format::kTable;
};

struct Selected {
  store::CampaignInfo campaign;
  std::vector<stats::StoredGroup> groups;
};

// The campaign and its aggregate groups (at the rate asked for), brought up to date first
// unless --no-refresh.
Selected select(store::Database& db, const QueryArgs& args) {
  store::JobStore store(db);
  Selected s{resolve_campaign(store, args.campaign), {}};
  if (!args.no_refresh) {
    stats::aggregate_campaign(db, s.campaign.id);
  } else if (!stats::aggregates_current(db, s.campaign.id)) {
    std::cerr << "note: the aggregates of '" << s.campaign.record.name
              << "' are older than its results (tetragel aggregate updates them)\n";
  }
  for (stats::StoredGroup& g : stats::stored_groups(db, s.campaign.id)) {
    if (args.rate && !same_rate(*args.rate, g.key.rate_mm_s)) continue;
    s.groups.push_back(std::move(g));
  }
  if (s.groups.empty()) {
    std::string what = "campaign '" + s.campaign.record.name + "' has no bead realisations";
    if (args.rate) what += " at " + std::to_string(*args.rate) + " mm/s";
    throw UsageError(what);
  }
  return s;
}

nlohmann::json context_of(const Selected& s, const std::string& table) {
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& g : s.groups) {
    groups.push_back({{"rate_mm_s", g.key.rate_mm_s},
                      {"protocol", g.key.protocol},
                      {"param_set_id", g.key.param_set_id},
                      {"jobs", g.n_jobs},
                      {"done", g.n_done},
                      {"failed", g.n_failed},
                      {"pending", g.n_pending},
                      {"partial", g.partial}});
  }
  return {{"campaign", s.campaign.record.name}, {"table", table}, {"groups", groups}};
}

// For people: which realisations the numbers stand for, and a warning when not all are in.
void describe_groups(const Selected& s, Format format) {
  std::ostream& out = format == Format::kTable ? std::cout : std::cerr;
  for (const auto& g : s.groups) {
    if (format != Format::kTable && !g.partial && g.n_failed == 0) continue;
    out << "campaign '" << s.campaign.record.name << "', " << g.key.rate_mm_s << " mm/s "
        << g.key.protocol << ": " << g.n_done << " of " << g.n_jobs << " realisations";
    if (g.n_failed > 0) out << ", " << g.n_failed << " failed (left out)";
    if (g.partial) out << " -- PARTIAL: " << g.n_pending << " not finished";
    out << '\n';
  }
  if (format == Format::kTable) out << '\n';
}

void add_summary(std::vector<Cell>& row, const stats::Summary& s, Format format) {
  row.push_back(count(s.n));
  for (const auto& v : {s.mean, s.s, s.cv, s.min, s.max}) row.push_back(number(v, format));
}

const std::vector<Column> kSummaryColumns = {{"n"}, {"mean"}, {"s"}, {"cv"}, {"min"}, {"max"}};

Table with_summary_columns(std::vector<Column> leading) {
  Table t;
  t.columns = std::move(leading);
  t.columns.insert(t.columns.end(), kSummaryColumns.begin(), kSummaryColumns.end());
  return t;
}

int run_envelope(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  const Selected s = select(db, args);
  Table t = with_summary_columns({{"rate_mm_s"}, {"protocol"}, {"strain"}});
  for (const auto& g : s.groups) {
    for (const stats::EnvelopePoint& p : stats::stored_envelope(db, g.id)) {
      auto row = row_of(number(g.key.rate_mm_s, args.format), g.key.protocol,
                        number(p.strain, args.format));
      add_summary(row, p.force, args.format);
      t.rows.push_back(std::move(row));
    }
  }
  describe_groups(s, args.format);
  if (args.format == Format::kTable) std::cout << "force envelope [N]\n";
  print(std::cout, t, args.format, context_of(s, "envelope"));
  return kExitOk;
}

int run_stats(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  const Selected s = select(db, args);
  const std::vector<double> strains =
      args.strains.empty() ? std::vector<double>{0.2, 0.4, 0.5} : args.strains;
  Table t = with_summary_columns({{"rate_mm_s"}, {"protocol"}, {"strain"}});
  for (const auto& g : s.groups) {
    const auto summaries = stats::force_at_strains(db, s.campaign.id, g.key, strains);
    for (std::size_t i = 0; i < strains.size(); ++i) {
      auto row = row_of(number(g.key.rate_mm_s, args.format), g.key.protocol,
                        number(strains[i], args.format));
      add_summary(row, summaries[i], args.format);
      t.rows.push_back(std::move(row));
    }
  }
  describe_groups(s, args.format);
  if (args.format == Format::kTable) std::cout << "force [N] at the given strains\n";
  print(std::cout, t, args.format, context_of(s, "stats"));
  return kExitOk;
}

int run_table4(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  const Selected s = select(db, args);
  Table t = with_summary_columns({{"rate_mm_s"}, {"protocol"}, {"quantity"}});
  for (const auto& g : s.groups) {
    for (const auto& [name, summary] : stats::stored_scalars(db, g.id)) {
      auto row = row_of(number(g.key.rate_mm_s, args.format), g.key.protocol, name);
      add_summary(row, summary, args.format);
      t.rows.push_back(std::move(row));
    }
  }
  describe_groups(s, args.format);
  if (args.format == Format::kTable) {
    std::cout << "Table 4 statistics (force_at_* in N; *_m in m; *_pa in Pa; cv = s / mean)\n";
  }
  print(std::cout, t, args.format, context_of(s, "table4"));
  return kExitOk;
}

int run_rate_sweep(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  const Selected s = select(db, args);
  Table t = with_summary_columns({{"rate_mm_s"}, {"protocol"}, {"done"}, {"failed"}, {"partial"}});
  for (const auto& g : s.groups) {
    const auto summary = stats::force_at_strains(db, s.campaign.id, g.key, {args.strain});
    auto row = row_of(number(g.key.rate_mm_s, args.format), g.key.protocol, count(g.n_done),
                      count(g.n_failed), g.partial);
    add_summary(row, summary.front(), args.format);
    t.rows.push_back(std::move(row));
  }
  describe_groups(s, args.format);
  if (args.format == Format::kTable) {
    std::cout << "force [N] at strain " << args.strain << " against the compression rate\n";
  }
  nlohmann::json ctx = context_of(s, "rate_sweep");
  ctx["strain"] = args.strain;
  print(std::cout, t, args.format, ctx);
  return kExitOk;
}

int run_jobs(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  const store::CampaignInfo c = resolve_campaign(store, args.campaign);
  std::optional<store::JobState> state;
  if (!args.state.empty()) state = store::parse_job_state(args.state);
  Table t{{{"job_id"},
           {"seed"},
           {"rate_mm_s"},
           {"protocol"},
           {"state"},
           {"attempts"},
           {"failures"},
           {"result_path"},
           {"error"}},
          {}};
  for (const store::JobRow& j : store.jobs(c.id, state)) {
    if (args.rate && !(j.rate_mm_s && same_rate(*j.rate_mm_s, *args.rate))) continue;
    t.rows.push_back(row_of(
        j.job_id, j.seed ? Cell(static_cast<std::int64_t>(store::seed_to_sql(*j.seed))) : Cell(),
        number(j.rate_mm_s, args.format), j.protocol, std::string(store::to_string(j.state)),
        static_cast<std::int64_t>(j.attempts), static_cast<std::int64_t>(j.failures), j.result_path,
        j.error));
  }
  print(std::cout, t, args.format, nlohmann::json{{"campaign", c.record.name}, {"table", "jobs"}});
  return kExitOk;
}

int run_aggregate(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  std::vector<store::CampaignInfo> campaigns;
  if (args.campaign.empty()) {
    campaigns = store.campaigns();
  } else {
    campaigns.push_back(resolve_campaign(store, args.campaign));
  }
  Table t{{{"campaign"},
           {"rate_mm_s"},
           {"protocol"},
           {"jobs"},
           {"done"},
           {"failed"},
           {"partial"},
           {"rewritten"}},
          {}};
  for (const auto& c : campaigns) {
    for (const stats::GroupReport& g : stats::aggregate_campaign(db, c.id)) {
      t.rows.push_back(row_of(c.record.name, number(g.key.rate_mm_s, args.format), g.key.protocol,
                              count(g.n_jobs), count(g.n_done), count(g.n_failed), g.partial,
                              g.rewritten));
    }
  }
  print(std::cout, t, args.format, nlohmann::json{{"table", "aggregate"}});
  return kExitOk;
}

void add_common(CLI::App& command, QueryArgs& args, Context& context, bool with_rate = true) {
  command.add_option("--campaign", args.campaign,
                     "Campaign name (may be left out when the database holds one)");
  if (with_rate) command.add_option("--rate", args.rate, "Only this compression rate [mm/s]");
  command.add_flag("--no-refresh", args.no_refresh,
                   "Read the stored aggregates as they are (default: bring them up to date "
                   "first)");
  add_format_option(command, args.format);
  add_database_option(command, context);
}

}  // namespace

void add_query_commands(CLI::App& app, Context& context) {
  CLI::App* query = app.add_subcommand(
      "query", "Statistics of a campaign's realisations from the results database");
  query->require_subcommand(1);

  auto add = [&](const char* name, const char* help,
                 int (*fn)(const QueryArgs&,
                           const Context&)) -> std::pair<CLI::App*, std::shared_ptr<QueryArgs>> {
    auto args = std::make_shared<QueryArgs>();
    CLI::App* command = query->add_subcommand(name, help);
    add_common(*command, *args, context);
    command->callback([args, fn, &context] {
      context.action = [args, fn, &context] { return fn(*args, context); };
    });
    return {command, args};
  };

  add("envelope",
      "Force envelope on the strain grid (0..0.6 step 0.005): n, mean, s, CV, min, max per rate",
      run_envelope);
  auto [stats_command, stats_args] =
      add("stats", "Force statistics at given strains (default 0.2,0.4,0.5)", run_stats);
  stats_command->add_option("--strains", stats_args->strains, "Strains, e.g. 0.1,0.3")
      ->delimiter(',');
  add("table4",
      "The paper's Table 4 per rate: water count, alginate fraction, F at 0.2/0.4/0.5, apparent "
      "modulus, TAR30, contact-force shares (n, mean, s, CV, min, max)",
      run_table4);
  auto [sweep_command, sweep_args] =
      add("rate-sweep", "Force at one strain (default 0.3) against the compression rate",
          run_rate_sweep);
  sweep_command->add_option("--strain", sweep_args->strain, "Strain (default 0.3)")
      ->check(CLI::Range(0.0, 1.0));
  auto [jobs_command, jobs_args] =
      add("jobs", "The campaign's jobs with state, attempts, result file and error", run_jobs);
  jobs_command->add_option("--state", jobs_args->state, "Only jobs in this state")
      ->check(CLI::IsMember({"queued", "running", "done", "failed"}));
  add_calibration_queries(*query, context);

  auto aggregate_args = std::make_shared<QueryArgs>();
  CLI::App* aggregate = app.add_subcommand(
      "aggregate", "Bring the stored envelopes and Table-4 statistics up to date (idempotent)");
  aggregate->add_option("--campaign", aggregate_args->campaign, "One campaign (default: all)");
  add_format_option(*aggregate, aggregate_args->format);
  add_database_option(*aggregate, context);
  aggregate->callback([aggregate_args, &context] {
    context.action = [aggregate_args, &context] { return run_aggregate(*aggregate_args, context); };
  });
}

}  // namespace tetragel::app
