#include "orchestrator/calibrate/driver.h"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "orchestrator/calibrate/bayes_opt.h"
#include "orchestrator/calibrate/objective.h"
#include "orchestrator/stats/aggregate.h"
#include "orchestrator/stats/statistics.h"
#include "orchestrator/store/jobs.h"
#include "solver/json/canonical.h"
#include "solver/version.h"

namespace tetragel::calibrate {

namespace {

using Json = nlohmann::json;

constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

struct Setup {
  const campaign::Campaign& campaign;
  std::int64_t campaign_id = 0;
  std::vector<Parameter> parameters;  // natural units, as the campaign gives them
  std::vector<Parameter> search;      // search_space(parameters): what the designs work in
  const Json& settings;
  stats::StrainGrid grid;
  // One target curve per rate the points run at (target_curves, each at one of the campaign's
  // rates): a point's objective is the root mean square of its per-rate RMSLEs.
  std::vector<RateCurve> targets;
  recordings::StrainWindow window;
  bool relative = false;
  std::string protocol;
};

std::vector<CalibrationPoint> load_points(store::Database& db, std::int64_t campaign_id) {
  store::Statement q = db.prepare(
      "SELECT position, stage, iteration, parameters_json, param_set_id, status, objective, "
      "coalesce(n_done, 0), coalesce(n_failed, 0) FROM calibration_points "
      "WHERE campaign_id = ?1 ORDER BY position");
  q.bind(1, campaign_id);
  std::vector<CalibrationPoint> points;
  while (q.step()) {
    CalibrationPoint p;
    p.position = static_cast<std::size_t>(q.column_int64(0));
    p.stage = q.column_text(1);
    p.iteration = static_cast<int>(q.column_int64(2));
    p.parameters = Json::parse(q.column_text(3));
    p.param_set_id = q.column_text(4);
    p.status = q.column_text(5);
    p.objective = q.column_optional_double(6);
    p.n_done = static_cast<std::size_t>(q.column_int64(7));
    p.n_failed = static_cast<std::size_t>(q.column_int64(8));
    points.push_back(std::move(p));
  }
  return points;
}

// The jobs of every point, in point order (the campaign's membership is rewritten to this list:
// it only ever grows).
std::vector<store::NewJob> jobs_of(const campaign::Campaign& campaign,
                                   const std::vector<CalibrationPoint>& points) {
  std::vector<store::NewJob> jobs;
  for (const CalibrationPoint& p : points) {
    for (const campaign::JobSpec& spec : campaign::expand_point(campaign, p.parameters)) {
      jobs.push_back(store::new_job(spec, kSolverVersion));
    }
  }
  return jobs;
}

void insert_points(store::Database& db, const Setup& setup, const std::string& stage, int iteration,
                   const std::vector<Json>& parameter_sets, std::size_t first_position) {
  store::Transaction transaction(db);
  store::Statement insert = db.prepare(
      "INSERT INTO calibration_points (campaign_id, position, stage, iteration, "
      "parameters_json, param_set_id) VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  std::size_t position = first_position;
  for (const Json& values : parameter_sets) {
    const auto jobs = campaign::expand_point(setup.campaign, values);
    if (jobs.empty()) throw std::logic_error("a calibration point without jobs (no seeds)");
    insert.reset();
    insert.bind(1, setup.campaign_id).bind(2, static_cast<std::int64_t>(position++));
    insert.bind(3, stage).bind(4, iteration).bind(5, json::canonical_dump(values));
    insert.bind(6, jobs.front().param_set_id).run();
  }
  transaction.commit();
}

Json point_json(const std::vector<Parameter>& parameters, const Point& x) {
  Json values = Json::object();
  for (std::size_t i = 0; i < parameters.size(); ++i) values[parameters[i].name] = x[i];
  return values;
}

Point point_of(const std::vector<Parameter>& parameters, const Json& values) {
  Point x;
  for (const Parameter& p : parameters) x.push_back(values.at(p.name).get<double>());
  return x;
}

// A stored point (natural values) in the search space, and a search-space point as stored.
Point search_point_of(const std::vector<Parameter>& parameters, const Json& values) {
  return to_search(point_of(parameters, values), parameters);
}
Json point_json_of_search(const std::vector<Parameter>& parameters, const Point& search) {
  return point_json(parameters, from_search(search, parameters));
}

// Every point has ended failed (none pending or evaluated): at the screening stage, the start
// design gave the optimiser nothing to learn from.
bool every_point_failed(const std::vector<CalibrationPoint>& points) {
  return !points.empty() && std::all_of(points.begin(), points.end(),
                                        [](const auto& p) { return p.status == "failed"; });
}

// Evaluates the pending points whose realisations have all ended (done or failed).
void evaluate(store::Database& db, const Setup& setup, spdlog::logger& log) {
  const auto reports = stats::aggregate_campaign(db, setup.campaign_id, setup.grid);
  std::vector<CalibrationPoint> points = load_points(db, setup.campaign_id);
  store::Transaction transaction(db);
  store::Statement update = db.prepare(
      std::string(
          "UPDATE calibration_points SET status = ?3, objective = ?4, n_done = ?5, n_failed = ?6, "
          "evaluated_at = ") +
      kNow + " WHERE campaign_id = ?1 AND position = ?2");
  for (const CalibrationPoint& p : points) {
    if (p.status != "pending") continue;
    // The point's group at each target rate; it is evaluated once every one has ended.
    std::vector<const stats::GroupReport*> groups;
    for (const RateCurve& target : setup.targets) {
      const auto report = std::find_if(reports.begin(), reports.end(), [&](const auto& r) {
        return r.key.param_set_id == p.param_set_id && r.key.protocol == setup.protocol &&
               stats::same_rate(r.key.rate_mm_s, target.rate_mm_s);
      });
      if (report == reports.end() || report->n_pending > 0) break;
      groups.push_back(&*report);
    }
    if (groups.size() != setup.targets.size()) continue;
    std::optional<double> objective;
    std::size_t n_done = 0, n_failed = 0, n_jobs = 0;
    double sum_of_squares = 0.0;
    std::string per_rate;
    bool every_rate = true;
    for (std::size_t r = 0; r < groups.size(); ++r) {
      const RateCurve& target = setup.targets[r];
      n_done += groups[r]->n_done;
      n_failed += groups[r]->n_failed;
      n_jobs += groups[r]->n_jobs;
      std::optional<double> rmsle;
      if (groups[r]->n_done > 0) {
        const stats::GroupKey key{p.param_set_id, target.rate_mm_s, setup.protocol};
        if (const auto curve = simulated_mean_curve(db, setup.campaign_id, key, setup.grid)) {
          const Comparison c = compare(*curve, target.curve, setup.grid, setup.window);
          rmsle = setup.relative ? c.rmsle_relative : c.rmsle_log1p;
        }
      }
      every_rate = every_rate && rmsle.has_value();
      if (rmsle) sum_of_squares += *rmsle * *rmsle;
      per_rate += fmt::format("{}{} mm/s {}", per_rate.empty() ? "" : ", ",
                              json::canonical_dump(Json(target.rate_mm_s)),
                              rmsle                    ? fmt::format("{:.6g}", *rmsle)
                              : groups[r]->n_done == 0 ? std::string("no realisation done")
                                                       : std::string("short of the window"));
    }
    if (every_rate) objective = std::sqrt(sum_of_squares / static_cast<double>(groups.size()));
    update.reset();
    update.bind(1, setup.campaign_id).bind(2, static_cast<std::int64_t>(p.position));
    update.bind(3, objective ? "evaluated" : "failed").bind(4, objective);
    update.bind(5, static_cast<std::int64_t>(n_done));
    update.bind(6, static_cast<std::int64_t>(n_failed)).run();
    const std::string rates = groups.size() > 1 ? " (" + per_rate + ")" : "";
    if (objective) {
      log.info("calibration point {} ({}): objective {:.6g}{}", p.position,
               json::canonical_dump(p.parameters), *objective, rates);
    } else {
      log.warn(
          "calibration point {} ({}): failed ({} of {} realisations done{}){}", p.position,
          json::canonical_dump(p.parameters), n_done, n_jobs,
          n_done > 0 && groups.size() == 1 ? ", curve does not reach the objective window" : "",
          rates);
    }
  }
  transaction.commit();
}

struct State {
  bool exists = false;
  std::string definition_sha256, stage;
  Json active, anova, convergence;
};

State read_state(store::Database& db, std::int64_t campaign_id) {
  store::Statement q = db.prepare(
      "SELECT definition_sha256, stage, active_json, anova_json, convergence_json "
      "FROM calibration_state WHERE campaign_id = ?1");
  q.bind(1, campaign_id);
  State s;
  if (!q.step()) return s;
  s.exists = true;
  s.definition_sha256 = q.column_text(0);
  s.stage = q.column_text(1);
  if (auto t = q.column_optional_text(2)) s.active = Json::parse(*t);
  if (auto t = q.column_optional_text(3)) s.anova = Json::parse(*t);
  if (auto t = q.column_optional_text(4)) s.convergence = Json::parse(*t);
  return s;
}

void write_state(store::Database& db, std::int64_t campaign_id, const std::string& definition,
                 const State& s, const Json& surrogate = nullptr) {
  store::Statement q = db.prepare(
      std::string(
          "INSERT INTO calibration_state (campaign_id, definition_sha256, stage, active_json, "
          "anova_json, surrogate_json, convergence_json, updated_at) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ") +
      kNow +
      ") "
      "ON CONFLICT (campaign_id) DO UPDATE SET stage = excluded.stage, "
      "active_json = excluded.active_json, anova_json = excluded.anova_json, "
      "surrogate_json = coalesce(excluded.surrogate_json, calibration_state.surrogate_json), "
      "convergence_json = excluded.convergence_json, updated_at = excluded.updated_at");
  q.bind(1, campaign_id).bind(2, definition).bind(3, s.stage);
  auto text = [](const Json& j) -> std::optional<std::string> {
    if (j.is_null()) return std::nullopt;
    return j.dump();
  };
  q.bind(4, text(s.active)).bind(5, text(s.anova)).bind(6, text(surrogate));
  q.bind(7, text(s.convergence)).run();
}

std::optional<double> best_of(const std::vector<CalibrationPoint>& points, int iteration,
                              bool up_to) {
  std::optional<double> best;
  for (const CalibrationPoint& p : points) {
    if (!p.objective) continue;
    if (up_to ? p.iteration > iteration : p.iteration != iteration) continue;
    if (!best || *p.objective < *best) best = p.objective;
  }
  return best;
}

StoppingOptions stopping_of(const Json& settings) {
  StoppingOptions s;
  s.min_iterations = settings.at("min_iterations").get<std::size_t>();
  s.max_iterations = settings.at("max_iterations").get<std::size_t>();
  s.tolerance = settings.at("tolerance").get<double>();
  s.window = settings.at("lookback").get<std::size_t>();
  return s;
}

ConvergenceCheck convergence_of(const std::vector<CalibrationPoint>& points, const Json& settings) {
  int last = 0;
  for (const CalibrationPoint& p : points) last = std::max(last, p.iteration);
  std::vector<std::optional<double>> iteration_best;
  for (int t = 1; t <= last; ++t) iteration_best.push_back(best_of(points, t, false));
  return check_convergence(iteration_best, stopping_of(settings), best_of(points, 0, false));
}

Json convergence_json(const ConvergenceCheck& c) {
  Json best = Json::array();
  for (const auto& b : c.best_so_far) best.push_back(b ? Json(*b) : Json(nullptr));
  return {{"iterations", c.iterations},
          {"best_so_far", best},
          {"delta", c.delta ? Json(*c.delta) : Json(nullptr)},
          {"reason", c.reason == StopReason::kConverged       ? "converged"
                     : c.reason == StopReason::kMaxIterations ? "max_iterations"
                                                              : "continue"}};
}

}  // namespace

std::vector<Parameter> calibrated_parameters(const campaign::Campaign& campaign) {
  std::vector<Parameter> out;
  const Json& settings = campaign.kind_settings;
  const Json log_scale = settings.contains("log_scale") ? settings.at("log_scale") : Json::array();
  for (const auto& [name, range] : settings.at("parameters").items()) {
    const bool log = std::find(log_scale.begin(), log_scale.end(), Json(name)) != log_scale.end();
    out.push_back({name, range.at(0).get<double>(), range.at(1).get<double>(), log});
  }
  return out;
}

store::SubmitReport submit_calibration(store::Database& db, const campaign::Campaign& campaign) {
  store::JobStore store(db);
  const auto existing = store.find_campaign(campaign.name);
  std::vector<CalibrationPoint> known;
  if (existing) known = load_points(db, existing->id);
  return store.submit(store::campaign_record(campaign), jobs_of(campaign, known));
}

CalibrationSummary run_calibration(store::Database& db, const campaign::Campaign& campaign,
                                   exec::Executor& executor, const exec::RunOptions& options,
                                   spdlog::logger& log) {
  if (campaign.kind != campaign::Kind::kCalibration) {
    throw std::invalid_argument("campaign '" + campaign.name + "' is not a calibration");
  }
  const Json& settings = campaign.kind_settings;
  store::JobStore store(db);
  Setup setup{campaign,
              0,
              calibrated_parameters(campaign),
              {},
              settings,
              options.grid,
              {},
              {},
              false,
              campaign.run.at("protocol").at("kind").get<std::string>()};
  setup.search = search_space(setup.parameters);
  setup.targets = target_curves(db, settings.at("target"), setup.grid);
  // A one-rate or exponential target is compared at the campaign's one rate.
  if (setup.targets.size() == 1) setup.targets.front().rate_mm_s = campaign.rates_mm_s.front();
  setup.window = {settings.at("objective").at("window").at(0).get<double>(),
                  settings.at("objective").at("window").at(1).get<double>()};
  setup.relative = settings.at("objective").at("form") == "relative";

  const store::CampaignRecord record = store::campaign_record(campaign);
  submit_calibration(db, campaign);  // the campaign row (and, on a resume, its jobs as they are)
  setup.campaign_id = store.find_campaign(campaign.name)->id;
  State state = read_state(db, setup.campaign_id);
  if (state.exists && state.definition_sha256 != campaign.definition_sha256) {
    throw std::invalid_argument(
        "calibration campaign '" + campaign.name +
        "' was started with another definition; its points and decisions belong to that one "
        "(give the changed calibration a new name)");
  }
  if (!state.exists) {
    state.exists = true;
    state.stage = "screening";
    write_state(db, setup.campaign_id, campaign.definition_sha256, state);
  }

  CalibrationSummary summary;
  const bool factorial = settings.at("screening") == "full_factorial";
  for (;;) {
    std::vector<CalibrationPoint> points = load_points(db, setup.campaign_id);
    if (points.empty()) {
      std::vector<Json> start;
      if (factorial) {
        for (const Point& x : full_factorial(setup.search).natural) {
          start.push_back(point_json_of_search(setup.parameters, x));
        }
      } else {
        const std::size_t n = settings.contains("initial_points")
                                  ? settings.at("initial_points").get<std::size_t>()
                                  : 2 * setup.parameters.size() + 1;
        for (const Point& x :
             latin_hypercube(setup.search, n, settings.at("seed").get<std::uint64_t>())) {
          start.push_back(point_json_of_search(setup.parameters, x));
        }
      }
      insert_points(db, setup, factorial ? "factorial" : "initial", 0, start, 0);
      log.info("calibration '{}': {} {} points", campaign.name, start.size(),
               factorial ? "full-factorial" : "space-filling");
      continue;
    }
    const bool pending = std::any_of(points.begin(), points.end(),
                                     [](const auto& p) { return p.status == "pending"; });
    if (pending) {
      store.submit(record, jobs_of(campaign, points));
      summary.last_run = exec::run_campaign(db, campaign.name, executor, options, log);
      ++summary.batches;
      evaluate(db, setup, log);
      if (summary.last_run.signal != 0 || summary.last_run.aborted) {
        summary.interrupted = true;
        break;
      }
      points = load_points(db, setup.campaign_id);
      if (std::any_of(points.begin(), points.end(),
                      [](const auto& p) { return p.status == "pending"; })) {
        // Realisations still running elsewhere (--no-wait) or not started: nothing to decide.
        summary.interrupted = true;
        break;
      }
    }
    if (state.stage == "screening" && every_point_failed(points)) {
      // Not one point of the start design has a curve: an optimiser has nothing to learn from,
      // and its proposals would fail the same way (a parameter range the solver cannot run).
      // The stored stage stays "screening"; read_calibration reports it as "failed".
      log.error(
          "calibration '{}': every point of the start design failed ({} points; tetragel status "
          "--campaign {} gives the solver's errors); nothing to optimise",
          campaign.name, points.size(), campaign.name);
      break;
    }
    if (state.stage == "screening") {
      std::vector<std::string> active;
      if (factorial) {
        const FactorialDesign design = full_factorial(setup.search);
        std::vector<std::optional<double>> response;
        for (const CalibrationPoint& p : points) response.push_back(p.objective);
        try {
          const AnovaTable table = anova_two_factor(design, response);
          state.anova = table;
          active = significant_parameters(table, settings.at("alpha").get<double>());
          log.info("calibration '{}': ANOVA on {} of {} runs:\n{}", campaign.name,
                   table.runs - table.missing, table.runs, format_table(table));
        } catch (const std::exception& e) {
          log.warn("calibration '{}': no ANOVA ({}); every parameter goes on", campaign.name,
                   e.what());
        }
        if (active.empty()) {
          log.warn(
              "calibration '{}': no parameter significant at alpha = {}; every parameter "
              "goes on",
              campaign.name, settings.at("alpha").get<double>());
        }
      }
      if (active.empty()) {
        for (const Parameter& p : setup.parameters) active.push_back(p.name);
      }
      // Mid-range in the search space: a log-scaled parameter is fixed at its bounds' geometric
      // mean.
      const Subspace sub = fix_at_mid_range(setup.search, active);
      Json fixed = Json::object();
      for (std::size_t i = 0; i < sub.all.size(); ++i) {
        if (std::find(sub.active.begin(), sub.active.end(), i) == sub.active.end()) {
          fixed[sub.all[i].name] = from_search(sub.full_values[i], setup.parameters[i]);
        }
      }
      state.active = {{"active", active}, {"fixed", fixed}};
      state.stage = "optimisation";
      write_state(db, setup.campaign_id, campaign.definition_sha256, state);
      continue;
    }
    if (state.stage != "optimisation") break;  // converged or max_iterations: done

    const ConvergenceCheck check = convergence_of(points, settings);
    state.convergence = convergence_json(check);
    if (check.stop()) {
      state.stage = check.reason == StopReason::kConverged ? "converged" : "max_iterations";
      write_state(db, setup.campaign_id, campaign.definition_sha256, state);
      log.info("calibration '{}': {} after {} iterations", campaign.name, state.stage,
               check.iterations);
      break;
    }
    // The next batch, in the subspace of the parameters that went on.
    const std::vector<std::string> active =
        state.active.at("active").get<std::vector<std::string>>();
    const Subspace sub = fix_at_mid_range(setup.search, active);
    const std::vector<Parameter> bounds = sub.active_parameters();
    std::vector<Evaluation> history;
    for (const CalibrationPoint& p : points) {
      history.push_back(
          {sub.project(search_point_of(setup.parameters, p.parameters)), p.objective});
    }
    BatchOptions batch;
    batch.batch_size = settings.at("batch_size").get<std::size_t>();
    const int iteration = static_cast<int>(check.iterations) + 1;
    const std::uint64_t seed = settings.at("seed").get<std::uint64_t>() * 1000003ull +
                               static_cast<std::uint64_t>(iteration);
    const Proposal proposal = propose(history, bounds, batch, seed);
    std::vector<Json> next;
    for (const Point& x : proposal.points) {
      next.push_back(point_json_of_search(setup.parameters, sub.embed(x)));
    }
    write_state(db, setup.campaign_id, campaign.definition_sha256, state,
                proposal.model ? proposal.model->to_json() : Json(nullptr));
    insert_points(db, setup, "optimisation", iteration, next, points.size());
    log.info("calibration '{}': iteration {}: {} points proposed", campaign.name, iteration,
             next.size());
  }
  summary.report = read_calibration(db, setup.campaign_id);
  return summary;
}

CalibrationReport read_calibration(store::Database& db, std::int64_t campaign_id) {
  CalibrationReport r;
  const State state = read_state(db, campaign_id);
  r.stage = state.exists ? state.stage : "screening";
  r.points = load_points(db, campaign_id);
  if (r.stage == "screening" && every_point_failed(r.points))
    r.stage = "failed";  // run_calibration stops there
  if (!state.anova.is_null()) r.anova = state.anova.get<AnovaTable>();
  if (!state.active.is_null()) {
    r.active = state.active.at("active").get<std::vector<std::string>>();
    r.fixed = state.active.at("fixed");
  }
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    const auto& o = r.points[i].objective;
    if (o && (!r.best || *o < *r.points[*r.best].objective)) r.best = i;
  }
  int last = 0;
  for (const CalibrationPoint& p : r.points) last = std::max(last, p.iteration);
  for (int t = 1; t <= last; ++t) {
    r.iteration_best.push_back(best_of(r.points, t, false));
    r.best_so_far.push_back(best_of(r.points, t, true));
  }
  if (!state.convergence.is_null() && !state.convergence.at("delta").is_null()) {
    r.last_delta = state.convergence.at("delta").get<double>();
  }
  return r;
}

std::optional<Identifiability> identify(const CalibrationReport& report,
                                        const campaign::Campaign& campaign) {
  const std::vector<Parameter> all = calibrated_parameters(campaign);
  std::vector<std::string> active = report.active;
  if (active.empty()) {
    for (const Parameter& p : all) active.push_back(p.name);
  }
  const Subspace sub = fix_at_mid_range(search_space(all), active);
  std::vector<Evaluation> history;
  for (const CalibrationPoint& p : report.points) {
    if (p.status == "pending") continue;
    history.push_back({sub.project(search_point_of(all, p.parameters)), p.objective});
  }
  std::optional<Identifiability> id = identifiability(
      history, sub.active_parameters(), campaign.kind_settings.at("seed").get<std::uint64_t>());
  // The intervals back in natural units (a log-scaled one's span is judged in its search space:
  // identified when it spans at most half of its decades).
  if (id) {
    for (ParameterInterval& interval : id->parameters) {
      const auto p = std::find_if(all.begin(), all.end(),
                                  [&](const Parameter& q) { return q.name == interval.name; });
      if (p == all.end() || !p->log_scale) continue;
      interval.log_scale = true;
      interval.min = p->min;
      interval.max = p->max;
      for (double* v : {&interval.best, &interval.model_best, &interval.lo, &interval.hi}) {
        if (std::isfinite(*v)) *v = from_search(*v, *p);
      }
    }
  }
  return id;
}

}  // namespace tetragel::calibrate
