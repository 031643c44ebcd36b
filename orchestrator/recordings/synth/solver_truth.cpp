#include "orchestrator/recordings/synth/solver_truth.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>

#include "orchestrator/recordings/analysis/signal.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/stats/result_reader.h"
#include "orchestrator/store/migrations.h"
#include "solver/json/sha256.h"

namespace tetragel::recordings {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

[[noreturn]] void fail(const std::string& file, const std::string& message) {
  throw InvalidInput({{file, std::nullopt, std::nullopt, message}});
}

// The law of one curve: compression H [mm] of a bead of diameter d, by similarity with the
// result's bead of initial height d0 (same strain H/d, force times (d/d0)^2).
BeadLaw curve_law(const std::shared_ptr<const SolverCurve>& curve, double d, double scale) {
  const double size = (d / curve->initial_height_mm) * (d / curve->initial_height_mm);
  const double factor = scale * size;
  BeadLaw law;
  law.force_n = [curve, d, factor](double h) {
    if (h <= 0.0) return 0.0;
    const auto f = interpolate(curve->strain, curve->force_n, h / d);
    // Solver forces can dip below zero (a dynamic bead bouncing off the wall); the
    // instrument's load cell sees the bead pressing, never pulling.
    return f ? factor * std::max(0.0, *f) : 0.0;
  };
  law.max_compression_mm = curve->strain.back() * d;
  if (curve->unloading_strain.size() >= 2) {
    law.unloading_turn_compression_mm = curve->unloading_strain.back() * d;
    law.unloading_zero_compression_mm = curve->unloading_strain.front() * d;
    law.unloading_force_n = [curve, d, factor](double h) {
      if (h <= curve->unloading_strain.front() * d) return 0.0;
      const double strain = std::min(h / d, curve->unloading_strain.back());
      const auto f = interpolate(curve->unloading_strain, curve->unloading_force_n, strain);
      return f ? factor * std::max(0.0, *f) : 0.0;
    };
  }
  if (curve->hold_time_s.size() >= 2) {
    law.hold_duration_s = curve->hold_time_s.back();
    law.hold_compression_mm = curve->hold_strain * d;
    law.hold_force_n = [curve, factor](double t) {
      const double clamped = std::clamp(t, 0.0, curve->hold_time_s.back());
      const auto f = interpolate(curve->hold_time_s, curve->hold_force_n, clamped);
      return f ? factor * std::max(0.0, *f) : 0.0;
    };
  }
  return law;
}

// A cyclic or relaxation run's own unloading branch or hold, from its /series (phase 2: the
// upper wall going back up until the force is zero; phase 3: the wall at rest). The turning
// point (the last loading sample) opens both.
void read_branches(const std::string& name, const stats::ResultFile& result, SolverCurve& c) {
  if (c.protocol != "cyclic" && c.protocol != "relaxation") return;
  stats::BeadSeries series;
  try {
    series = stats::read_bead_series(name);
  } catch (const stats::ResultFileError& error) {
    fail(name, error.what());
  }
  double alpha = 1.0;
  if (result.derived.contains("time_scale") && result.derived["time_scale"].is_number())
    alpha = result.derived["time_scale"].get<double>();
  const int wanted = c.protocol == "cyclic" ? 2 : 3;
  std::size_t first = series.phase.size();
  for (std::size_t i = 0; i < series.phase.size(); ++i) {
    if (series.phase[i] == wanted) {
      first = i;
      break;
    }
  }
  // A run that ended before its unloading or hold has none (a truth that replays branches
  // refuses it; a mean-curve truth does not use them).
  if (first == series.phase.size() || first == 0) return;
  const std::size_t turn = first - 1;
  // The hold from its first sample at rest, its clock from there: at the stop, an accelerated
  // run's force drops within one sample by its contact damping, which goes with the wall's
  // speed (up to ~20 % of the force on the small beads at 50 mm/s) and is absent at the real
  // rate. The instrument starts the hold's relaxation at the loading's force of the turn.
  const std::size_t opens = wanted == 3 ? first : turn;
  std::vector<double> x, f;
  for (std::size_t i = opens; i < series.phase.size(); ++i) {
    if (i > turn && series.phase[i] != wanted) break;
    if (!std::isfinite(series.force_n[i]) || !std::isfinite(series.strain[i])) break;
    x.push_back(wanted == 2 ? series.strain[i] : alpha * (series.time_s[i] - series.time_s[opens]));
    f.push_back(series.force_n[i]);
  }
  if (wanted == 3) {
    c.hold_time_s = std::move(x);
    c.hold_force_n = std::move(f);
    c.hold_strain = series.strain[turn];
    return;
  }
  // By increasing strain; a sample that does not lower the strain (the wall at its turn) is
  // left out, so that the interpolation's abscissae increase strictly.
  for (std::size_t k = x.size(); k-- > 0;) {
    if (!c.unloading_strain.empty() && !(x[k] > c.unloading_strain.back())) continue;
    c.unloading_strain.push_back(x[k]);
    c.unloading_force_n.push_back(f[k]);
  }
}

class SolverTruth final : public Truth {
 public:
  SolverTruth(std::vector<SolverCurve> curves, RealisationUse use, RateLaw rate, json source)
      : use_(use), rate_(rate), source_(std::move(source)) {
    for (SolverCurve& c : curves) {
      // Replayed branches must come from every realisation: a replicate would otherwise fall back
      // on the assumed shape behind a real run.
      if (use == RealisationUse::kCycle && (c.protocol == "cyclic" || c.protocol == "relaxation") &&
          (c.protocol == "cyclic" ? c.unloading_strain.size() : c.hold_time_s.size()) < 2) {
        fail(c.file,
             "a " + c.protocol + " run whose /series has no " +
                 (c.protocol == "cyclic" ? "unloading branch (phase 2)" : "hold (phase 3)") +
                 " to replay (did it end early?); --realisations mean uses the assumed "
                 "shape instead");
      }
      curves_.push_back(std::make_shared<const SolverCurve>(std::move(c)));
    }
    mean_ = std::make_shared<const SolverCurve>(mean_curve());
  }

