#include "orchestrator/store/migrations.h"

#include <sqlite3.h>

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "orchestrator/campaign/campaign.h"

namespace tetragel::store {
namespace {

// Migration 1: laboratory recordings (issue 6). Samples are stored converted to s, mm and N,
// one row each, so that sqlite3 users can read them without tetragel.
constexpr std::string_view kRecordingsSql = R"sql(
CREATE TABLE recording_sets (
  id               INTEGER PRIMARY KEY,
  name             TEXT NOT NULL UNIQUE,
  synthetic        INTEGER NOT NULL CHECK (synthetic IN (0, 1)),
  description      TEXT,
  source_dir       TEXT NOT NULL,
  manifest_file    TEXT,
  manifest_sha256  TEXT,
  manifest_json    TEXT,
  imported_at      TEXT NOT NULL,
  tetragel_version TEXT NOT NULL
);

CREATE TABLE recordings (
  id                        INTEGER PRIMARY KEY,
  set_id                    INTEGER NOT NULL REFERENCES recording_sets(id) ON DELETE CASCADE,
  file_name                 TEXT NOT NULL,
  file_sha256               TEXT NOT NULL,
  metadata_file             TEXT,
  metadata_sha256           TEXT,
  replicate                 TEXT NOT NULL,
  rate_mm_s                 REAL NOT NULL CHECK (rate_mm_s > 0),
  protocol                  TEXT NOT NULL
                            CHECK (protocol IN ('monotonic', 'cyclic', 'relaxation')),
  target_strain             REAL CHECK (target_strain > 0 AND target_strain < 1),
  hold_time_s               REAL CHECK (hold_time_s > 0),
  precompression_speed_mm_s REAL CHECK (precompression_speed_mm_s > 0),
  batch                     TEXT,
  age_days                  REAL CHECK (age_days >= 0),
  measured_diameter_mm      REAL CHECK (measured_diameter_mm > 0),
  start_height_mm           REAL CHECK (start_height_mm > 0),
  displacement_kind         TEXT NOT NULL CHECK (displacement_kind IN ('travel', 'height')),
  sample_count              INTEGER NOT NULL CHECK (sample_count > 0),
  metadata_json             TEXT NOT NULL,
  UNIQUE (set_id, file_name),
  CHECK (protocol <> 'cyclic' OR target_strain IS NOT NULL),
  CHECK (protocol <> 'relaxation' OR hold_time_s IS NOT NULL)
);
CREATE INDEX recordings_by_rate ON recordings (set_id, protocol, rate_mm_s);

CREATE TABLE recording_samples (
  recording_id    INTEGER NOT NULL REFERENCES recordings(id) ON DELETE CASCADE,
  sample          INTEGER NOT NULL,
  time_s          REAL NOT NULL,
  displacement_mm REAL NOT NULL,
  force_n         REAL NOT NULL,
  PRIMARY KEY (recording_id, sample)
) WITHOUT ROWID;
)sql";

// Migration 2: campaigns, jobs and their attempts, results, aggregates (issue 4). Job ids are
// content hashes (campaign.h); a job shared by two campaigns is one row in jobs and one row per
// campaign in campaign_jobs. Curves and scalars are rows, not blobs, so that sqlite3 users can
// read them; docs/database.md lists every column.
constexpr std::string_view kJobStoreSql = R"sql(
CREATE TABLE campaigns (
  id                INTEGER PRIMARY KEY,
  name              TEXT NOT NULL UNIQUE,
  kind              TEXT NOT NULL,
  description       TEXT NOT NULL DEFAULT '',
  source            TEXT,
  definition_json   TEXT NOT NULL,
  definition_sha256 TEXT NOT NULL,
  retries           INTEGER NOT NULL CHECK (retries >= 0),
  on_failure        TEXT NOT NULL CHECK (on_failure IN ('keep_going', 'abort')),
  aggregates_stale  INTEGER NOT NULL DEFAULT 1 CHECK (aggregates_stale IN (0, 1)),
  created_at        TEXT NOT NULL,
  updated_at        TEXT NOT NULL
);

CREATE TABLE jobs (
  job_id         TEXT PRIMARY KEY CHECK (length(job_id) = 64),
  kind           TEXT NOT NULL CHECK (kind IN ('bead', 'scene')),
  config_json    TEXT NOT NULL,
  seed           INTEGER,
  param_set_id   TEXT,
  rate_mm_s      REAL,
  protocol       TEXT,
  solver_version TEXT NOT NULL,
  state          TEXT NOT NULL DEFAULT 'queued'
                 CHECK (state IN ('queued', 'running', 'done', 'failed')),
  attempts       INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  failures       INTEGER NOT NULL DEFAULT 0 CHECK (failures >= 0),
  last_attempt   INTEGER REFERENCES attempts(id),
  error          TEXT,
  created_at     TEXT NOT NULL,
  updated_at     TEXT NOT NULL,
  CHECK (kind <> 'bead' OR (seed IS NOT NULL AND param_set_id IS NOT NULL AND
                            rate_mm_s IS NOT NULL AND protocol IS NOT NULL)),
  CHECK (state <> 'running' OR last_attempt IS NOT NULL)
);
CREATE INDEX jobs_by_state ON jobs (state);
CREATE INDEX jobs_summary ON jobs (job_id, state, kind, param_set_id, rate_mm_s, protocol);

CREATE TABLE campaign_jobs (
  campaign_id INTEGER NOT NULL REFERENCES campaigns(id) ON DELETE CASCADE,
  job_id      TEXT NOT NULL REFERENCES jobs(job_id),
  position    INTEGER NOT NULL,
  PRIMARY KEY (campaign_id, job_id),
  UNIQUE (campaign_id, position)
) WITHOUT ROWID;
CREATE INDEX campaign_jobs_by_job ON campaign_jobs (job_id);

CREATE TABLE attempts (
  id           INTEGER PRIMARY KEY,
  job_id       TEXT NOT NULL REFERENCES jobs(job_id) ON DELETE CASCADE,
  number       INTEGER NOT NULL CHECK (number >= 1),
  campaign_id  INTEGER REFERENCES campaigns(id) ON DELETE SET NULL,
  host         TEXT NOT NULL,
  owner_pid    INTEGER NOT NULL,
  owner_start  INTEGER NOT NULL,
  pid          INTEGER,
  started_at   TEXT NOT NULL,
  heartbeat_at TEXT NOT NULL,
  finished_at  TEXT,
  outcome      TEXT NOT NULL DEFAULT 'running'
               CHECK (outcome IN ('running', 'succeeded', 'failed', 'lost', 'interrupted')),
  exit_status  INTEGER,
  term_signal  INTEGER,
  error        TEXT,
  stderr_tail  TEXT,
  UNIQUE (job_id, number),
  CHECK ((outcome = 'running') = (finished_at IS NULL))
);
CREATE INDEX attempts_running ON attempts (owner_pid) WHERE outcome = 'running';

CREATE TABLE results (
  job_id             TEXT PRIMARY KEY REFERENCES jobs(job_id) ON DELETE CASCADE,
  attempt_id         INTEGER NOT NULL REFERENCES attempts(id),
  path               TEXT NOT NULL,
  sha256             TEXT NOT NULL CHECK (length(sha256) = 64),
  bytes              INTEGER NOT NULL CHECK (bytes > 0),
  mtime_ns           INTEGER NOT NULL,
  solver_version     TEXT NOT NULL,
  derived_json       TEXT,
  packing_stats_json TEXT,
  preparation_json   TEXT,
  recorded_at        TEXT NOT NULL
);

CREATE TABLE result_curve (
  job_id TEXT NOT NULL REFERENCES results(job_id) ON DELETE CASCADE,
  point  INTEGER NOT NULL,
  strain REAL NOT NULL,
  force  REAL,
  PRIMARY KEY (job_id, point)
) WITHOUT ROWID;

CREATE TABLE result_scalars (
  job_id TEXT NOT NULL REFERENCES results(job_id) ON DELETE CASCADE,
  name   TEXT NOT NULL,
  value  REAL NOT NULL,
  PRIMARY KEY (job_id, name)
) WITHOUT ROWID;

CREATE TRIGGER jobs_done_needs_result_update BEFORE UPDATE OF state ON jobs
WHEN NEW.state = 'done' AND NOT EXISTS (SELECT 1 FROM results WHERE job_id = NEW.job_id)
BEGIN
  SELECT RAISE(ABORT, 'a job is done only with a recorded result (row in results)');
END;
CREATE TRIGGER jobs_done_needs_result_insert BEFORE INSERT ON jobs
WHEN NEW.state = 'done' AND NOT EXISTS (SELECT 1 FROM results WHERE job_id = NEW.job_id)
BEGIN
  SELECT RAISE(ABORT, 'a job is done only with a recorded result (row in results)');
END;

CREATE TRIGGER jobs_outcome_marks_aggregates AFTER UPDATE OF state ON jobs
WHEN OLD.state <> NEW.state AND
     (OLD.state IN ('done', 'failed') OR NEW.state IN ('done', 'failed'))
BEGIN
  UPDATE campaigns SET aggregates_stale = 1
  WHERE aggregates_stale = 0
    AND id IN (SELECT campaign_id FROM campaign_jobs WHERE job_id = NEW.job_id);
END;
CREATE TRIGGER campaign_jobs_insert_marks_aggregates AFTER INSERT ON campaign_jobs
BEGIN
  UPDATE campaigns SET aggregates_stale = 1 WHERE id = NEW.campaign_id AND aggregates_stale = 0;
END;
CREATE TRIGGER campaign_jobs_delete_marks_aggregates AFTER DELETE ON campaign_jobs
BEGIN
  UPDATE campaigns SET aggregates_stale = 1 WHERE id = OLD.campaign_id AND aggregates_stale = 0;
END;

CREATE TABLE aggregate_groups (
  id            INTEGER PRIMARY KEY,
  campaign_id   INTEGER NOT NULL REFERENCES campaigns(id) ON DELETE CASCADE,
  param_set_id  TEXT NOT NULL,
  rate_mm_s     REAL NOT NULL,
  protocol      TEXT NOT NULL,
  n_jobs        INTEGER NOT NULL,
  n_done        INTEGER NOT NULL,
  n_failed      INTEGER NOT NULL,
  n_pending     INTEGER NOT NULL,
  partial       INTEGER NOT NULL CHECK (partial IN (0, 1)),
  grid_start    REAL NOT NULL,
  grid_step     REAL NOT NULL CHECK (grid_step > 0),
  grid_points   INTEGER NOT NULL CHECK (grid_points > 0),
  inputs_sha256 TEXT NOT NULL,
  computed_at   TEXT NOT NULL,
  UNIQUE (campaign_id, param_set_id, rate_mm_s, protocol),
  CHECK (n_jobs = n_done + n_failed + n_pending),
  CHECK (partial = (n_done < n_jobs))
);

CREATE TABLE aggregate_envelope (
  group_id INTEGER NOT NULL REFERENCES aggregate_groups(id) ON DELETE CASCADE,
  point    INTEGER NOT NULL,
  strain   REAL NOT NULL,
  n        INTEGER NOT NULL,
  mean     REAL,
  s        REAL,
  cv       REAL,
  min      REAL,
  max      REAL,
  PRIMARY KEY (group_id, point)
) WITHOUT ROWID;

CREATE TABLE aggregate_scalars (
  group_id INTEGER NOT NULL REFERENCES aggregate_groups(id) ON DELETE CASCADE,
  name     TEXT NOT NULL,
  n        INTEGER NOT NULL,
  mean     REAL,
  s        REAL,
  cv       REAL,
  min      REAL,
  max      REAL,
  PRIMARY KEY (group_id, name)
) WITHOUT ROWID;

CREATE VIEW job_status AS
SELECT c.name AS campaign, j.job_id, j.kind, j.seed, j.rate_mm_s, j.protocol, j.state,
       j.attempts, j.failures, a.host, a.pid, a.owner_pid, a.started_at, a.heartbeat_at,
       a.finished_at, a.exit_status, a.term_signal, coalesce(j.error, a.error) AS error,
       a.stderr_tail, r.path AS result_path, r.sha256 AS result_sha256
FROM campaign_jobs cj
JOIN campaigns c ON c.id = cj.campaign_id
JOIN jobs j ON j.job_id = cj.job_id
LEFT JOIN attempts a ON a.id = j.last_attempt
LEFT JOIN results r ON r.job_id = j.job_id;
)sql";

