#include "orchestrator/exec/runner.h"

#include <poll.h>
#include <signal.h>
#include <spdlog/fmt/fmt.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "orchestrator/stats/aggregate.h"
#include "orchestrator/stats/result_reader.h"
#include "solver/json/sha256.h"

namespace tetragel::exec {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The signal handler's only state: which signal came first and how many came.
volatile std::sig_atomic_t g_signal = 0;
volatile std::sig_atomic_t g_signal_count = 0;

extern "C" void on_signal(int sig) {
  if (g_signal == 0) g_signal = sig;
  g_signal_count = g_signal_count + 1;
}

// SIGINT and SIGTERM handlers for the lifetime of a run; the previous ones come back after.
class SignalScope {
 public:
  explicit SignalScope(bool install) : installed_(install) {
    g_signal = 0;
    g_signal_count = 0;
    if (!installed_) return;
    struct sigaction action {};
    action.sa_handler = on_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = 0;  // no SA_RESTART: poll() returns at once with EINTR
    ::sigaction(SIGINT, &action, &old_int_);
    ::sigaction(SIGTERM, &action, &old_term_);
  }
  ~SignalScope() {
    if (!installed_) return;
    ::sigaction(SIGINT, &old_int_, nullptr);
    ::sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  bool installed_;
  struct sigaction old_int_ {
  }, old_term_{};
};

double cpu_seconds_of_self() {
  struct rusage usage {};
  ::getrusage(RUSAGE_SELF, &usage);
  auto s = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  return s(usage.ru_utime) + s(usage.ru_stime);
}

std::string signal_name(int sig) {
  const char* abbrev = ::sigabbrev_np(sig);
  return abbrev != nullptr ? std::string("SIG") + abbrev : "signal " + std::to_string(sig);
}

void write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

std::string last_line(const std::string& text) {
  std::size_t end = text.find_last_not_of("\r\n \t");
  if (end == std::string::npos) return {};
  const std::size_t start = text.find_last_of('\n', end);
  return text.substr(start == std::string::npos ? 0 : start + 1,
                     end + 1 - (start == std::string::npos ? 0 : start + 1));
}

// A solver log line without spdlog's "[time] [logger] [level] " prefix: the error of an attempt
// is then the solver's own words.
std::string without_log_prefix(std::string line) {
  for (int group = 0; group < 3 && line.size() > 1 && line.front() == '['; ++group) {
    const std::size_t close = line.find("] ");
    if (close == std::string::npos) break;
    line.erase(0, close + 2);
  }
  return line;
}

void sleep_interruptibly(std::chrono::milliseconds ms) {
  ::poll(nullptr, 0, static_cast<int>(ms.count()));
}

struct Checked {
  std::optional<store::ResultRecord> record;
  std::string error;
  bool retriable = true;
};

// The solver's time-scale check (solver/protocol/bead_run.h, docs/mechanisms.md §3) when it
// failed: a mechanism's half-time below ten of the bead's wave times, in words.
std::optional<std::string> unresolved_time_scale(const nlohmann::json& derived) {
  if (!derived.is_object()) return std::nullopt;
  const auto c = derived.find("time_scale_check");
  if (c == derived.end() || !c->is_object() || c->value("resolved", true)) return std::nullopt;
  const double threshold = c->value("resolved_at_wave_times", 10.0);
  std::string items;
  const auto times = c->find("half_times");
  if (times != c->end() && times->is_object()) {
    for (auto t = times->begin(); t != times->end(); ++t) {
      const double ratio = t->is_object() ? t->value("wave_times", 0.0) : 0.0;
      if (ratio < threshold)
        items += fmt::format("{}{} {:.2g}", items.empty() ? "" : ", ", t.key(), ratio);
    }
  }
  return fmt::format(
      "time scale {:.4g}: half-times in wave times of the bead ({}) below {:g}: the bead's inertia "
      "is part of that relaxation; lower simulated_rate_mm_s (docs/mechanisms.md §3)",
      derived.value("time_scale", 1.0), items, threshold);
}

// The result of an attempt that exited 0, or why it is not one.
Checked check_result(const store::Claim& claim, const fs::path& path) {
  Checked out;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    out.error = "the solver exited 0 but left no result file " + path.string();
    return out;
  }
  stats::ResultFile file;
  try {
    file = stats::read_result_file(path);
  } catch (const stats::ResultFileError& e) {
    out.error = std::string("result file is not complete: ") + e.what();
    return out;
  }
  const std::string kind(store::to_string(claim.kind));
  if (file.kind != kind) {
    out.error =
        "result file " + path.string() + " holds a " + file.kind + " result, the job is a " + kind;
    out.retriable = false;
    return out;
  }
  if (file.solver_version != claim.solver_version) {
    out.error = "result written by solver version " + file.solver_version +
                ", the job was submitted for " + claim.solver_version +
                " (use the matching tetragel-solver, or resubmit)";
    out.retriable = false;
    return out;
  }
  if (claim.seed && file.seed != claim.seed) {
    out.error = "result file " + path.string() + " is for seed " +
                (file.seed ? std::to_string(*file.seed) : std::string("(none)")) +
                ", the job's seed is " + std::to_string(*claim.seed);
    return out;
  }
  store::ResultRecord r;
  r.path = fs::absolute(path);
  try {
    r.sha256 = json::sha256_file_hex(path.string());
  } catch (const std::runtime_error& e) {
    out.error = e.what();
    return out;
  }
  r.bytes = static_cast<std::int64_t>(st.st_size);
  r.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  r.solver_version = file.solver_version;
  if (claim.kind == store::JobKind::kBead) {
    r.scalars = stats::table4_scalars(file);
    r.derived = std::move(file.derived);
    r.packing_stats = std::move(file.packing_stats);
    r.preparation = std::move(file.preparation);
    r.curve_strain = std::move(file.curve_strain);
    r.curve_force = std::move(file.curve_force);
  }
  out.record = std::move(r);
  return out;
}

// check_result, and for a process that ran on another host (TaskResult::remote_read), that this
// host reads the bytes that one read. A shared file system may show a file renamed into place
// on another node a moment late: a file missing or different here is looked at again a few times
// before the attempt counts as failed.
Checked check_remote_result(const store::Claim& claim, const fs::path& path, const TaskResult& r) {
  if (!r.remote_read) return check_result(claim, path);
  const RemoteRead& remote = *r.remote_read;
  if (!remote.sha256) {
    Checked out;
    out.error =
        "the solver exited 0 but " + r.where + " could not read its result file: " + remote.error;
    return out;
  }
  Checked checked;
  for (const int delay_ms : {0, 100, 300, 1000}) {
    if (delay_ms > 0) sleep_interruptibly(std::chrono::milliseconds(delay_ms));
    checked = check_result(claim, path);
    if (!checked.retriable) return checked;
    if (checked.record && checked.record->sha256 == *remote.sha256) return checked;
  }
  if (!checked.record) return checked;
  Checked out;
  out.error = "result file " + path.string() + " has SHA-256 " + checked.record->sha256 +
              " here but " + *remote.sha256 + " on " + r.where +
              " (is the results directory shared by all nodes?)";
  return out;
}

store::AttemptFailure failure_of(const TaskResult& r, const fs::path& log_file) {
  store::AttemptFailure f;
  f.exit_status = r.exit_status;
  f.signal = r.signal;
  if (!r.start_error.empty()) {
    f.error = r.start_error;
  } else if (r.signal) {
    f.error = "solver killed by " + signal_name(*r.signal);
  } else if (r.exit_status) {
    f.error = "solver exited with status " + std::to_string(*r.exit_status);
    switch (*r.exit_status) {
      case 2:
        f.error += " (invalid input)";
        f.retriable = false;
        break;
      case 3:
        // The solver is deterministic for a seed: the same job goes unstable at the same step,
        // unless its protocol's step is smaller (handle() decides whether it may be).
        f.error += " (simulation unstable)";
        f.retriable = false;
        break;
      case 4:
        f.error += " (unstable while the bead was prepared; a smaller protocol step does not help)";
        f.retriable = false;
        break;
      case 127:
        f.error += " (could not be executed)";
        break;
      default:
        break;
    }
  }
  f.stderr_tail = file_tail(log_file);
  if (const std::string line = without_log_prefix(last_line(f.stderr_tail)); !line.empty())
    f.error += ": " + line;
  return f;
}

std::string duration_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<long long>(std::llround(seconds));
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buffer;
}

