#include "orchestrator/calibrate/identify.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "orchestrator/calibrate/eigen.h"
#include "orchestrator/calibrate/gp.h"

namespace tetragel::calibrate {

std::optional<Identifiability> identifiability(std::span<const Evaluation> history,
                                               std::span<const Parameter> bounds,
                                               std::uint64_t seed, const IdentifyOptions& options) {
  std::vector<const Evaluation*> ok;
  for (const Evaluation& e : history) {
    if (e.objective) ok.push_back(&e);
  }
  if (ok.size() < options.min_evaluations || bounds.empty()) return std::nullopt;
  const auto d = static_cast<Eigen::Index>(bounds.size());
  Eigen::MatrixXd x(static_cast<Eigen::Index>(ok.size()), d);
  Eigen::VectorXd y(static_cast<Eigen::Index>(ok.size()));
  Eigen::VectorXd lower(d), upper(d);
  for (Eigen::Index i = 0; i < d; ++i) {
    lower(i) = bounds[static_cast<std::size_t>(i)].min;
    upper(i) = bounds[static_cast<std::size_t>(i)].max;
  }
  std::size_t best = 0;
  for (std::size_t r = 0; r < ok.size(); ++r) {
    for (Eigen::Index i = 0; i < d; ++i) {
      x(static_cast<Eigen::Index>(r), i) = ok[r]->x[static_cast<std::size_t>(i)];
    }
    y(static_cast<Eigen::Index>(r)) = *ok[r]->objective;
    if (*ok[r]->objective < *ok[best]->objective) best = r;
  }
  const GaussianProcess gp = GaussianProcess::fit(x, y, lower, upper, seed);

  // The sample: a Latin hypercube over the box and the evaluated points themselves.
  std::vector<Point> sample =
      latin_hypercube(bounds, options.samples_per_dimension * bounds.size(), seed ^ 0x1d3f);
  for (const Evaluation* e : ok) sample.push_back(e->x);
  std::vector<GpPrediction> predicted;
  predicted.reserve(sample.size());
  double mu_min = std::numeric_limits<double>::infinity();
  std::size_t at_min = 0;
  for (const Point& p : sample) {
    predicted.push_back(gp.predict(Eigen::Map<const Eigen::VectorXd>(p.data(), d)));
    if (predicted.back().mean < mu_min) {
      mu_min = predicted.back().mean;
      at_min = predicted.size() - 1;
    }
  }
  const double scale = gp.output_scale();
  const double noise_var = gp.hyperparameters().noise_variance * scale * scale;

  Identifiability out;
  out.evaluations = ok.size();
  out.noise_sd = std::sqrt(noise_var);
  out.model_minimum = mu_min;
  out.samples = sample.size();
  for (std::size_t i = 0; i < bounds.size(); ++i) {
    ParameterInterval p;
    p.name = bounds[i].name;
    p.min = bounds[i].min;
    p.max = bounds[i].max;
    p.best = ok[best]->x[i];
    p.model_best = sample[at_min][i];
    p.lo = std::numeric_limits<double>::infinity();
    p.hi = -std::numeric_limits<double>::infinity();
    out.parameters.push_back(p);
  }
  for (std::size_t s = 0; s < sample.size(); ++s) {
    const double allowed = options.k * std::sqrt(noise_var + std::max(0.0, predicted[s].variance));
    if (predicted[s].mean - mu_min > allowed) continue;
    ++out.region_samples;
    for (std::size_t i = 0; i < bounds.size(); ++i) {
      out.parameters[i].lo = std::min(out.parameters[i].lo, sample[s][i]);
      out.parameters[i].hi = std::max(out.parameters[i].hi, sample[s][i]);
    }
  }
  for (ParameterInterval& p : out.parameters) {
    p.identified = p.hi - p.lo <= options.identified_fraction * (p.max - p.min);
  }
  return out;
}

void to_json(nlohmann::json& j, const Identifiability& id) {
  nlohmann::json params = nlohmann::json::array();
  for (const ParameterInterval& p : id.parameters) {
    params.push_back({{"name", p.name},
                      {"bounds", {p.min, p.max}},
                      {"best", p.best},
                      {"model_best", p.model_best},
                      {"interval", {p.lo, p.hi}},
                      {"identified", p.identified},
                      {"scale", p.log_scale ? "log" : "linear"}});
  }
  j = {{"evaluations", id.evaluations},
       {"noise_sd", id.noise_sd},
       {"model_minimum", id.model_minimum},
       {"region_samples", id.region_samples},
       {"samples", id.samples},
       {"parameters", params}};
}

}  // namespace tetragel::calibrate