// Migration 3: calibration campaigns (issue 7). A calibration's points are written before their
// jobs are submitted, so that a resumed calibration continues with the same points; the state
// row holds what the stages decided (the ANOVA table, the parameters that went on, the
// surrogate, the stopping check).
constexpr std::string_view kCalibrationSql = R"sql(
CREATE TABLE calibration_points (
  campaign_id     INTEGER NOT NULL REFERENCES campaigns(id) ON DELETE CASCADE,
  position        INTEGER NOT NULL CHECK (position >= 0),
  stage           TEXT NOT NULL CHECK (stage IN ('factorial', 'initial', 'optimisation')),
  iteration       INTEGER NOT NULL CHECK (iteration >= 0),
  parameters_json TEXT NOT NULL,
  param_set_id    TEXT NOT NULL,
  status          TEXT NOT NULL DEFAULT 'pending'
                  CHECK (status IN ('pending', 'evaluated', 'failed')),
  objective       REAL,
  n_done          INTEGER,
  n_failed        INTEGER,
  evaluated_at    TEXT,
  PRIMARY KEY (campaign_id, position),
  CHECK (status <> 'evaluated' OR objective IS NOT NULL)
);
CREATE INDEX calibration_points_by_iteration ON calibration_points (campaign_id, iteration);

