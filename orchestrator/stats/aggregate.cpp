#include "orchestrator/stats/aggregate.h"

#include <limits>
#include <map>
#include <set>

#include "orchestrator/store/jobs.h"
#include "solver/json/canonical.h"
#include "solver/json/sha256.h"

namespace tetragel::stats {
namespace {

struct Group {
  GroupKey key;
  std::size_t n_jobs = 0, n_done = 0, n_failed = 0;
  std::vector<std::string> done_jobs;  // by job id
  std::string inputs_sha256;
  std::optional<std::int64_t> stored_id;
  std::string stored_inputs;
};

std::vector<Group> read_groups(store::Database& db, std::int64_t campaign_id,
                               const StrainGrid& grid) {
  std::vector<Group> groups;
  {
    store::Statement q = db.prepare(
        "SELECT j.param_set_id, j.rate_mm_s, j.protocol, count(*), "
        "sum(j.state = 'done'), sum(j.state = 'failed') "
        "FROM campaign_jobs cj JOIN jobs j INDEXED BY jobs_summary ON j.job_id = cj.job_id "
        "WHERE cj.campaign_id = ?1 AND j.kind = 'bead' "
        "GROUP BY j.param_set_id, j.rate_mm_s, j.protocol "
        "ORDER BY j.rate_mm_s, j.protocol, j.param_set_id");
    q.bind(1, campaign_id);
    while (q.step()) {
      Group g;
      g.key = {q.column_text(0), q.column_double(1), q.column_text(2)};
      g.n_jobs = static_cast<std::size_t>(q.column_int64(3));
      g.n_done = static_cast<std::size_t>(q.column_int64(4));
      g.n_failed = static_cast<std::size_t>(q.column_int64(5));
      groups.push_back(std::move(g));
    }
  }
  store::Statement done = db.prepare(
      "SELECT j.job_id, r.sha256 FROM campaign_jobs cj JOIN jobs j ON j.job_id = cj.job_id "
      "JOIN results r ON r.job_id = j.job_id WHERE cj.campaign_id = ?1 AND j.state = 'done' "
      "AND j.param_set_id = ?2 AND j.rate_mm_s = ?3 AND j.protocol = ?4 ORDER BY j.job_id");
  store::Statement stored = db.prepare(
      "SELECT id, inputs_sha256 FROM aggregate_groups WHERE campaign_id = ?1 AND "
      "param_set_id = ?2 AND rate_mm_s = ?3 AND protocol = ?4");
  for (Group& g : groups) {
    json::Sha256 inputs;
    inputs.update(
        json::canonical_dump(nlohmann::json{{"grid", {grid.start, grid.step, grid.points}},
                                            {"counts", {g.n_jobs, g.n_done, g.n_failed}}}));
    done.reset();
    done.bind(1, campaign_id).bind(2, g.key.param_set_id).bind(3, g.key.rate_mm_s);
    done.bind(4, g.key.protocol);
    while (done.step()) {
      g.done_jobs.push_back(done.column_text(0));
      inputs.update("\n" + g.done_jobs.back() + " " + done.column_text(1));
    }
    g.inputs_sha256 = inputs.hex_digest();
    stored.reset();
    stored.bind(1, campaign_id).bind(2, g.key.param_set_id).bind(3, g.key.rate_mm_s);
    stored.bind(4, g.key.protocol);
    if (stored.step()) {
      g.stored_id = stored.column_int64(0);
      g.stored_inputs = stored.column_text(1);
    }
  }
  return groups;
}

// The cheap test: campaigns.aggregates_stale is set by triggers whenever a member job enters or
// leaves done or failed, or the membership changes, and cleared by aggregation; the grid must
// also be the one asked for.
bool flagged_current(store::Database& db, std::int64_t campaign_id, const StrainGrid& grid) {
  store::Statement q = db.prepare(
      "SELECT c.aggregates_stale, (SELECT count(*) FROM aggregate_groups g "
      "WHERE g.campaign_id = c.id AND NOT (g.grid_start = ?2 AND g.grid_step = ?3 AND "
      "g.grid_points = ?4)) FROM campaigns c WHERE c.id = ?1");
  q.bind(1, campaign_id).bind(2, grid.start).bind(3, grid.step);
  q.bind(4, static_cast<std::int64_t>(grid.points));
  return q.step() && q.column_int64(0) == 0 && q.column_int64(1) == 0;
}

void bind_summary(store::Statement& q, int first, const Summary& s) {
  q.bind(first, static_cast<std::int64_t>(s.n));
  q.bind(first + 1, s.mean).bind(first + 2, s.s).bind(first + 3, s.cv);
  q.bind(first + 4, s.min).bind(first + 5, s.max);
}

void write_group(store::Database& db, std::int64_t campaign_id, const Group& g,
                 const StrainGrid& grid) {
  // The done realisations' curves on the grid, and their scalars.
  std::vector<std::vector<double>> curves;  // [realisation][grid point]
  std::map<std::string, std::vector<double>> scalars;
  store::Statement curve =
      db.prepare("SELECT strain, force FROM result_curve WHERE job_id = ?1 ORDER BY point");
  store::Statement scalar = db.prepare("SELECT name, value FROM result_scalars WHERE job_id = ?1");
  for (const std::string& job : g.done_jobs) {
    std::vector<double> strain, force;
    curve.reset();
    curve.bind(1, job);
    while (curve.step()) {
      strain.push_back(curve.column_double(0));
      // NULL is a strain the realisation did not reach (NaN in the file).
      force.push_back(curve.column_is_null(1) ? std::numeric_limits<double>::quiet_NaN()
                                              : curve.column_double(1));
    }
    curves.push_back(resample(strain, force, grid));
    scalar.reset();
    scalar.bind(1, job);
    while (scalar.step()) scalars[scalar.column_text(0)].push_back(scalar.column_double(1));
  }

  const std::size_t pending = g.n_jobs - g.n_done - g.n_failed;
  store::Statement upsert = db.prepare(
      "INSERT INTO aggregate_groups (campaign_id, param_set_id, rate_mm_s, protocol, n_jobs, "
      "n_done, n_failed, n_pending, partial, grid_start, grid_step, grid_points, inputs_sha256, "
      "computed_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, "
      "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')) "
      "ON CONFLICT (campaign_id, param_set_id, rate_mm_s, protocol) DO UPDATE SET "
      "n_jobs = excluded.n_jobs, n_done = excluded.n_done, n_failed = excluded.n_failed, "
      "n_pending = excluded.n_pending, partial = excluded.partial, "
      "grid_start = excluded.grid_start, grid_step = excluded.grid_step, "
      "grid_points = excluded.grid_points, inputs_sha256 = excluded.inputs_sha256, "
      "computed_at = excluded.computed_at RETURNING id");
  upsert.bind(1, campaign_id).bind(2, g.key.param_set_id).bind(3, g.key.rate_mm_s);
  upsert.bind(4, g.key.protocol).bind(5, static_cast<std::int64_t>(g.n_jobs));
  upsert.bind(6, static_cast<std::int64_t>(g.n_done));
  upsert.bind(7, static_cast<std::int64_t>(g.n_failed));
  upsert.bind(8, static_cast<std::int64_t>(pending));
  upsert.bind(9, g.n_done < g.n_jobs ? 1 : 0).bind(10, grid.start).bind(11, grid.step);
  upsert.bind(12, static_cast<std::int64_t>(grid.points)).bind(13, g.inputs_sha256);
  upsert.step();
  const std::int64_t id = upsert.column_int64(0);
  upsert.reset();

  for (const char* table : {"aggregate_envelope", "aggregate_scalars"}) {
    store::Statement clear =
        db.prepare(std::string("DELETE FROM ") + table + " WHERE group_id = ?1");
    clear.bind(1, id).run();
  }
  store::Statement point = db.prepare(
      "INSERT INTO aggregate_envelope (group_id, point, strain, n, mean, s, cv, min, max) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)");
  std::vector<double> at(curves.size());
  for (std::size_t i = 0; i < grid.points; ++i) {
    for (std::size_t k = 0; k < curves.size(); ++k) at[k] = curves[k][i];
    point.reset();
    point.bind(1, id).bind(2, static_cast<std::int64_t>(i)).bind(3, grid.strain(i));
    bind_summary(point, 4, summarize(at));
    point.run();
  }
  store::Statement named = db.prepare(
      "INSERT INTO aggregate_scalars (group_id, name, n, mean, s, cv, min, max) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
  for (const auto& [name, values] : scalars) {
    named.reset();
    named.bind(1, id).bind(2, name);
    bind_summary(named, 3, summarize(values));
    named.run();
  }
}

Summary summary_from(store::Statement& q, int first) {
  Summary s;
  s.n = static_cast<std::size_t>(q.column_int64(first));
  s.mean = q.column_optional_double(first + 1);
  s.s = q.column_optional_double(first + 2);
  s.cv = q.column_optional_double(first + 3);
  s.min = q.column_optional_double(first + 4);
  s.max = q.column_optional_double(first + 5);
  return s;
}

// The done jobs' curves of a group, as (strain, force) per job.
std::vector<std::pair<std::vector<double>, std::vector<double>>> group_curves(
    store::Database& db, std::int64_t campaign_id, const GroupKey& key) {
  store::Statement q = db.prepare(
      "SELECT c.job_id, c.strain, c.force FROM campaign_jobs cj "
      "JOIN jobs j ON j.job_id = cj.job_id JOIN result_curve c ON c.job_id = j.job_id "
      "WHERE cj.campaign_id = ?1 AND j.state = 'done' AND j.param_set_id = ?2 AND "
      "j.rate_mm_s = ?3 AND j.protocol = ?4 ORDER BY c.job_id, c.point");
  q.bind(1, campaign_id).bind(2, key.param_set_id).bind(3, key.rate_mm_s).bind(4, key.protocol);
  std::vector<std::pair<std::vector<double>, std::vector<double>>> curves;
  std::string current;
  while (q.step()) {
    std::string job = q.column_text(0);
    if (curves.empty() || job != current) {
      curves.emplace_back();
      current = std::move(job);
    }
    curves.back().first.push_back(q.column_double(1));
    curves.back().second.push_back(q.column_is_null(2) ? std::numeric_limits<double>::quiet_NaN()
                                                       : q.column_double(2));
  }
  return curves;
}

}  // namespace

std::vector<StoredGroup> stored_groups(store::Database& db, std::int64_t campaign_id) {
  store::Statement q = db.prepare(
      "SELECT id, param_set_id, rate_mm_s, protocol, n_jobs, n_done, n_failed, n_pending, "
      "partial, grid_start, grid_step, grid_points, computed_at FROM aggregate_groups "
      "WHERE campaign_id = ?1 ORDER BY rate_mm_s, protocol, param_set_id");
  q.bind(1, campaign_id);
  std::vector<StoredGroup> out;
  while (q.step()) {
    StoredGroup g;
    g.id = q.column_int64(0);
    g.key = {q.column_text(1), q.column_double(2), q.column_text(3)};
    g.n_jobs = static_cast<std::size_t>(q.column_int64(4));
    g.n_done = static_cast<std::size_t>(q.column_int64(5));
    g.n_failed = static_cast<std::size_t>(q.column_int64(6));
    g.n_pending = static_cast<std::size_t>(q.column_int64(7));
    g.partial = q.column_int64(8) != 0;
    g.grid.start = q.column_double(9);
    g.grid.step = q.column_double(10);
    g.grid.points = static_cast<std::size_t>(q.column_int64(11));
    g.computed_at = q.column_text(12);
    out.push_back(std::move(g));
  }
  return out;
}

std::vector<EnvelopePoint> stored_envelope(store::Database& db, std::int64_t group_id) {
  store::Statement q = db.prepare(
      "SELECT strain, n, mean, s, cv, min, max FROM aggregate_envelope WHERE group_id = ?1 "
      "ORDER BY point");
  q.bind(1, group_id);
  std::vector<EnvelopePoint> out;
  while (q.step()) out.push_back({q.column_double(0), summary_from(q, 1)});
  return out;
}

std::vector<std::pair<std::string, Summary>> stored_scalars(store::Database& db,
                                                            std::int64_t group_id) {
  store::Statement q = db.prepare(
      "SELECT name, n, mean, s, cv, min, max FROM aggregate_scalars WHERE group_id = ?1 "
      "ORDER BY name");
  q.bind(1, group_id);
  std::vector<std::pair<std::string, Summary>> out;
  while (q.step()) out.emplace_back(q.column_text(0), summary_from(q, 1));
  return out;
}

std::vector<Summary> force_at_strains(store::Database& db, std::int64_t campaign_id,
                                      const GroupKey& key, const std::vector<double>& strains) {
  const auto curves = group_curves(db, campaign_id, key);
  std::vector<Summary> out;
  std::vector<double> values(curves.size());
  for (double strain : strains) {
    for (std::size_t k = 0; k < curves.size(); ++k) {
      values[k] = interpolate(curves[k].first, curves[k].second, strain);
    }
    out.push_back(summarize(values));
  }
  return out;
}

bool aggregates_current(store::Database& db, std::int64_t campaign_id, const StrainGrid& grid) {
  return flagged_current(db, campaign_id, grid);
}

std::vector<GroupReport> aggregate_campaign(store::Database& db, std::int64_t campaign_id,
                                            const StrainGrid& grid) {
  auto report_of = [](const Group& g, bool rewritten) {
    GroupReport r;
    r.key = g.key;
    r.n_jobs = g.n_jobs;
    r.n_done = g.n_done;
    r.n_failed = g.n_failed;
    r.n_pending = g.n_jobs - g.n_done - g.n_failed;
    r.partial = g.n_done < g.n_jobs;
    r.rewritten = rewritten;
    return r;
  };
  std::vector<GroupReport> reports;
  // A read-only look first: the common case of a query on a finished campaign takes no lock.
  if (flagged_current(db, campaign_id, grid)) {
    for (const StoredGroup& g : stored_groups(db, campaign_id)) {
      GroupReport r;
      r.key = g.key;
      r.n_jobs = g.n_jobs;
      r.n_done = g.n_done;
      r.n_failed = g.n_failed;
      r.n_pending = g.n_pending;
      r.partial = g.partial;
      reports.push_back(r);
    }
    return reports;
  }
  store::Transaction transaction(db);
  const std::vector<Group> groups = read_groups(db, campaign_id, grid);
  std::set<std::int64_t> keep;
  for (const Group& g : groups) {
    const bool current = g.stored_id && g.stored_inputs == g.inputs_sha256;
    if (!current) write_group(db, campaign_id, g, grid);
    reports.push_back(report_of(g, !current));
  }
  // Groups the campaign no longer has (its definition changed) go.
  store::Statement q = db.prepare(
      "SELECT id, param_set_id, rate_mm_s, protocol FROM aggregate_groups WHERE campaign_id = ?1");
  q.bind(1, campaign_id);
  std::vector<std::int64_t> stale;
  while (q.step()) {
    const GroupKey key{q.column_text(1), q.column_double(2), q.column_text(3)};
    bool found = false;
    for (const Group& g : groups) {
      found = found || (g.key.param_set_id == key.param_set_id &&
                        g.key.rate_mm_s == key.rate_mm_s && g.key.protocol == key.protocol);
    }
    if (!found) stale.push_back(q.column_int64(0));
  }
  store::Statement drop = db.prepare("DELETE FROM aggregate_groups WHERE id = ?1");
  for (std::int64_t id : stale) {
    drop.reset();
    drop.bind(1, id).run();
  }
  store::Statement clean = db.prepare("UPDATE campaigns SET aggregates_stale = 0 WHERE id = ?1");
  clean.bind(1, campaign_id).run();
  transaction.commit();
  return reports;
}

}  // namespace tetragel::stats
