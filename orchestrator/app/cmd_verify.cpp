// tetragel verify REPORT_DIR [--workers N] [--format table|csv|json] [--db PATH]
// Issue 8 §3 steps 3-4 on the solver. `diagnose --report DIR` names a mechanism and prepares, in
// DIR, the solver fit of its parameter (calibrate-MECHANISM.json) and one validation campaign
// per monotonic model campaign with the mechanism switched on (verify-*.json). This command runs
// them: the fit first, its best value into copies of the validation campaigns (named
// "-calibrated"), those at every recorded rate, and a diagnosis of the recordings against them
// (DIR/verified-MECHANISM/). Size scatter and aging have no fit; on a quasi-static model their
// campaigns are ensembles at the model's rate, diagnosed --quasi-static (the entry's
// "quasi_static"), and aging has one per batch age, each meeting its batch. It then sets the
// solver's RMSLE after beside the model's before and the surrogate's after, cell by cell, marks the
// fit's own cells, writes DIR/verification.json and DIR/verification.md, and records the result in
// DIR/report.json (rmsle_after_solver, the new parameter set). Rerunning resumes: done realisations
// are not run again. docs/diagnose.md, "The solver fit".
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/campaign/campaign.h"
#include "orchestrator/diagnose/locate_inputs.h"
#include "orchestrator/diagnose/report.h"
#include "orchestrator/stats/aggregate.h"
#include "solver/json/canonical.h"
#include "solver/json/parse.h"

