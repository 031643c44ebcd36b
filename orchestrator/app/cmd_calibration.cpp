// tetragel query calibration | validation    a calibration's state and result; the paper's
//                                            Table 3b for a validation (or any campaign against
//                                            a recording set)
// and the data behind `tetragel plot --kind calibration | validation`.
#include <spdlog/fmt/fmt.h>

#include <iostream>
#include <memory>

#include "orchestrator/app/campaign_cli.h"
#include "orchestrator/calibrate/driver.h"
#include "orchestrator/calibrate/objective.h"
#include "orchestrator/campaign/campaign.h"
#include "orchestrator/stats/aggregate.h"
#include "solver/json/canonical.h"

namespace tetragel::app {

namespace {

using Json = nlohmann::json;

Json curve_json(const calibrate::Curve& c) {
  Json out = Json::array();
  for (const auto& f : c.force_n) out.push_back(f ? Json(*f) : Json(nullptr));
  return out;
}

Json strains_json(const stats::StrainGrid& grid) {
  Json out = Json::array();
  for (std::size_t i = 0; i < grid.points; ++i) out.push_back(grid.strain(i));
  return out;
}

campaign::Campaign campaign_of(const store::CampaignInfo& info) {
  // The stored definition is the resolved document; re-reading it gives the Campaign.
  json::Document document;
  document.source = info.record.source.empty() ? info.record.name : info.record.source;
  document.value = info.record.definition;
  return campaign::load_campaign(document, std::filesystem::path(info.record.source).parent_path());
}

struct QueryArgs {
  std::string campaign;
  std::string recordings;
  Format format = Format::kTable;
};

}  // namespace

Json calibration_document(store::Database& db, const store::CampaignInfo& info) {
  if (info.record.kind != "calibration") {
    throw UsageError("campaign '" + info.record.name + "' is a " + info.record.kind +
                     ", not a calibration");
  }
  const campaign::Campaign c = campaign_of(info);
  const calibrate::CalibrationReport r = calibrate::read_calibration(db, info.id);
  const stats::StrainGrid grid;
  Json points = Json::array();
  for (const auto& p : r.points) {
    points.push_back({{"position", p.position},
                      {"stage", p.stage},
                      {"iteration", p.iteration},
                      {"parameters", p.parameters},
                      {"status", p.status},
                      {"objective", p.objective ? Json(*p.objective) : Json(nullptr)},
                      {"done", p.n_done},
                      {"failed", p.n_failed},
                      {"param_set_id", p.param_set_id}});
  }
  Json iterations = Json::array();
  for (std::size_t t = 0; t < r.iteration_best.size(); ++t) {
    iterations.push_back(
        {{"iteration", t + 1},
         {"best", r.iteration_best[t] ? Json(*r.iteration_best[t]) : Json(nullptr)},
         {"best_so_far", r.best_so_far[t] ? Json(*r.best_so_far[t]) : Json(nullptr)}});
  }
  Json doc = {{"campaign", info.record.name},
              {"table", "calibration"},
              {"stage", r.stage},
              {"finished", r.finished()},
              {"objective", c.kind_settings.at("objective")},
              {"target", c.kind_settings.at("target")},
              {"active", r.active},
              {"fixed", r.fixed},
              {"iterations", iterations},
              {"last_delta", r.last_delta ? Json(*r.last_delta) : Json(nullptr)},
              {"points", points},
              {"anova", r.anova ? Json(*r.anova) : Json(nullptr)},
              {"strain", strains_json(grid)}};
  // The target at each rate the points ran at (a one-rate or exponential target stands for the
  // campaign's rate); target_curve and best_curve are the first rate's.
  std::vector<calibrate::RateCurve> targets;
  try {
    targets = calibrate::target_curves(db, c.kind_settings.at("target"), grid);
    if (targets.size() == 1) targets.front().rate_mm_s = c.rates_mm_s.front();
  } catch (const std::invalid_argument& e) {
    doc["target_error"] = e.what();
  }
  doc["rates_mm_s"] = c.rates_mm_s;
  doc["target_curve"] = targets.empty() ? Json(nullptr) : curve_json(targets.front().curve);
  doc["target_curves"] = Json::array();
  for (const calibrate::RateCurve& t : targets) {
    doc["target_curves"].push_back({{"rate_mm_s", t.rate_mm_s}, {"force", curve_json(t.curve)}});
  }
  if (r.best) {
    const auto& b = r.points[*r.best];
    const Json best_run = campaign::run_with_point(c.run, b.parameters);
    doc["best"] = {{"position", b.position},
                   {"iteration", b.iteration},
                   {"parameters", b.parameters},
                   {"overrides", best_run.at("overrides")},
                   {"objective", *b.objective}};
    if (best_run.contains("mechanisms")) doc["best"]["mechanisms"] = best_run.at("mechanisms");
    stats::aggregate_campaign(db, info.id, grid);
    const Json& objective = c.kind_settings.at("objective");
    const recordings::StrainWindow window{objective.at("window").at(0).get<double>(),
                                          objective.at("window").at(1).get<double>()};
    doc["best_curves"] = Json::array();
    for (const double rate : c.rates_mm_s) {
      const stats::GroupKey key{b.param_set_id, rate,
                                c.run.at("protocol").at("kind").get<std::string>()};
      const auto curve = calibrate::simulated_mean_curve(db, info.id, key, grid);
      if (!curve) continue;
      if (!doc.contains("best_curve")) doc["best_curve"] = curve_json(*curve);
      Json entry = {{"rate_mm_s", rate}, {"force", curve_json(*curve)}};
      // The point's RMSLE at this rate (its objective is their root mean square).
      for (const calibrate::RateCurve& t : targets) {
        if (!stats::same_rate(t.rate_mm_s, rate)) continue;
        const calibrate::Comparison cmp = calibrate::compare(*curve, t.curve, grid, window);
        const auto& value =
            objective.at("form") == "relative" ? cmp.rmsle_relative : cmp.rmsle_log1p;
        entry["rmsle"] = value ? Json(*value) : Json(nullptr);
      }
      doc["best_curves"].push_back(std::move(entry));
    }
  } else {
    doc["best"] = nullptr;
  }
  const auto identified = calibrate::identify(r, c);
  doc["identifiability"] = identified ? Json(*identified) : Json(nullptr);
  return doc;
}

Json validation_document(store::Database& db, const store::CampaignInfo& info,
                         const std::string& recordings_override) {
  std::string set = recordings_override;
  recordings::StrainWindow window{0.10, 0.50};
  if (info.record.kind == "validation") {
    const Json& v = info.record.definition.at("validation");
    if (set.empty()) set = v.at("recordings").get<std::string>();
    window = {v.at("window").at(0).get<double>(), v.at("window").at(1).get<double>()};
  }
  if (set.empty()) {
    throw UsageError("campaign '" + info.record.name + "' is a " + info.record.kind +
                     ": name the recording set to compare with (--recordings SET)");
  }
  const stats::StrainGrid grid;
  stats::aggregate_campaign(db, info.id, grid);
  const std::vector<calibrate::RateCurve> recorded =
      calibrate::recording_mean_curves(db, set, grid);
  Json rows = Json::array();
  for (const stats::StoredGroup& g : stats::stored_groups(db, info.id)) {
    if (g.key.protocol != "monotonic") continue;
    Json row = {{"rate_mm_s", g.key.rate_mm_s},
                {"param_set_id", g.key.param_set_id},
                {"realisations", g.n_done},
                {"failed", g.n_failed},
                {"partial", g.partial}};
    const auto sim = calibrate::simulated_mean_curve(db, info.id, g.key, grid);
    const calibrate::Curve* rec = calibrate::curve_at(recorded, g.key.rate_mm_s);
    if (sim) row["simulated_curve"] = curve_json(*sim);
    if (rec) row["recorded_curve"] = curve_json(*rec);
    if (sim && rec) {
      const calibrate::Comparison cmp = calibrate::compare(*sim, *rec, grid, window);
      auto opt = [](const std::optional<double>& x) { return x ? Json(*x) : Json(nullptr); };
      row["rmsle_log1p"] = opt(cmp.rmsle_log1p);
      row["rmsle_relative"] = opt(cmp.rmsle_relative);
      row["points"] = cmp.points;
      row["worst_strain"] = opt(cmp.worst_strain);
      row["worst_ratio"] = opt(cmp.worst_ratio);
    } else {
      row["note"] =
          !rec ? "no monotonic recordings at this rate in '" + set + "'" : "no done realisation";
    }
    rows.push_back(std::move(row));
  }
  return {{"campaign", info.record.name},     {"table", "validation"},        {"recordings", set},
          {"window", {window.lo, window.hi}}, {"strain", strains_json(grid)}, {"rows", rows}};
}

campaign::Campaign resolve_with_database(store::Database& db, const campaign::Campaign& loaded) {
  campaign::Campaign c = loaded;
  try {
    if (c.kind == campaign::Kind::kValidation) {
      const std::string set = c.kind_settings.at("recordings").get<std::string>();
      campaign::resolve_validation_rates(c, calibrate::recording_rates(db, set));
    }
    if (c.kind == campaign::Kind::kCalibration) {
      calibrate::target_curves(db, c.kind_settings.at("target"), stats::StrainGrid{});
    }
  } catch (const campaign::CampaignError& e) {
    throw UsageError(std::string("invalid campaign, nothing was submitted:\n") + e.what());
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("invalid campaign, nothing was submitted:\n") + c.source + ": " +
                     (c.kind == campaign::Kind::kCalibration ? "/calibration/target"
                                                             : "/validation/recordings") +
                     ": " + e.what());
  }
  return c;
}