CREATE TABLE calibration_state (
  campaign_id       INTEGER PRIMARY KEY REFERENCES campaigns(id) ON DELETE CASCADE,
  definition_sha256 TEXT NOT NULL,
  stage             TEXT NOT NULL
                    CHECK (stage IN ('screening', 'optimisation', 'converged', 'max_iterations')),
  active_json       TEXT,
  anova_json        TEXT,
  surrogate_json    TEXT,
  convergence_json  TEXT,
  updated_at        TEXT NOT NULL
);
)sql";

// Migration 4: a run's mechanisms are part of its parameter set (campaign.h, param_set_id).
// Before, a model with a mechanism on had the id of the model without it; within one campaign
// that grouped right (a campaign has one mechanism setting), across campaigns and in a
// calibration of a mechanism's parameters it did not. The jobs whose config has "mechanisms"
// get the derived id, the calibration points of campaigns whose run has them too, and the
// campaigns holding such jobs re-aggregate (their groups under the old ids are dropped then).
void rekey_mechanism_param_sets(Database& db) {
  // Read first, then write: SQLite does not promise which rows a SELECT visits while the same
  // table is updated under it.
  std::vector<std::pair<std::string, std::string>> jobs;  // job_id, new param_set_id
  struct Point {
    std::int64_t campaign_id = 0, position = 0;
    std::string new_id;
  };
  std::vector<Point> points;
  {
    Statement q = db.prepare(
        "SELECT job_id, param_set_id, json_extract(config_json, '$.mechanisms') FROM jobs "
        "WHERE param_set_id IS NOT NULL AND "
        "json_extract(config_json, '$.mechanisms') IS NOT NULL");
    while (q.step()) {
      jobs.emplace_back(q.column_text(0),
                        campaign::param_set_id_with_mechanisms(
                            q.column_text(1), nlohmann::json::parse(q.column_text(2))));
    }
  }
  {
    Statement q = db.prepare(
        "SELECT p.campaign_id, p.position, p.param_set_id, "
        "json_extract(c.definition_json, '$.run.mechanisms') FROM calibration_points p "
        "JOIN campaigns c ON c.id = p.campaign_id "
        "WHERE json_extract(c.definition_json, '$.run.mechanisms') IS NOT NULL");
    while (q.step()) {
      points.push_back({q.column_int64(0), q.column_int64(1),
                        campaign::param_set_id_with_mechanisms(
                            q.column_text(2), nlohmann::json::parse(q.column_text(3)))});
    }
  }
  Statement job = db.prepare("UPDATE jobs SET param_set_id = ?2 WHERE job_id = ?1");
  Statement stale = db.prepare(
      "UPDATE campaigns SET aggregates_stale = 1 "
      "WHERE id IN (SELECT campaign_id FROM campaign_jobs WHERE job_id = ?1)");
  for (const auto& [job_id, new_id] : jobs) {
    job.reset();
    job.bind(1, job_id).bind(2, new_id).run();
    stale.reset();
    stale.bind(1, job_id).run();
  }
  Statement point = db.prepare(
      "UPDATE calibration_points SET param_set_id = ?3 WHERE campaign_id = ?1 AND position = ?2");
  for (const Point& r : points) {
    point.reset();
    point.bind(1, r.campaign_id).bind(2, r.position).bind(3, r.new_id).run();
  }
}