namespace tetragel::app {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

struct VerifyArgs {
  std::string report;
  std::vector<std::string> mechanisms;  // empty: every prepared one
  std::size_t workers = 0;              // 0: one per core
  Format format = Format::kTable;
};

// A file of the report folder; json::parse_file's "path:line:column: message" as a usage error.
Json read_json(const fs::path& file) {
  try {
    return json::parse_file(file.string());
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
}

// A file the report names, looked up in the report folder given on this command line (the
// report may have been written from another working directory).
fs::path in_report(const fs::path& dir, const Json& entry, const std::string& pointer) {
  const fs::path file = dir / fs::path(entry.at("file").get<std::string>()).filename();
  if (!fs::exists(file)) {
    throw UsageError((dir / "report.json").string() + ": " + pointer + "/file: " + file.string() +
                     " is missing");
  }
  return file;
}

// The solver fit of one mechanism, once its calibration has run.
struct Fit {
  std::string mechanism, calibration;
  std::vector<double> rates_mm_s;  // the rates the fit saw (its target's)
  Json diameter_mm;                // [lo, hi] or null: which recordings the fit saw
  Json parameters, mechanisms, identifiability;
  double objective = 0.0;
};

// One cell (protocol, rate, batch, bead size) of the recordings: two sizes of one batch name
// are two cells.
struct CellKey {
  std::string protocol, batch;
  double rate_mm_s = 0.0;
  std::optional<double> diameter_mm;  // absent: the set has one size
};

CellKey key_of(const Json& row) {
  CellKey key{row.at("protocol").get<std::string>(), row.value("batch", std::string()),
              row.at("rate").get<double>(), std::nullopt};
  if (row.contains("diameter_mm")) key.diameter_mm = row.at("diameter_mm").get<double>();
  return key;
}

// The row of `rows` that is the cell `key`: same protocol, batch and rate, and of the bead sizes
// within same_bead_size the nearest in ln d.
const Json* find_cell(const Json& rows, const CellKey& key) {
  const Json* best = nullptr;
  double best_distance = 0.0;
  for (const Json& r : rows) {
    const CellKey k = key_of(r);
    if (k.protocol != key.protocol || k.batch != key.batch ||
        !stats::same_rate(k.rate_mm_s, key.rate_mm_s) ||
        k.diameter_mm.has_value() != key.diameter_mm.has_value())
      continue;
    double distance = 0.0;
    if (key.diameter_mm) {
      if (!diagnose::same_bead_size(*k.diameter_mm, *key.diameter_mm)) continue;
      distance = std::abs(std::log(*k.diameter_mm / *key.diameter_mm));
    }
    if (best == nullptr || distance < best_distance) {
      best = &r;
      best_distance = distance;
    }
  }
  return best;
}

std::optional<double> value_of(const Json* row, const char* form) {
  if (row == nullptr || !row->contains(form) || row->at(form).is_null()) return std::nullopt;
  return row->at(form).get<double>();
}

// The cell is the solver fit's training data: its rate and, when the fit took one bead size,
// that size.
bool trained_on(const CellKey& cell, const Fit& fit) {
  if (std::none_of(fit.rates_mm_s.begin(), fit.rates_mm_s.end(),
                   [&](double rate) { return stats::same_rate(cell.rate_mm_s, rate); }))
    return false;
  if (fit.diameter_mm.is_null() || !cell.diameter_mm) return true;
  return fit.diameter_mm.at(0).get<double>() <= *cell.diameter_mm &&
         *cell.diameter_mm <= fit.diameter_mm.at(1).get<double>();
}

struct Mean {
  double sum = 0.0;
  int n = 0;
  void add(std::optional<double> v) {
    if (v) {
      sum += *v;
      ++n;
    }
  }
  Json json() const { return n > 0 ? Json(sum / n) : Json(nullptr); }
};

// The three columns of the table, for one cell or as means.
template <typename T>
struct Columns {
  T before, surrogate_after, solver_after;
};

Json columns_json(const Columns<Mean>& m) {
  return {{"before", m.before.json()},
          {"surrogate_after", m.surrogate_after.json()},
          {"solver_after", m.solver_after.json()}};
}

std::string three(const Json& v) {
  if (v.is_null()) return "-";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  s << v.get<double>();
  return s.str();
}

// Runs one campaign file to its end; false (with the exit code) when it did not finish.
bool run_to_end(const fs::path& file, const std::string& what, const VerifyArgs& args,
                const Context& context, int& code) {
  std::cerr << "verify: " << what << " (" << file.string() << ")\n";
  code = run_campaign_file(file.string(), args.workers, context);
  if (code != kExitOk) {
    std::cerr << "verify: " << file.string() << " did not finish (exit code " << code
              << "); tetragel status shows its jobs\n";
  }
  return code == kExitOk;
}

int run_verify(const VerifyArgs& args, const Context& context) {
  const fs::path dir = args.report;
  const fs::path report_file = dir / "report.json";
  Json report = read_json(report_file);
  const Json verification = report.value("verification", Json());
  if (!verification.is_object() || !verification.contains("campaigns")) {
    throw UsageError(report_file.string() +
                     ": /verification: no verification campaign (mechanism " +
                     report.value("mechanism", Json()).dump() + ": nothing to run on the solver)");
  }
  // What verify reads of the report, checked before anything runs.
  for (const char* member : {"recordings", "mechanism"}) {
    if (!report.contains(member) || !report.at(member).is_string())
      throw UsageError(report_file.string() + ": /" + member + ": a string is required");
  }
  for (const char* member : {"rmsle_before", "rmsle_after"}) {
    if (!report.contains(member) || !report.at(member).is_array())
      throw UsageError(report_file.string() + ": /" + member + ": an array is required");
  }
  const std::string recordings = report.at("recordings").get<std::string>();
  int code = kExitOk;

  // --mechanism: verify these of the prepared mechanisms (e.g. one of a tie), skip the others.
  std::set<std::string> prepared;
  for (const char* list : {"calibrations", "campaigns"}) {
    for (const Json& entry : verification.value(list, Json::array()))
      if (entry.contains("mechanism") && entry.at("mechanism").is_string())
        prepared.insert(entry.at("mechanism").get<std::string>());
  }
  for (const std::string& m : args.mechanisms) {
    if (prepared.count(m) == 0) {
      std::string names;
      for (const std::string& p : prepared) names += (names.empty() ? "" : ", ") + p;
      throw UsageError(report_file.string() + ": /verification: no verification of '" + m +
                       "' was prepared (prepared: " + (names.empty() ? "none" : names) + ")");
    }
  }
  const auto selected = [&](const std::string& mechanism) {
    return args.mechanisms.empty() || std::find(args.mechanisms.begin(), args.mechanisms.end(),
                                                mechanism) != args.mechanisms.end();
  };
  Json skipped = Json::array();
  for (const std::string& p : prepared)
    if (!selected(p)) skipped.push_back(p);

  // The solver fit: each calibration, then its best point's mechanisms.
  std::vector<Fit> fits;
  Json failed_fits = Json::array(), failed_runs = Json::array();
  const auto fit_failed = [&](const std::string& mechanism) {
    for (const Json& f : failed_fits) {
      if (f.at("mechanism") == mechanism) return true;
    }
    return false;
  };
  const Json calibrations = verification.value("calibrations", Json::array());
  for (std::size_t i = 0; i < calibrations.size(); ++i) {
    const Json& c = calibrations[i];
    if (!c.contains("file")) {
      std::cerr << "verify: no solver fit of " << c.value("mechanism", std::string("?")) << ": "
                << c.value("error", std::string("not prepared")) << '\n';
      continue;
    }
    const std::string pointer = "/verification/calibrations/" + std::to_string(i);
    const fs::path file = in_report(dir, c, pointer);
    const std::string mechanism = c.at("mechanism").get<std::string>();
    if (!selected(mechanism)) continue;
    const bool finished = run_to_end(file, "the solver fit of " + mechanism, args, context, code);
    store::Database db = open_existing_database(context);
    store::JobStore store(db);
    const store::CampaignInfo info = resolve_campaign(store, c.at("name").get<std::string>());
    const Json doc = calibration_document(db, info);
    if (!finished && doc.at("stage") != "failed") {
      std::cerr << "verify: interrupted; rerun tetragel verify to resume\n";
      return code;
    }
    if (doc.at("best").is_null() || !doc.at("best").contains("mechanisms")) {
      // The solver could not run the mechanism over the fit's range: say why, in the solver's
      // words, and verify the other mechanisms (their campaigns are independent).
      std::string why = "no point of the fit gave a curve that reaches the objective window";
      for (const store::JobRow& job : store.jobs(info.id, store::JobState::kFailed)) {
        why += "; first solver error: " + job.error;
        break;
      }
      std::cerr << "verify: the solver fit of " << mechanism << " failed: " << why << '\n';
      failed_fits.push_back({{"mechanism", mechanism},
                             {"calibration", info.record.name},
                             {"stage", doc.at("stage")},
                             {"error", why}});
      continue;
    }
    const Json campaign_file = read_json(file);
    Fit f;
    f.mechanism = mechanism;
    f.calibration = info.record.name;
    const Json& target = campaign_file.at("calibration").at("target");
    f.rates_mm_s = target.contains("rates_mm_s")
                       ? target.at("rates_mm_s").get<std::vector<double>>()
                       : std::vector<double>{c.at("rate_mm_s").get<double>()};
    std::sort(f.rates_mm_s.begin(), f.rates_mm_s.end());
    f.diameter_mm = target.value("diameter_mm", Json());
    f.parameters = doc.at("best").at("parameters");
    f.objective = doc.at("best").at("objective").get<double>();
    f.mechanisms = doc.at("best").at("mechanisms");
    f.identifiability = doc.at("identifiability");
    fits.push_back(std::move(f));
  }
  const auto fit_of = [&](const std::string& mechanism) -> const Fit* {
    for (const Fit& f : fits) {
      if (f.mechanism == mechanism) return &f;
    }
    return nullptr;
  };

  // The validation campaigns, with the fitted value where there is one (a copy named
  // "-calibrated"); then each mechanism's campaigns diagnosed together, one per bead size.
  std::map<std::string, std::vector<std::string>> names_by_mechanism;
  // Mechanisms whose campaigns are one ensemble at the model's rate (rate-independent ones on a
  // quasi-static model): diagnosed --quasi-static, that rate standing for every recorded rate.
  std::set<std::string> quasi_static;
  Json parameter_sets = Json::array();
  const Json& campaigns = verification.at("campaigns");
  for (std::size_t i = 0; i < campaigns.size(); ++i) {
    const Json& v = campaigns[i];
    if (!v.contains("file")) continue;  // diagnose could not build it; report.json says why
    const std::string mechanism = v.at("mechanism").get<std::string>();
    if (!selected(mechanism)) continue;
    // Its fit could not run: the surrogate's value lies in the range that failed.
    if (fit_failed(mechanism)) continue;
    fs::path file = in_report(dir, v, "/verification/campaigns/" + std::to_string(i));
    Json campaign = read_json(file);
    if (const Fit* f = fit_of(mechanism)) {
      std::string name = campaign.at("name").get<std::string>();
      if (name.size() > 89) name.resize(89);
      campaign["name"] = name + "-calibrated";
      campaign["run"]["mechanisms"] = f->mechanisms;
      std::string fitted;
      for (const auto& [p, value] : f->parameters.items())
        fitted += (fitted.empty() ? "" : ", ") + p;
      campaign["description"] = campaign.at("description").get<std::string>() +
                                "; the calibrated " + fitted + " of " + f->calibration;
      const std::string stem = file.stem().string() + "-calibrated.json";
      diagnose::write_report_file(dir, stem, campaign.dump(2) + "\n");
      file = dir / stem;
    }
    const bool complete =
        run_to_end(file, "the solver with " + mechanism + " on", args, context, code);
    // Its parameter set, as the run stored it (the rates come from the recording set).
    store::Database db = open_existing_database(context);
    if (!complete) {
      // Interrupted (jobs still queued or running): a rerun resumes. Ended with failed jobs: the
      // solver fails them the same way again, so the done ones are compared and the failures
      // reported.
      store::JobStore store(db);
      const store::CampaignInfo info =
          resolve_campaign(store, campaign.at("name").get<std::string>());
      const auto jobs = store.jobs(info.id);
      std::size_t done = 0, failed = 0;
      std::string first_error;
      for (const store::JobRow& job : jobs) {
        done += job.state == store::JobState::kDone;
        if (job.state == store::JobState::kFailed && failed++ == 0) first_error = job.error;
      }
      if (done + failed < jobs.size()) {
        std::cerr << "verify: interrupted; rerun tetragel verify to resume\n";
        return code;
      }
      failed_runs.push_back({{"mechanism", mechanism},
                             {"campaign", info.record.name},
                             {"failed", failed},
                             {"jobs", jobs.size()},
                             {"error", "first solver error: " + first_error}});
      std::cerr << "verify: " << failed << " of " << jobs.size() << " realisations of "
                << info.record.name << " failed (first solver error: " << first_error
                << "); the done ones are compared\n";
      if (done == 0) continue;
    }
    const campaign::Campaign loaded =
        resolve_with_database(db, campaign::load_campaign_file(file.string()));
    const std::vector<campaign::JobSpec> jobs = campaign::expand(loaded);
    std::set<std::string> ids;
    for (const campaign::JobSpec& job : jobs) ids.insert(job.param_set_id);
    for (const std::string& id : ids)
      parameter_sets.push_back({{"campaign", loaded.name}, {"param_set_id", id}});
    names_by_mechanism[mechanism].push_back(loaded.name);
    if (v.value("quasi_static", false)) quasi_static.insert(mechanism);
  }
  if (names_by_mechanism.empty() && failed_fits.empty() && failed_runs.empty()) {
    throw UsageError(report_file.string() + ": /verification/campaigns: none was prepared" +
                     (args.mechanisms.empty() ? std::string() : " for the selected mechanisms") +
                     " (each entry gives its error)");
  }

  const Json& before = report.at("rmsle_before");
  const Json& surrogate = report.at("rmsle_after");
  Json out = {{"report", report_file.string()},
              {"mechanism", report.at("mechanism")},
              {"parameters", report.at("parameters")},
              {"fitted", Json::array()},
              {"failed", failed_fits},
              {"failed_runs", failed_runs},
              {"skipped", skipped},
              {"verified", Json::array()}};
  for (const Fit& f : fits) {
    out["fitted"].push_back({{"mechanism", f.mechanism},
                             {"calibration", f.calibration},
                             {"rate_mm_s", f.rates_mm_s.front()},
                             {"rates_mm_s", f.rates_mm_s},
                             {"diameter_mm", f.diameter_mm},
                             {"parameters", f.parameters},
                             {"objective", f.objective},
                             {"mechanisms", f.mechanisms},
                             {"identifiability", f.identifiability}});
  }
  std::ostringstream md;
  md << "# Solver verification of `" << report.at("mechanism").get<std::string>() << "` ("
     << report_file.string() << ")\n\n";
  for (const Fit& f : fits) {
    std::string values;
    for (const auto& [p, value] : f.parameters.items())
      values += (values.empty() ? "" : ", ") + p + " = " + json::canonical_dump(value);
    md << "Solver fit of " << f.mechanism << " (calibration `" << f.calibration << "`, at "
       << rates_words(f.rates_mm_s) << " mm/s): " << values << ", objective "
       << three(Json(f.objective))
       << (f.rates_mm_s.size() > 1
               ? " (root mean square of the per-rate relative RMSLEs of the mean curves)"
               : " (relative RMSLE of the mean curve)")
       << "; the verification runs with it.\n\n";
  }
  if (!skipped.empty()) {
    std::string names;
    for (const Json& m : skipped) names += (names.empty() ? "`" : "`, `") + m.get<std::string>();
    md << "Not verified by this run (`--mechanism`): " << names << "`.\n\n";
  }
  for (const Json& f : failed_runs) {
    md << "Campaign `" << f.at("campaign").get<std::string>() << "`: " << f.at("failed").dump()
       << " of " << f.at("jobs").dump() << " realisations **failed** ("
       << f.at("error").get<std::string>() << "); the done ones are compared.\n\n";
  }
  for (const Json& f : failed_fits) {
    md << "Solver fit of " << f.at("mechanism").get<std::string>() << " (calibration `"
       << f.at("calibration").get<std::string>()
       << "`) **failed**: " << f.at("error").get<std::string>()
       << ". Not verified on the solver.\n\n";
  }
  Table table{{{"mechanism"},
               {"rate_mm_s", 3},
               {"batch"},
               {"diameter_mm", 3},
               {"fit_cell"},
               {"before", 3},
               {"surrogate_after", 3},
               {"solver_after", 3}},
              {}};
  Json solver_rows = Json::array();
  for (const auto& [mechanism, names] : names_by_mechanism) {
    const fs::path verified_dir = dir / ("verified-" + mechanism);
    std::cerr << "verify: diagnosing " << recordings << " against the solver with " << mechanism
              << " on (" << verified_dir.string() << ")\n";
    const Json verified = diagnose_into_report(names, recordings, verified_dir, context,
                                               quasi_static.count(mechanism) > 0);
    // The verification diagnosis's "before" is the mechanism-on model against the recordings.
    const Json& solver = verified.at("rmsle_before");
    // Held out only from this mechanism's own solver fit; without one the solver ran the
    // surrogate's values, fitted on every recording: in sample everywhere.
    const Fit* fit = fit_of(mechanism);
    Json rows = Json::array();
    Columns<Mean> all, held;
    for (const Json& b : before) {
      const CellKey key = key_of(b);
      if (key.protocol != "monotonic") continue;
      const bool training = fit == nullptr || trained_on(key, *fit);
      const Columns<const Json*> found{&b, find_cell(surrogate, key), find_cell(solver, key)};
      const Columns<std::optional<double>> relative{value_of(found.before, "relative"),
                                                    value_of(found.surrogate_after, "relative"),
                                                    value_of(found.solver_after, "relative")};
      const auto both_forms = [](const Json* r) {
        Json forms;
        for (const char* form : {"relative", "log1p"}) {
          const auto v = value_of(r, form);
          forms[form] = v ? Json(*v) : Json(nullptr);
        }
        return forms;
      };
      Json row = {{"protocol", key.protocol},
                  {"rate", key.rate_mm_s},
                  {"batch", key.batch},
                  {"training", training},
                  {"before", both_forms(found.before)},
                  {"surrogate_after", both_forms(found.surrogate_after)},
                  {"solver_after", both_forms(found.solver_after)}};
      if (key.diameter_mm) row["diameter_mm"] = *key.diameter_mm;
      all.before.add(relative.before);
      all.surrogate_after.add(relative.surrogate_after);
      all.solver_after.add(relative.solver_after);
      if (!training) {
        held.before.add(relative.before);
        held.surrogate_after.add(relative.surrogate_after);
        held.solver_after.add(relative.solver_after);
      }
      table.rows.push_back(row_of(mechanism, key.rate_mm_s, key.batch.empty() ? "-" : key.batch,
                                  key.diameter_mm ? Cell(*key.diameter_mm) : Cell(std::monostate{}),
                                  training, cell(relative.before), cell(relative.surrogate_after),
                                  cell(relative.solver_after)));
      Json solver_row = {{"protocol", key.protocol},
                         {"rate", key.rate_mm_s},
                         {"relative", row["solver_after"]["relative"]},
                         {"log1p", row["solver_after"]["log1p"]},
                         {"held_out", !training},
                         {"mechanism", mechanism}};
      if (!key.batch.empty()) solver_row["batch"] = key.batch;
      if (key.diameter_mm) solver_row["diameter_mm"] = *key.diameter_mm;
      solver_rows.push_back(solver_row);
      rows.push_back(std::move(row));
    }
    const Json mean = columns_json(all), mean_held = columns_json(held);
    // The solver's time-scale check over the runs compared (docs/mechanisms.md §3).
    store::TimeScaleSummary ts;
    {
      store::Database db = open_existing_database(context);
      store::JobStore store(db);
      for (const std::string& name : names)
        ts.add(store.time_scale_summary(resolve_campaign(store, name).id));
    }
    const Json time_scale = ts.json();
    std::ostringstream time_scale_words;
    if (ts.unresolved > 0) {
      time_scale_words << "**Time scale**: " << ts.unresolved << " of " << ts.checked
                       << " realisations with " << mechanism
                       << " on were not resolved at their time scale (least "
                       << three(time_scale["min_wave_times"])
                       << " wave times of the bead, docs/mechanisms.md §3): for them the "
                          "solver's after is not that of the real protocol.\n\n";
      std::cerr << "verify: " << ts.unresolved << " of " << ts.checked << " realisations with "
                << mechanism << " on were not resolved at their time scale (docs/mechanisms.md "
                << "§3)\n";
    } else if (ts.checked > 0) {
      time_scale_words << "Time scale: every one of the " << ts.checked << " realisations with "
                       << mechanism << " on was resolved (least "
                       << three(time_scale["min_wave_times"]) << " wave times of the bead).\n\n";
    }
    // The re-diagnosis names a mechanism, "none", or nothing (null) when naming was not possible.
    const std::string left = verified.at("mechanism").is_string()
                                 ? verified.at("mechanism").get<std::string>()
                                 : "not named: " + verified.value("naming", std::string());
    out["verified"].push_back({{"mechanism", mechanism},
                               {"report", (verified_dir / "report.json").string()},
                               {"campaigns", names},
                               {"calibrated", fit != nullptr},
                               {"mechanism_left", verified.at("mechanism")},
                               {"located_left", verified.at("located").size()},
                               {"rows", rows},
                               {"mean", mean},
                               {"mean_held_out", mean_held},
                               {"time_scale", time_scale}});
    md << "Against `" << verified.value("campaign", std::string()) << "`: what the diagnosis still "
       << "finds with " << mechanism << " on: `" << left << "`, " << verified.at("located").size()
       << " located entries.\n\n"
       << "| rate [mm/s] | batch | bead [mm] | before | surrogate after (held out) | solver after"
       << (fit != nullptr ? " (calibrated)" : " (surrogate's values)")
       << " |\n|---|---|---|---|---|---|\n";
    for (const Json& r : rows) {
      md << "| " << json::canonical_dump(r.at("rate"))
         << (fit != nullptr && r.at("training").get<bool>() ? " (fit)" : "") << " | "
         << (r.at("batch").get<std::string>().empty() ? "-" : r.at("batch").get<std::string>())
         << " | " << three(r.value("diameter_mm", Json())) << " | "
         << three(r["before"]["relative"]) << " | " << three(r["surrogate_after"]["relative"])
         << " | " << three(r["solver_after"]["relative"]) << " |\n";
    }
    md << "| mean | | | " << three(mean["before"]) << " | " << three(mean["surrogate_after"])
       << " | " << three(mean["solver_after"]) << " |\n";
    if (fit != nullptr) {
      md << "| mean held out | | | " << three(mean_held["before"]) << " | "
         << three(mean_held["surrogate_after"]) << " | " << three(mean_held["solver_after"])
         << " |\n";
    }
    md << "\nRMSLE, relative form, strain 0.10-0.50 (log1p form in verification.json)."
       << (fit == nullptr ? " Without a solver fit the solver runs the surrogate's values: an "
                            "in-sample check of them."
                          : " (fit): the solver fit's training data (its rates and bead size), in "
                            "sample; every other cell is held out from it.")
       << "\n\n"
       << time_scale_words.str();
  }
  diagnose::write_report_file(dir, "verification.json", out.dump(1) + "\n");
  diagnose::write_report_file(dir, "verification.md", md.str());

  // report.json: the solver's after beside the surrogate's, and the new parameter set.
  report["rmsle_after_solver"] = solver_rows;
  report["verification"]["status"] =
      "run by tetragel verify: verification.json and verification.md in this folder; "
      "rmsle_after_solver is the solver's with the mechanism on" +
      std::string(fits.empty() ? " (the surrogate's values)" : " (its solver-fitted value)");
  if (names_by_mechanism.empty()) {
    report["verification"]["status"] =
        "run by tetragel verify: nothing verified on the solver (verification.json's \"failed\" "
        "and \"failed_runs\" say why)";
  }
  report["verification"]["result"] = {
      {"fitted", out["fitted"]},    {"failed", failed_fits},
      {"failed_runs", failed_runs}, {"skipped", skipped},
      {"verified", Json::array()},  {"file", (dir / "verification.json").string()}};
  for (const Json& v : out["verified"]) {
    report["verification"]["result"]["verified"].push_back({{"campaigns", v["campaigns"]},
                                                            {"mechanism_left", v["mechanism_left"]},
                                                            {"located_left", v["located_left"]},
                                                            {"mean", v["mean"]},
                                                            {"mean_held_out", v["mean_held_out"]},
                                                            {"time_scale", v["time_scale"]}});
  }
  if (report.contains("model") && report["model"].is_object() && !parameter_sets.empty()) {
    report["model"]["stored_in_database"] = true;
    report["model"].erase("why_not_stored");
    report["model"]["parameter_sets"] = parameter_sets;
  }
  diagnose::write_report_file(dir, "report.json", report.dump(2) + "\n");
  // report.md gains the same table (replacing the one an earlier verify appended).
  if (std::ifstream in(dir / "report.md"); in) {
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    constexpr std::string_view kSection = "\n## Solver verification (tetragel verify)\n";
    if (const auto at = text.find(kSection); at != std::string::npos) text.resize(at);
    std::string table = md.str();
    table = table.substr(table.find('\n') + 1);  // its own title goes
    diagnose::write_report_file(dir, "report.md", text + std::string(kSection) + table);
  }

  if (args.format == Format::kJson) {
    std::cout << out.dump(2) << '\n';
  } else if (args.format == Format::kCsv) {
    print(std::cout, table, args.format);
  } else {
    std::cout << md.str() << "report: " << (dir / "verification.{md,json}").string() << '\n';
  }
  // A mechanism that could not be fitted, or realisations that failed, are a failure of this
  // command, even when the rest was verified.
  return failed_fits.empty() && failed_runs.empty() ? kExitOk : kExitFailure;
}

}  // namespace

void add_verify_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<VerifyArgs>();
  CLI::App* cmd = app.add_subcommand(
      "verify",
      "Run on the solver what diagnose --report prepared: the fit of the named mechanism's "
      "parameter, the model with the fitted mechanism at every recorded rate (at the model's "
      "rate for size scatter and aging on a quasi-static model; one run per batch age for "
      "aging), and a diagnosis against it; prints the held-out RMSLE before and after (model, "
      "surrogate, solver) and "
      "records the new parameter set in the report (rerun to resume)");
  cmd->add_option("report", args->report, "The report folder of tetragel diagnose --report")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--mechanism", args->mechanisms,
                  "Verify only this prepared mechanism (repeatable; e.g. one of a tie): its "
                  "solver fit and campaigns; the others are listed as skipped");
  cmd->add_option("--workers,-j", args->workers, "Solver processes at once (default: one per core)")
      ->check(CLI::Range(1, 4096));
  add_format_option(*cmd, args->format);
  add_database_option(*cmd, context);
  cmd->callback([args, &context] {
    context.action = [args, &context] { return run_verify(*args, context); };
  });
}

}  // namespace tetragel::app
