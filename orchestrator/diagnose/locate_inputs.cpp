#include "orchestrator/diagnose/locate_inputs.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "orchestrator/calibrate/objective.h"
#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/repository.h"
#include "orchestrator/stats/aggregate.h"

namespace tetragel::diagnose {

namespace {

bool same_rate(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

std::string describe(const char* name, const recordings::Stats& s, const char* unit) {
  std::ostringstream out;
  out << name << " " << s.mean << unit;
  if (s.s) out << " (s " << *s.s << unit << ", n " << s.n << ")";
  return out.str();
}

}  // namespace

LocateInputs gather_inputs(store::Database& db, std::int64_t campaign_id,
                           const std::string& recording_set, const stats::StrainGrid& grid) {
  recordings::RecordingSet set;
  try {
    set = recordings::load_recording_set(db, recording_set);
  } catch (const std::exception& e) {
    throw std::invalid_argument("recording set '" + recording_set + "': " + e.what());
  }
  recordings::AnalysisOptions options;
  options.grid = calibrate::recordings_grid(grid);
  const recordings::SetAnalysis analysis = recordings::analyse_set(set, options);

  stats::aggregate_campaign(db, campaign_id, grid);
  LocateInputs out;
  std::vector<bool> used(analysis.groups.size(), false);
  for (const stats::StoredGroup& g : stats::stored_groups(db, campaign_id)) {
    const recordings::RateGroup* match = nullptr;
    for (std::size_t k = 0; k < analysis.groups.size(); ++k) {
      const recordings::RateGroup& r = analysis.groups[k];
      if (std::string(recordings::to_string(r.protocol)) == g.key.protocol &&
          same_rate(r.rate_mm_s, g.key.rate_mm_s) && !r.members.empty()) {
        match = &r;
        used[k] = true;
      }
    }
    if (!match || g.n_done == 0) {
      out.not_compared.push_back({g.key.protocol, "loading", g.key.rate_mm_s,
                                  !match ? "in the campaign only: no analysed " + g.key.protocol +
                                               " recording at this rate"
                                         : "no done realisation"});
      continue;
    }
    GroupInput in;
    in.param_set_id = g.key.param_set_id;
    in.protocol = g.key.protocol;
    in.rate_mm_s = g.key.rate_mm_s;
    in.simulated.resize(grid.points);
    in.recorded.resize(grid.points);
    for (const stats::EnvelopePoint& p : stats::stored_envelope(db, g.id)) {
      const long i = std::lround((p.strain - grid.start) / grid.step);
      if (i < 0 || static_cast<std::size_t>(i) >= grid.points || p.force.n != g.n_done ||
          !p.force.mean)
        continue;
      in.simulated[static_cast<std::size_t>(i)] = PointStats{p.force.n, *p.force.mean, p.force.cv};
    }
    for (std::size_t i = 0; i < grid.points && i < match->envelope.size(); ++i) {
      const recordings::Stats& s = match->envelope[i];
      if (s.n != match->members.size()) continue;
      in.recorded[i] = PointStats{s.n, s.mean, s.cv};
    }
    NameGroup named;
    named.param_set_id = in.param_set_id;
    named.protocol = in.protocol;
    named.rate_mm_s = in.rate_mm_s;
    named.simulated = in.simulated;
    for (const std::size_t m : match->members) {
      const recordings::RecordingAnalysis& a = analysis.recordings[m];
      ReplicateCurve r;
      r.force_n = a.loading_curve;
      r.force_n.resize(grid.points);
      r.diameter_mm = a.diameter_mm;
      r.age_days = a.metadata.age_days;
      r.batch = a.metadata.batch.value_or("");
      named.replicates.push_back(std::move(r));
    }
    for (const auto& [name, summary] : stats::stored_scalars(db, g.id)) {
      if (name == "bead_diameter_m" && summary.mean) named.sim_diameter_mm = *summary.mean * 1e3;
      if (name == "reduced_modulus_apparent_pa" && summary.mean)
        named.sim_reduced_modulus_pa = *summary.mean;
    }
    out.groups.push_back(std::move(in));
    out.name_groups.push_back(std::move(named));
    // The hold and the unloading branch: the recordings have their metrics, the simulation's
    // aggregates do not (stats/aggregate.h keeps the loading envelope and Table-4 scalars only).
    if (match->protocol == recordings::ProtocolKind::kRelaxation && match->t50_s.n > 0) {
      out.not_compared.push_back(
          {g.key.protocol, "hold", g.key.rate_mm_s,
           "recordings: " + describe("t50", match->t50_s, " s") + ", " +
               describe("final ratio", match->final_ratio, "") +
               "; the simulation's aggregates hold no relaxation metrics, so the hold is not "
               "compared"});
    }
    if (match->protocol == recordings::ProtocolKind::kCyclic && match->hysteresis_mj.n > 0) {
      out.not_compared.push_back(
          {g.key.protocol, "unloading", g.key.rate_mm_s,
           "recordings: " + describe("hysteresis", match->hysteresis_mj, " mJ") + ", " +
               describe("residual strain", match->residual_strain, "") +
               "; the simulation's aggregates hold no hysteresis or residual strain, so the "
               "unloading branch is not compared"});
    }
  }
  for (std::size_t k = 0; k < analysis.groups.size(); ++k) {
    const recordings::RateGroup& r = analysis.groups[k];
    if (used[k] || r.members.empty()) continue;
    out.not_compared.push_back({std::string(recordings::to_string(r.protocol)), "loading",
                                r.rate_mm_s,
                                "in the recordings only: the campaign has no group "
                                "at this protocol and rate"});
  }
  return out;
}

}  // namespace tetragel::diagnose