std::optional<int> run_if_calibration(store::Database& db, const std::string& name,
                                      exec::Executor& executor, const exec::RunOptions& options,
                                      spdlog::logger& log, Format format, bool quiet) {
  store::JobStore store(db);
  const store::CampaignInfo info = resolve_campaign(store, name);
  if (info.record.kind != "calibration") return std::nullopt;
  const campaign::Campaign c = resolve_with_database(db, campaign_of(info));
  const calibrate::CalibrationSummary s = calibrate::run_calibration(db, c, executor, options, log);
  const calibrate::CalibrationReport& r = s.report;
  std::size_t failed = 0;
  for (const auto& p : r.points) failed += p.status == "failed";
  if (format == Format::kJson) {
    Json out = {{"campaign", name},          {"stage", r.stage},
                {"finished", r.finished()},  {"interrupted", s.interrupted},
                {"points", r.points.size()}, {"failed_points", failed},
                {"batches_run", s.batches},  {"iterations", r.iteration_best.size()}};
    if (r.best) {
      out["best"] = {{"parameters", r.points[*r.best].parameters},
                     {"objective", *r.points[*r.best].objective}};
    }
    std::cout << out.dump(2) << '\n';
  } else if (!quiet) {
    std::cout << "calibration '" << name << "': " << r.stage << ", " << r.points.size()
              << " points (" << failed << " failed), " << r.iteration_best.size()
              << " optimisation iterations";
    if (r.best) {
      std::cout << "; best objective " << *r.points[*r.best].objective << " at "
                << r.points[*r.best].parameters.dump();
    }
    std::cout << "\n(tetragel query calibration --campaign " << name << " for the details)\n";
  }
  if (s.last_run.signal != 0) return 128 + s.last_run.signal;
  if (s.interrupted) return kExitFailure;
  return r.finished() ? kExitOk : kExitFailure;
}

