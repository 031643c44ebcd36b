#pragma once
// Campaigns: a JSON file (schemas/campaign.schema.json) that says which solver realisations to
// run. This layer loads and validates it, applies the schema's defaults and expands it into
// jobs; it writes nothing (the store and the executors take the jobs from here).
//
// Every resolved run config is also checked against the solver's schemas/run.schema.json, so
// that a misspelt override fails at submission and not in every job.
//
// Identities (content hashes, so re-submitting the same work adds nothing):
//   job_id       = sha256(canonical_dump({"solver_version", "run", "seed", "inputs"}))
//                  "run" is the resolved run config without its file paths (packing_file),
//                  "inputs" maps each such member to its file's SHA-256 (so moving a file does
//                  not change ids, editing it does). The campaign's name, description and
//                  failure policy are not part of it: two campaigns asking for the same
//                  realisation share it.
//   param_set_id = sha256(canonical_dump({"solver_version", "preset", "lambda", "overrides",
//                  "inputs"})): the model, without seed and protocol, so that the realisations
//                  of one parameter set group across seeds, rates and protocols (aggregation
//                  is per campaign x param_set_id x rate x protocol).
//                  A run with "mechanisms" (the added physics, docs/mechanisms.md) is another
//                  model: its id is sha256(canonical_dump({"model": <the id above>,
//                  "mechanisms"})), derived from the id without them so that the store's
//                  migration 4 could re-key the runs stored before mechanisms counted. The
//                  time_scale of rate-time similarity is protocol, not model.
// The solver version is tetragel::kSolverVersion (bump it when results change meaning).
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "solver/json/parse.h"
#include "solver/json/schema.h"

namespace tetragel::campaign {

// A campaign that cannot be used: unreadable, not JSON, or against the schema. errors() holds
// one entry per problem (empty for I/O and syntax errors, whose what() says it all); what() is
// the full human text, one line per problem. The CLI maps it to exit code 2.
class CampaignError : public std::runtime_error {
 public:
  CampaignError(const std::string& text, std::vector<json::SchemaError> errors);
  const std::vector<json::SchemaError>& errors() const { return errors_; }