  BeadLaw bead(double d, double rate) const override {
    return curve_law(mean_, d, rate_.factor(rate) / rate_.factor(mean_->rate_mm_s));
  }

  BeadLaw replicate_bead(int replicate, double d, double rate) const override {
    return curve_law(curve_of(replicate), d, rate_.factor(rate) / rate_.factor(mean_->rate_mm_s));
  }

  std::optional<double> replicate_diameter_mm(int replicate, double /*rate*/) const override {
    return curve_of(replicate)->initial_height_mm;
  }

  std::optional<double> native_rate_mm_s() const override { return mean_->rate_mm_s; }

  json describe() const override {
    json realisations = json::array();
    for (const auto& c : curves_) {
      json r{{"file", c->file},
             {"sha256", c->sha256},
             {"solver_version", c->solver_version},
             {"initial_height_mm", c->initial_height_mm},
             {"max_strain", c->strain.back()},
             {"points", c->strain.size()}};
      if (c->seed) r["seed"] = *c->seed;
      if (!c->job_id.empty()) r["job_id"] = c->job_id;
      realisations.push_back(std::move(r));
    }
    return {
        {"law", "solver"},
        {"description",
         "loading curve(s) of tetragel-solver bead results (/curve/strain, /curve/force); "
         "compression = strain x initial height; other diameters by similarity (same "
         "strain, force times (d/d0)^2)"},
        {"source", source_},
        {"rate_mm_s", mean_->rate_mm_s},
        {"protocol", mean_->protocol},
        {"replicates",
         use_ == RealisationUse::kCycle
             ? "cycle: replicate k takes realisation (k - 1) mod n, at its initial height"
             : "mean: every replicate takes the mean curve at the mean initial height"},
        {"mean_initial_height_mm", mean_->initial_height_mm},
        {"unloading", use_ == RealisationUse::kCycle && !curves_.front()->unloading_strain.empty()
                          ? "the realisation's own (/series phase 2)"
                          : "none of its own: the instrument simulator's unloading model"},
        {"hold", use_ == RealisationUse::kCycle && !curves_.front()->hold_time_s.empty()
                     ? "the realisation's own (/series phase 3, real time)"
                     : "none of its own: the instrument simulator's relaxation model"},
        {"realisations", realisations},
        {"rate_law", rate_.to_json()}};
  }

