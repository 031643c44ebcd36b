// tetragel plot [--campaign NAME] [--kind envelope|rate-sweep|calibration|validation] [--out PNG]
// envelope, rate-sweep: brings the aggregates up to date and draws them with
// scripts/plot_envelope.py (matplotlib), which reads the database itself, so the same figure can
// be redrawn without tetragel. calibration, validation: writes the data (the documents of
// `tetragel query calibration|validation --format json`, with the curves) to PNG.json beside the
// figure and draws it with scripts/plot_calibration.py.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/stats/aggregate.h"

namespace tetragel::app {
namespace {

namespace fs = std::filesystem;

struct PlotArgs {
  std::string campaign;
  std::string kind = "envelope";
  std::optional<double> rate;
  double strain = 0.3;
  std::string out;
  std::string results;
  std::string python = "/usr/bin/python3";
  std::string script;
  std::string recordings;
};

// TETRAGEL_PLOT_SCRIPT overrides the shipped script for installed copies.
fs::path default_script(const std::string& kind) {
  if (const char* env = std::getenv("TETRAGEL_PLOT_SCRIPT"); env != nullptr && *env != '\0') {
    return env;
  }
  const bool data = kind == "calibration" || kind == "validation";
  return shipped_script(data ? "plot_calibration.py" : "plot_envelope.py");
}

// Runs the plot script (argv[0] the interpreter, argv[1] the script) and names the figure.
int draw(const std::vector<std::string>& argv, const fs::path& out) {
  const int code = run_program(argv);
  if (code != 0) {
    std::cerr << "error: " << argv[0] << ' ' << argv[1] << " exited with status " << code << '\n';
    return kExitFailure;
  }
  std::cout << out.string() << '\n';
  return kExitOk;
}

int run_plot(const PlotArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  const store::CampaignInfo c = resolve_campaign(store, args.campaign);
  stats::aggregate_campaign(db, c.id);
  const fs::path script = args.script.empty() ? default_script(args.kind) : fs::path(args.script);
  if (!fs::exists(script)) {
    throw UsageError("plot script " + script.string() +
                     " not found (give --script PATH or set TETRAGEL_PLOT_SCRIPT)");
  }
  const fs::path out =
      args.out.empty() ? results_root(context, args.results) / c.record.name / (args.kind + ".png")
                       : fs::absolute(args.out);
  if (args.kind == "calibration" || args.kind == "validation") {
    const nlohmann::json doc = args.kind == "calibration"
                                   ? calibration_document(db, c)
                                   : validation_document(db, c, args.recordings);
    fs::create_directories(out.parent_path());
    const fs::path data = out.string() + ".json";
    {
      const fs::path partial = data.string() + ".tmp";
      std::ofstream(partial) << doc.dump() << '\n';
      fs::rename(partial, data);
    }
    return draw({args.python, script.string(), "--data", data.string(), "--out", out.string()},
                out);
  }
  std::vector<std::string> argv = {
      args.python,  script.string(), "--db",   fs::absolute(context.database).string(),
      "--campaign", c.record.name,   "--kind", args.kind,
      "--out",      out.string()};
  if (args.rate) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.17g", *args.rate);
    argv.insert(argv.end(), {"--rate", buffer});
  }
  char strain[32];
  std::snprintf(strain, sizeof strain, "%.17g", args.strain);
  argv.insert(argv.end(), {"--strain", strain});
  return draw(argv, out);
}

}  // namespace

fs::path shipped_script(const std::string& file_name) {
  return fs::path(TETRAGEL_SCHEMA_DIR).parent_path() / "scripts" / file_name;
}

int run_program(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

void add_plot_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<PlotArgs>();
  CLI::App* plot = app.add_subcommand(
      "plot",
      "PNG of a campaign: the force envelope (mean, +-s, min-max) with every realisation as a "
      "thin line (the paper's Fig. 4d), or a rate sweep's force at one strain against the rate");
  plot->add_option("--campaign", args->campaign, "Campaign name (optional with one campaign)");
  plot->add_option("--kind", args->kind,
                   "envelope (default), rate-sweep, calibration (convergence and the best fit "
                   "against the target) or validation (envelopes against the recordings per rate)")
      ->check(CLI::IsMember({"envelope", "rate-sweep", "calibration", "validation"}));
  plot->add_option("--recordings", args->recordings,
                   "validation: the recording set (default: the validation campaign's own)");
  plot->add_option("--rate", args->rate, "envelope: only this rate [mm/s]");
  plot->add_option("--strain", args->strain, "rate-sweep: the strain (default 0.3)")
      ->check(CLI::Range(0.0, 1.0));
  plot->add_option("--out,-o", args->out,
                   "PNG file (default: results/<campaign>/<kind>.png beside the results)");
  add_results_option(*plot, args->results);
  plot->add_option("--python", args->python, "Python with matplotlib (default /usr/bin/python3)");
  plot->add_option("--script", args->script, "Plot script (default scripts/plot_envelope.py)");
  add_database_option(*plot, context);
  plot->callback(
      [args, &context] { context.action = [args, &context] { return run_plot(*args, context); }; });
}

}  // namespace tetragel::app
