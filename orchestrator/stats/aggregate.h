#pragma once
// Aggregation of a campaign's results into the results database (tables aggregate_groups,
// aggregate_envelope, aggregate_scalars; docs/database.md), per campaign x parameter set x rate x
// protocol:
//   * the force envelope on a strain grid: at each strain the n, mean, s, CV, min and max of the
//     done realisations' forces (a realisation that stopped earlier is not counted beyond its
//     last strain, so n may fall towards the end of the grid);
//   * the Table-4 scalars (statistics.h) with the same statistics.
// Failed realisations are left out and counted (n_failed); a group with realisations not done
// is marked partial. Aggregation is idempotent: a group whose inputs (the done jobs and their
// result checksums, the counts, the grid) did not change is not rewritten.
#include <cstdint>
#include <string>
#include <vector>

#include "orchestrator/stats/statistics.h"
#include "orchestrator/store/database.h"

namespace tetragel::stats {

struct GroupKey {
  std::string param_set_id;
  double rate_mm_s = 0.0;
  std::string protocol;
};

struct GroupReport {
  GroupKey key;
  std::size_t n_jobs = 0, n_done = 0, n_failed = 0, n_pending = 0;
  bool partial = false;
  bool rewritten = false;  // false when the stored aggregate was already current
};

// Brings the campaign's aggregates up to date; returns one report per group, by rate.
std::vector<GroupReport> aggregate_campaign(store::Database& db, std::int64_t campaign_id,
                                            const StrainGrid& grid = {});

// Whether every group of the campaign is current (no write needed); for read-only callers.
bool aggregates_current(store::Database& db, std::int64_t campaign_id, const StrainGrid& grid = {});

// Reading the stored aggregates back (what queries and plots show).
struct StoredGroup {
  std::int64_t id = 0;
  GroupKey key;
  std::size_t n_jobs = 0, n_done = 0, n_failed = 0, n_pending = 0;
  bool partial = false;
  StrainGrid grid;
  std::string computed_at;
};
// By rate, then protocol and parameter set.
std::vector<StoredGroup> stored_groups(store::Database& db, std::int64_t campaign_id);

struct EnvelopePoint {
  double strain = 0.0;
  Summary force;  // [N]
};
std::vector<EnvelopePoint> stored_envelope(store::Database& db, std::int64_t group_id);
// By name.
std::vector<std::pair<std::string, Summary>> stored_scalars(store::Database& db,
                                                            std::int64_t group_id);

// The statistics of the group's done realisations' forces at arbitrary strains, each curve
// interpolated linearly between its own points (exact at the points of the file's grid).
std::vector<Summary> force_at_strains(store::Database& db, std::int64_t campaign_id,
                                      const GroupKey& key, const std::vector<double>& strains);

}  // namespace tetragel::stats