 private:
  std::shared_ptr<const SolverCurve> curve_of(int replicate) const {
    if (use_ == RealisationUse::kMean) return mean_;
    const auto n = static_cast<int>(curves_.size());
    return curves_[static_cast<std::size_t>(((replicate - 1) % n + n) % n)];
  }

  SolverCurve mean_curve() const {
    SolverCurve mean;
    mean.rate_mm_s = curves_.front()->rate_mm_s;
    mean.protocol = curves_.front()->protocol;
    double end = curves_.front()->strain.back();
    double height = 0.0;
    for (const auto& c : curves_) {
      end = std::min(end, c->strain.back());
      height += c->initial_height_mm;
    }
    mean.initial_height_mm = height / static_cast<double>(curves_.size());
    for (double strain : curves_.front()->strain) {
      if (strain > end) break;
      double sum = 0.0;
      for (const auto& c : curves_) sum += interpolate(c->strain, c->force_n, strain).value();
      mean.strain.push_back(strain);
      mean.force_n.push_back(sum / static_cast<double>(curves_.size()));
    }
    return mean;
  }

  std::vector<std::shared_ptr<const SolverCurve>> curves_;
  std::shared_ptr<const SolverCurve> mean_;
  RealisationUse use_;
  RateLaw rate_;
  json source_;
};

std::string format_rate(double rate) {
  std::ostringstream out;
  out << rate;
  return out.str();
}

}  // namespace

SolverCurve read_solver_curve(const fs::path& path) {
  // Recorded absolute: the manifest should name the file wherever it is read from.
  const std::string name = fs::absolute(path).lexically_normal().string();
  stats::ResultFile result;
  try {
    result = stats::read_result_file(path);
  } catch (const stats::ResultFileError& error) {
    fail(name, error.what());
  }
  if (result.kind != "bead") fail(name, "a " + result.kind + " result, not a bead result");

  SolverCurve c;
  c.file = name;
  c.sha256 = ::tetragel::json::sha256_file_hex(name);
  c.seed = result.seed;
  c.solver_version = result.solver_version;
  const json& protocol = result.config.value("protocol", json::object());
  if (!protocol.is_object() || !protocol.contains("rate_mm_s") ||
      !protocol["rate_mm_s"].is_number() || !(protocol["rate_mm_s"].get<double>() > 0.0)) {
    fail(name, "the config attribute has no positive protocol.rate_mm_s");
  }
  c.rate_mm_s = protocol["rate_mm_s"].get<double>();
  c.protocol = protocol.value("kind", std::string("monotonic"));
  if (!result.derived.is_object() || !result.derived.contains("initial_height") ||
      !result.derived["initial_height"].is_number()) {
    fail(name, "the derived attribute has no numeric initial_height");
  }
  c.initial_height_mm = result.derived["initial_height"].get<double>() * 1e3;
  if (!(c.initial_height_mm > 0.0) || !std::isfinite(c.initial_height_mm)) {
    fail(name, "initial_height must be positive and finite");
  }

  // The curve up to its last finite force: beyond the strain a run reached it holds NaN.
  for (std::size_t i = 0; i < result.curve_strain.size(); ++i) {
    if (!std::isfinite(result.curve_force[i])) break;
    const double strain = result.curve_strain[i];
    if (!std::isfinite(strain) || strain < 0.0 || (i > 0 && !(strain > c.strain.back()))) {
      fail(name, "/curve/strain must be finite, >= 0 and strictly increasing (point " +
                     std::to_string(i) + ")");
    }
    c.strain.push_back(strain);
    c.force_n.push_back(result.curve_force[i]);
  }
  if (c.strain.size() < 2) fail(name, "/curve holds fewer than two points with a finite force");
  read_branches(name, result, c);
  return c;
}

