// tetragel run CAMPAIGN.json | --campaign NAME     submit (idempotent) and run to the end
//   [--mpi]                                        ... on the ranks of an MPI job (docs/cluster.md)
// tetragel submit CAMPAIGN.json                    submit only
#include <unistd.h>

#include <iostream>
#include <memory>
#include <optional>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/calibrate/driver.h"
#include "orchestrator/campaign/campaign.h"
#include "orchestrator/exec/local_pool.h"
#include "orchestrator/exec/mpi_executor.h"
#include "orchestrator/exec/runner.h"
#include "orchestrator/store/migrations.h"
#include "solver/version.h"

namespace tetragel::app {
namespace {

namespace fs = std::filesystem;

// Loads the campaign before anything touches the database: an invalid file leaves it as it
// was (not even created).
campaign::Campaign load_or_explain(const std::string& file) {
  try {
    return campaign::load_campaign_file(file);
  } catch (const campaign::CampaignError& e) {
    // Exit code 2 with every problem on its own line (file:line:col: /pointer: message [rule]).
    throw UsageError(std::string("invalid campaign, nothing was submitted:\n") + e.what());
  }
}

store::SubmitReport submit(store::Database& db, const campaign::Campaign& loaded) {
  // Validation and calibration campaigns need the database first (their recording set).
  const campaign::Campaign c = resolve_with_database(db, loaded);
  if (c.kind == campaign::Kind::kCalibration) return calibrate::submit_calibration(db, c);
  store::JobStore store(db);
  std::vector<store::NewJob> jobs;
  for (const campaign::JobSpec& spec : campaign::expand(c)) {
    jobs.push_back(store::new_job(spec, kSolverVersion));
  }
  return store.submit(store::campaign_record(c), jobs);
}

void print_submit(const std::string& name, const store::SubmitReport& r, const Context& context,
                  Format format) {
  if (format == Format::kJson) {
    std::cout << nlohmann::json{{"campaign", name},
                                {"database", context.database},
                                {"jobs", r.jobs},
                                {"added", r.added},
                                {"already_known", r.already_known},
                                {"dropped", r.dropped},
                                {"campaign_created", r.campaign_created},
                                {"definition_changed", r.definition_changed}}
                     .dump(2)
              << '\n';
    return;
  }
  std::cout << "campaign '" << name << "': " << r.jobs << " jobs, " << r.added << " new, "
            << r.already_known << " already in " << context.database;
  if (r.dropped > 0) {
    std::cout << "; " << r.dropped << " jobs of its previous definition are no longer part of it"
              << " (kept in the store)";
  }
  std::cout << '\n';
}

struct SubmitArgs {
  std::string file;
  Format format = Format::kTable;
};

int run_submit(const SubmitArgs& args, const Context& context) {
  const campaign::Campaign c = load_or_explain(args.file);
  store::Database db = open_database(context);
  print_submit(c.name, submit(db, c), context, args.format);
  return kExitOk;
}

struct RunArgs {
  std::string file;
  std::string campaign;
  std::size_t workers = 0;  // 0: one per core
  std::string solver;
  std::string results;
  std::string on_interrupt = "stop";
  std::string verify = "changed";
  bool retry_failed = false;
  bool no_wait = false;
  bool quiet = false;
  bool mpi = false;
  int heartbeat_s = 10;
  int grace_s = 120;
  Format format = Format::kTable;
};

int run_run(const RunArgs& args, const Context& context) {
  // Under --mpi every rank runs this command: ranks >= 1 serve rank 0's tasks and return; only
  // rank 0 goes on, and only it opens the database. Checks that need no MPI come first, so that
  // no rank waits for a rank 0 that has already given up.
  if (args.mpi && args.workers > 0) {
    throw UsageError(
        "--workers does not apply with --mpi: every rank but rank 0 runs one realisation "
        "(mpirun -n N gives N - 1 at once)");
  }
  std::optional<exec::MpiWorld> world;
  if (args.mpi) {
    world.emplace();
    if (world->size() < 2) {
      throw UsageError(
          "--mpi needs at least 2 MPI ranks (mpirun -n N, N >= 2): rank 0 runs the campaign, "
          "ranks 1 to N-1 one realisation each; on one machine, run without --mpi");
    }
    if (world->rank() > 0) {
      exec::serve_tasks(*world);
      return kExitOk;
    }
  }
  if (args.file.empty() && args.campaign.empty()) {
    throw UsageError("give a campaign file (tetragel run CAMPAIGN.json) or --campaign NAME");
  }
  if (args.heartbeat_s >= args.grace_s) {
    throw UsageError(
        "--heartbeat must be shorter than --grace (a live orchestrator would be "
        "taken for dead)");
  }
  std::optional<campaign::Campaign> loaded;
  if (!args.file.empty()) {
    loaded = load_or_explain(args.file);
    if (!args.campaign.empty() && args.campaign != loaded->name) {
      throw UsageError("--campaign " + args.campaign + " does not match the file's name '" +
                       loaded->name + "'");
    }
  }
  fs::path solver;
  if (!args.solver.empty()) {
    solver = fs::absolute(args.solver);
  } else if (auto next = exec::solver_next_to_executable()) {
    solver = *next;
  } else {
    throw UsageError("no tetragel-solver next to this tetragel; give --solver PATH");
  }

  store::Database db = loaded ? open_database(context) : open_existing_database(context);
  std::string name = args.campaign;
  if (loaded) {
    const store::SubmitReport report = submit(db, *loaded);
    if (args.format == Format::kTable && !args.quiet) {
      print_submit(loaded->name, report, context, args.format);
    }
    name = loaded->name;
  } else {
    store::JobStore store(db);
    name = resolve_campaign(store, name).record.name;
  }

  exec::RunOptions options;
  options.solver = solver;
  options.results_root = results_root(context, args.results);
  // Workers may start in another directory (another node): give them absolute paths.
  if (world) options.results_root = fs::absolute(options.results_root);
  options.heartbeat_interval = std::chrono::seconds(args.heartbeat_s);
  options.heartbeat_grace = std::chrono::seconds(args.grace_s);
  options.on_interrupt =
      args.on_interrupt == "finish" ? exec::OnInterrupt::kFinish : exec::OnInterrupt::kStop;
  options.verify = args.verify == "full" ? store::VerifyMode::kFull : store::VerifyMode::kChanged;
  options.retry_failed = args.retry_failed;
  options.wait_for_others = !args.no_wait;
  options.progress = !args.quiet && ::isatty(STDERR_FILENO) != 0;
  auto log = campaign_logger(options.results_root, name, args.quiet);
  std::unique_ptr<exec::Executor> executor;
  if (world) {
    executor = std::make_unique<exec::MpiExecutor>(*world);
  } else {
    executor = std::make_unique<exec::LocalPool>(
        args.workers > 0 ? args.workers : exec::LocalPool::default_slots());
  }
  if (auto code = run_if_calibration(db, name, *executor, options, *log, args.format, args.quiet)) {
    return *code;
  }
  const exec::RunSummary s = exec::run_campaign(db, name, *executor, options, *log);

  if (args.format == Format::kJson) {
    std::cout << nlohmann::json{{"campaign", name},
                                {"jobs", s.after.total()},
                                {"done", s.after.done},
                                {"failed", s.after.failed},
                                {"queued", s.after.queued},
                                {"running", s.after.running},
                                {"started", s.started},
                                {"succeeded", s.succeeded},
                                {"failed_attempts", s.failed_attempts},
                                {"stopped", s.stopped},
                                {"reaped", s.reaped},
                                {"time_scale_unresolved", s.time_scale_unresolved},
                                {"smaller_step_requeued", s.smaller_step_requeued},
                                {"smaller_step_done", s.smaller_step_done},
                                {"requeued_at_start", s.requeued_at_start},
                                {"signal", s.signal},
                                {"aborted", s.aborted},
                                {"wall_seconds", s.wall_seconds},
                                {"complete", s.complete()}}
                     .dump(2)
              << '\n';
  } else if (!args.quiet) {
    if (s.started == 0 && s.complete()) {
      std::cout << "campaign '" << name << "': all " << s.after.total()
                << " jobs are done; nothing to run\n";
    } else {
      std::cout << "campaign '" << name << "': " << s.after.done << " of " << s.after.total()
                << " done, " << s.after.failed << " failed, " << s.after.queued << " queued, "
                << s.after.running << " running elsewhere; this run: " << s.started << " started, "
                << s.succeeded << " done, " << s.failed_attempts << " failed attempts";
      if (s.reaped + s.requeued_at_start > 0) {
        std::cout << ", " << s.reaped + s.requeued_at_start << " re-queued";
      }
      std::printf(" (%.1f s)\n", s.wall_seconds);
    }
    if (s.time_scale_unresolved > 0) {
      std::cout << s.time_scale_unresolved
                << " realisation(s) of this run: a mechanism's half-time below ten wave times of "
                   "the bead, not resolved at its time scale (lower simulated_rate_mm_s; the "
                   "log names them; docs/mechanisms.md §3)\n";
    }
    if (s.smaller_step_requeued + s.smaller_step_done > 0) {
      std::cout << s.smaller_step_requeued
                << " attempt(s) of this run went unstable and were re-queued with half the "
                   "protocol's time step; "
                << s.smaller_step_done
                << " job(s) finished with a smaller step (failure_policy.unstable_step_halvings; "
                   "attempts.time_step_factor; docs/database.md)\n";
    }
    if (s.aborted) std::cout << "aborted (failure policy 'abort'): " << s.abort_reason << '\n';
    if (s.after.failed > 0) {
      std::cout << s.after.failed << " job(s) failed; see tetragel status --campaign " << name
                << " (rerun with --retry-failed to try them again)\n";
    }
    std::cout << "log: " << (options.results_root / name / "campaign.log").string() << '\n';
  }
  if (s.signal != 0) return 128 + s.signal;
  return s.complete() ? kExitOk : kExitFailure;
}

}  // namespace

int run_campaign_file(const std::string& file, std::size_t workers, const Context& context) {
  RunArgs args;
  args.file = file;
  args.workers = workers;
  args.quiet = true;
  return run_run(args, context);
}

void add_run_commands(CLI::App& app, Context& context) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand(
      "run",
      "Submit a campaign (adding only jobs not yet in the store) and run its realisations as "
      "solver processes until all are done or failed; rerun to resume after any interruption");
  run->add_option("campaign_file", args->file, "Campaign JSON (schemas/campaign.schema.json)")
      ->check(CLI::ExistingFile);
  run->add_option("--campaign", args->campaign, "Run a campaign already in the database");
  run->add_option("--workers,-j", args->workers, "Solver processes at once (default: one per core)")
      ->check(CLI::Range(1, 4096));
  run->add_option("--solver", args->solver,
                  "tetragel-solver executable (default: the one next to tetragel)");
  add_results_option(*run, args->results);
  run->add_option("--on-interrupt", args->on_interrupt,
                  "On SIGINT/SIGTERM: stop the running solvers and re-queue their jobs (stop, "
                  "default) or let them finish (finish); a second signal always stops")
      ->check(CLI::IsMember({"stop", "finish"}));
  run->add_option("--verify", args->verify,
                  "How done jobs are checked against their files first: changed (SHA-256 when "
                  "size or mtime differ, default) or full (SHA-256 of every file)")
      ->check(CLI::IsMember({"changed", "full"}));
  run->add_flag("--retry-failed", args->retry_failed,
                "Re-queue the campaign's failed jobs with a fresh retry budget");
  run->add_flag("--no-wait", args->no_wait,
                "Return when the queue is empty even if other orchestrators still run jobs of "
                "the campaign");
  run->add_option("--heartbeat", args->heartbeat_s, "Heartbeat interval [s] (default 10)")
      ->check(CLI::Range(1, 3600));
  run->add_option("--grace", args->grace_s,
                  "A running job whose heartbeat is older than this [s] is taken back "
                  "(default 120)")
      ->check(CLI::Range(2, 86400));
  run->add_flag("--quiet,-q", args->quiet, "No progress line, summary or warnings on stderr");
  run->add_flag("--mpi", args->mpi,
                "Run on the ranks of an MPI job (mpirun -n N / srun, N >= 2): rank 0 runs the "
                "campaign and alone opens the database, ranks 1 to N-1 run one realisation each "
                "in the results directory, which all nodes must share; N = 1 is an error (exit "
                "2); see docs/cluster.md");
  add_format_option(*run, args->format);
  add_database_option(*run, context);
  run->callback(
      [args, &context] { context.action = [args, &context] { return run_run(*args, context); }; });

  auto submit_args = std::make_shared<SubmitArgs>();
  CLI::App* sub = app.add_subcommand(
      "submit", "Validate a campaign and record its jobs without running them (idempotent)");
  sub->add_option("campaign_file", submit_args->file, "Campaign JSON")
      ->required()
      ->check(CLI::ExistingFile);
  add_format_option(*sub, submit_args->format);
  add_database_option(*sub, context);
  sub->callback([submit_args, &context] {
    context.action = [submit_args, &context] { return run_submit(*submit_args, context); };
  });
}

}  // namespace tetragel::app