namespace {

Cell num(const Json& j, Format format) {
  if (j.is_null()) return std::monostate{};
  return number(j.get<double>(), format);
}

int run_calibration_query(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  const store::CampaignInfo info = resolve_campaign(store, args.campaign);
  const Json doc = calibration_document(db, info);
  if (args.format == Format::kJson) {
    Json out = doc;
    out.erase("strain");
    out.erase("target_curve");
    out.erase("best_curve");
    std::cout << out.dump(2) << '\n';
    return kExitOk;
  }
  std::vector<std::string> names;
  if (!doc.at("points").empty()) {
    for (const auto& item : doc.at("points").at(0).at("parameters").items()) {
      names.push_back(item.key());
    }
  }
  Table points;
  for (const char* c : {"position", "stage", "iteration", "status", "objective"}) {
    points.columns.push_back({c});
  }
  for (const auto& n : names) points.columns.push_back({n});
  for (const Json& p : doc.at("points")) {
    std::vector<Cell> row =
        row_of(p.at("position").get<std::int64_t>(), p.at("stage").get<std::string>(),
               p.at("iteration").get<std::int64_t>(), p.at("status").get<std::string>(),
               num(p.at("objective"), args.format));
    for (const auto& n : names) row.push_back(num(p.at("parameters").at(n), args.format));
    points.rows.push_back(std::move(row));
  }
  if (args.format == Format::kCsv) {
    print(std::cout, points, args.format);
    return kExitOk;
  }
  std::cout << "calibration '" << info.record.name << "': " << doc.at("stage").get<std::string>()
            << ", " << doc.at("points").size() << " points\n";
  if (!doc.at("active").empty()) {
    std::cout << "parameters calibrated: " << doc.at("active").dump()
              << "; fixed at mid-range: " << doc.at("fixed").dump() << '\n';
  }
  if (!doc.at("best").is_null()) {
    std::cout << "best: objective " << doc.at("best").at("objective").get<double>() << " (point "
              << doc.at("best").at("position") << ", iteration " << doc.at("best").at("iteration")
              << "): " << doc.at("best").at("parameters").dump() << '\n';
    if (doc.at("rates_mm_s").size() > 1 && doc.contains("best_curves")) {
      // The objective is the root mean square of these.
      std::cout << "best per rate (RMSLE, " << doc.at("objective").at("form").get<std::string>()
                << "):";
      for (const Json& b : doc.at("best_curves")) {
        std::cout << ' ' << json::canonical_dump(b.at("rate_mm_s")) << " mm/s "
                  << (b.contains("rmsle") && !b.at("rmsle").is_null()
                          ? fmt::format("{:.4g}", b.at("rmsle").get<double>())
                          : std::string("-"));
      }
      std::cout << '\n';
    }
  }
  if (!doc.at("iterations").empty()) {
    Table conv{{{"iteration"}, {"best_of_iteration"}, {"best_so_far"}}, {}};
    for (const Json& it : doc.at("iterations")) {
      conv.rows.push_back(row_of(it.at("iteration").get<std::int64_t>(),
                                 num(it.at("best"), args.format),
                                 num(it.at("best_so_far"), args.format)));
    }
    std::cout << "\nconvergence (Eq. 8";
    if (!doc.at("last_delta").is_null()) std::cout << ", last Delta_t " << doc.at("last_delta");
    std::cout << "):\n";
    print(std::cout, conv, args.format);
  }
  if (!doc.at("identifiability").is_null()) {
    const Json& id = doc.at("identifiability");
    Table t{{{"parameter"},
             {"best"},
             {"gp_minimum"},
             {"indistinguishable_from"},
             {"to"},
             {"identified"}},
            {}};
    for (const Json& p : id.at("parameters")) {
      t.rows.push_back(row_of(
          p.at("name").get<std::string>(), num(p.at("best"), args.format),
          num(p.at("model_best"), args.format), num(p.at("interval").at(0), args.format),
          num(p.at("interval").at(1), args.format), p.at("identified").get<bool>() ? "yes" : "no"));
    }
    std::cout << "\nidentifiability (GP over " << id.at("evaluations")
              << " evaluations; objective noise sd " << id.at("noise_sd").get<double>()
              << "; gp_minimum: where the GP's mean is lowest, "
              << id.at("model_minimum").get<double>()
              << "; parameters the evaluations cannot tell from the best, docs/calibration.md):\n";
    print(std::cout, t, args.format);
  }
  if (!doc.at("anova").is_null()) {
    std::cout << "\nANOVA (full factorial):\n"
              << calibrate::format_table(doc.at("anova").get<calibrate::AnovaTable>());
  }
  std::cout << "\npoints:\n";
  print(std::cout, points, args.format);
  return kExitOk;
}

int run_validation_query(const QueryArgs& args, const Context& context) {
  store::Database db = open_existing_database(context);
  store::JobStore store(db);
  const store::CampaignInfo info = resolve_campaign(store, args.campaign);
  const Json doc = validation_document(db, info, args.recordings);
  Table t{{{"rate_mm_s"},
           {"param_set_id"},
           {"realisations"},
           {"rmsle_log1p"},
           {"rmsle_relative"},
           {"worst_strain"},
           {"sim_over_rec_there"},
           {"note"}},
          {}};
  for (const Json& r : doc.at("rows")) {
    auto get = [&](const char* k) { return r.contains(k) ? r.at(k) : Json(nullptr); };
    // A calibration's points differ only by their parameter set: the table shows its id's first
    // 12 characters (as `status` does), the JSON the whole id, for joins with `query calibration`.
    const std::string set_id = r.at("param_set_id").get<std::string>();
    t.rows.push_back(
        row_of(number(r.at("rate_mm_s").get<double>(), args.format),
               args.format == Format::kTable ? short_id(set_id) : set_id,
               r.at("realisations").get<std::int64_t>(), num(get("rmsle_log1p"), args.format),
               num(get("rmsle_relative"), args.format), num(get("worst_strain"), args.format),
               num(get("worst_ratio"), args.format), r.value("note", std::string())));
  }
  if (args.format == Format::kTable) {
    std::cout << "campaign '" << info.record.name << "' against recordings '"
              << doc.at("recordings").get<std::string>() << "', RMSLE over strain "
              << doc.at("window").at(0) << "-" << doc.at("window").at(1)
              << " (log1p: the paper's Table 3b form; relative: RMS of ln(F_sim/F_rec))\n";
  }
  print(std::cout, t, args.format,
        Json{{"campaign", info.record.name},
             {"table", "validation"},
             {"recordings", doc.at("recordings")},
             {"window", doc.at("window")}});
  return kExitOk;
}

}  // namespace