namespace {

// The groups of a campaign that the selection leaves: exactly one, or (several_rates) one
// parameter set and protocol at one or more rates.
std::vector<CampaignRealisations> load_groups(const CampaignSelection& s, bool several_rates) {
  const std::string db_name = s.database.string();
  if (!fs::exists(s.database)) fail(db_name, "no results database here (give --db)");
  store::DatabaseOptions options;
  options.create = false;
  store::Database db = store::open_results_database(s.database, options);

  store::Statement found = db.prepare("SELECT id FROM campaigns WHERE name = ?");
  found.bind(1, s.campaign);
  if (!found.step()) fail(db_name, "no campaign named '" + s.campaign + "'");
  const std::int64_t campaign_id = found.column_int64(0);

  // Every bead job of the campaign, by group, in campaign order; the result columns are NULL
  // for jobs that are not done.
  store::Statement rows = db.prepare(
      "SELECT j.job_id, j.param_set_id, j.rate_mm_s, j.protocol, j.state, r.path, r.sha256 "
      "FROM campaign_jobs cj JOIN jobs j ON j.job_id = cj.job_id "
      "LEFT JOIN results r ON r.job_id = j.job_id "
      "WHERE cj.campaign_id = ? AND j.kind = 'bead' ORDER BY cj.position");
  rows.bind(1, campaign_id);
  struct Row {
    std::string job_id, path, sha256;
    bool done = false;
  };
  using Key = std::tuple<std::string, double, std::string>;
  std::map<Key, std::vector<Row>> groups;
  while (rows.step()) {
    const Key key{rows.column_text(1), rows.column_double(2), rows.column_text(3)};
    groups[key].push_back({rows.column_text(0), rows.column_optional_text(5).value_or(""),
                           rows.column_optional_text(6).value_or(""),
                           rows.column_text(4) == "done"});
  }
  if (groups.empty()) fail(db_name, "campaign '" + s.campaign + "' has no bead realisations");

  std::vector<const std::pair<const Key, std::vector<Row>>*> chosen;
  std::string listing;  // every group of the campaign, for the error messages
  for (const auto& group : groups) {
    const auto& [param_set, rate, protocol] = group.first;
    listing += "\n  param set " + param_set.substr(0, 12) + ", " + format_rate(rate) + " mm/s, " +
               protocol + " (" + std::to_string(group.second.size()) + " jobs)";
    const bool rate_ok =
        !s.rate_mm_s || std::abs(rate - *s.rate_mm_s) <= 1e-9 * std::abs(*s.rate_mm_s);
    if (rate_ok && param_set.rfind(s.param_set_prefix, 0) == 0) chosen.push_back(&group);
  }
  const auto selection_error = [&](const std::string& what) {
    fail(db_name, "campaign '" + s.campaign + "': " + what +
                      " the selection (choose with --truth-rate and/or --param-set):" + listing);
  };
  if (chosen.empty()) selection_error("no group matches");
  if (!several_rates && chosen.size() != 1) {
    selection_error(std::to_string(chosen.size()) + " groups match");
  }
  if (several_rates) {
    // One parameter set and protocol at several rates, each rate once.
    for (const auto* group : chosen) {
      if (std::get<0>(group->first) != std::get<0>(chosen.front()->first) ||
          std::get<2>(group->first) != std::get<2>(chosen.front()->first)) {
        selection_error("groups of several parameter sets or protocols match");
      }
    }
  }

  std::vector<CampaignRealisations> out;
  for (const auto* group : chosen) {
    CampaignRealisations g;
    std::tie(g.param_set_id, g.rate_mm_s, g.protocol) = group->first;
    g.jobs_in_group = group->second.size();
    for (const Row& row : group->second) {
      if (!row.done) continue;
      SolverCurve c = read_solver_curve(row.path);
      if (c.sha256 != row.sha256) {
        fail(row.path, "the file's SHA-256 is not the one recorded for job " + row.job_id +
                           " (changed since it was recorded; `tetragel repair` re-queues it)");
      }
      c.job_id = row.job_id;
      g.curves.push_back(std::move(c));
    }
    if (g.curves.empty()) {
      fail(db_name, "campaign '" + s.campaign + "': the group at " + format_rate(g.rate_mm_s) +
                        " mm/s has no done realisations yet");
    }
    out.push_back(std::move(g));
  }
  return out;
}

}  // namespace