struct Running {
  store::Claim claim;
  JobPaths paths;
  std::int64_t pid = 0;
};

}  // namespace

JobPaths job_paths(const fs::path& results_root, const std::string& campaign,
                   const std::string& job_id, int attempt) {
  const fs::path dir = results_root / campaign;
  return {dir / (job_id + ".h5"), dir / "work" / (job_id + ".json"),
          dir / "work" / (job_id + "." + std::to_string(attempt) + ".log")};
}

std::optional<fs::path> solver_next_to_executable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return std::nullopt;
  const fs::path solver = self.parent_path() / "tetragel-solver";
  if (::access(solver.c_str(), X_OK) != 0) return std::nullopt;
  return solver;
}

std::string file_tail(const fs::path& path, std::size_t max_lines, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = size > static_cast<std::streamoff>(max_bytes)
                                  ? size - static_cast<std::streamoff>(max_bytes)
                                  : 0;
  in.seekg(from);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The progress line of a terminal run is rewritten with '\r'; keep the last state of a line.
  std::vector<std::string> lines;
  std::string line;
  for (char c : text) {
    if (c == '\n') {
      lines.push_back(line);
      line.clear();
    } else if (c == '\r') {
      line.clear();
    } else {
      line += c;
    }
  }
  if (!line.empty()) lines.push_back(line);
  if (from > 0 && !lines.empty()) lines.erase(lines.begin());  // cut mid-line
  const std::size_t first = lines.size() > max_lines ? lines.size() - max_lines : 0;
  std::string out;
  for (std::size_t i = first; i < lines.size(); ++i) out += lines[i] + "\n";
  return out;
}