void add_calibration_queries(CLI::App& query, Context& context) {
  auto calibration = std::make_shared<QueryArgs>();
  CLI::App* c = query.add_subcommand(
      "calibration",
      "A calibration campaign: stage, best parameters and objective, convergence per iteration "
      "(Eq. 8), the ANOVA table of the full factorial, every point");
  c->add_option("--campaign", calibration->campaign, "Campaign name");
  add_format_option(*c, calibration->format);
  add_database_option(*c, context);
  c->callback([calibration, &context] {
    context.action = [calibration, &context] {
      return run_calibration_query(*calibration, context);
    };
  });

  auto validation = std::make_shared<QueryArgs>();
  CLI::App* v = query.add_subcommand(
      "validation",
      "RMSLE per rate and parameter set (a calibration's points are rows of their own) between a "
      "campaign's mean curves and a recording set's replicate means (the paper's Table 3b), and "
      "where in strain they differ most");
  v->add_option("--campaign", validation->campaign, "Campaign name");
  v->add_option("--recordings", validation->recordings,
                "Recording set (default: the validation campaign's own)");
  add_format_option(*v, validation->format);
  add_database_option(*v, context);
  v->callback([validation, &context] {
    context.action = [validation, &context] { return run_validation_query(*validation, context); };
  });
}

}  // namespace tetragel::app
