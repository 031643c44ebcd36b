#include "orchestrator/store/jobs.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "solver/json/canonical.h"
#include "solver/json/sha256.h"
#include "solver/version.h"

namespace tetragel::store {
namespace {

using Json = nlohmann::json;

std::string sql_with_now(std::string_view text) {
  // Statements name the current time as {now}; one spelling of it in the whole store.
  std::string out(text);
  for (std::size_t at = out.find("{now}"); at != std::string::npos; at = out.find("{now}")) {
    out.replace(at, 5, kSqlNow);
  }
  return out;
}

// The start time of a process in clock ticks since boot (field 22 of /proc/PID/stat), or
// nullopt when there is no such process (or it is a zombie: it has exited, only its parent has
// not collected it yet).
std::optional<std::int64_t> process_start_ticks(std::int64_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!in || !std::getline(in, text)) return std::nullopt;
  // The command name (field 2) may hold spaces and parentheses; the fields after it start past
  // the last ')'.
  const std::size_t close = text.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream fields(text.substr(close + 1));
  std::string field;
  // Fields 3 (state) ... 22 (starttime).
  for (int index = 3; index <= 22; ++index) {
    if (!(fields >> field)) return std::nullopt;
    if (index == 3 && (field == "Z" || field == "X")) return std::nullopt;
  }
  try {
    return std::stoll(field);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string host_name() {
  char buffer[256] = {};
  if (::gethostname(buffer, sizeof buffer - 1) != 0) return "localhost";
  return buffer;
}

JobKind parse_kind(const std::string& text) {
  if (text == "bead") return JobKind::kBead;
  if (text == "scene") return JobKind::kScene;
  throw Error("jobs.kind holds '" + text + "', which this tetragel does not know", SQLITE_ERROR);
}

// Whether `claim` is still the job's current running attempt.
bool claim_is_current(Database& db, const Claim& claim) {
  Statement q = db.prepare(
      "SELECT j.state, j.last_attempt, a.outcome FROM jobs j JOIN attempts a ON a.id = ?2 "
      "WHERE j.job_id = ?1");
  q.bind(1, claim.job_id).bind(2, claim.attempt_id);
  if (!q.step()) return false;
  return q.column_text(0) == "running" && q.column_optional_int64(1) == claim.attempt_id &&
         q.column_text(2) == "running";
}

std::string json_or_null_text(const Json& value) { return value.is_null() ? "" : value.dump(); }

struct FileFacts {
  bool exists = false;
  std::int64_t bytes = 0;
  std::int64_t mtime_ns = 0;
};

FileFacts stat_file(const std::filesystem::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return {};
  return {true, static_cast<std::int64_t>(st.st_size),
          static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec};
}

}  // namespace

std::string_view to_string(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kDone:
      return "done";
    case JobState::kFailed:
      return "failed";
  }
  return "unknown";
}

std::optional<JobState> parse_job_state(std::string_view name) {
  for (JobState s : {JobState::kQueued, JobState::kRunning, JobState::kDone, JobState::kFailed}) {
    if (to_string(s) == name) return s;
  }
  return std::nullopt;
}

std::string_view to_string(JobKind kind) { return kind == JobKind::kBead ? "bead" : "scene"; }

std::int64_t seed_to_sql(std::uint64_t seed) {
  // Two's complement reinterpretation, written out so that it is defined for every seed.
  if (seed <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    return static_cast<std::int64_t>(seed);
  }
  return -static_cast<std::int64_t>(~seed) - 1;
}

std::uint64_t seed_from_sql(std::int64_t value) {
  if (value >= 0) return static_cast<std::uint64_t>(value);
  return ~static_cast<std::uint64_t>(-(value + 1));
}

CampaignRecord campaign_record(const campaign::Campaign& c) {
  CampaignRecord r;
  r.name = c.name;
  r.kind = campaign::to_string(c.kind);
  r.description = c.description;
  r.source = c.source;
  r.definition = c.document;
  r.definition_sha256 = c.definition_sha256;
  r.retries = c.failure_policy.retries;
  r.on_failure = campaign::to_string(c.failure_policy.on_failure);
  r.unstable_step_halvings = c.failure_policy.unstable_step_halvings;
  return r;
}

double Claim::time_step_factor() const { return std::ldexp(1.0, -step_halvings); }

std::string factor_text(double factor) {
  std::ostringstream out;
  out << factor;
  return out.str();
}

NewJob new_job(const campaign::JobSpec& spec, const std::string& solver_version) {
  NewJob job;
  job.job_id = spec.job_id;
  job.kind = JobKind::kBead;
  job.config = spec.run_config;
  job.seed = spec.seed;
  job.param_set_id = spec.param_set_id;
  job.rate_mm_s = spec.rate_mm_s;
  job.protocol = spec.protocol;
  job.solver_version = solver_version.empty() ? std::string(kSolverVersion) : solver_version;
  return job;
}

NewJob scene_job(const nlohmann::json& scene, const std::string& solver_version) {
  NewJob job;
  job.kind = JobKind::kScene;
  job.config = scene;
  job.solver_version = solver_version.empty() ? std::string(kSolverVersion) : solver_version;
  job.job_id = json::sha256_hex(
      json::canonical_dump(Json{{"solver_version", job.solver_version}, {"scene", scene}}));
  return job;
}

Owner current_owner() {
  // Cached per pid: a forked child that asks gets its own identity.
  static Owner cached;
  const std::int64_t pid = ::getpid();
  if (cached.pid != pid) {
    Owner o;
    o.host = host_name();
    o.pid = pid;
    o.start_ticks = process_start_ticks(pid).value_or(0);
    cached = o;
  }
  return cached;
}

bool process_running(std::int64_t pid) { return process_start_ticks(pid).has_value(); }

bool owner_alive_on_this_host(const Owner& owner) {
  const auto start = process_start_ticks(owner.pid);
  return start && *start == owner.start_ticks;
}

// ---------------------------------------------------------------------------------------------
JobStore::JobStore(Database& db) : db_(db) {}

SubmitReport JobStore::submit(const CampaignRecord& campaign, const std::vector<NewJob>& jobs) {
  SubmitReport report;
  report.jobs = jobs.size();
  Transaction transaction(db_);

  std::int64_t campaign_id = 0;
  {
    Statement find = db_.prepare("SELECT id, definition_sha256 FROM campaigns WHERE name = ?1");
    find.bind(1, campaign.name);
    if (find.step()) {
      campaign_id = find.column_int64(0);
      report.definition_changed = find.column_text(1) != campaign.definition_sha256;
    } else {
      report.campaign_created = true;
    }
  }
  if (report.campaign_created) {
    Statement insert = db_.prepare(
        sql_with_now("INSERT INTO campaigns (name, kind, description, source, definition_json, "
                     "definition_sha256, retries, on_failure, created_at, updated_at) "
                     "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, {now}, {now})"));
    insert.bind(1, campaign.name).bind(2, campaign.kind).bind(3, campaign.description);
    insert.bind(4, campaign.source).bind(5, campaign.definition.dump());
    insert.bind(6, campaign.definition_sha256).bind(7, campaign.retries);
    insert.bind(8, campaign.on_failure).run();
    campaign_id = db_.last_insert_rowid();
  } else if (report.definition_changed) {
    Statement update = db_.prepare(sql_with_now(
        "UPDATE campaigns SET kind = ?2, description = ?3, source = ?4, definition_json = ?5, "
        "definition_sha256 = ?6, retries = ?7, on_failure = ?8, updated_at = {now} "
        "WHERE id = ?1"));
    update.bind(1, campaign_id).bind(2, campaign.kind).bind(3, campaign.description);
    update.bind(4, campaign.source).bind(5, campaign.definition.dump());
    update.bind(6, campaign.definition_sha256).bind(7, campaign.retries);
    update.bind(8, campaign.on_failure).run();
  }

  Statement insert_job = db_.prepare(sql_with_now(
      "INSERT INTO jobs (job_id, kind, config_json, seed, param_set_id, rate_mm_s, protocol, "
      "solver_version, state, created_at, updated_at) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, 'queued', {now}, {now}) "
      "ON CONFLICT (job_id) DO NOTHING"));
  std::set<std::string> ids;
  for (const NewJob& job : jobs) {
    if (!ids.insert(job.job_id).second) {
      throw Error("campaign '" + campaign.name + "' lists job " + job.job_id + " twice",
                  SQLITE_CONSTRAINT);
    }
    insert_job.reset();
    insert_job.bind(1, job.job_id).bind(2, to_string(job.kind));
    insert_job.bind(3, json::canonical_dump(job.config));
    if (job.seed) {
      insert_job.bind(4, seed_to_sql(*job.seed));
    } else {
      insert_job.bind_null(4);
    }
    if (job.param_set_id.empty()) {
      insert_job.bind_null(5);
    } else {
      insert_job.bind(5, job.param_set_id);
    }
    insert_job.bind(6, job.rate_mm_s);
    if (job.protocol.empty()) {
      insert_job.bind_null(7);
    } else {
      insert_job.bind(7, job.protocol);
    }
    insert_job.bind(8, job.solver_version);
    insert_job.run();
    if (db_.changes() == 1) {
      ++report.added;
    } else {
      ++report.already_known;
    }
  }

  // Membership: rewritten only when it differs, so that a repeated submission writes nothing.
  std::set<std::string> old_members;
  {
    Statement members = db_.prepare("SELECT job_id FROM campaign_jobs WHERE campaign_id = ?1");
    members.bind(1, campaign_id);
    while (members.step()) old_members.insert(members.column_text(0));
  }
  for (const std::string& id : old_members) {
    if (ids.count(id) == 0) ++report.dropped;
  }
  if (old_members != ids || report.definition_changed) {
    Statement clear = db_.prepare("DELETE FROM campaign_jobs WHERE campaign_id = ?1");
    clear.bind(1, campaign_id).run();
    Statement add = db_.prepare(
        "INSERT INTO campaign_jobs (campaign_id, job_id, position) VALUES (?1, ?2, ?3)");
    std::int64_t position = 0;
    for (const NewJob& job : jobs) {
      add.reset();
      add.bind(1, campaign_id).bind(2, job.job_id).bind(3, position++).run();
    }
  }
  transaction.commit();
  return report;
}

namespace {

CampaignInfo campaign_from_row(Statement& q) {
  CampaignInfo info;
  info.id = q.column_int64(0);
  info.record.name = q.column_text(1);
  info.record.kind = q.column_text(2);
  info.record.description = q.column_text(3);
  info.record.source = q.column_text(4);
  info.record.definition = Json::parse(q.column_text(5));
  info.record.definition_sha256 = q.column_text(6);
  info.record.retries = static_cast<int>(q.column_int64(7));
  info.record.on_failure = q.column_text(8);
  info.record.unstable_step_halvings =
      info.record.definition.value("failure_policy", Json::object())
          .value("unstable_step_halvings", 0);
  info.created_at = q.column_text(9);
  info.updated_at = q.column_text(10);
  return info;
}

constexpr std::string_view kCampaignColumns =
    "SELECT id, name, kind, description, coalesce(source, ''), definition_json, "
    "definition_sha256, retries, on_failure, created_at, updated_at FROM campaigns";

}  // namespace

std::optional<CampaignInfo> JobStore::find_campaign(const std::string& name) {
  Statement q = db_.prepare(std::string(kCampaignColumns) + " WHERE name = ?1");
  q.bind(1, name);
  if (!q.step()) return std::nullopt;
  return campaign_from_row(q);
}

std::vector<CampaignInfo> JobStore::campaigns() {
  Statement q = db_.prepare(std::string(kCampaignColumns) + " ORDER BY name");
  std::vector<CampaignInfo> out;
  while (q.step()) out.push_back(campaign_from_row(q));
  return out;
}

StateCounts JobStore::counts(std::int64_t campaign_id) {
  Statement q = db_.prepare(
      "SELECT j.state, count(*) FROM campaign_jobs cj "
      "JOIN jobs j INDEXED BY jobs_summary ON j.job_id = cj.job_id "
      "WHERE cj.campaign_id = ?1 GROUP BY j.state");
  q.bind(1, campaign_id);
  StateCounts c;
  while (q.step()) {
    const auto n = static_cast<std::size_t>(q.column_int64(1));
    switch (parse_job_state(q.column_text(0)).value_or(JobState::kFailed)) {
      case JobState::kQueued:
        c.queued = n;
        break;
      case JobState::kRunning:
        c.running = n;
        break;
      case JobState::kDone:
        c.done = n;
        break;
      case JobState::kFailed:
        c.failed = n;
        break;
    }
  }
  return c;
}

void TimeScaleSummary::add(const TimeScaleSummary& other) {
  checked += other.checked;
  unresolved += other.unresolved;
  if (other.least && (!least || *other.least < *least)) least = other.least;
}

nlohmann::json TimeScaleSummary::json() const {
  return {{"checked", checked},
          {"unresolved", unresolved},
          {"min_wave_times", least ? nlohmann::json(*least) : nlohmann::json()}};
}

TimeScaleSummary JobStore::time_scale_summary(std::int64_t campaign_id) {
  Statement q = db_.prepare(
      "SELECT count(u.value), coalesce(sum(u.value), 0), min(w.value) FROM campaign_jobs cj "
      "JOIN result_scalars u ON u.job_id = cj.job_id AND u.name = 'time_scale_unresolved' "
      "LEFT JOIN result_scalars w ON w.job_id = cj.job_id AND w.name = 'time_scale_wave_times' "
      "WHERE cj.campaign_id = ?1");
  q.bind(1, campaign_id);
  TimeScaleSummary out;
  if (q.step()) {
    out.checked = q.column_int64(0);
    out.unresolved = q.column_int64(1);
    if (!q.column_is_null(2)) out.least = q.column_double(2);
  }
  return out;
}

std::size_t JobStore::smaller_step_done(std::int64_t campaign_id) {
  Statement q = db_.prepare(
      "SELECT count(*) FROM campaign_jobs cj JOIN results r ON r.job_id = cj.job_id "
      "JOIN attempts a ON a.id = r.attempt_id "
      "WHERE cj.campaign_id = ?1 AND a.time_step_factor IS NOT NULL");
  q.bind(1, campaign_id);
  return q.step() ? static_cast<std::size_t>(q.column_int64(0)) : 0;
}

std::vector<JobRow> JobStore::jobs(std::int64_t campaign_id, std::optional<JobState> state) {
  Statement q = db_.prepare(
      "SELECT j.job_id, j.kind, j.seed, j.rate_mm_s, coalesce(j.protocol, ''), j.state, "
      "j.attempts, j.failures, coalesce(j.error, a.error, ''), coalesce(a.host, ''), a.pid, "
      "coalesce(a.started_at, ''), coalesce(a.finished_at, ''), "
      "CASE WHEN a.outcome = 'running' THEN "
      "(julianday('now') - julianday(a.heartbeat_at)) * 86400.0 END, "
      "a.exit_status, a.term_signal, coalesce(r.path, ''), a.time_step_factor "
      // One state: found through the state index (status asks for the few running and failed
      // jobs of campaigns with thousands done).
      + std::string(state ? "FROM jobs j INDEXED BY jobs_by_state CROSS JOIN campaign_jobs cj "
                            "ON cj.job_id = j.job_id AND cj.campaign_id = ?1 "
                          : "FROM campaign_jobs cj JOIN jobs j ON j.job_id = cj.job_id ") +
      "LEFT JOIN attempts a ON a.id = j.last_attempt LEFT JOIN results r ON r.job_id = j.job_id "
      "WHERE cj.campaign_id = ?1 AND (?2 IS NULL OR j.state = ?2) ORDER BY cj.position");
  q.bind(1, campaign_id);
  if (state) {
    q.bind(2, to_string(*state));
  } else {
    q.bind_null(2);
  }
  std::vector<JobRow> out;
  while (q.step()) {
    JobRow r;
    r.job_id = q.column_text(0);
    r.kind = parse_kind(q.column_text(1));
    if (const auto seed = q.column_optional_int64(2)) r.seed = seed_from_sql(*seed);
    r.rate_mm_s = q.column_optional_double(3);
    r.protocol = q.column_text(4);
    r.state = parse_job_state(q.column_text(5)).value_or(JobState::kFailed);
    r.attempts = static_cast<int>(q.column_int64(6));
    r.failures = static_cast<int>(q.column_int64(7));
    r.error = q.column_text(8);
    r.host = q.column_text(9);
    r.pid = q.column_optional_int64(10);
    r.started_at = q.column_text(11);
    r.finished_at = q.column_text(12);
    r.heartbeat_age_s = q.column_optional_double(13);
    if (const auto e = q.column_optional_int64(14)) r.exit_status = static_cast<int>(*e);
    if (const auto s = q.column_optional_int64(15)) r.signal = static_cast<int>(*s);
    r.result_path = q.column_text(16);
    r.time_step_factor = q.column_optional_double(17);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<GroupCounts> JobStore::group_counts(std::int64_t campaign_id) {
  Statement q = db_.prepare(
      "SELECT j.param_set_id, j.rate_mm_s, j.protocol, sum(j.state = 'queued'), "
      "sum(j.state = 'running'), sum(j.state = 'done'), sum(j.state = 'failed') "
      "FROM campaign_jobs cj JOIN jobs j INDEXED BY jobs_summary ON j.job_id = cj.job_id "
      "WHERE cj.campaign_id = ?1 AND j.kind = 'bead' "
      "GROUP BY j.param_set_id, j.rate_mm_s, j.protocol "
      "ORDER BY j.rate_mm_s, j.protocol, j.param_set_id");
  q.bind(1, campaign_id);
  std::vector<GroupCounts> out;
  while (q.step()) {
    GroupCounts g;
    g.param_set_id = q.column_text(0);
    g.rate_mm_s = q.column_double(1);
    g.protocol = q.column_text(2);
    g.counts.queued = static_cast<std::size_t>(q.column_int64(3));
    g.counts.running = static_cast<std::size_t>(q.column_int64(4));
    g.counts.done = static_cast<std::size_t>(q.column_int64(5));
    g.counts.failed = static_cast<std::size_t>(q.column_int64(6));
    out.push_back(std::move(g));
  }
  return out;
}

std::vector<Claim> JobStore::claim(std::int64_t campaign_id, const Owner& owner, std::size_t max) {
  std::vector<Claim> claims;
  if (max == 0) return claims;
  Transaction transaction(db_);
  Statement policy = db_.prepare(
      "SELECT coalesce(json_extract(definition_json, '$.failure_policy.unstable_step_halvings'), "
      "0) FROM campaigns WHERE id = ?1");
  policy.bind(1, campaign_id);
  const int max_halvings = policy.step() ? static_cast<int>(policy.column_int64(0)) : 0;
  auto read = [&](Statement& pick) {
    std::int64_t last_position = -1;
    while (pick.step()) {
      Claim c;
      c.job_id = pick.column_text(0);
      c.kind = parse_kind(pick.column_text(1));
      c.config = Json::parse(pick.column_text(2));
      if (const auto seed = pick.column_optional_int64(3)) c.seed = seed_from_sql(*seed);
      c.solver_version = pick.column_text(4);
      c.attempt = static_cast<int>(pick.column_int64(5)) + 1;
      c.campaign_id = campaign_id;
      last_position = pick.column_int64(6);
      if (c.kind == JobKind::kBead) {
        c.max_step_halvings = max_halvings;
        c.step_halvings = std::min(static_cast<int>(pick.column_int64(7)), max_halvings);
      }
      claims.push_back(std::move(c));
    }
    return last_position;
  };
  // The earlier attempts of the job whose protocol went unstable (solver exit status 3).
  constexpr std::string_view kColumns =
      "SELECT j.job_id, j.kind, j.config_json, j.seed, j.solver_version, j.attempts, "
      "cj.position, (SELECT count(*) FROM attempts a WHERE a.job_id = j.job_id AND "
      "a.exit_status = 3) ";
  // Forward from where this store's last claim stopped: the jobs before it are running or done,
  // and stepping over them on every claim would make a claim cost O(done).
  std::int64_t& cursor = claim_cursor_[campaign_id];
  const std::int64_t from = cursor;
  Statement forward =
      db_.prepare(std::string(kColumns) +
                  "FROM campaign_jobs cj JOIN jobs j ON j.job_id = cj.job_id "
                  "WHERE cj.campaign_id = ?1 AND cj.position >= ?3 AND j.state = 'queued' "
                  "ORDER BY cj.position LIMIT ?2");
  forward.bind(1, campaign_id).bind(2, static_cast<std::int64_t>(max)).bind(3, from);
  if (const std::int64_t last = read(forward); last >= 0) cursor = last + 1;
  if (claims.size() < max) {
    // Then the queued jobs behind the cursor (re-queued ones), found from the queued jobs of the
    // store, which are few by then.
    Statement behind =
        db_.prepare(std::string(kColumns) +
                    "FROM jobs j INDEXED BY jobs_by_state CROSS JOIN campaign_jobs cj "
                    "ON cj.job_id = j.job_id AND cj.campaign_id = ?1 "
                    "WHERE j.state = 'queued' AND cj.position < ?3 ORDER BY cj.position LIMIT ?2");
    behind.bind(1, campaign_id).bind(2, static_cast<std::int64_t>(max - claims.size()));
    behind.bind(3, from);
    read(behind);
  }
  Statement attempt = db_.prepare(sql_with_now(
      "INSERT INTO attempts (job_id, number, campaign_id, host, owner_pid, owner_start, "
      "started_at, heartbeat_at, outcome, time_step_factor) VALUES (?1, ?2, ?3, ?4, ?5, ?6, "
      "{now}, {now}, 'running', ?7)"));
  Statement take = db_.prepare(
      sql_with_now("UPDATE jobs SET state = 'running', attempts = attempts + 1, last_attempt = ?2, "
                   "error = NULL, updated_at = {now} WHERE job_id = ?1 AND state = 'queued'"));
  for (Claim& c : claims) {
    attempt.reset();
    attempt.bind(1, c.job_id).bind(2, c.attempt).bind(3, campaign_id).bind(4, owner.host);
    attempt.bind(5, owner.pid).bind(6, owner.start_ticks);
    attempt.bind(7,
                 c.step_halvings > 0 ? std::optional<double>(c.time_step_factor()) : std::nullopt);
    attempt.run();
    c.attempt_id = db_.last_insert_rowid();
    take.reset();
    take.bind(1, c.job_id).bind(2, c.attempt_id).run();
    if (db_.changes() != 1) {
      // Impossible inside one write transaction; failing loudly beats running a job twice.
      throw Error("claim of job " + c.job_id + " raced inside its transaction", SQLITE_ERROR);
    }
  }
  transaction.commit();
  return claims;
}

void JobStore::set_pids(const std::vector<std::pair<std::int64_t, std::int64_t>>& attempt_pids) {
  if (attempt_pids.empty()) return;
  Transaction transaction(db_);
  Statement update =
      db_.prepare("UPDATE attempts SET pid = ?2 WHERE id = ?1 AND outcome = 'running'");
  for (const auto& [attempt, pid] : attempt_pids) {
    update.reset();
    update.bind(1, attempt).bind(2, pid).run();
  }
  transaction.commit();
}

void JobStore::heartbeat(const Owner& owner) {
  Transaction transaction(db_);
  Statement update = db_.prepare(
      sql_with_now("UPDATE attempts SET heartbeat_at = {now} WHERE outcome = 'running' AND "
                   "host = ?1 AND owner_pid = ?2 AND owner_start = ?3"));
  update.bind(1, owner.host).bind(2, owner.pid).bind(3, owner.start_ticks).run();
  transaction.commit();
}

bool JobStore::record_success(const Claim& claim, const ResultRecord& result) {
  Transaction transaction(db_);
  if (!claim_is_current(db_, claim)) return false;
  Statement clear = db_.prepare("DELETE FROM results WHERE job_id = ?1");
  clear.bind(1, claim.job_id).run();
  Statement insert = db_.prepare(sql_with_now(
      "INSERT INTO results (job_id, attempt_id, path, sha256, bytes, mtime_ns, solver_version, "
      "derived_json, packing_stats_json, preparation_json, recorded_at) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, nullif(?8, ''), nullif(?9, ''), nullif(?10, ''), "
      "{now})"));
  insert.bind(1, claim.job_id).bind(2, claim.attempt_id).bind(3, result.path.string());
  insert.bind(4, result.sha256).bind(5, result.bytes).bind(6, result.mtime_ns);
  insert.bind(7, result.solver_version).bind(8, json_or_null_text(result.derived));
  insert.bind(9, json_or_null_text(result.packing_stats));
  insert.bind(10, json_or_null_text(result.preparation)).run();

  Statement point = db_.prepare(
      "INSERT INTO result_curve (job_id, point, strain, force) VALUES (?1, ?2, ?3, ?4)");
  for (std::size_t i = 0; i < result.curve_strain.size() && i < result.curve_force.size(); ++i) {
    point.reset();
    point.bind(1, claim.job_id).bind(2, static_cast<std::int64_t>(i));
    point.bind(3, result.curve_strain[i]);
    // SQLite stores NaN as NULL anyway; binding NULL says so.
    if (std::isfinite(result.curve_force[i])) {
      point.bind(4, result.curve_force[i]);
    } else {
      point.bind_null(4);
    }
    point.run();
  }
  Statement scalar =
      db_.prepare("INSERT INTO result_scalars (job_id, name, value) VALUES (?1, ?2, ?3)");
  for (const auto& [name, value] : result.scalars) {
    if (!std::isfinite(value)) continue;
    scalar.reset();
    scalar.bind(1, claim.job_id).bind(2, name).bind(3, value).run();
  }
  Statement attempt = db_.prepare(sql_with_now(
      "UPDATE attempts SET outcome = 'succeeded', exit_status = 0, finished_at = {now}, "
      "heartbeat_at = {now} WHERE id = ?1"));
  attempt.bind(1, claim.attempt_id).run();
  Statement job = db_.prepare(sql_with_now(
      "UPDATE jobs SET state = 'done', error = NULL, updated_at = {now} WHERE job_id = ?1"));
  job.bind(1, claim.job_id).run();
  transaction.commit();
  return true;
}

FailureOutcome JobStore::record_failure(const Claim& claim, const AttemptFailure& failure,
                                        int retries) {
  Transaction transaction(db_);
  if (!claim_is_current(db_, claim)) return FailureOutcome::kLost;
  Statement read = db_.prepare("SELECT failures FROM jobs WHERE job_id = ?1");
  read.bind(1, claim.job_id);
  read.step();
  // A re-queue for a smaller step is not a retry: the failure count stays.
  const std::int64_t failures = read.column_int64(0) + (failure.smaller_step ? 0 : 1);
  const bool final = !failure.smaller_step && (!failure.retriable || failures > retries);

  Statement attempt = db_.prepare(
      sql_with_now("UPDATE attempts SET outcome = 'failed', finished_at = {now}, exit_status = ?2, "
                   "term_signal = ?3, error = ?4, stderr_tail = ?5 WHERE id = ?1"));
  attempt.bind(1, claim.attempt_id);
  attempt.bind(
      2, failure.exit_status ? std::optional<std::int64_t>(*failure.exit_status) : std::nullopt);
  attempt.bind(3, failure.signal ? std::optional<std::int64_t>(*failure.signal) : std::nullopt);
  attempt.bind(4, failure.error).bind(5, failure.stderr_tail).run();

  std::string reason = "attempt " + std::to_string(claim.attempt) + ": " + failure.error;
  if (failure.smaller_step) {
    reason += " (re-queued with the protocol's time step x " +
              factor_text(claim.time_step_factor() / 2.0) + ", halving " +
              std::to_string(claim.step_halvings + 1) + " of " +
              std::to_string(claim.max_step_halvings) + ")";
  } else if (!final) {
    reason += " (retry " + std::to_string(failures) + " of " + std::to_string(retries) + ")";
  } else if (!failure.retriable) {
    reason += " (not retried: the same input fails the same way)";
  }
  Statement job = db_.prepare(
      sql_with_now("UPDATE jobs SET state = ?2, failures = ?3, error = ?4, updated_at = {now} "
                   "WHERE job_id = ?1"));
  job.bind(1, claim.job_id).bind(2, final ? "failed" : "queued").bind(3, failures);
  job.bind(4, reason).run();
  if (!final) rewind_cursor(claim);
  transaction.commit();
  return final ? FailureOutcome::kFailed : FailureOutcome::kRequeued;
}

bool JobStore::release(const Claim& claim, const std::string& reason) {
  Transaction transaction(db_);
  if (!claim_is_current(db_, claim)) return false;
  Statement attempt = db_.prepare(
      sql_with_now("UPDATE attempts SET outcome = 'interrupted', finished_at = {now}, error = ?2 "
                   "WHERE id = ?1"));
  attempt.bind(1, claim.attempt_id).bind(2, reason).run();
  Statement job = db_.prepare(sql_with_now(
      "UPDATE jobs SET state = 'queued', error = ?2, updated_at = {now} WHERE job_id = ?1"));
  job.bind(1, claim.job_id).bind(2, reason).run();
  rewind_cursor(claim);
  transaction.commit();
  return true;
}

void JobStore::rewind_cursor(const Claim& claim) {
  // A job this store puts back comes next again, in campaign order (a retry right away).
  const auto it = claim_cursor_.find(claim.campaign_id);
  if (it == claim_cursor_.end()) return;
  Statement q =
      db_.prepare("SELECT position FROM campaign_jobs WHERE campaign_id = ?1 AND job_id = ?2");
  q.bind(1, claim.campaign_id).bind(2, claim.job_id);
  if (q.step()) it->second = std::min(it->second, q.column_int64(0));
}

namespace {

struct Stale {
  std::string job_id;
  std::int64_t attempt_id;
  std::string reason;
};

std::vector<Stale> find_stale(Database& db, const ReapOptions& options) {
  const Owner me = current_owner();
  Statement q = db.prepare(
      "SELECT j.job_id, a.id, a.host, a.owner_pid, a.owner_start, "
      "(julianday('now') - julianday(a.heartbeat_at)) * 86400.0 "
      "FROM jobs j JOIN attempts a ON a.id = j.last_attempt WHERE j.state = 'running'");
  std::vector<Stale> stale;
  while (q.step()) {
    Owner owner{q.column_text(2), q.column_int64(3), q.column_int64(4)};
    if (owner.host == me.host && owner.pid == me.pid && owner.start_ticks == me.start_ticks) {
      continue;  // our own: we know whether they run
    }
    const double age = q.column_double(5);
    std::string reason;
    if (owner.host == me.host && !options.owner_alive(owner)) {
      reason =
          "orchestrator process " + std::to_string(owner.pid) + " on " + owner.host + " is gone";
    } else if (age > static_cast<double>(options.grace.count())) {
      reason = "no heartbeat from " + owner.host + ":" + std::to_string(owner.pid) + " for " +
               std::to_string(static_cast<long long>(age)) + " s (grace " +
               std::to_string(options.grace.count()) + " s)";
    }
    if (!reason.empty()) stale.push_back({q.column_text(0), q.column_int64(1), reason});
  }
  return stale;
}

}  // namespace

std::vector<Requeue> JobStore::reap(const ReapOptions& options) {
  // A read first, so that the common case (nothing stale) takes no write lock; the decision is
  // taken again under the lock, where exactly one reaper can win each job.
  if (find_stale(db_, options).empty()) return {};
  Transaction transaction(db_);
  std::vector<Requeue> reaped;
  Statement lose = db_.prepare(
      sql_with_now("UPDATE attempts SET outcome = 'lost', finished_at = {now}, error = ?2 "
                   "WHERE id = ?1 AND outcome = 'running'"));
  Statement requeue =
      db_.prepare(sql_with_now("UPDATE jobs SET state = 'queued', error = ?3, updated_at = {now} "
                               "WHERE job_id = ?1 AND state = 'running' AND last_attempt = ?2"));
  for (const Stale& s : find_stale(db_, options)) {
    requeue.reset();
    requeue.bind(1, s.job_id).bind(2, s.attempt_id).bind(3, "re-queued: " + s.reason).run();
    if (db_.changes() != 1) continue;
    lose.reset();
    lose.bind(1, s.attempt_id).bind(2, s.reason).run();
    reaped.push_back({s.job_id, s.reason});
  }
  transaction.commit();
  if (!reaped.empty()) claim_cursor_.clear();  // rare: look from the start again
  return reaped;
}

std::vector<Requeue> JobStore::stale_jobs(const ReapOptions& options) {
  std::vector<Requeue> out;
  for (const Stale& s : find_stale(db_, options)) out.push_back({s.job_id, s.reason});
  return out;
}

std::vector<Requeue> JobStore::verify_done(std::int64_t campaign_id, VerifyMode mode, bool apply) {
  struct Done {
    std::string job_id, path, sha256;
    std::int64_t bytes, mtime_ns;
  };
  std::vector<Done> done;
  {
    Statement q = db_.prepare(
        "SELECT j.job_id, r.path, r.sha256, r.bytes, r.mtime_ns FROM campaign_jobs cj "
        "JOIN jobs j ON j.job_id = cj.job_id JOIN results r ON r.job_id = j.job_id "
        "WHERE cj.campaign_id = ?1 AND j.state = 'done' ORDER BY cj.position");
    q.bind(1, campaign_id);
    while (q.step()) {
      done.push_back({q.column_text(0), q.column_text(1), q.column_text(2), q.column_int64(3),
                      q.column_int64(4)});
    }
  }
  // Files are read outside the write lock; the updates below are conditional on the recorded
  // checksum, so a job re-recorded meanwhile by another orchestrator is left alone.
  struct Bad {
    const Done* job;
    std::string reason;
  };
  std::vector<Bad> bad;
  std::vector<std::pair<const Done*, std::int64_t>> touched;  // same content, new mtime
  for (const Done& d : done) {
    const FileFacts facts = stat_file(d.path);
    if (!facts.exists) {
      bad.push_back({&d, "result file " + d.path + " is missing"});
      continue;
    }
    if (facts.bytes != d.bytes) {
      bad.push_back({&d, "result file " + d.path + " has " + std::to_string(facts.bytes) +
                             " bytes, " + std::to_string(d.bytes) + " were recorded"});
      continue;
    }
    if (mode == VerifyMode::kChanged && facts.mtime_ns == d.mtime_ns) continue;
    std::string sha;
    try {
      sha = json::sha256_file_hex(d.path);
    } catch (const std::runtime_error& e) {
      bad.push_back({&d, std::string("result file cannot be read: ") + e.what()});
      continue;
    }
    if (sha != d.sha256) {
      bad.push_back({&d, "result file " + d.path + " does not match its recorded checksum"});
    } else if (facts.mtime_ns != d.mtime_ns) {
      touched.emplace_back(&d, facts.mtime_ns);
    }
  }
  std::vector<Requeue> requeued;
  if (!apply) {
    for (const Bad& b : bad) requeued.push_back({b.job->job_id, b.reason});
    return requeued;
  }
  if (bad.empty() && touched.empty()) return requeued;
  Transaction transaction(db_);
  Statement drop = db_.prepare("DELETE FROM results WHERE job_id = ?1 AND sha256 = ?2");
  Statement requeue =
      db_.prepare(sql_with_now("UPDATE jobs SET state = 'queued', error = ?2, updated_at = {now} "
                               "WHERE job_id = ?1 AND state = 'done'"));
  for (const Bad& b : bad) {
    drop.reset();
    drop.bind(1, b.job->job_id).bind(2, b.job->sha256).run();
    if (db_.changes() != 1) continue;
    requeue.reset();
    requeue.bind(1, b.job->job_id).bind(2, "re-queued: " + b.reason).run();
    requeued.push_back({b.job->job_id, b.reason});
  }
  if (!requeued.empty()) claim_cursor_.erase(campaign_id);
  Statement touch =
      db_.prepare("UPDATE results SET mtime_ns = ?3 WHERE job_id = ?1 AND sha256 = ?2");
  for (const auto& [d, mtime] : touched) {
    touch.reset();
    touch.bind(1, d->job_id).bind(2, d->sha256).bind(3, mtime).run();
  }
  transaction.commit();
  return requeued;
}

std::size_t JobStore::requeue_failed(std::int64_t campaign_id) {
  Transaction transaction(db_);
  Statement update = db_.prepare(sql_with_now(
      "UPDATE jobs SET state = 'queued', failures = 0, error = NULL, updated_at = {now} "
      "WHERE state = 'failed' AND job_id IN "
      "(SELECT job_id FROM campaign_jobs WHERE campaign_id = ?1)"));
  update.bind(1, campaign_id).run();
  const int n = db_.changes();
  transaction.commit();
  claim_cursor_.erase(campaign_id);
  return static_cast<std::size_t>(n);
}

}  // namespace tetragel::store
