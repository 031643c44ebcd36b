#pragma once
// The inputs of Locate (locate.h) from the results database: every aggregation group of a
// campaign that has a matching protocol and rate in a recording set, as two envelopes on the
// aggregation grid (the simulation's stored envelope, the recordings' replicate envelope), each
// only where every curve of its side reaches the point (past the shortest curve the mean of the
// survivors is biased towards the stiffer beads). For relaxation and cyclic groups also the hold
// and unloading metrics of every done realisation (its result file's /series, read by
// stats/result_reader.h) and every analysed replicate.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/name.h"
#include "orchestrator/stats/statistics.h"
#include "orchestrator/store/database.h"

namespace tetragel::diagnose {

// A phase present on one side only, or on both but not compared (with the reason).
struct PhaseNote {
  std::string protocol, phase;
  double rate_mm_s = 0.0;
  std::string note;
};

struct LocateInputs {
  std::vector<GroupInput> groups;
  // The same groups for Name (name.h): each recording's own curve and metadata, and the
  // simulated bead's stored diameter and apparent modulus.
  std::vector<NameGroup> name_groups;
  // Hold and unloading metrics (phase_metrics.h) of the groups whose protocol is relaxation or
  // cyclic on both sides, computed on demand from the result files' /series.
  std::vector<PhaseGroupInput> phases;
  std::vector<PhaseNote> not_compared;
};

struct GatherOptions {
  // The model is rate-independent (quasi-static; docs/bead.md): the campaign's one simulated
  // rate per parameter set and protocol stands for every recorded rate of that protocol, so an
  // accelerated ensemble is compared with recordings at all rates. Its unloading branch is
  // compared as it is; each simulated hold is stretched in time to the recordings' hold (the
  // same on every time scale when the model is rate-independent), and not compared when the
  // model's own holds relax by more than 5 % (then it is not). Where a campaign has several
  // rates of one parameter set and protocol (holds run at the recorded rates, by rate-time
  // similarity), those groups are compared rate by rate, as without the option.
  bool quasi_static = false;
  // The bead sizes [mm] of every model ensemble of the diagnosis (model_bead_sizes_mm, over all
  // its campaigns). When they differ by more than 5 %, a recording is compared with the
  // groups of the model nearest its own diameter (in ln d) only, so that bead batches of
  // different size each meet a model of their size; otherwise every group sees every recording.
  std::vector<double> model_bead_sizes_mm;
  // The storage ages [days] of the model campaigns that run the solver's aging
  // (run.mechanisms.aging.age_days, one per campaign), and this campaign's. When they differ,
  // a recording (metadata age_days) is compared with the groups of the model nearest its age
  // only, so that each batch meets the model of its age (the verification of a named aging);
  // a recording without an age then meets none of them.
  std::vector<double> model_ages_days;
  std::optional<double> own_age_days;
};

// The storage age [days] a run definition's solver aging gives its bead
// (run.mechanisms.aging.age_days), if it has one.
std::optional<double> run_age_days(const nlohmann::json& run);

// Two model bead diameters of one size: within 5 % (the group means of one nominal bead differ by
// a per cent or two between protocols and seeds).
bool same_bead_size(double a_mm, double b_mm);

// The model bead size [mm] of every aggregation group of the campaign that stores one (its mean
// initial height between the plates, the diameter its strain refers to; aggregating it first).
std::vector<double> model_bead_sizes_mm(store::Database& db, std::int64_t campaign_id,
                                        const stats::StrainGrid& grid = {});

// Brings the campaign's aggregates up to date first (as query validation does). Throws
// std::invalid_argument when the recording set is unknown.
LocateInputs gather_inputs(store::Database& db, std::int64_t campaign_id,
                           const std::string& recording_set, const stats::StrainGrid& grid = {},
                           const GatherOptions& gather = {});

}  // namespace tetragel::diagnose
