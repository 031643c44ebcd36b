// tetragel diagnose --campaign SIM --recordings SET [--holdout rate|protocol|none] [--report DIR]
//                   [--format table|json]
// Issue 8 §3: Locate (where the campaign's ensembles and the recordings differ beyond their
// scatter, and with what pattern), then Name / Model / Show at the screening level (which candidate
// explains it on held-out recordings, its settings, the held-out RMSLE before and after by the
// surrogate). orchestrator/diagnose, docs/diagnose.md.
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/locate_inputs.h"
#include "orchestrator/diagnose/model.h"
#include "orchestrator/diagnose/name.h"
#include "orchestrator/diagnose/report.h"

namespace tetragel::app {

namespace {

struct DiagnoseArgs {
  std::string campaign, recordings, report, format = "table", holdout = "rate";
  std::vector<double> window;
  std::size_t min_run = 10;
  double alpha = 0.05;
  bool quasi_static = false;
};

diagnose::Holdout holdout_from(const std::string& text) {
  if (text == "protocol") return diagnose::Holdout::kProtocol;
  if (text == "none") return diagnose::Holdout::kNone;
  return diagnose::Holdout::kRate;
}

// Name and Model on the groups of one parameter set: the one with the most located entries, or
// the first when nothing is located (a campaign of several parameter sets is named one set at a
// time; the others are noted).
diagnose::Diagnosis name_and_model(const diagnose::LocateResult& located,
                                   const diagnose::LocateInputs& inputs, const DiagnoseArgs& args,
                                   const diagnose::LocateOptions& locate_options) {
  std::map<std::string, std::size_t> count;
  for (const diagnose::Located& l : located.located) ++count[l.param_set_id];
  std::string chosen = inputs.name_groups.empty() ? "" : inputs.name_groups.front().param_set_id;
  std::size_t most = 0;
  for (const auto& [id, n] : count) {
    if (n > most) {
      chosen = id;
      most = n;
    }
  }
  diagnose::Diagnosis d;
  d.param_set_id = chosen;
  std::vector<diagnose::NameGroup> groups;
  for (const diagnose::NameGroup& g : inputs.name_groups) {
    if (g.param_set_id == chosen) groups.push_back(g);
  }
  std::set<std::string> sets;
  for (const diagnose::NameGroup& g : inputs.name_groups) sets.insert(g.param_set_id);
  if (sets.size() > 1) {
    d.notes.push_back("the campaign has " + std::to_string(sets.size()) +
                      " parameter sets; named: " + chosen +
                      (most > 0 ? " (the most located entries)" : " (the first)"));
  }
  diagnose::NameOptions options;
  options.holdout = holdout_from(args.holdout);
  options.grid.start = locate_options.grid_start;
  options.grid.step = locate_options.grid_step;
  options.window_lo = locate_options.window_lo;
  options.window_hi = locate_options.window_hi;
  d.name = diagnose::name_mechanism(groups, options);
  d.model = diagnose::model_settings(d.name, diagnose::model_inputs(groups));
  // Step 4 proper (not done): a solver campaign with d.model[0].run_fragment at the held-out
  // rates, compared like `query validation`, would replace the surrogate's rmsle_after here.
  return d;
}

int run_diagnose(const DiagnoseArgs& args, const Context& context) {
  diagnose::LocateOptions options;
  if (!args.window.empty()) {
    if (args.window.size() != 2 || !(args.window[0] < args.window[1])) {
      throw UsageError("--window takes two strains LO HI with LO < HI");
    }
    options.window_lo = args.window[0];
    options.window_hi = args.window[1];
  }
  options.min_run = args.min_run;
  options.alpha = args.alpha;
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  const store::CampaignInfo info = resolve_campaign(store, args.campaign);
  const stats::StrainGrid grid;
  options.grid_start = grid.start;
  options.grid_step = grid.step;
  diagnose::LocateInputs inputs;
  try {
    diagnose::GatherOptions gather;
    gather.quasi_static = args.quasi_static;
    inputs = diagnose::gather_inputs(db, info.id, args.recordings, grid, gather);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (inputs.groups.empty()) {
    throw UsageError("campaign '" + info.record.name + "' and recording set '" + args.recordings +
                     "' have no protocol and rate in common (with done realisations and analysed "
                     "recordings)");
  }
  const diagnose::LocateResult result = diagnose::locate(inputs.groups, inputs.phases, options);
  const diagnose::ReportContext rc{info.record.name, args.recordings, inputs.not_compared};
  // Name runs whether or not Locate found something: Locate compares rate-group means, Name also
  // sees batches and the replicates' scatter.
  const diagnose::Diagnosis diagnosis = name_and_model(result, inputs, args, options);
  if (!args.report.empty()) diagnose::write_report(args.report, result, rc, &diagnosis);
  if (args.format == "json") {
    std::cout << diagnose::report_json(result, rc, &diagnosis).dump(2) << '\n';
  } else {
    std::cout << diagnose::report_text(result, rc, &diagnosis);
    if (!args.report.empty()) std::cout << "report: " << args.report << "/report.{md,json}\n";
  }
  return kExitOk;
}

}  // namespace

void add_diagnose_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<DiagnoseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "diagnose",
      "Locate where a campaign's ensembles and a recording set differ beyond their scatter (per "
      "protocol, phase, rate and strain window) and the pattern across rates; then name the "
      "missing physics from a registry of candidates scored on held-out recordings, give its "
      "settings and the held-out RMSLE before and after (screening level: surrogates, no solver "
      "run)");
  cmd->add_option("--campaign", args->campaign, "Campaign name (optional with one campaign)");
  cmd->add_option("--recordings", args->recordings, "Recording set to compare with")->required();
  cmd->add_option("--report", args->report, "Folder for report.json and report.md");
  cmd->add_option("--format", args->format, "table (default) or json")
      ->check(CLI::IsMember({"table", "json"}));
  cmd->add_option("--window", args->window, "Strain range compared, LO HI (default 0.02 0.60)")
      ->expected(2);
  cmd->add_option("--min-run", args->min_run,
                  "Consecutive significant grid points that make a window (default 10)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--alpha", args->alpha, "Family-wise error rate (default 0.05)")
      ->check(CLI::Range(1e-9, 0.5));
  cmd->add_option("--holdout", args->holdout,
                  "What Name holds out to score the candidates: rate (leave-one-rate-out, "
                  "default), protocol (leave-one-protocol-out) or none (in sample)")
      ->check(CLI::IsMember({"rate", "protocol", "none"}));
  cmd->add_flag(
      "--quasi-static", args->quasi_static,
      "The model is rate-independent (verify it: docs/bead.md): the campaign's one "
      "simulated rate per protocol stands for every recorded rate (loading branches only)");
  add_database_option(*cmd, context);
  cmd->callback([args, &context] {
    context.action = [args, &context] { return run_diagnose(*args, context); };
  });
}

}  // namespace tetragel::app
