#pragma once
// Runs a submitted campaign to its end: claims queued jobs from the store, runs each as one
// solver process on an Executor, checks what it left behind and records it. Survives being
// killed at any moment: the store says what is done, a rerun finishes the rest.
//
//   start    re-queue failed jobs (if asked); reap stale running jobs of any campaign (owner gone
//            from this host, or no heartbeat for the grace period); check the campaign's done jobs
//            against their files (missing / changed / truncated -> re-queued, with the reason
//            logged)
//   loop     claim as many jobs as there are free slots; for each write its config, start
//            `tetragel-solver run --config CFG [--seed N] --out RESULT --quiet`; when a process
//            ends, the job is done only if it exited 0 and RESULT exists under its final name,
//            reads as a complete result of the right kind, seed and solver version, and its
//            SHA-256 is recorded (for a process that ran on another host, the SHA-256 that host
//            read of the file must match this host's); anything else is a failed attempt
//            (retried up to the campaign's `retries`, except exit status 2, invalid input, which
//            would fail the same way again); heartbeats and reaping every heartbeat interval
//   end      when nothing of the campaign is queued or running; then aggregate
// Signals: the first SIGINT/SIGTERM stops dispatching; running solvers are stopped (SIGTERM,
// then SIGKILL after a grace) and their jobs re-queued without counting a failure, or, with
// OnInterrupt::kFinish, left to finish and recorded; a second signal stops them in any case.
// The failure policy `abort` stops the campaign the same way when a job ends failed.
//
// Files, under results_root/<campaign>/:
//   <job_id>.h5              the result (written by the solver under a temporary name, renamed)
//   work/<job_id>.json       the config the solver read
//   work/<job_id>.<n>.log    the solver's stdout and stderr of attempt n
//   campaign.log             the orchestrator's log (written by the caller's logger)
#include <spdlog/logger.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "orchestrator/exec/executor.h"
#include "orchestrator/stats/statistics.h"
#include "orchestrator/store/jobs.h"

namespace tetragel::exec {

enum class OnInterrupt { kStop, kFinish };

struct RunOptions {
  std::filesystem::path solver;        // the tetragel-solver executable
  std::filesystem::path results_root;  // results go to results_root/<campaign>/
  std::chrono::seconds heartbeat_interval{10};
  std::chrono::seconds heartbeat_grace{120};
  std::chrono::milliseconds stop_grace{5000};  // SIGTERM -> SIGKILL
  OnInterrupt on_interrupt = OnInterrupt::kStop;
  bool retry_failed = false;
  store::VerifyMode verify = store::VerifyMode::kChanged;
  // When the queue is empty but another orchestrator still runs jobs of the campaign: wait for
  // them (re-queued and run here if their owner dies), so that the end of a run is the end of
  // the campaign.
  bool wait_for_others = true;
  bool progress = false;       // a progress line on stderr (for a terminal)
  bool handle_signals = true;  // SIGINT/SIGTERM handlers for the duration of the run
  bool aggregate = true;
  stats::StrainGrid grid;
};

struct RunSummary {
  std::string campaign;
  store::StateCounts before, after;
  std::size_t started = 0;    // solver processes started by this run
  std::size_t succeeded = 0;  // ... that became done
  std::size_t failed_attempts = 0;
  std::size_t stopped = 0;            // stopped by a signal or abort, re-queued
  std::size_t lost_claims = 0;        // taken away by a reaper while they ran
  std::size_t requeued_at_start = 0;  // done jobs whose files did not check out
  std::size_t reaped = 0;
  std::size_t retried_failed = 0;
  // Done by this run with a mechanism time the solver's time-scale check did not resolve.
  std::size_t time_scale_unresolved = 0;
  // Attempts whose protocol went unstable and were re-queued with half the step
  // (failure_policy.unstable_step_halvings), and jobs this run finished with a smaller step.
  std::size_t smaller_step_requeued = 0;
  std::size_t smaller_step_done = 0;
  int signal = 0;        // the signal that interrupted the run, 0 if none
  bool aborted = false;  // the failure policy `abort` fired
  std::string abort_reason;
  double wall_seconds = 0.0;
  double solver_wall_seconds = 0.0;  // sum over this run's solver processes
  double solver_cpu_seconds = 0.0;
  double orchestrator_cpu_seconds = 0.0;  // this process, during the run
  bool complete() const { return after.queued == 0 && after.running == 0 && after.failed == 0; }
};

// Throws std::invalid_argument when the campaign is not in the store or the solver is not an
// executable file; store::Error on database failures.
RunSummary run_campaign(store::Database& db, const std::string& campaign, Executor& executor,
                        const RunOptions& options, spdlog::logger& log);

struct JobPaths {
  std::filesystem::path result, config, log;
};
JobPaths job_paths(const std::filesystem::path& results_root, const std::string& campaign,
                   const std::string& job_id, int attempt);

// tetragel-solver in the directory of the running executable, if there is one.
std::optional<std::filesystem::path> solver_next_to_executable();

// The last `max_lines` lines of a text file (at most `max_bytes` from its end).
std::string file_tail(const std::filesystem::path& path, std::size_t max_lines = 20,
                      std::size_t max_bytes = 4000);

}  // namespace tetragel::exec