RunSummary run_campaign(store::Database& db, const std::string& campaign_name, Executor& executor,
                        const RunOptions& options, spdlog::logger& log) {
  const auto t0 = Clock::now();
  const double cpu0 = cpu_seconds_of_self();
  store::JobStore store(db);
  const auto campaign = store.find_campaign(campaign_name);
  if (!campaign) {
    throw std::invalid_argument("no campaign named '" + campaign_name + "' in " +
                                db.path().string());
  }
  if (::access(options.solver.c_str(), X_OK) != 0) {
    throw std::invalid_argument("solver " + options.solver.string() +
                                " is not an executable file (use --solver PATH)");
  }
  const std::int64_t id = campaign->id;
  const int retries = campaign->record.retries;
  const bool abort_on_failure = campaign->record.on_failure == "abort";
  const store::Owner owner = store::current_owner();
  fs::create_directories(options.results_root / campaign_name / "work");

  RunSummary summary;
  summary.campaign = campaign_name;
  SignalScope signals(options.handle_signals);
  log.info("run of campaign '{}' by {}:{}: {} slots, solver {}, results in {}", campaign_name,
           owner.host, owner.pid, executor.slots(), options.solver.string(),
           (options.results_root / campaign_name).string());

  if (options.retry_failed) {
    summary.retried_failed = store.requeue_failed(id);
    if (summary.retried_failed > 0) {
      log.info("re-queued {} failed jobs with a fresh retry budget", summary.retried_failed);
    }
  }
  const store::ReapOptions reap_options{options.heartbeat_grace, store::owner_alive_on_this_host};
  auto reap = [&] {
    for (const store::Requeue& r : store.reap(reap_options)) {
      ++summary.reaped;
      log.warn("job {} re-queued: {}", r.job_id, r.reason);
    }
  };
  reap();
  for (const store::Requeue& r : store.verify_done(id, options.verify)) {
    ++summary.requeued_at_start;
    log.warn("job {} re-queued: {}", r.job_id, r.reason);
  }
  summary.before = store.counts(id);
  log.info("campaign '{}': {} jobs, {} done, {} failed, {} queued, {} running elsewhere",
           campaign_name, summary.before.total(), summary.before.done, summary.before.failed,
           summary.before.queued, summary.before.running);

  std::map<std::string, Running> running;  // by task id
  bool dispatch = true;
  bool stopping = false;
  auto last_beat = Clock::now();
  auto last_progress = Clock::time_point{};
  std::size_t finished_here = 0;

  auto stop = [&](const std::string& why) {
    dispatch = false;
    if (!stopping && executor.running() > 0) {
      log.warn("stopping {} running solver(s): {}", executor.running(), why);
      executor.stop_all(options.stop_grace);
    }
    stopping = true;
  };

  auto progress = [&](bool force) {
    if (!options.progress) return;
    const auto now = Clock::now();
    if (!force && now - last_progress < std::chrono::seconds(1)) return;
    last_progress = now;
    const store::StateCounts c = store.counts(id);
    const double hours = std::chrono::duration<double>(now - t0).count() / 3600.0;
    const double per_hour = hours > 0 ? static_cast<double>(finished_here) / hours : 0.0;
    const double eta =
        per_hour > 0 ? 3600.0 * static_cast<double>(c.queued + c.running) / per_hour : std::nan("");
    std::fprintf(stderr,
                 "\r%s: %zu/%zu done, %zu running, %zu failed, %zu queued | %.1f realisations/h "
                 "| ETA %s   ",
                 campaign_name.c_str(), c.done, c.total(), c.running, c.failed, c.queued, per_hour,
                 duration_text(eta).c_str());
    std::fflush(stderr);
  };

  auto handle = [&](const TaskResult& r) {
    const auto it = running.find(r.id);
    if (it == running.end()) return;  // not ours (cannot happen with one runner per executor)
    const Running job = std::move(it->second);
    running.erase(it);
    summary.solver_wall_seconds += r.wall_seconds;
    summary.solver_cpu_seconds += r.cpu_seconds;
    ++finished_here;
    const store::Claim& claim = job.claim;
    // A partial file the process left if it was killed while writing.
    std::error_code ec;
    fs::remove(job.paths.result.string() + ".tmp." + std::to_string(r.pid), ec);

    const std::string on = r.where.empty() ? std::string() : " (" + r.where + ")";
    if (r.exit_status == 0 && r.start_error.empty()) {
      Checked checked = check_remote_result(claim, job.paths.result, r);
      if (checked.record) {
        if (store.record_success(claim, *checked.record)) {
          ++summary.succeeded;
          if (claim.step_halvings > 0) ++summary.smaller_step_done;
          log.info("job {} done (attempt {}, {:.2f} s{}, sha256 {})", claim.job_id, claim.attempt,
                   r.wall_seconds, r.where.empty() ? "" : ", " + r.where,
                   checked.record->sha256.substr(0, 16));
          if (const auto why = unresolved_time_scale(checked.record->derived)) {
            ++summary.time_scale_unresolved;
            log.warn("job {}: {}", claim.job_id, *why);
          }
        } else {
          ++summary.lost_claims;
          log.warn("job {}: finished, but its claim was taken back meanwhile; not recorded",
                   claim.job_id);
        }
        return;
      }
      store::AttemptFailure f;
      f.exit_status = 0;
      f.error = checked.error;
      f.retriable = checked.retriable;
      f.stderr_tail = file_tail(job.paths.log);
      const auto outcome = store.record_failure(claim, f, retries);
      ++summary.failed_attempts;
      log.error("job {} attempt {}{}: {}", claim.job_id, claim.attempt, on, f.error);
      if (outcome == store::FailureOutcome::kFailed && abort_on_failure) {
        summary.aborted = true;
        summary.abort_reason = "job " + claim.job_id + " failed: " + f.error;
        stop("failure policy 'abort'");
      }
      return;
    }
    if (r.stopped) {
      const std::string why = summary.aborted
                                  ? "stopped: campaign aborted"
                                  : "stopped by the orchestrator on " + signal_name(g_signal);
      if (store.release(claim, why)) {
        ++summary.stopped;
        log.info("job {} attempt {} {}; re-queued", claim.job_id, claim.attempt, why);
      }
      return;
    }
    store::AttemptFailure f = failure_of(r, job.paths.log);
    if (f.exit_status == 3 && claim.kind == store::JobKind::kBead) {
      if (claim.step_halvings < claim.max_step_halvings) {
        f.smaller_step = true;
      } else if (claim.max_step_halvings == 0) {
        f.error +=
            " (failure_policy.unstable_step_halvings would run it again with a smaller step)";
      }
    }
    const store::FailureOutcome outcome = store.record_failure(claim, f, retries);
    ++summary.failed_attempts;
    switch (outcome) {
      case store::FailureOutcome::kRequeued:
        if (f.smaller_step) {
          ++summary.smaller_step_requeued;
          log.warn(
              "job {} attempt {}{} went unstable, will run again with the protocol's time "
              "step x {}: {}",
              claim.job_id, claim.attempt, on, store::factor_text(claim.time_step_factor() / 2.0),
              f.error);
        } else {
          log.warn("job {} attempt {}{} failed, will retry: {}", claim.job_id, claim.attempt, on,
                   f.error);
        }
        break;
      case store::FailureOutcome::kFailed:
        log.error("job {} failed for good after attempt {}{}: {}", claim.job_id, claim.attempt, on,
                  f.error);
        if (abort_on_failure) {
          summary.aborted = true;
          summary.abort_reason = "job " + claim.job_id + " failed: " + f.error;
          stop("failure policy 'abort'");
        }
        break;
      case store::FailureOutcome::kLost:
        ++summary.lost_claims;
        log.warn("job {}: attempt {} ended, but its claim was taken back meanwhile", claim.job_id,
                 claim.attempt);
        break;
    }
  };

  for (;;) {
    if (g_signal != 0 && summary.signal == 0) {
      summary.signal = g_signal;
      log.warn("{}: no new jobs will start", signal_name(g_signal));
      dispatch = false;
      if (options.on_interrupt == OnInterrupt::kStop) {
        stop(signal_name(g_signal));
      } else {
        log.info("letting {} running solver(s) finish (signal again to stop them)",
                 executor.running());
      }
    }
    if (g_signal_count >= 2 && !stopping) stop("second signal");

    if (dispatch && executor.running() < executor.slots()) {
      const auto claims = store.claim(id, owner, executor.slots() - executor.running());
      std::vector<std::pair<std::int64_t, std::int64_t>> pids;
      for (const store::Claim& claim : claims) {
        Running job{claim,
                    job_paths(options.results_root, campaign_name, claim.job_id, claim.attempt), 0};
        Task task;
        task.id = std::to_string(claim.attempt_id);
        task.argv = {
            options.solver.string(),   "run",    "--config", job.paths.config.string(), "--out",
            job.paths.result.string(), "--quiet"};
        if (claim.seed) {
          task.argv.push_back("--seed");
          task.argv.push_back(std::to_string(*claim.seed));
        }
        if (claim.step_halvings > 0) {
          task.argv.push_back("--time-step-factor");
          task.argv.push_back(store::factor_text(claim.time_step_factor()));
        }
        task.log_file = job.paths.log;
        task.result_file = job.paths.result;
        try {
          // A file under the final name that was never recorded (an attempt killed after its
          // rename) must not pass for this attempt's result.
          std::error_code ec;
          fs::remove(job.paths.result, ec);
          write_atomically(job.paths.config, claim.config.dump(2) + "\n");
          job.pid = executor.start(task);
        } catch (const std::exception& e) {
          store::AttemptFailure f;
          f.error = std::string("cannot start the solver: ") + e.what();
          store.record_failure(claim, f, retries);
          ++summary.failed_attempts;
          log.error("job {}: {}", claim.job_id, f.error);
          continue;
        }
        ++summary.started;
        pids.emplace_back(claim.attempt_id, job.pid);
        log.info("job {} attempt {} started: pid {}{}{}", claim.job_id, claim.attempt, job.pid,
                 claim.seed ? ", seed " + std::to_string(*claim.seed) : std::string(),
                 claim.step_halvings > 0
                     ? ", protocol time step x " + store::factor_text(claim.time_step_factor())
                     : std::string());
        running.emplace(task.id, std::move(job));
      }
      store.set_pids(pids);
    }

    if (executor.running() == 0) {
      if (!dispatch) break;
      const store::StateCounts c = store.counts(id);
      if (c.queued == 0) {
        if (c.running == 0 || !options.wait_for_others) break;
        // Others run the rest: wait, and take their jobs back if they die.
        progress(false);
        sleep_interruptibly(std::chrono::milliseconds(500));
        if (Clock::now() - last_beat >= options.heartbeat_interval) {
          last_beat = Clock::now();
          reap();
        }
        continue;
      }
      continue;  // queued jobs that another orchestrator claimed first: look again
    }

    for (const TaskResult& r : executor.wait(std::chrono::milliseconds(250))) handle(r);
    if (Clock::now() - last_beat >= options.heartbeat_interval) {
      last_beat = Clock::now();
      if (executor.running() > 0) store.heartbeat(owner);
      reap();
    }
    progress(false);
  }
  if (options.progress) {
    progress(true);
    std::fprintf(stderr, "\n");
  }

  if (options.aggregate) {
    for (const stats::GroupReport& g : stats::aggregate_campaign(db, id, options.grid)) {
      log.info("aggregate {} mm/s {} (param set {}): {} of {} done, {} failed{}{}", g.key.rate_mm_s,
               g.key.protocol, g.key.param_set_id.substr(0, 12), g.n_done, g.n_jobs, g.n_failed,
               g.partial ? ", partial" : "", g.rewritten ? "" : " (unchanged)");
    }
  }
  summary.after = store.counts(id);
  summary.wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  summary.orchestrator_cpu_seconds = cpu_seconds_of_self() - cpu0;
  log.info(
      "run of '{}' ends: {} started, {} done, {} failed attempts, {} stopped; campaign {} of "
      "{} done, {} failed, {} queued, {} running; {:.1f} s",
      campaign_name, summary.started, summary.succeeded, summary.failed_attempts, summary.stopped,
      summary.after.done, summary.after.total(), summary.after.failed, summary.after.queued,
      summary.after.running, summary.wall_seconds);
  log.flush();
  return summary;
}

}  // namespace tetragel::exec
