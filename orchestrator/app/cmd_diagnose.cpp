// tetragel diagnose --campaign SIM [--campaign SIM2 ...] --recordings SET
//                   [--holdout rate|protocol|none] [--report DIR] [--format table|json]
// Issue 8 §3: Locate (where the campaign's ensembles and the recordings differ beyond their
// scatter, and with what pattern), then Name / Model / Show at the screening level (which candidate
// explains it on held-out recordings, its settings, the held-out RMSLE before and after by the
// surrogate). orchestrator/diagnose, docs/diagnose.md.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/campaign/campaign.h"
#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/locate_inputs.h"
#include "orchestrator/diagnose/model.h"
#include "orchestrator/diagnose/name.h"
#include "orchestrator/diagnose/report.h"
#include "solver/json/canonical.h"

namespace tetragel::app {

namespace {

struct DiagnoseArgs {
  // One model campaign per protocol, or one for all (a campaign has one protocol).
  std::vector<std::string> campaigns;
  std::string recordings, report, format = "table", holdout = "rate";
  std::vector<double> window;
  std::size_t min_run = 10;
  double alpha = 0.05;
  bool quasi_static = false;
  // The report's overlays: drawn with this interpreter unless no_plot.
  std::string python = "/usr/bin/python3";
  bool no_plot = false;
};

// The report's overlays (docs/diagnose.md, Step 4): overlays.json, drawn by the shipped
// scripts/plot_diagnosis.py into overlays.png under a temporary name that is renamed when the
// script succeeds. Files of an earlier diagnosis in the folder are removed when nothing is drawn,
// so that a figure never belongs to another report. Returns what went wrong, or "".
std::string draw_overlays(const DiagnoseArgs& args, const diagnose::LocateResult& result,
                          const diagnose::ReportContext& context, diagnose::Diagnosis& diagnosis) {
  namespace fs = std::filesystem;
  const fs::path dir = args.report;
  const fs::path data_path = dir / "overlays.json", figure = dir / "overlays.png";
  const nlohmann::json data =
      args.no_plot ? nlohmann::json() : diagnose::overlays_json(result, context, diagnosis);
  std::error_code ignored;
  if (data.is_null()) {
    fs::remove(data_path, ignored);
    fs::remove(figure, ignored);
    return "";
  }
  diagnose::write_report_file(dir, data_path.filename().string(), data.dump() + "\n");
  const fs::path script = shipped_script("plot_diagnosis.py");
  if (!fs::exists(script)) {
    fs::remove(figure, ignored);
    return "the plot script " + script.string() + " is not there";
  }
  const fs::path temp = dir / (".overlays.tmp." + std::to_string(::getpid()) + ".png");
  const int code = run_program(
      {args.python, script.string(), "--data", data_path.string(), "--out", temp.string()});
  if (code != 0 || !fs::exists(temp)) {
    fs::remove(temp, ignored);
    fs::remove(figure, ignored);
    return args.python + " " + script.string() + " exited with status " + std::to_string(code) +
           (code == 127 ? " (the interpreter cannot be run; give --python or --no-plot)" : "");
  }
  fs::rename(temp, figure);
  diagnosis.overlays_figure = figure.filename().string();
  return "";
}

diagnose::Holdout holdout_from(const std::string& text) {
  if (text == "protocol") return diagnose::Holdout::kProtocol;
  if (text == "none") return diagnose::Holdout::kNone;
  return diagnose::Holdout::kRate;
}

// Name and Model on the groups of one parameter set: the one with the most located entries, or
// the first when nothing is located (a campaign of several parameter sets is named one set at a
// time; the others are noted).
diagnose::Diagnosis name_and_model(const diagnose::LocateResult& located,
                                   const diagnose::LocateInputs& inputs, const DiagnoseArgs& args,
                                   const diagnose::LocateOptions& locate_options) {
  std::map<std::string, std::size_t> count;
  for (const diagnose::Located& l : located.located) ++count[l.param_set_id];
  std::string chosen = inputs.name_groups.empty() ? "" : inputs.name_groups.front().param_set_id;
  std::size_t most = 0;
  for (const auto& [id, n] : count) {
    if (n > most) {
      chosen = id;
      most = n;
    }
  }
  diagnose::Diagnosis d;
  d.param_set_id = chosen;
  // The models of several batch ages (the verification of aging: one parameter set per age,
  // each group holding its batch's recordings) are one model: named together.
  const auto aged = [&](const std::string& id) {
    return std::any_of(inputs.name_groups.begin(), inputs.name_groups.end(),
                       [&](const diagnose::NameGroup& g) {
                         return g.param_set_id == id && g.model_age_days.has_value();
                       });
  };
  const bool by_age = aged(chosen);
  std::vector<diagnose::NameGroup> groups;
  std::set<std::string> sets, named_sets;
  for (const diagnose::NameGroup& g : inputs.name_groups) {
    sets.insert(g.param_set_id);
    if (g.param_set_id == chosen || (by_age && g.model_age_days)) {
      groups.push_back(g);
      named_sets.insert(g.param_set_id);
    }
  }
  if (named_sets.size() > 1) {
    d.notes.push_back("the " + std::to_string(named_sets.size()) +
                      " parameter sets of the model at its batches' ages are named together, "
                      "each with the recordings of its age");
  }
  if (sets.size() > named_sets.size()) {
    d.notes.push_back("the campaign has " + std::to_string(sets.size()) +
                      " parameter sets; named: " + chosen +
                      (most > 0 ? " (the most located entries)" : " (the first)"));
  }
  diagnose::NameOptions options;
  options.holdout = holdout_from(args.holdout);
  options.grid.start = locate_options.grid_start;
  options.grid.step = locate_options.grid_step;
  options.window_lo = locate_options.window_lo;
  options.window_hi = locate_options.window_hi;
  d.name = diagnose::name_mechanism(groups, options);
  if (const auto unscored = diagnose::unscored_residual_strain(located))
    d.notes.push_back(*unscored);
  d.model = diagnose::model_settings(d.name, diagnose::model_inputs(groups));
  return d;
}

// The mechanism's member the solver fit calibrates, with its bounds, scale and training rates:
// - the Maxwell element's stiffness ratio over its prior (the surrogate's bead-level amplitude
//   maps to it only roughly, docs/diagnose.md), at one rate: with τ as the surrogate set it, the
//   ratio sets the level of the stiffening, which one rate measures;
// - the permeability from 100 x below the surrogate's to 3 x above, in log10, at two rates. The
//   surrogate's k takes the bead's radius as the drainage length; on coarse DEM beads the fluid
//   drains over a few sphere spacings, and the k that reproduced the paper's rate stiffening on
//   the solver was 33 x lower (docs/diagnosis-proof.md, "The paper's reconstruction"). k sets
//   where the stiffening saturates, which one rate cannot tell from a level: fitted at one rate
//   the paper's k went to the lower bound.
struct CalibratedMember {
  std::string name;
  nlohmann::json bounds;
  bool log_scale = false;
  std::size_t training_rates = 1;
};
std::optional<CalibratedMember> calibrated_member(const nlohmann::json& run_fragment) {
  const nlohmann::json& mechanisms = run_fragment.at("mechanisms");
  if (mechanisms.contains("maxwell"))
    return CalibratedMember{"maxwell.stiffness_ratio", nlohmann::json{0.1, 10.0}, false, 1};
  if (mechanisms.contains("drainage")) {
    const double k = mechanisms.at("drainage").at("permeability_m2").get<double>();
    return CalibratedMember{"drainage.permeability_m2", nlohmann::json{k / 100.0, 3.0 * k}, true,
                            2};
  }
  return std::nullopt;
}

// The solver fit's training rates among the compared monotonic ones (increasing): the lower
// middle, and for a two-rate fit the lowest too (when it is another rate). The faster rates stay
// held out.
std::vector<double> training_rates(const std::vector<double>& monotonic, std::size_t wanted) {
  const std::size_t middle = (monotonic.size() - 1) / 2;
  if (wanted < 2 || middle == 0) return {monotonic[middle]};
  return {monotonic.front(), monotonic[middle]};
}

// What the solver fit of a named mechanism needs to know about the model campaigns: each one's
// bead size and the recorded monotonic rates the diagnosis compared.
struct FitContext {
  std::map<std::int64_t, double> bead_size_mm;  // by campaign id; absent: unknown
  std::vector<double> monotonic_rates_mm_s;     // increasing
};

// The calibration campaign of the solver fit: the first monotonic model's run with the
// mechanism on, its calibrated member searched on the solver (calibrated_member) against the
// recordings at its training rates (training_rates), of that model's bead size when the
// recordings hold several, with the model's first 8 seeds (paired with the model bead by bead).
// Null when the mechanism has no calibrated member.
nlohmann::json calibration_campaign(const diagnose::ModelSetting& m,
                                    const store::CampaignInfo& model, const DiagnoseArgs& args,
                                    const FitContext& fit) {
  const auto member = calibrated_member(m.run_fragment);
  const nlohmann::json& def = model.record.definition;
  if (!member || fit.monotonic_rates_mm_s.empty() || !def.contains("run")) return nullptr;
  const std::vector<double> rates =
      training_rates(fit.monotonic_rates_mm_s, member->training_rates);
  // The run's own rate is the lower middle (a target at several rates runs at each of them).
  const double rate = rates.back();
  nlohmann::json run = def.at("run");
  run.merge_patch(m.run_fragment);
  run["protocol"]["rate_mm_s"] = rate;
  nlohmann::json target = {{"recordings", args.recordings}};
  if (rates.size() > 1) {
    target["rates_mm_s"] = rates;
  } else {
    target["rate_mm_s"] = rate;
  }
  if (const auto size = fit.bead_size_mm.find(model.id); size != fit.bead_size_mm.end()) {
    // When the models have other sizes: the recordings within 10 % of this one, and nearer to
    // it than to any other model size (in ln d).
    double half_width = std::log(1.1);
    bool other_sizes = false;
    for (const auto& [id, other] : fit.bead_size_mm) {
      if (id == model.id || diagnose::same_bead_size(other, size->second)) continue;
      other_sizes = true;
      half_width = std::min(half_width, 0.5 * std::abs(std::log(other / size->second)));
    }
    if (other_sizes)
      target["diameter_mm"] = {size->second * std::exp(-half_width),
                               size->second * std::exp(half_width)};
  }
  // The model's own beads (its first 8 seeds): the fit is paired with the model. The stored
  // definition is the resolved one, so this loads (a CampaignError goes to the caller).
  const campaign::Campaign resolved =
      campaign::load_campaign(json::parse_document(def.dump(), model.record.name), args.report);
  nlohmann::json seeds = nlohmann::json::array();
  for (std::size_t i = 0; i < resolved.seeds.size() && i < 8; ++i)
    seeds.push_back(resolved.seeds[i]);
  std::string name =
      model.record.name + "-calibrate-" + diagnose::to_string(m.mechanism) + "-" + args.recordings;
  if (name.size() > 100) name.resize(100);
  nlohmann::json c = {
      {"name", name},
      {"kind", "calibration"},
      {"description", "tetragel diagnose: the solver fit of " + diagnose::to_string(m.mechanism) +
                          "'s " + member->name + " against recording set '" + args.recordings +
                          "' at " + rates_words(rates) + " mm/s, on campaign '" +
                          model.record.name + "''s run"},
      {"run", run},
      {"seeds", {{"list", seeds}}},
      {"calibration",
       {{"parameters", {{member->name, member->bounds}}},
        {"target", target},
        // The strain window of the before/after table (Show), in its unit-free form.
        {"objective", {{"form", "relative"}, {"window", {0.10, 0.50}}}},
        {"screening", "none"},
        {"initial_points", 3},
        {"batch_size", 2},
        {"min_iterations", 2},
        {"max_iterations", 3},
        {"seed", 1}}}};
  if (member->log_scale) c["calibration"]["log_scale"] = nlohmann::json::array({member->name});
  if (def.contains("failure_policy")) c["failure_policy"] = def.at("failure_policy");
  // A model over bead sizes is fitted over the same sizes.
  if (def.contains("diameter_ratio_distribution"))
    c["diameter_ratio_distribution"] = def.at("diameter_ratio_distribution");
  // The Biot fluid's explicit update is stable below a diffusion number ∝ k x time_scale x dt
  // (docs/mechanisms.md §2): at the slowest training rate the upper part of a permeability range
  // can exceed it. Two halvings of the protocol's step cover 4 x beyond it; the jobs that stay
  // stable do not pay for them.
  if (member->name == "drainage.permeability_m2") {
    nlohmann::json& policy = c["failure_policy"];
    policy["unstable_step_halvings"] = std::max(2, policy.value("unstable_step_halvings", 0));
  }
  if (args.quasi_static && def.at("run").contains("protocol") &&
      def.at("run").at("protocol").contains("rate_mm_s"))
    c["simulated_rate_mm_s"] = def.at("run").at("protocol").at("rate_mm_s");
  return c;
}

// Size scatter's verification: the model's bead drawn from the recordings' diameter
// distribution (the campaign's diameter_ratio_distribution), mapped onto the model's
// diameter_ratio by the model bead's measured size. Null with `why` when the model cannot.
nlohmann::json diameter_distribution_for(const diagnose::ModelSetting& m,
                                         const store::CampaignInfo& model, std::size_t models,
                                         const FitContext& fit, std::string& why) {
  const nlohmann::json& run = model.record.definition.at("run");
  if (models > 1) {
    why =
        "the model has several bead sizes (one campaign each): the recordings' diameters are "
        "not one distribution";
    return nullptr;
  }
  if (run.value("preset", std::string()) != "small") {
    why = "the model's preset " + run.value("preset", nlohmann::json()).dump() +
          " has no bead-size setting (run.diameter_ratio is the small preset's)";
    return nullptr;
  }
  const auto size = fit.bead_size_mm.find(model.id);
  const double mean_mm = m.settings.value("diameter_mean_mm", 0.0);
  const double sd_mm = m.settings.value("diameter_sd_mm", 0.0);
  if (size == fit.bead_size_mm.end() || !(size->second > 0.0) || !(mean_mm > 0.0) ||
      !(sd_mm > 0.0)) {
    why = "the model bead's size or the recordings' diameter mean and sd are not known";
    return nullptr;
  }
  // The ratio per millimetre of the model's bead: its diameter_ratio over its measured size.
  const nlohmann::json& def = model.record.definition;
  const double ratio = def.contains("diameter_ratio_distribution")
                           ? def.at("diameter_ratio_distribution").at("mean").get<double>()
                           : run.value("diameter_ratio", 0.5);
  const double per_mm = ratio / size->second;
  const auto round4 = [](double x) { return std::round(x * 1e4) / 1e4; };
  const double mean = round4(mean_mm * per_mm), sd = round4(sd_mm * per_mm);
  // At lambda = 2 the small preset needs a ratio of 0.51 or more (schemas/run.schema.json).
  const double floor = run.value("lambda", 1.0) >= 2.0 ? 0.51 : 0.01;
  const double lo = round4(std::max(mean - 3.0 * sd, floor));
  const double hi = round4(std::min(mean + 3.0 * sd, 1.0));
  if (!(lo < mean && mean < hi) || !(sd > 0.0)) {
    why = "the recordings' diameters (mean " + std::to_string(mean_mm) + " mm) map to a ratio of " +
          std::to_string(mean) + ", outside what the small preset runs";
    return nullptr;
  }
  return {{"mean", mean}, {"sd", sd}, {"min", lo}, {"max", hi}};
}

// Steps 2-4 on the solver, prepared: for each named solver mechanism the calibration of its
// amplitude on the solver (calibration_campaign), and for each monotonic model campaign (one
// per bead size) a validation campaign, that campaign's run with the fitted mechanism
// switched on (and the cohesion scaled when the fit says the baseline is the fast limit), at
// every rate of the recording set, written to the report folder (checked by the campaign loader
// first). Running them puts the new parameter set in the database; `diagnose` with them as the
// model campaigns then compares the solver's "after" with the recordings, size by size. Size
// scatter has no fit: its validation campaign runs the model over the recordings' diameters.
nlohmann::json prepare_verification(const diagnose::Diagnosis& d,
                                    const std::vector<const store::CampaignInfo*>& models,
                                    const DiagnoseArgs& args, const Context& context,
                                    const FitContext& fit) {
  if (args.report.empty() || !d.name.possible || d.name.mechanism == diagnose::Mechanism::kNone)
    return nullptr;
  nlohmann::json campaigns = nlohmann::json::array(), commands = nlohmann::json::array();
  nlohmann::json calibrations = nlohmann::json::array();
  for (const diagnose::ModelSetting& m : d.model) {
    // Size scatter is an ensemble over the recordings' diameters, with nothing to fit.
    const bool ensemble = m.mechanism == diagnose::Mechanism::kSizeScatter;
    // Aging: one run per batch age (the solver's aging at that age), the surrogate's beta: the
    // solver's factor on every elastic constant is the surrogate's factor on the force
    // (MechanismSignature.AgingScalesTheForceAtEveryStrain), so there is nothing to fit.
    const nlohmann::json by_age = m.settings.value("run_fragments_by_age_days", nlohmann::json());
    const bool aging = by_age.is_object() && !by_age.empty();
    if (m.run_fragment.is_null() && !ensemble && !aging) continue;
    // Neither has a time constant: on a quasi-static model the model's own rate stands for
    // every recorded rate, as it did in the diagnosis (one ensemble, compared --quasi-static).
    const bool rate_independent = args.quasi_static && (ensemble || aging);
    bool rediagnose_quasi_static = false;
    const std::string mechanism = diagnose::to_string(m.mechanism);
    // The solver fit first: its best value replaces the surrogate's in the verification
    // campaigns (tetragel verify, cmd_verify.cpp).
    const std::string file_name = "calibrate-" + mechanism + ".json";
    const std::filesystem::path file = std::filesystem::path(args.report) / file_name;
    if (!ensemble && !aging) {
      try {
        if (const nlohmann::json c = calibration_campaign(m, *models.front(), args, fit);
            !c.is_null()) {
          campaign::load_campaign(json::parse_document(c.dump(2), file.string()), args.report);
          diagnose::write_report_file(args.report, file_name, c.dump(2) + "\n");
          calibrations.push_back(
              {{"mechanism", mechanism},
               {"model", models.front()->record.name},
               {"file", file.string()},
               {"name", c.at("name")},
               {"parameter", c["calibration"]["parameters"].begin().key()},
               {"rate_mm_s", c["run"]["protocol"]["rate_mm_s"]},
               {"rates_mm_s", c["calibration"]["target"].contains("rates_mm_s")
                                  ? c["calibration"]["target"]["rates_mm_s"]
                                  : nlohmann::json::array({c["run"]["protocol"]["rate_mm_s"]})}});
          commands.push_back("tetragel run " + file.string() + " --db " + context.database);
        }
      } catch (const campaign::CampaignError& e) {
        calibrations.push_back({{"mechanism", mechanism}, {"error", e.what()}});
      }
    }
    std::string rediagnose;
    // The runs to verify: one, or one per batch age (its fragment and a suffix for its names).
    std::vector<std::pair<std::string, nlohmann::json>> variants;
    if (aging) {
      for (const auto& [age, fragment] : by_age.items())
        variants.emplace_back("-" + age + "d", fragment);
    } else {
      variants.emplace_back("", m.run_fragment);
    }
    for (const store::CampaignInfo* info : models) {
      const nlohmann::json& model = info->record.definition;
      if (!model.contains("run")) continue;
      const bool at_model_rate = rate_independent && model.at("run").contains("protocol") &&
                                 model.at("run").at("protocol").contains("rate_mm_s");
      rediagnose_quasi_static = rediagnose_quasi_static || at_model_rate;
      for (const auto& [suffix, fragment] : variants) {
        std::string name =
            info->record.name + "-verify-" + mechanism + suffix + "-" + args.recordings;
        if (name.size() > 100) name.resize(100);
        nlohmann::json run = model.at("run");
        if (run.contains("protocol") && !at_model_rate) run["protocol"].erase("rate_mm_s");
        nlohmann::json sizes;
        if (ensemble) {
          std::string why;
          sizes = diameter_distribution_for(m, *info, models.size(), fit, why);
          if (sizes.is_null()) {
            campaigns.push_back(
                {{"mechanism", mechanism}, {"model", info->record.name}, {"error", why}});
            continue;
          }
          run.erase("diameter_ratio");
        }
        if (!fragment.is_null()) run.merge_patch(fragment);
        if (const auto scale = m.settings.find("cohesion_scale"); scale != m.settings.end()) {
          for (const char* h : {"h11", "h22", "h12"}) {
            auto& cohesion = run["overrides"]["cohesion"];
            if (cohesion.contains(h))
              cohesion[h] = cohesion[h].get<double>() * scale->get<double>();
          }
        }
        const std::string where =
            at_model_rate ? "at the model's own rate, which stands for every recorded rate "
                            "(quasi-static, as in the diagnosis)"
                          : "at every monotonic rate of the set";
        nlohmann::json v = {
            {"name", name},
            {"kind", at_model_rate ? "ensemble" : "validation"},
            {"description", "tetragel diagnose: the solver verification of " + mechanism +
                                " named against recording set '" + args.recordings +
                                "': campaign '" + info->record.name +
                                "''s run with the fitted mechanism switched on (report.json "
                                "model.settings), " +
                                where},
            {"run", run}};
        if (!at_model_rate) v["validation"] = {{"recordings", args.recordings}};
        if (ensemble) {
          v["description"] =
              "tetragel diagnose: the solver verification of size_scatter named "
              "against recording set '" +
              args.recordings + "': campaign '" + info->record.name +
              "''s run over the recordings' bead diameters (diameter_ratio_"
              "distribution: their mean and sd mapped by the model bead's size), " +
              where;
          v["diameter_ratio_distribution"] = sizes;
        } else if (model.contains("diameter_ratio_distribution")) {
          v["diameter_ratio_distribution"] = model.at("diameter_ratio_distribution");
        }
        if (aging) {
          v["description"] =
              "tetragel diagnose: the solver verification of aging named against "
              "recording set '" +
              args.recordings + "': campaign '" + info->record.name + "''s run at batch age " +
              suffix.substr(1, suffix.size() - 2) +
              " days (run.mechanisms.aging with the fitted beta), compared with "
              "that batch's recordings, " +
              where;
        }
        if (model.contains("seeds")) v["seeds"] = model.at("seeds");
        if (model.contains("failure_policy")) v["failure_policy"] = model.at("failure_policy");
        // The model was compared as quasi-static at its one rate: run the mechanism at that speed,
        // its time constants scaled to each real rate (rate-time similarity).
        if (args.quasi_static && !at_model_rate && model.at("run").contains("protocol") &&
            model.at("run").at("protocol").contains("rate_mm_s"))
          v["simulated_rate_mm_s"] = model.at("run").at("protocol").at("rate_mm_s");
        // The first model keeps the file name earlier reports used.
        const std::string file_name = "verify-" + mechanism + suffix +
                                      (info == models.front() ? "" : "-" + info->record.name) +
                                      ".json";
        const std::filesystem::path file = std::filesystem::path(args.report) / file_name;
        try {
          campaign::load_campaign(json::parse_document(v.dump(2), file.string()), args.report);
        } catch (const campaign::CampaignError& e) {
          campaigns.push_back(
              {{"mechanism", mechanism}, {"model", info->record.name}, {"error", e.what()}});
          continue;
        }
        diagnose::write_report_file(args.report, file_name, v.dump(2) + "\n");
        // quasi_static: one ensemble at the model's rate, compared with every recorded rate.
        campaigns.push_back({{"mechanism", mechanism},
                             {"model", info->record.name},
                             {"file", file.string()},
                             {"name", name},
                             {"quasi_static", at_model_rate}});
        commands.push_back("tetragel run " + file.string() + " --db " + context.database);
        rediagnose += " --campaign " + name;
      }
    }
    if (!rediagnose.empty()) {
      commands.push_back("tetragel diagnose" + rediagnose + " --recordings " + args.recordings +
                         (rediagnose_quasi_static ? " --quasi-static" : "") + " --report " +
                         (std::filesystem::path(args.report) / ("verified-" + mechanism)).string() +
                         " --db " + context.database);
    }
  }
  if (campaigns.empty()) return nullptr;
  return {{"status",
           "prepared, not run: a calibration of the winner's parameter on the solver and "
           "validation campaigns with the winner switched on (one per monotonic model campaign; "
           "for aging one per batch age; size scatter and aging, which have nothing to fit, as "
           "ensembles at a quasi-static model's rate) are in the report folder; `tetragel verify` "
           "(command) runs the calibration, puts its "
           "best value into the validation campaigns, runs them and diagnoses the recordings "
           "against them for the solver's RMSLE after (rmsle_after here is the surrogate's; "
           "commands are the same steps one by one, with the surrogate's values)"},
          {"command", "tetragel verify " + args.report + " --db " + context.database},
          {"calibrations", calibrations},
          {"campaigns", campaigns},
          {"commands", commands}};
}

// The inputs of several model campaigns (one per protocol) as one.
void merge_inputs(diagnose::LocateInputs& into, diagnose::LocateInputs&& from) {
  for (auto& g : from.groups) into.groups.push_back(std::move(g));
  for (auto& g : from.name_groups) into.name_groups.push_back(std::move(g));
  for (auto& p : from.phases) into.phases.push_back(std::move(p));
  for (auto& n : from.not_compared) into.not_compared.push_back(std::move(n));
}

// A recorded protocol and rate that one campaign lacks but another compares is not "in the
// recordings only"; with several campaigns each one's gather lists the others' groups so.
void drop_compared_elsewhere(diagnose::LocateInputs& inputs) {
  const auto compared = [&](const diagnose::PhaseNote& n) {
    if (n.phase != "loading" || n.note.rfind("in the recordings only", 0) != 0) return false;
    for (const diagnose::GroupInput& g : inputs.groups) {
      if (g.protocol == n.protocol && stats::same_rate(g.rate_mm_s, n.rate_mm_s)) return true;
    }
    return false;
  };
  std::vector<diagnose::PhaseNote> kept;
  std::set<std::tuple<std::string, std::string, double, std::string>> seen;
  for (diagnose::PhaseNote& n : inputs.not_compared) {
    if (compared(n)) continue;
    // The same recordings-only group, listed by every campaign: once.
    if (!seen.insert({n.protocol, n.phase, n.rate_mm_s, n.note}).second) continue;
    kept.push_back(std::move(n));
  }
  inputs.not_compared = std::move(kept);
}

// The whole diagnosis: writes the report folder when one is given, prints the report to `out`
// (table or JSON as args.format says) unless it is null, and returns report.json's document.
nlohmann::json diagnose_campaigns(const DiagnoseArgs& args, const Context& context,
                                  std::ostream* out) {
  diagnose::LocateOptions options;
  if (!args.window.empty()) {
    if (args.window.size() != 2 || !(args.window[0] < args.window[1])) {
      throw UsageError("--window takes two strains LO HI with LO < HI");
    }
    options.window_lo = args.window[0];
    options.window_hi = args.window[1];
  }
  options.min_run = args.min_run;
  options.alpha = args.alpha;
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  std::vector<store::CampaignInfo> infos;
  for (const std::string& name :
       args.campaigns.empty() ? std::vector<std::string>{""} : args.campaigns) {
    infos.push_back(resolve_campaign(store, name));
    for (std::size_t k = 0; k + 1 < infos.size(); ++k) {
      if (infos[k].id == infos.back().id)
        throw UsageError("campaign '" + infos.back().record.name + "' is given twice");
    }
  }
  const stats::StrainGrid grid;
  options.grid_start = grid.start;
  options.grid_step = grid.step;
  diagnose::LocateInputs inputs;
  FitContext fit;
  std::string names;
  try {
    diagnose::GatherOptions gather;
    gather.quasi_static = args.quasi_static;
    // Models of several bead sizes: each recording meets the model of its size.
    for (const store::CampaignInfo& info : infos) {
      for (const double d : diagnose::model_bead_sizes_mm(db, info.id, grid)) {
        gather.model_bead_sizes_mm.push_back(d);
        fit.bead_size_mm.emplace(info.id, d);
      }
      // Models of several ages (the solver's aging): each batch meets the model of its age.
      if (const auto age =
              diagnose::run_age_days(info.record.definition.value("run", nlohmann::json())))
        gather.model_ages_days.push_back(*age);
    }
    // Which campaign compares each protocol, (recorded) rate and bead size: two campaigns of one
    // protocol and size would compare the same recordings twice (two of one model), or mix two
    // models in one diagnosis (each is diagnosed on its own).
    struct Owner {
      std::string protocol;
      double rate_mm_s = 0.0, size_mm = 0.0;
      std::optional<double> age_days;
      std::string campaign;
    };
    std::vector<Owner> owners;
    for (const store::CampaignInfo& info : infos) {
      gather.own_age_days =
          diagnose::run_age_days(info.record.definition.value("run", nlohmann::json()));
      diagnose::LocateInputs one =
          diagnose::gather_inputs(db, info.id, args.recordings, grid, gather);
      for (const diagnose::GroupInput& g : one.groups) {
        const double d = g.sim_size_mm.value_or(0.0);
        for (const Owner& o : owners) {
          if (o.campaign != info.record.name && o.protocol == g.protocol &&
              stats::same_rate(o.rate_mm_s, g.rate_mm_s) &&
              diagnose::same_bead_size(o.size_mm, d) && o.age_days == g.model_age_days)
            throw UsageError("campaigns '" + o.campaign + "' and '" + info.record.name +
                             "' both compare the " + g.protocol + " recordings of one bead size" +
                             (g.model_age_days ? " and age" : "") +
                             ": give one campaign per protocol and "
                             "size, of one model (diagnose another model on its own)");
        }
        owners.push_back({g.protocol, g.rate_mm_s, d, g.model_age_days, info.record.name});
      }
      merge_inputs(inputs, std::move(one));
      names += (names.empty() ? "" : ", ") + info.record.name;
    }
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  drop_compared_elsewhere(inputs);
  if (inputs.groups.empty()) {
    throw UsageError("campaign '" + names + "' and recording set '" + args.recordings +
                     "' have no protocol and rate in common (with done realisations and analysed "
                     "recordings)");
  }
  // The verification campaigns are built on the model's monotonic runs (one per bead size),
  // or on the first campaign when none is monotonic.
  std::vector<const store::CampaignInfo*> monotonic_models;
  for (const store::CampaignInfo& info : infos) {
    const nlohmann::json& def = info.record.definition;
    if (def.contains("run") && def["run"].contains("protocol") &&
        def["run"]["protocol"].value("kind", std::string("monotonic")) == "monotonic")
      monotonic_models.push_back(&info);
  }
  if (monotonic_models.empty()) monotonic_models.push_back(&infos.front());
  const diagnose::LocateResult result = diagnose::locate(inputs.groups, inputs.phases, options);
  const diagnose::ReportContext rc{names, args.recordings, inputs.not_compared};
  // Name runs whether or not Locate found something: Locate compares rate-group means, Name also
  // sees batches and the replicates' scatter.
  diagnose::Diagnosis diagnosis = name_and_model(result, inputs, args, options);
  for (const diagnose::GroupInput& g : inputs.groups) {
    if (g.protocol != "monotonic") continue;
    if (std::none_of(fit.monotonic_rates_mm_s.begin(), fit.monotonic_rates_mm_s.end(),
                     [&](double r) { return stats::same_rate(r, g.rate_mm_s); }))
      fit.monotonic_rates_mm_s.push_back(g.rate_mm_s);
  }
  std::sort(fit.monotonic_rates_mm_s.begin(), fit.monotonic_rates_mm_s.end());
  diagnosis.verification = prepare_verification(diagnosis, monotonic_models, args, context, fit);
  std::string plot_error;
  if (!args.report.empty()) {
    plot_error = draw_overlays(args, result, rc, diagnosis);
    diagnose::write_report(args.report, result, rc, &diagnosis);
  }
  nlohmann::json document = diagnose::report_json(result, rc, &diagnosis);
  if (out != nullptr) {
    if (args.format == "json") {
      *out << document.dump(2) << '\n';
    } else {
      *out << diagnose::report_text(result, rc, &diagnosis);
      if (!args.report.empty()) {
        *out << "report: " << args.report << "/report.{md,json}"
             << (diagnosis.overlays_figure.empty() ? "" : ", overlays.png") << '\n';
      }
    }
  }
  // The figure is part of the report: its failure fails the command, after the rest is written.
  if (!plot_error.empty()) {
    throw std::runtime_error("overlays.png was not drawn: " + plot_error + "; report.json, " +
                             "report.md and overlays.json are written in " + args.report);
  }
  return document;
}

int run_diagnose(const DiagnoseArgs& args, const Context& context) {
  diagnose_campaigns(args, context, &std::cout);
  return kExitOk;
}

}  // namespace

nlohmann::json diagnose_into_report(const std::vector<std::string>& campaigns,
                                    const std::string& recordings,
                                    const std::filesystem::path& report, const Context& context,
                                    bool quasi_static) {
  DiagnoseArgs args;
  args.quasi_static = quasi_static;
  args.campaigns = campaigns;
  args.recordings = recordings;
  args.report = report.string();
  return diagnose_campaigns(args, context, nullptr);
}

void add_diagnose_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<DiagnoseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "diagnose",
      "Locate where a campaign's ensembles and a recording set differ beyond their scatter (per "
      "protocol, phase, rate and strain window) and the pattern across rates; then name the "
      "missing physics from a registry of candidates scored on held-out recordings, give its "
      "settings and the held-out RMSLE before and after (screening level: surrogates, no solver "
      "run)");
  cmd->add_option("--campaign", args->campaigns,
                  "Model campaign (optional with one campaign in the store); repeat it for one "
                  "campaign per protocol (monotonic, cyclic, relaxation) of the same model")
      ->take_all();
  cmd->add_option("--recordings", args->recordings, "Recording set to compare with")->required();
  cmd->add_option("--report", args->report,
                  "Folder for report.json, report.md and the held-out cells' overlays "
                  "(overlays.png, drawn from overlays.json by scripts/plot_diagnosis.py)");
  cmd->add_option("--python", args->python,
                  "Python with matplotlib for the overlays (default /usr/bin/python3)");
  cmd->add_flag("--no-plot", args->no_plot, "Write the report without the overlays figure");
  cmd->add_option("--format", args->format, "table (default) or json")
      ->check(CLI::IsMember({"table", "json"}));
  cmd->add_option("--window", args->window, "Strain range compared, LO HI (default 0.02 0.60)")
      ->expected(2);
  cmd->add_option("--min-run", args->min_run,
                  "Consecutive significant grid points that make a window (default 10)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--alpha", args->alpha, "Family-wise error rate (default 0.05)")
      ->check(CLI::Range(1e-9, 0.5));
  cmd->add_option("--holdout", args->holdout,
                  "What Name holds out to score the candidates: rate (leave-one-rate-out, "
                  "default), protocol (leave-one-protocol-out) or none (in sample)")
      ->check(CLI::IsMember({"rate", "protocol", "none"}));
  cmd->add_flag("--quasi-static", args->quasi_static,
                "The model is rate-independent (verify it: docs/bead.md): the campaign's one "
                "simulated rate per protocol stands for every recorded rate (loading and unloading "
                "branches as they are, holds stretched to the recordings' clock)");
  add_database_option(*cmd, context);
  cmd->callback([args, &context] {
    context.action = [args, &context] { return run_diagnose(*args, context); };
  });
}

}  // namespace tetragel::app