// Migration 5: the protocol time step an attempt ran with, as a factor of the job's own (NULL:
// its own). The orchestrator halves it for a job whose protocol went unstable
// (failure_policy.unstable_step_halvings).
constexpr std::string_view kTimeStepSql = R"sql(
ALTER TABLE attempts ADD COLUMN time_step_factor REAL
  CHECK (time_step_factor IS NULL OR (time_step_factor > 0 AND time_step_factor <= 1));
)sql";

constexpr std::array kMigrations = {
    Migration{1, "laboratory recordings: recording_sets, recordings, recording_samples",
              kRecordingsSql},
    Migration{2, "job store: campaigns, jobs, campaign_jobs, attempts, results, aggregates",
              kJobStoreSql},
    Migration{3, "calibration campaigns: calibration_points, calibration_state", kCalibrationSql},
    Migration{4,
              "parameter sets include the run's mechanisms: jobs and calibration points re-keyed",
              "", &rekey_mechanism_param_sets},
    Migration{5, "attempts record the protocol time step they ran with (time_step_factor)",
              kTimeStepSql},
};

constexpr std::string_view kVersionTableSql = R"sql(
CREATE TABLE IF NOT EXISTS schema_version (
  version     INTEGER PRIMARY KEY,
  description TEXT NOT NULL,
  applied_at  TEXT NOT NULL
);
)sql";

