#pragma once
// The job store: campaigns, their realisations (jobs), every attempt to run one, and the
// recorded results, in the results database (tables of migration 2, docs/database.md).
//
// A job's life:   queued --claim--> running --success--> done
//                                      |  \--failure, retries left--> queued
//                                      |   \--failure, none left----> failed
//                                      \--owner dead / heartbeat stale (reap), interrupted-->
//                                      queued
// Invariants the store keeps (and `tetragel repair` checks):
//   * a job is `done` only with a results row naming the file and its SHA-256 (a trigger refuses
//     anything else); the file was checked to exist and read before that row was written;
//   * a `running` job has exactly one attempt with outcome `running`, whose id is the claim:
//     every later change of that attempt names it, so an owner that lost its claim (reaped while
//     it looked dead) cannot record over the job's next attempt;
//   * every state change is one BEGIN IMMEDIATE transaction, so two orchestrators (or a claim
//     and a reaper) never both act on the same job.
// Attempts that were lost (reaped) or interrupted do not count against the retry budget: only a
// solver that ran and failed does.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "orchestrator/campaign/campaign.h"
#include "orchestrator/store/database.h"

namespace tetragel::store {

enum class JobState { kQueued, kRunning, kDone, kFailed };
std::string_view to_string(JobState state);
// nullopt for a name that is not a state.
std::optional<JobState> parse_job_state(std::string_view name);

// What the solver is asked to run: a bead realisation (RUN.json + seed) or a scene (scene JSON,
// no seed; the tiny jobs of the overhead benchmark and the crash tests).
enum class JobKind { kBead, kScene };
std::string_view to_string(JobKind kind);

// A campaign as the store keeps it.
struct CampaignRecord {
  std::string name;
  std::string kind;  // "ensemble", "rate_sweep", or "scenes" for hand-built scene sets
  std::string description;
  std::string source;         // file it was read from, if any
  nlohmann::json definition;  // the resolved document
  std::string definition_sha256;
  int retries = 2;
  std::string on_failure = "keep_going";  // or "abort"
  int unstable_step_halvings = 0;         // definition's failure_policy (not a column)
};
CampaignRecord campaign_record(const campaign::Campaign& campaign);

// One realisation to submit.
struct NewJob {
  std::string job_id;  // 64 hex digits, the content hash
  JobKind kind = JobKind::kBead;
  nlohmann::json config;              // RUN.json or the scene JSON, exactly what the solver reads
  std::optional<std::uint64_t> seed;  // bead runs only
  // Bead runs only: the aggregation key (campaign x param set x rate x protocol).
  std::string param_set_id;
  std::optional<double> rate_mm_s;
  std::string protocol;
  std::string solver_version;  // the version the job id was computed for
};
NewJob new_job(const campaign::JobSpec& spec, const std::string& solver_version);
// A scene job; its id is the hash of the canonical scene and the solver version.
NewJob scene_job(const nlohmann::json& scene, const std::string& solver_version);

struct SubmitReport {
  std::size_t jobs = 0;           // in the campaign as submitted
  std::size_t added = 0;          // new rows in jobs
  std::size_t already_known = 0;  // existed already (from this or another campaign)
  std::size_t dropped = 0;        // were in the campaign's previous definition, are not now
  bool campaign_created = false;
  bool definition_changed = false;
};

// The orchestrator process that owns running attempts. start_ticks (the process start time,
// /proc/PID/stat field 22) tells a live owner from a new process that reuses its pid.
struct Owner {
  std::string host;
  std::int64_t pid = 0;
  std::int64_t start_ticks = 0;
};
Owner current_owner();
// Whether `owner` (which must be on this host) still runs.
bool owner_alive_on_this_host(const Owner& owner);
// Whether a process of this pid runs on this host (a zombie does not: it has exited and waits
// only for its parent, or for init, to collect it).
bool process_running(std::int64_t pid);

struct Claim {
  std::string job_id;
  std::int64_t attempt_id = 0;  // the claim token
  int attempt = 0;              // 1, 2, ... for this job
  JobKind kind = JobKind::kBead;
  nlohmann::json config;
  std::optional<std::uint64_t> seed;
  std::string solver_version;
  std::int64_t campaign_id = 0;
  // The protocol time step of this attempt is 0.5^step_halvings of the job's own: one halving
  // per earlier attempt whose protocol went unstable (solver exit status 3), at most the
  // campaign's failure_policy.unstable_step_halvings (max_step_halvings; 0 for scene jobs).
  int step_halvings = 0;
  int max_step_halvings = 0;
  double time_step_factor() const;
};

// A time-step factor as text: 0.5, 0.25, ... (powers of two print exactly).
std::string factor_text(double factor);

// How an attempt ended, when it did not succeed.
struct AttemptFailure {
  std::optional<int> exit_status;  // the solver's exit code, when it exited
  std::optional<int> signal;       // the signal that ended it, when one did
  std::string error;               // one line: why this attempt is not a result
  std::string stderr_tail;         // the last lines of the solver's output
  // Whether another attempt may succeed: false for invalid input (solver exit 2), whose result
  // would be the same.
  bool retriable = true;
  // The protocol went unstable and the campaign allows another halving of its step: re-queued
  // for that, outside the retry budget (Claim::step_halvings of the next attempt is one more).
  bool smaller_step = false;
};

enum class FailureOutcome {
  kRequeued,  // retries left: back to the queue
  kFailed,    // no retries left (or not retriable): the job is failed
  kLost,      // the claim was no longer ours (reaped meanwhile); nothing recorded
};

// What a successful attempt recorded: the file and what aggregation needs from it.
struct ResultRecord {
  std::filesystem::path path;  // absolute
  std::string sha256;
  std::int64_t bytes = 0;
  std::int64_t mtime_ns = 0;
  std::string solver_version;
  nlohmann::json derived;                               // null for scenes
  nlohmann::json packing_stats;                         // null for scenes
  nlohmann::json preparation;                           // null for scenes
  std::vector<double> curve_strain, curve_force;        // bead: the loading curve
  std::vector<std::pair<std::string, double>> scalars;  // bead: Table-4 scalars by name
};

struct StateCounts {
  std::size_t queued = 0, running = 0, done = 0, failed = 0;
  std::size_t total() const { return queued + running + done + failed; }
};

struct CampaignInfo {
  std::int64_t id = 0;
  CampaignRecord record;
  std::string created_at, updated_at;
};

struct ReapOptions {
  // A running attempt whose heartbeat is older than this is taken back, wherever its owner runs.
  std::chrono::seconds grace{120};
  // Decides, for an owner on this host, whether it still runs; the default reads /proc. Tests
  // replace it to play an owner that died.
  std::function<bool(const Owner&)> owner_alive = owner_alive_on_this_host;
};

struct Requeue {
  std::string job_id;
  std::string reason;
};

// One job of a campaign as status and queries show it (the view job_status has the same).
struct JobRow {
  std::string job_id;
  JobKind kind = JobKind::kBead;
  std::optional<std::uint64_t> seed;
  std::optional<double> rate_mm_s;
  std::string protocol;
  JobState state = JobState::kQueued;
  int attempts = 0;
  int failures = 0;
  std::string error;  // why the job is failed, or was re-queued
  // The last attempt, if any.
  std::string host;
  std::optional<std::int64_t> pid;
  std::string started_at, finished_at;
  std::optional<double> heartbeat_age_s;  // running attempts
  std::optional<int> exit_status, signal;
  std::optional<double> time_step_factor;  // the protocol step's factor, when below 1
  std::string result_path;
};

// The jobs of one aggregation group (param set x rate x protocol) of a campaign, by state.
struct GroupCounts {
  std::string param_set_id;
  double rate_mm_s = 0.0;
  std::string protocol;
  StateCounts counts;
};

// How done jobs are checked against their files at the start of a run.
enum class VerifyMode {
  kChanged,  // size and mtime first; the SHA-256 only when either differs (the default)
  kFull,     // the SHA-256 of every file (repair)
};

// The solver's time-scale check (docs/mechanisms.md §3) over a campaign's done realisations, from
// the result scalars time_scale_unresolved and time_scale_wave_times: how many carry it, how many
// it did not resolve, and the least margin.
struct TimeScaleSummary {
  std::int64_t checked = 0, unresolved = 0;
  std::optional<double> least;
  void add(const TimeScaleSummary& other);  // several campaigns' realisations together
  // {"checked", "unresolved", "min_wave_times" (null when none was checked)}
  nlohmann::json json() const;
};

class JobStore {
 public:
  // `db` must be migrated (open_results_database) and outlive the store.
  explicit JobStore(Database& db);