CampaignRealisations load_campaign_realisations(const CampaignSelection& s) {
  return std::move(load_groups(s, false).front());
}

std::vector<CampaignRealisations> load_campaign_rate_groups(const CampaignSelection& s) {
  return load_groups(s, true);
}

std::unique_ptr<Truth> make_solver_truth(std::vector<SolverCurve> curves, RealisationUse use,
                                         const RateLaw& rate, json source) {
  if (curves.empty()) throw InvalidInput("a solver truth needs at least one result");
  for (const SolverCurve& c : curves) {
    if (std::abs(c.rate_mm_s - curves.front().rate_mm_s) > 1e-9 * curves.front().rate_mm_s) {
      fail(c.file, "ran at " + format_rate(c.rate_mm_s) + " mm/s, " + curves.front().file + " at " +
                       format_rate(curves.front().rate_mm_s) + " mm/s: one truth is one rate");
    }
  }
  return std::make_unique<SolverTruth>(std::move(curves), use, rate, std::move(source));
}

namespace {

// Several one-rate truths: each test rate is served by the truth made at that rate.
class RateTableTruth final : public Truth {
 public:
  explicit RateTableTruth(std::vector<std::unique_ptr<Truth>> truths)
      : truths_(std::move(truths)) {}

  BeadLaw bead(double d, double rate) const override { return at(rate).bead(d, rate); }
  BeadLaw replicate_bead(int replicate, double d, double rate) const override {
    return at(rate).replicate_bead(replicate, d, rate);
  }
  std::optional<double> replicate_diameter_mm(int replicate, double rate) const override {
    return at(rate).replicate_diameter_mm(replicate, rate);
  }
  json describe() const override {
    json rates = json::array();
    for (const auto& t : truths_) rates.push_back(t->describe());
    return {{"law", "solver, one truth per rate"},
            {"description",
             "each test rate is served by the solver realisations run at that rate (no rate "
             "law between them)"},
            {"rates", rates}};
  }

 private:
  const Truth& at(double rate) const {
    std::string known;
    for (const auto& t : truths_) {
      const double native = *t->native_rate_mm_s();
      if (std::abs(native - rate) <= 1e-9 * native) return *t;
      known += (known.empty() ? "" : ", ") + format_rate(native);
    }
    throw InvalidInput("the truth has realisations at " + known + " mm/s, not at " +
                       format_rate(rate) + " mm/s");
  }
  std::vector<std::unique_ptr<Truth>> truths_;
};

}  // namespace

std::unique_ptr<Truth> make_rate_table_truth(std::vector<std::unique_ptr<Truth>> truths) {
  if (truths.empty()) throw InvalidInput("a rate table truth needs at least one rate");
  for (const auto& t : truths) {
    if (!t->native_rate_mm_s()) throw InvalidInput("a rate table truth needs one-rate truths");
  }
  return std::make_unique<RateTableTruth>(std::move(truths));
}

}  // namespace tetragel::recordings