bool has_version_table(Database& db) {
  Statement query = db.prepare(
      "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'schema_version'");
  query.step();
  return query.column_int64(0) > 0;
}

int read_version(Database& db) {
  if (!has_version_table(db)) return 0;
  Statement query = db.prepare("SELECT coalesce(max(version), 0) FROM schema_version");
  query.step();
  return static_cast<int>(query.column_int64(0));
}

}  // namespace

std::span<const Migration> migrations() { return kMigrations; }

int latest_schema_version() { return kMigrations.back().id; }

int schema_version(Database& db) { return read_version(db); }

int migrate(Database& db) { return migrate(db, kMigrations); }

int migrate(Database& db, std::span<const Migration> list) {
  // Reading the version outside the transaction is only a shortcut for the common case of an
  // up-to-date database; the decision is taken again under the write lock below, so two
  // processes opening an old database at once apply each migration exactly once.
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (list[i].id != static_cast<int>(i) + 1) {
      throw Error("migration list out of order: entry " + std::to_string(i) + " has id " +
                      std::to_string(list[i].id) + ", expected " + std::to_string(i + 1),
                  SQLITE_MISUSE);
    }
  }
  const int latest = list.empty() ? 0 : list.back().id;
  const int seen = read_version(db);
  if (seen > latest) {
    throw Error("database " + db.path().string() + " has schema version " + std::to_string(seen) +
                    ", newer than this tetragel (" + std::to_string(latest) +
                    "); use a newer build",
                SQLITE_ERROR);
  }
  if (seen == latest) return 0;

  Transaction transaction(db);
  db.execute(kVersionTableSql);
  const int current = read_version(db);
  int applied = 0;
  for (const Migration& migration : list) {
    if (migration.id <= current) continue;
    try {
      db.execute(migration.sql);
      if (migration.after) migration.after(db);
    } catch (const Error& error) {
      throw Error("migration " + std::to_string(migration.id) + " (" +
                      std::string(migration.description) + ") failed: " + error.what(),
                  error.code());
    }
    Statement record = db.prepare(
        "INSERT INTO schema_version (version, description, applied_at) "
        "VALUES (?1, ?2, strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))");
    record.bind(1, migration.id).bind(2, migration.description).run();
    ++applied;
  }
  transaction.commit();
  return applied;
}

Database open_results_database(const std::filesystem::path& path, const DatabaseOptions& options) {
  Database db(path, options);
  if (!options.read_only) {
    migrate(db);
  } else if (const int version = schema_version(db); version != latest_schema_version()) {
    throw Error("database " + path.string() + " has schema version " + std::to_string(version) +
                    ", this tetragel expects " + std::to_string(latest_schema_version()) +
                    " (open it writable once to migrate)",
                SQLITE_ERROR);
  }
  return db;
}

}  // namespace tetragel::store
