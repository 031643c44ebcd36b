// tetragel diagnose --campaign SIM --recordings SET [--report DIR] [--format table|json]
// Step 1 of issue 8 §3 (Locate): where the campaign's ensembles and the recordings differ beyond
// their scatter, and with what pattern (orchestrator/diagnose, docs/diagnose.md). Naming a
// mechanism is a later step; the output says so.
#include <iostream>
#include <memory>
#include <stdexcept>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/locate_inputs.h"
#include "orchestrator/diagnose/report.h"

namespace tetragel::app {

namespace {

struct DiagnoseArgs {
  std::string campaign, recordings, report, format = "table";
  std::vector<double> window;
  std::size_t min_run = 10;
  double alpha = 0.05;
};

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
    inputs = diagnose::gather_inputs(db, info.id, args.recordings, grid);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (inputs.groups.empty()) {
    throw UsageError("campaign '" + info.record.name + "' and recording set '" + args.recordings +
                     "' have no protocol and rate in common (with done realisations and analysed "
                     "recordings)");
  }
  const diagnose::LocateResult result = diagnose::locate(inputs.groups, options);
  const diagnose::ReportContext rc{info.record.name, args.recordings, inputs.not_compared};
  if (!args.report.empty()) diagnose::write_report(args.report, result, rc);
  if (args.format == "json") {
    std::cout << diagnose::report_json(result, rc).dump(2) << '\n';
  } else {
    std::cout << diagnose::report_text(result, rc);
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
      "protocol, phase, rate and strain window) and the pattern across rates; naming the missing "
      "mechanism is not implemented yet");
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
  add_database_option(*cmd, context);
  cmd->callback([args, &context] {
    context.action = [args, &context] { return run_diagnose(*args, context); };
  });
}

}  // namespace tetragel::app
