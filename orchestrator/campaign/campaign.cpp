#include "orchestrator/campaign/campaign.h"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <limits>
#include <utility>

#include "solver/json/canonical.h"
#include "solver/json/sha256.h"
#include "solver/version.h"

namespace tetragel::campaign {
namespace {

// tetragel::json (the validator, canonical form) is `json::` here.
using Json = nlohmann::json;

std::string join_lines(const std::string& text) {
  // format_errors ends every line with '\n'; what() should not end in one.
  return text.empty() || text.back() != '\n' ? text : text.substr(0, text.size() - 1);
}

[[noreturn]] void fail(const std::string& source, json::SchemaError error) {
  std::vector<json::SchemaError> errors{std::move(error)};
  throw CampaignError(join_lines(json::format_errors(source, errors)), errors);
}

// Seeds are validated as integers in [0, 2^64 - 1], but 1.8446744073709552e19 passes that test
// (it compares equal to 2^64 - 1 as a double) and does not fit: converting it would be undefined.
std::uint64_t to_seed(const Json& value, const std::string& source, const std::string& pointer) {
  if (value.is_number_integer()) return value.get<std::uint64_t>();
  const double d = value.get<double>();
  if (d >= 18446744073709551616.0) {
    fail(source, {pointer, "maximum", value.dump() + " does not fit in a 64-bit seed"});
  }
  return static_cast<std::uint64_t>(d);
}

std::vector<std::uint64_t> resolve_seeds(const Json& seeds, const std::string& source) {
  std::vector<std::uint64_t> out;
  if (const auto list = seeds.find("list"); list != seeds.end()) {
    for (std::size_t i = 0; i < list->size(); ++i) {
      out.push_back(to_seed((*list)[i], source, "/seeds/list/" + std::to_string(i)));
    }
    return out;
  }
  const auto count = seeds.at("count").get<std::uint64_t>();
  const std::uint64_t first = to_seed(seeds.at("first"), source, "/seeds/first");
  if (first > std::numeric_limits<std::uint64_t>::max() - (count - 1)) {
    fail(source, {"/seeds/first", "maximum",
                  "seeds " + std::to_string(first) + " + " + std::to_string(count) +
                      " - 1 exceed the largest 64-bit seed"});
  }
  for (std::uint64_t i = 0; i < count; ++i) out.push_back(first + i);
  return out;
}

// Run-config members that name files: resolved against the campaign's folder, hashed, and
// represented in job identities by their checksum. A new file-valued member is one more entry.
constexpr const char* kInputFileMembers[] = {"packing_file"};

std::map<std::string, InputFile> resolve_inputs(Json& run, const std::string& source,
                                                const std::filesystem::path& base_directory) {
  std::map<std::string, InputFile> inputs;
  for (const char* member : kInputFileMembers) {
    const auto it = run.find(member);
    if (it == run.end()) continue;
    InputFile file;
    file.path =
        std::filesystem::absolute(base_directory / it->get<std::string>()).lexically_normal();
    try {
      file.sha256 = json::sha256_file_hex(file.path.string());
    } catch (const std::runtime_error& e) {
      fail(source, {std::string("/run/") + member, "file",
                    "input " + json::describe_value(*it) + " cannot be read: " + e.what()});
    }
    *it = file.path.string();
    inputs.emplace(member, std::move(file));
  }
  return inputs;
}

// Each rate's run config against the solver's schema; pointers are made relative to the campaign
// document ("/run/...") so that the errors point into the file the user wrote.
void check_run_configs(const Campaign& c, const json::Document& document) {
  std::vector<json::SchemaError> errors;
  // The configs the campaign can produce: per rate (a validation whose rates come from its
  // recording set later: any rate), and for a calibration its parameters at either bound.
  std::vector<Json> configs;
  const std::vector<double> rates = c.rates_mm_s.empty() ? std::vector<double>{1.0} : c.rates_mm_s;
  for (const double rate : rates) {
    Json run_config = run_config_at(c, rate);
    if (c.kind != Kind::kCalibration) {
      configs.push_back(std::move(run_config));
      continue;
    }
    for (std::size_t bound = 0; bound < 2; ++bound) {
      Json at_bound = run_config;
      Json values = Json::object();
      for (const auto& [name, range] : c.kind_settings.at("parameters").items()) {
        values[name] = range.at(bound);
      }
      configs.push_back(run_with_point(at_bound, values));
    }
  }
  // Under a diameter distribution the extreme sizes it can draw.
  if (c.diameter_ratios) {
    std::vector<Json> sized;
    for (const Json& run_config : configs) {
      for (const double ratio : {c.diameter_ratios->min, c.diameter_ratios->max}) {
        sized.push_back(run_config);
        sized.back()["diameter_ratio"] = ratio;
      }
    }
    configs = std::move(sized);
  }
  for (const Json& run_config : configs) {
    for (json::SchemaError& e : run_schema().validate(run_config)) {
      e.pointer = "/run" + e.pointer;
      e.message += " (schemas/run.schema.json)";
      errors.push_back(std::move(e));
    }
    if (!errors.empty()) break;  // the other rates would repeat the same errors
  }
  if (!errors.empty()) {
    const std::string text = join_lines(json::format_errors(document, errors));
    throw CampaignError(text, std::move(errors));
  }
}

Kind parse_kind(const std::string& kind) {
  if (kind == "ensemble") return Kind::kEnsemble;
  if (kind == "rate_sweep") return Kind::kRateSweep;
  if (kind == "validation") return Kind::kValidation;
  if (kind == "calibration") return Kind::kCalibration;
  // The schema's enum admits only the kinds above; reaching this is a schema/code mismatch.
  throw std::logic_error("campaign kind \"" + kind + "\" is in the schema but not implemented");
}

Json input_checksums(const std::map<std::string, InputFile>& inputs) {
  Json out = Json::object();
  for (const auto& [name, file] : inputs) out[name] = file.sha256;
  return out;
}

const std::string& version_or_default(const std::string& version) {
  static const std::string built_in = kSolverVersion;
  return version.empty() ? built_in : version;
}

}  // namespace

CampaignError::CampaignError(const std::string& text, std::vector<json::SchemaError> errors)
    : std::runtime_error(text), errors_(std::move(errors)) {}

std::string to_string(Kind kind) {
  switch (kind) {
    case Kind::kEnsemble:
      return "ensemble";
    case Kind::kRateSweep:
      return "rate_sweep";
    case Kind::kValidation:
      return "validation";
    case Kind::kCalibration:
      return "calibration";
  }
  return "unknown";
}

std::string to_string(OnFailure on_failure) {
  return on_failure == OnFailure::kAbort ? "abort" : "keep_going";
}

const json::Schema& campaign_schema() {
  static const json::Schema schema =
      json::Schema::from_file(std::string(TETRAGEL_SCHEMA_DIR) + "/campaign.schema.json");
  return schema;
}

const json::Schema& run_schema() {
  static const json::Schema schema =
      json::Schema::from_file(std::string(TETRAGEL_SCHEMA_DIR) + "/run.schema.json");
  return schema;
}

Campaign load_campaign_file(const std::filesystem::path& path) {
  json::Document document;
  try {
    document = json::load_document(path.string());
  } catch (const std::runtime_error& e) {
    throw CampaignError(e.what(), {});
  }
  return load_campaign(document, std::filesystem::absolute(path).parent_path());
}

Campaign load_campaign(const json::Document& document,
                       const std::filesystem::path& base_directory) {
  const json::Schema& schema = campaign_schema();
  if (auto errors = schema.validate(document.value); !errors.empty()) {
    // The text first: argument evaluation order is unspecified, and the errors are moved.
    const std::string text = join_lines(json::format_errors(document, errors));
    throw CampaignError(text, std::move(errors));
  }
  Json resolved = schema.apply_defaults(document.value);
  if (const auto errors = schema.validate(resolved); !errors.empty()) {
    throw std::logic_error("campaign.schema.json: its defaults are not valid:\n" +
                           json::format_errors(document.source, errors));
  }
  resolved.erase("$schema");  // an editor hint, not part of what the campaign asks for

  Campaign c;
  c.source = document.source;
  c.name = resolved.at("name").get<std::string>();
  c.description = resolved.value("description", "");
  c.kind = parse_kind(resolved.at("kind").get<std::string>());
  const Json& policy = resolved.at("failure_policy");
  c.failure_policy.retries = policy.at("retries").get<int>();
  c.failure_policy.on_failure =
      policy.at("on_failure") == "abort" ? OnFailure::kAbort : OnFailure::kKeepGoing;
  c.failure_policy.unstable_step_halvings = policy.value("unstable_step_halvings", 0);
  c.seeds = resolve_seeds(resolved.at("seeds"), c.source);
  c.run = resolved.at("run");
  if (resolved.at("seeds").value("distinct_per_rate", false)) {
    const auto [lo, hi] = std::minmax_element(c.seeds.begin(), c.seeds.end());
    c.seed_stride = *hi - *lo + 1;
  }
  if (const auto d = resolved.find("diameter_ratio_distribution"); d != resolved.end()) {
    const std::string pointer = "/diameter_ratio_distribution";
    if (c.run.value("preset", std::string()) != "small") {
      fail(c.source, {pointer, "preset",
                      "a distribution of bead diameters needs run.preset \"small\", the preset "
                      "whose bead size is run.diameter_ratio (this run has preset " +
                          c.run.value("preset", Json()).dump() + ")"});
    }
    if (c.run.contains("diameter_ratio")) {
      fail(c.source, {"/run/diameter_ratio", "diameter_ratio_distribution",
                      "give either run.diameter_ratio or diameter_ratio_distribution (which "
                      "sets every realisation's), not both"});
    }
    DiameterDistribution dist;
    dist.mean = d->at("mean").get<double>();
    dist.sd = d->at("sd").get<double>();
    dist.min = d->value("min", std::max(0.01, dist.mean - 3.0 * dist.sd));
    dist.max = d->value("max", std::min(1.0, dist.mean + 3.0 * dist.sd));
    if (!(dist.min < dist.mean && dist.mean < dist.max)) {
      fail(c.source, {pointer, "bounds",
                      "the mean " + json::canonical_dump(Json(dist.mean)) +
                          " must lie strictly between min " + json::canonical_dump(Json(dist.min)) +
                          " and max " + json::canonical_dump(Json(dist.max))});
    }
    c.diameter_ratios = dist;
  }
  if (const auto v = resolved.find("simulated_rate_mm_s"); v != resolved.end()) {
    c.simulated_rate_mm_s = v->get<double>();
    if (c.run.contains("time_scale")) {
      fail(c.source, {"/run/time_scale", "simulated_rate_mm_s",
                      "give either run.time_scale or simulated_rate_mm_s (which sets each "
                      "rate's time_scale), not both"});
    }
  }
  switch (c.kind) {
    case Kind::kEnsemble:
      c.rates_mm_s = {c.run.at("protocol").at("rate_mm_s").get<double>()};
      break;
    case Kind::kRateSweep:
      c.rates_mm_s = resolved.at("rates_mm_s").get<std::vector<double>>();
      break;
    case Kind::kValidation:
      c.kind_settings = resolved.at("validation");
      if (resolved.contains("rates_mm_s")) {
        c.rates_mm_s = resolved.at("rates_mm_s").get<std::vector<double>>();
      }
      break;
    case Kind::kCalibration: {
      c.kind_settings = resolved.at("calibration");
      // A target at several rates runs every point at each of them (increasing); otherwise the
      // run's own rate.
      if (const auto r = c.kind_settings.at("target").find("rates_mm_s");
          r != c.kind_settings.at("target").end()) {
        c.rates_mm_s = r->get<std::vector<double>>();
        std::sort(c.rates_mm_s.begin(), c.rates_mm_s.end());
      } else {
        c.rates_mm_s = {c.run.at("protocol").at("rate_mm_s").get<double>()};
      }
      for (const auto& [name, range] : c.kind_settings.at("parameters").items()) {
        if (const std::size_t dot = name.find('.'); dot != std::string::npos) {
          const std::string mechanism = name.substr(0, dot);
          if (!c.run.contains("mechanisms") || !c.run.at("mechanisms").contains(mechanism)) {
            fail(c.source, {"/calibration/parameters/" + name, "mechanism",
                            "calibrating " + name + " needs run.mechanisms." + mechanism +
                                " (with its required members; the ones not calibrated stay as "
                                "given there)"});
          }
        }
        if (!(range.at(0).get<double>() < range.at(1).get<double>())) {
          fail(c.source, {"/calibration/parameters/" + name, "bounds",
                          "the lower bound " + range.at(0).dump() +
                              " must be below the upper bound " + range.at(1).dump()});
        }
      }
      const Json log_scale = c.kind_settings.value("log_scale", Json::array());
      for (std::size_t i = 0; i < log_scale.size(); ++i) {
        const std::string name = log_scale.at(i).get<std::string>();
        const std::string pointer = "/calibration/log_scale/" + std::to_string(i);
        if (!c.kind_settings.at("parameters").contains(name)) {
          fail(c.source, {pointer, "log_scale",
                          "'" + name + "' is not a calibrated parameter (calibration.parameters)"});
        }
        const Json& range = c.kind_settings.at("parameters").at(name);
        if (!(range.at(0).get<double>() > 0.0)) {
          fail(c.source,
               {pointer, "log_scale",
                "'" + name + "' is searched in log10 and needs a positive lower bound, not " +
                    range.at(0).dump()});
        }
      }
      if (const auto d = c.kind_settings.at("target").find("diameter_mm");
          d != c.kind_settings.at("target").end()) {
        if (!c.kind_settings.at("target").contains("recordings")) {
          fail(c.source, {"/calibration/target/diameter_mm", "recordings",
                          "diameter_mm selects recordings; an exponential target has none"});
        }
        if (!(d->at(0).get<double>() < d->at(1).get<double>())) {
          fail(c.source, {"/calibration/target/diameter_mm", "bounds",
                          "the range must be [lo, hi] with lo < hi"});
        }
      }
      const Json& objective = c.kind_settings.at("objective");
      if (!(objective.at("window").at(0).get<double>() <
            objective.at("window").at(1).get<double>())) {
        fail(c.source, {"/calibration/objective/window", "bounds",
                        "the window must be [lo, hi] with lo < hi"});
      }
      if (c.kind_settings.at("min_iterations").get<int>() >
          c.kind_settings.at("max_iterations").get<int>()) {
        fail(c.source,
             {"/calibration/min_iterations", "bounds", "min_iterations exceeds max_iterations"});
      }
      break;
    }
  }
  if (c.simulated_rate_mm_s > 0.0) {
    for (const double rate : c.rates_mm_s) {
      if (rate > c.simulated_rate_mm_s) {
        fail(c.source, {"/simulated_rate_mm_s", "minimum",
                        "the rate " + json::canonical_dump(Json(rate)) +
                            " mm/s exceeds simulated_rate_mm_s " +
                            json::canonical_dump(Json(c.simulated_rate_mm_s)) +
                            " (time_scale would fall below 1)"});
      }
    }
  }
  if (c.seed_stride > 0) {
    const std::size_t rates = std::max<std::size_t>(1, c.rates_mm_s.size());
    const std::uint64_t largest = *std::max_element(c.seeds.begin(), c.seeds.end());
    if ((std::numeric_limits<std::uint64_t>::max() - largest) / c.seed_stride < rates - 1) {
      fail(c.source, {"/seeds/distinct_per_rate", "maximum",
                      "the seeds shifted per rate exceed the largest 64-bit seed"});
    }
  }
  c.inputs = resolve_inputs(c.run, c.source, base_directory);
  check_run_configs(c, document);
  c.definition_sha256 = json::sha256_hex(json::canonical_dump(resolved));
  c.document = std::move(resolved);
  return c;
}

std::string job_id(const nlohmann::json& run_config, std::uint64_t seed,
                   const std::map<std::string, InputFile>& inputs,
                   const std::string& solver_version) {
  Json run = run_config;
  for (const char* member : kInputFileMembers) run.erase(member);  // the checksums stand for them
  const Json identity = {{"solver_version", version_or_default(solver_version)},
                         {"run", std::move(run)},
                         {"seed", seed},
                         {"inputs", input_checksums(inputs)}};
  return json::sha256_hex(json::canonical_dump(identity));
}

std::string param_set_id(const nlohmann::json& run_config,
                         const std::map<std::string, InputFile>& inputs,
                         const std::string& solver_version) {
  const Json identity = {{"solver_version", version_or_default(solver_version)},
                         {"preset", run_config.at("preset")},
                         {"lambda", run_config.at("lambda")},
                         {"overrides", run_config.at("overrides")},
                         {"inputs", input_checksums(inputs)}};
  const std::string model = json::sha256_hex(json::canonical_dump(identity));
  const auto mechanisms = run_config.find("mechanisms");
  if (mechanisms == run_config.end()) return model;
  return param_set_id_with_mechanisms(model, *mechanisms);
}

std::string param_set_id_with_mechanisms(const std::string& model_id,
                                         const nlohmann::json& mechanisms) {
  const Json identity = {{"model", model_id}, {"mechanisms", mechanisms}};
  return json::sha256_hex(json::canonical_dump(identity));
}

void resolve_validation_rates(Campaign& campaign, const std::vector<double>& set_rates) {
  if (campaign.kind != Kind::kValidation) return;
  if (!campaign.rates_mm_s.empty()) {
    // Named rates: each must be one the set has, or its realisations would have nothing to be
    // compared with.
    const auto recorded = [&](double rate) {
      return std::any_of(set_rates.begin(), set_rates.end(),
                         [&](double r) { return std::abs(r - rate) <= 1e-9; });
    };
    std::vector<double> have = set_rates;
    std::sort(have.begin(), have.end());
    std::string listed;
    for (const double r : have)
      listed += (listed.empty() ? "" : ", ") + json::canonical_dump(Json(r));
    std::vector<json::SchemaError> errors;
    for (std::size_t i = 0; i < campaign.rates_mm_s.size(); ++i) {
      if (recorded(campaign.rates_mm_s[i])) continue;
      errors.push_back({"/rates_mm_s/" + std::to_string(i), "rates",
                        "recording set \"" +
                            campaign.kind_settings.at("recordings").get<std::string>() +
                            "\" has no monotonic recordings at " +
                            json::canonical_dump(Json(campaign.rates_mm_s[i])) +
                            " mm/s (its rates: " + (listed.empty() ? "none" : listed) + ")"});
    }
    if (!errors.empty()) {
      throw CampaignError(join_lines(json::format_errors(campaign.source, errors)), errors);
    }
    return;
  }
  const auto calibration = campaign.kind_settings.find("calibration_rate_mm_s");
  std::vector<double> rates;
  for (const double rate : set_rates) {
    if (calibration != campaign.kind_settings.end() &&
        std::abs(rate - calibration->get<double>()) <= 1e-9) {
      continue;
    }
    if (std::find_if(rates.begin(), rates.end(),
                     [&](double r) { return std::abs(r - rate) <= 1e-9; }) == rates.end()) {
      rates.push_back(rate);
    }
  }
  std::sort(rates.begin(), rates.end());
  if (rates.empty()) {
    fail(campaign.source,
         {"/validation/recordings", "rates",
          "recording set \"" + campaign.kind_settings.at("recordings").get<std::string>() +
              "\" has no monotonic rate to validate at (besides the calibration rate)"});
  }
  campaign.rates_mm_s = std::move(rates);
}

nlohmann::json run_with_point(const nlohmann::json& run, const nlohmann::json& values) {
  Json out = run;
  for (const auto& [name, value] : values.items()) {
    if (const std::size_t dot = name.find('.'); dot != std::string::npos) {
      out["mechanisms"][name.substr(0, dot)][name.substr(dot + 1)] = value;
    } else {
      out["overrides"]["cohesion"][name] = value;
    }
  }
  return out;
}

std::vector<JobSpec> expand_point(const Campaign& campaign, const nlohmann::json& values,
                                  const ExpandOptions& options) {
  Campaign point = campaign;
  point.kind = Kind::kEnsemble;
  point.run = run_with_point(campaign.run, values);
  return expand(point, options);
}

nlohmann::json run_config_at(const Campaign& campaign, double rate) {
  Json run_config = campaign.run;
  run_config["protocol"]["rate_mm_s"] = rate;
  if (campaign.simulated_rate_mm_s > 0.0) {
    run_config["time_scale"] = campaign.simulated_rate_mm_s / rate;
  }
  return run_config;
}

double diameter_ratio_for_seed(const DiameterDistribution& d, std::uint64_t seed) {
  // splitmix64 of the seed: a fixed, well-mixed 64-bit value, so that neighbouring seeds get
  // unrelated sizes; its top 53 bits give u in (0, 1).
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  const double u = (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
  const boost::math::normal normal;
  const double lo = boost::math::cdf(normal, (d.min - d.mean) / d.sd);
  const double hi = boost::math::cdf(normal, (d.max - d.mean) / d.sd);
  const double ratio = d.mean + d.sd * boost::math::quantile(normal, lo + u * (hi - lo));
  return std::clamp(std::round(ratio * 1e6) / 1e6, d.min, d.max);
}

nlohmann::json run_config_for_seed(const Campaign& campaign, const nlohmann::json& run_config,
                                   std::uint64_t seed) {
  if (!campaign.diameter_ratios) return run_config;
  Json sized = run_config;
  sized["diameter_ratio"] = diameter_ratio_for_seed(*campaign.diameter_ratios, seed);
  return sized;
}

std::vector<std::uint64_t> seeds_at(const Campaign& campaign, std::size_t rate_index) {
  std::vector<std::uint64_t> seeds = campaign.seeds;
  for (std::uint64_t& seed : seeds) seed += rate_index * campaign.seed_stride;
  return seeds;
}

std::vector<JobSpec> expand(const Campaign& campaign, const ExpandOptions& options) {
  if (campaign.kind == Kind::kCalibration) return {};
  if (campaign.kind == Kind::kValidation && campaign.rates_mm_s.empty()) {
    throw std::logic_error("validation campaign '" + campaign.name +
                           "': rates not resolved from its recording set");
  }
  const std::string& version = version_or_default(options.solver_version);
  const std::string parameters = param_set_id(campaign.run, campaign.inputs, version);
  const std::string protocol = campaign.run.at("protocol").at("kind").get<std::string>();
  std::vector<JobSpec> jobs;
  jobs.reserve(campaign.rates_mm_s.size() * campaign.seeds.size());
  for (std::size_t r = 0; r < campaign.rates_mm_s.size(); ++r) {
    const double rate = campaign.rates_mm_s[r];
    const Json run_config = run_config_at(campaign, rate);
    for (const std::uint64_t seed : seeds_at(campaign, r)) {
      JobSpec job;
      job.run_config = run_config_for_seed(campaign, run_config, seed);
      job.job_id = job_id(job.run_config, seed, campaign.inputs, version);
      job.campaign = campaign.name;
      job.seed = seed;
      job.rate_mm_s = rate;
      job.protocol = protocol;
      job.param_set_id = parameters;
      jobs.push_back(std::move(job));
    }
  }
  return jobs;
}

}  // namespace tetragel::campaign