 private:
  std::vector<json::SchemaError> errors_;
};

enum class Kind { kEnsemble, kRateSweep, kValidation, kCalibration };
std::string to_string(Kind kind);

enum class OnFailure { kKeepGoing, kAbort };
std::string to_string(OnFailure on_failure);

struct FailurePolicy {
  int retries = 2;  // extra attempts after the first failure
  OnFailure on_failure = OnFailure::kKeepGoing;
  // Attempts of a bead job whose protocol went unstable, each with half the previous protocol
  // step (docs/database.md); they do not count against `retries`.
  int unstable_step_halvings = 0;
};

// A run-config member that names a file (today only "packing_file"; the table is
// kInputFileMembers in campaign.cpp).
struct InputFile {
  std::filesystem::path path;  // absolute
  std::string sha256;
};

// diameter_ratio_distribution: an ensemble over bead sizes. Each realisation's
// run.diameter_ratio is a normal of this mean and sd truncated to [min, max], drawn as a fixed
// function of its seed (diameter_ratio_for_seed).
struct DiameterDistribution {
  double mean = 0.0, sd = 0.0, min = 0.0, max = 0.0;
};

// The diameter ratio of the realisation with this seed: mean + sd Phi^-1(p), with p uniform on
// [Phi((min - mean) / sd), Phi((max - mean) / sd)] from a hash of the seed (splitmix64), rounded
// to 1e-6 so that the job's config, and with it its id, does not depend on the last bits of the
// quantile function.
double diameter_ratio_for_seed(const DiameterDistribution& distribution, std::uint64_t seed);

struct Campaign {
  std::string source;  // the file it came from (or the name given for in-memory text)
  std::string name;
  std::string description;
  Kind kind = Kind::kEnsemble;
  FailurePolicy failure_policy;
  std::vector<std::uint64_t> seeds;
  // seeds.distinct_per_rate: the i-th rate takes seeds + i * seed_stride (0: every rate the
  // same seeds).
  std::uint64_t seed_stride = 0;
  // diameter_ratio_distribution, when given: every job's run.diameter_ratio comes from it.
  std::optional<DiameterDistribution> diameter_ratios;
  // Rate-time similarity: the walls move at this speed [mm/s] and each rate's run gets
  // time_scale = simulated_rate_mm_s / rate (0: off, every run at its own rate).
  double simulated_rate_mm_s = 0.0;
  // The ensemble's one rate, the sweep's rates in order, a validation's rates (empty until
  // resolve_validation_rates() when the file names none), a calibration's simulation rate.
  std::vector<double> rates_mm_s;
  // The base run object with defaults applied and input paths made absolute; for a rate sweep
  // it has no protocol rate yet.
  nlohmann::json run;
  std::map<std::string, InputFile> inputs;  // by run-config member name
  // The validated document with all defaults filled in, and its canonical hash: the same
  // campaign written differently (key order, 1 vs 1.0, defaults left out) has the same hash.
  nlohmann::json document;
  std::string definition_sha256;
  // The kind's own member with defaults applied ("validation" / "calibration"), else null.
  nlohmann::json kind_settings;
};

// A validation campaign that names no rates: every monotonic rate of its recording set
// (`set_rates`) except the calibration rate, in increasing order. Throws CampaignError when
// none is left. One that names its rates keeps them, and each must be one of `set_rates`
// (CampaignError at /rates_mm_s/i otherwise).
void resolve_validation_rates(Campaign& campaign, const std::vector<double>& set_rates);

// The campaign schema and the solver's run schema (schemas/ under TETRAGEL_SCHEMA_DIR), loaded
// once.
const json::Schema& campaign_schema();
const json::Schema& run_schema();

// Reads, validates and resolves a campaign file; input paths are relative to its folder.
// Throws CampaignError.
Campaign load_campaign_file(const std::filesystem::path& path);
// The same for a parsed document (json::parse_document keeps line numbers for the errors);
// input paths are relative to `base_directory`.
Campaign load_campaign(const json::Document& document, const std::filesystem::path& base_directory);

struct JobSpec {
  std::string job_id;
  std::string campaign;       // campaign name
  nlohmann::json run_config;  // RUN.json: the resolved run object with this job's rate
  std::uint64_t seed = 0;
  double rate_mm_s = 0.0;
  std::string protocol;  // the protocol kind ("monotonic", ...)
  std::string param_set_id;
};

struct ExpandOptions {
  std::string solver_version;  // empty: tetragel::kSolverVersion
};

// The run config of the campaign's rate `rate` (its index among the campaign's rates decides the
// seeds, not the config): the base run with the protocol rate and, under rate-time similarity,
// its time_scale.
nlohmann::json run_config_at(const Campaign& campaign, double rate);
// The seeds of the rate at `rate_index` (seeds.distinct_per_rate shifts them per rate).
std::vector<std::uint64_t> seeds_at(const Campaign& campaign, std::size_t rate_index);

// The run config of the job with this seed: `run_config` with, under a diameter distribution,
// the seed's diameter_ratio.
nlohmann::json run_config_for_seed(const Campaign& campaign, const nlohmann::json& run_config,
                                   std::uint64_t seed);

// All jobs of a campaign, rate by rate (in the campaign's order) and seed by seed within a rate.
// Deterministic: the same campaign gives the same jobs in the same order. A calibration has no
// jobs up front (its driver adds them stage by stage with expand_point).
std::vector<JobSpec> expand(const Campaign& campaign, const ExpandOptions& options = {});

// A calibration point's values set in a run object: a cohesion parameter ("h11") under
// overrides.cohesion, a mechanism's member ("maxwell.stiffness_ratio") under
// mechanisms.maxwell (load_campaign has checked that the run has that mechanism).
nlohmann::json run_with_point(const nlohmann::json& run, const nlohmann::json& values);

// The jobs of one parameter point of a calibration: run_with_point of the campaign's run, at the
// run's rate, one job per seed.
std::vector<JobSpec> expand_point(const Campaign& campaign, const nlohmann::json& values,
                                  const ExpandOptions& options = {});

// The identities, exposed for tests and for tools that check a stored job against its config.
std::string job_id(const nlohmann::json& run_config, std::uint64_t seed,
                   const std::map<std::string, InputFile>& inputs,
                   const std::string& solver_version);
std::string param_set_id(const nlohmann::json& run_config,
                         const std::map<std::string, InputFile>& inputs,
                         const std::string& solver_version);
// The id of a model with `mechanisms` on, from the id of the same model without them.
std::string param_set_id_with_mechanisms(const std::string& model_id,
                                         const nlohmann::json& mechanisms);

}  // namespace tetragel::campaign
