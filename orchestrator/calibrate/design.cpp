#include "orchestrator/calibrate/design.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "orchestrator/calibrate/random.h"

namespace tetragel::calibrate {

void to_json(nlohmann::json& j, const Parameter& p) {
  j = nlohmann::json{{"name", p.name}, {"min", p.min}, {"max", p.max}};
  if (p.log_scale) j["scale"] = "log";
}

void from_json(const nlohmann::json& j, Parameter& p) {
  j.at("name").get_to(p.name);
  j.at("min").get_to(p.min);
  j.at("max").get_to(p.max);
  p.log_scale = j.value("scale", "linear") == "log";
}

void validate(std::span<const Parameter> parameters) {
  if (parameters.empty()) throw std::invalid_argument("calibration: no parameters");
  std::set<std::string> names;
  for (const Parameter& p : parameters) {
    if (p.name.empty()) throw std::invalid_argument("calibration: a parameter has no name");
    if (!names.insert(p.name).second)
      throw std::invalid_argument("calibration: parameter '" + p.name + "' given twice");
    if (!std::isfinite(p.min) || !std::isfinite(p.max) || !(p.min < p.max))
      throw std::invalid_argument("calibration: parameter '" + p.name +
                                  "' needs finite bounds with min < max");
    if (p.log_scale && !(p.min > 0.0))
      throw std::invalid_argument("calibration: parameter '" + p.name +
                                  "' is log-scaled and needs a positive lower bound");
  }
}

std::vector<Parameter> search_space(std::span<const Parameter> parameters) {
  validate(parameters);
  std::vector<Parameter> out;
  for (const Parameter& p : parameters) {
    out.push_back(p.log_scale ? Parameter{p.name, std::log10(p.min), std::log10(p.max), false} : p);
  }
  return out;
}

double to_search(double natural, const Parameter& p) {
  return p.log_scale ? std::log10(natural) : natural;
}

double from_search(double search, const Parameter& p) {
  if (!p.log_scale) return search;
  if (search == std::log10(p.min)) return p.min;
  if (search == std::log10(p.max)) return p.max;
  return std::pow(10.0, search);
}

double to_natural(double coded, const Parameter& p) {
  return 0.5 * (p.min + p.max) + coded * 0.5 * (p.max - p.min);
}

double to_coded(double natural, const Parameter& p) {
  return (natural - 0.5 * (p.min + p.max)) / (0.5 * (p.max - p.min));
}

namespace {
void check_size(std::size_t n, std::span<const Parameter> parameters) {
  if (n != parameters.size())
    throw std::invalid_argument("calibration: point has " + std::to_string(n) + " values for " +
                                std::to_string(parameters.size()) + " parameters");
}

// A point through a per-parameter map: value i through map(value, parameter i).
template <class Map>
Point each_parameter(std::span<const double> x, std::span<const Parameter> parameters, Map map) {
  check_size(x.size(), parameters);
  Point out(x.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = map(x[i], parameters[i]);
  return out;
}
}  // namespace

Point to_natural(std::span<const double> coded, std::span<const Parameter> parameters) {
  return each_parameter(coded, parameters,
                        [](double c, const Parameter& p) { return to_natural(c, p); });
}

Point to_coded(std::span<const double> natural, std::span<const Parameter> parameters) {
  return each_parameter(natural, parameters,
                        [](double v, const Parameter& p) { return to_coded(v, p); });
}

Point to_search(std::span<const double> natural, std::span<const Parameter> parameters) {
  return each_parameter(natural, parameters,
                        [](double v, const Parameter& p) { return to_search(v, p); });
}

Point from_search(std::span<const double> search, std::span<const Parameter> parameters) {
  return each_parameter(search, parameters,
                        [](double u, const Parameter& p) { return from_search(u, p); });
}

FactorialDesign full_factorial(std::span<const Parameter> parameters) {
  validate(parameters);
  const std::size_t k = parameters.size();
  if (k > 20) throw std::invalid_argument("full factorial: more than 20 factors");
  FactorialDesign d;
  d.parameters.assign(parameters.begin(), parameters.end());
  const std::size_t runs = std::size_t{1} << k;
  d.coded.reserve(runs);
  d.natural.reserve(runs);
  for (std::size_t r = 0; r < runs; ++r) {
    std::vector<double> c(k);
    Point v(k);
    for (std::size_t i = 0; i < k; ++i) {
      const bool high = ((r >> i) & 1U) != 0;
      c[i] = high ? 1.0 : -1.0;
      v[i] = high ? parameters[i].max : parameters[i].min;  // exact bounds, no rounding
    }
    d.coded.push_back(std::move(c));
    d.natural.push_back(std::move(v));
  }
  return d;
}

Point centre_point(std::span<const Parameter> parameters) {
  validate(parameters);
  Point v(parameters.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = to_natural(0.0, parameters[i]);
  return v;
}

std::vector<Parameter> Subspace::active_parameters() const {
  std::vector<Parameter> out;
  for (std::size_t i : active) out.push_back(all[i]);
  return out;
}

Point Subspace::embed(std::span<const double> active_point) const {
  if (active_point.size() != active.size())
    throw std::invalid_argument("subspace: point has " + std::to_string(active_point.size()) +
                                " values for " + std::to_string(active.size()) +
                                " active parameters");
  Point full = full_values;
  for (std::size_t a = 0; a < active.size(); ++a) full[active[a]] = active_point[a];
  return full;
}

Point Subspace::project(std::span<const double> full_point) const {
  check_size(full_point.size(), all);
  Point p(active.size());
  for (std::size_t a = 0; a < active.size(); ++a) p[a] = full_point[active[a]];
  return p;
}

Subspace fix_at_mid_range(std::span<const Parameter> all, std::span<const std::string> keep) {
  validate(all);
  Subspace s;
  s.all.assign(all.begin(), all.end());
  s.full_values = centre_point(all);
  for (const std::string& name : keep) {
    const auto it =
        std::find_if(all.begin(), all.end(), [&](const Parameter& p) { return p.name == name; });
    if (it == all.end())
      throw std::invalid_argument("subspace: '" + name + "' is not a calibrated parameter");
    s.active.push_back(static_cast<std::size_t>(it - all.begin()));
  }
  std::sort(s.active.begin(), s.active.end());
  s.active.erase(std::unique(s.active.begin(), s.active.end()), s.active.end());
  return s;
}

std::vector<Point> latin_hypercube(std::span<const Parameter> parameters, std::size_t n,
                                   std::uint64_t seed) {
  std::vector<Point> points(n, Point(parameters.size()));
  detail::SplitMix64 random(seed * 0x9E3779B97F4A7C15ull + 1);
  for (std::size_t d = 0; d < parameters.size(); ++d) {
    std::vector<std::size_t> strata(n);
    for (std::size_t i = 0; i < n; ++i) strata[i] = i;
    for (std::size_t i = n; i > 1; --i) std::swap(strata[i - 1], strata[random.next() % i]);
    for (std::size_t i = 0; i < n; ++i) {
      const double u = (static_cast<double>(strata[i]) + 0.5) / static_cast<double>(n);
      points[i][d] = parameters[d].min + u * (parameters[d].max - parameters[d].min);
    }
  }
  return points;
}

}  // namespace tetragel::calibrate