  // Records a campaign and its jobs in one transaction: jobs already stored (by id) are kept as
  // they are, whatever their state; the campaign's membership becomes exactly `jobs`, in order.
  SubmitReport submit(const CampaignRecord& campaign, const std::vector<NewJob>& jobs);

  std::optional<CampaignInfo> find_campaign(const std::string& name);
  std::vector<CampaignInfo> campaigns();
  StateCounts counts(std::int64_t campaign_id);
  // The campaign's jobs in campaign order, all or those in one state.
  std::vector<JobRow> jobs(std::int64_t campaign_id, std::optional<JobState> state = {});
  // Bead jobs only, by rate.
  std::vector<GroupCounts> group_counts(std::int64_t campaign_id);
  TimeScaleSummary time_scale_summary(std::int64_t campaign_id);
  // Done jobs whose result came from an attempt with a smaller protocol step (time_step_factor).
  std::size_t smaller_step_done(std::int64_t campaign_id);

  // Claims up to `max` queued jobs of the campaign for `owner` in one transaction: each becomes
  // running with a new attempt. Jobs come in campaign order (a job this store re-queues comes
  // next again); jobs that another process re-queued behind the ones this store claimed already
  // come once the queue ahead is empty.
  std::vector<Claim> claim(std::int64_t campaign_id, const Owner& owner, std::size_t max);
  // Records the solver processes' pids once started (one transaction for the batch).
  void set_pids(const std::vector<std::pair<std::int64_t, std::int64_t>>& attempt_pids);
  // Refreshes the heartbeat of every running attempt of `owner`.
  void heartbeat(const Owner& owner);

  // The claim's job becomes done with `result`. False when the claim was lost.
  bool record_success(const Claim& claim, const ResultRecord& result);
  FailureOutcome record_failure(const Claim& claim, const AttemptFailure& failure, int retries);
  // Back to the queue without counting a failure (the orchestrator stopped it). False when the
  // claim was lost.
  bool release(const Claim& claim, const std::string& reason);

  // Re-queues stale running jobs (all campaigns): an owner on this host that no longer runs, or
  // a heartbeat older than the grace period. Each is taken by exactly one reaper.
  std::vector<Requeue> reap(const ReapOptions& options = {});
  // What reap() would take back, without taking it.
  std::vector<Requeue> stale_jobs(const ReapOptions& options = {});
  // Done jobs of the campaign whose result file is missing, changed or truncated go back to the
  // queue with their results removed (with apply = false: only reported).
  std::vector<Requeue> verify_done(std::int64_t campaign_id, VerifyMode mode, bool apply = true);
  // Failed jobs of the campaign back to the queue with a fresh retry budget.
  std::size_t requeue_failed(std::int64_t campaign_id);

  Database& database() { return db_; }

 private:
  void rewind_cursor(const Claim& claim);

  Database& db_;
  // Per campaign: the position after this store's last claim (where the next one looks first).
  std::map<std::int64_t, std::int64_t> claim_cursor_;
};

// Timestamps are ISO-8601 UTC text with milliseconds, as SQLite writes them.
inline constexpr std::string_view kSqlNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

// Seeds are unsigned 64-bit, SQLite integers signed: seeds >= 2^63 are stored as seed - 2^64.
std::int64_t seed_to_sql(std::uint64_t seed);
std::uint64_t seed_from_sql(std::int64_t value);

}  // namespace tetragel::store
